"""Small Tikhonov terms on accelerations, wrenches and torques."""

from __future__ import annotations

import numpy as np

from wbc.exceptions import ConfigurationError
from wbc.jit import kernel, warms
from wbc.layout import Context
from wbc.task import Objective, Task


class Regularization(Task):
    """``½ (w_q ‖q̈‖² + w_λ ‖λ‖² + w_τ ‖τ‖²)``.

    Keyword Args:
        acceleration: ``w_q`` [s⁴/rad²].
        wrench: ``w_λ`` [1/N²].
        torque: ``w_τ`` [1/(N·m)²].
    """

    name = "regularization"

    def __init__(
        self, *, acceleration: float = 1e-6, wrench: float = 1e-6, torque: float = 1e-6
    ) -> None:
        super().__init__(weight=1.0)
        for key, value in (("acceleration", acceleration), ("wrench", wrench), ("torque", torque)):
            if not np.isfinite(value) or value < 0:
                raise ConfigurationError(f"regularization {key} weight must be >= 0, got {value!r}")
        self.weights = (float(acceleration), float(wrench), float(torque))

    def compute(self, ctx: Context) -> Objective:
        layout = ctx.layout
        w_q, w_l, w_t = self.weights
        n, na = layout.n, ctx.tau_matrix.shape[0]
        A = np.vstack([np.eye(n), ctx.tau_matrix])
        b = np.concatenate([np.zeros(n), -ctx.tau_offset])
        w = np.concatenate([np.full(n, w_q), np.full(na, w_t)])
        w[layout.wrenches] = w_l
        return Objective(A, b, w)

    def add_to(self, ctx: Context, H: np.ndarray, g: np.ndarray) -> None:
        """The diagonal on ``x``, plus ``w_τ ‖T x + t₀‖²`` through the torque map,
        in one kernel call (:func:`wbc.tasks.regularization.add_regularization`)."""
        w_q, w_l, w_t = self.weights
        add_regularization(H, g, ctx.layout.nv, w_q, w_l, w_t, ctx.tau_matrix, ctx.tau_offset)


# ---------------------------------------------------------------- kernels


@kernel
def add_regularization(
    H: np.ndarray,
    g: np.ndarray,
    nv: int,
    w_acceleration: float,
    w_wrench: float,
    w_torque: float,
    T: np.ndarray,
    t0: np.ndarray,
) -> None:
    """Add ``½ (w_q ‖q̈‖² + w_λ ‖λ‖² + w_τ ‖T x + t₀‖²)`` to the cost, in place.

    ``x = (q̈, λ)`` with ``q̈`` its first ``nv`` entries
    (:class:`wbc.tasks.Regularization`).
    """
    n = H.shape[0]
    for i in range(n):
        H[i, i] += w_acceleration if i < nv else w_wrench
    if w_torque == 0.0:
        return
    for r in range(T.shape[0]):
        for a in range(n):
            wa = w_torque * T[r, a]
            if wa == 0.0:
                continue
            g[a] += wa * t0[r]
            for b in range(n):
                H[a, b] += wa * T[r, b]


@warms
def _warm_up() -> None:
    z1 = np.zeros(6)
    add_regularization(np.zeros((6, 6)), z1.copy(), 3, 1.0, 1.0, 1.0, np.eye(6), z1)
