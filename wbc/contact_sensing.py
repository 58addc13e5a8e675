r"""Pad contact from the pads' force/torque sensors, with debounce and hysteresis.

A pad touches when the normal force it applies (the ``z`` force of
:meth:`wbc.pad_load.PadLoadCompensation.pads`: the raw F/T reading with the
pad's weight and inertia taken out, in the pad site's frame, whose ``z``
axis faces the object) stays above a threshold for a few consecutive
cycles, a debounce against sensor noise; it is free again when that force
stays below a lower one (hysteresis). No simulator contact list is read.
"""

from __future__ import annotations

import numpy as np

from .exceptions import ConfigurationError, check_count


class ContactDetector:
    """Contact of each pad from its measured normal force, with debounce and hysteresis.

    Args:
        n_pads: Number of pads ``P``.

    Keyword Args:
        threshold: Normal force [N] above which a pad counts as touching.
        release: Normal force [N] below which a touching pad counts as free
            (``< threshold``).
        cycles: Consecutive cycles the force must stay past a threshold
            before the state changes (≥ 1).

    Raises:
        ConfigurationError: If ``0 <= release < threshold`` or ``cycles >= 1``
            does not hold.
    """

    def __init__(
        self, n_pads: int, *, threshold: float = 2.0, release: float = 0.5, cycles: int = 3
    ) -> None:
        if not (np.isfinite(threshold) and np.isfinite(release) and 0 <= release < threshold):
            raise ConfigurationError(
                f"contact thresholds need 0 <= release < threshold, got release = {release!r} N, "
                f"threshold = {threshold!r} N"
            )
        cycles = check_count("cycles", cycles, 1)
        self.threshold = float(threshold)
        self.release = float(release)
        self.cycles = cycles
        self.touching = np.zeros(int(n_pads), dtype=bool)
        self._count = np.zeros(int(n_pads), dtype=np.int64)

    def reset(self) -> None:
        """Every pad free."""
        self.touching[:] = False
        self._count[:] = 0

    def update(self, normal_force: np.ndarray) -> np.ndarray:
        """Feed one cycle's normal forces ``(P,)`` [N]; the pads in contact ``(P,)`` (a view)."""
        f = np.asarray(normal_force, dtype=float)
        if f.shape != self.touching.shape:
            raise ConfigurationError(
                f"normal forces have shape {f.shape}, expected {self.touching.shape}"
            )
        # a pad's count runs while its force is past the threshold of the other state
        past = np.where(self.touching, f < self.release, f > self.threshold)
        self._count = np.where(past, self._count + 1, 0)
        flip = self._count >= self.cycles
        self.touching ^= flip
        self._count[flip] = 0
        return self.touching
