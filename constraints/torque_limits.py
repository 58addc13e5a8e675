r"""Actuator torque limits, ``−τ_max ≤ τ(x) ≤ τ_max``.

With ``τ`` eliminated from the decision vector, ``τ = T x + t₀``
(:class:`wbc.layout.Context`), the limits become rows
``−τ_max − t₀ ≤ T x ≤ τ_max − t₀``.
"""

from __future__ import annotations

import numpy as np

from wbc.constraint import InequalityConstraint
from wbc.exceptions import ConfigurationError
from wbc.jit import kernel, warms
from wbc.layout import Context


class TorqueLimits(InequalityConstraint):
    """Torque limits of the actuated joints.

    Keyword Args:
        scale: Fraction ``∈ (0, 1]`` of the model's limits that the QP may use
            (a margin for the torque computed from the solution's rounding).
        limits: Explicit limits ``(na,)`` [N·m]; default: the MJCF ``ctrlrange``.
    """

    name = "torque_limits"

    def __init__(self, *, scale: float = 0.99, limits: np.ndarray | None = None) -> None:
        if not 0 < scale <= 1:
            raise ConfigurationError(f"torque limit scale must be in (0, 1], got {scale!r}")
        self.scale = float(scale)
        self.limits = None if limits is None else np.array(limits, dtype=float)  # a C-ordered copy
        if self.limits is not None and (
            not np.all(np.isfinite(self.limits)) or np.any(self.limits <= 0)
        ):
            raise ConfigurationError(f"torque limits must be finite and > 0, got {self.limits}")

    def torque_limit(self, robot_limit: np.ndarray) -> np.ndarray:
        """``scale`` times the limits (the explicit ones, else ``robot_limit``) ``(na,)`` [N·m]."""
        return self.scale * (robot_limit if self.limits is None else self.limits)

    def row_count(self, ctx: Context) -> int:
        return ctx.tau_offset.shape[0]

    def compute_into(self, ctx: Context, C: np.ndarray, l: np.ndarray, u: np.ndarray) -> None:
        """The torque map into ``C`` and the bounds, in one kernel call
        (:func:`wbc.constraints.torque_limits.torque_rows`)."""
        limits = ctx.state.robot.torque_limit if self.limits is None else self.limits
        if limits.shape != ctx.tau_offset.shape:
            raise ConfigurationError(
                f"torque limits have shape {limits.shape}, expected {ctx.tau_offset.shape}"
            )
        torque_rows(limits, self.scale, ctx.tau_matrix, ctx.tau_offset, C, l, u)


# ---------------------------------------------------------------- kernels


@kernel
def torque_rows(
    limits: np.ndarray,
    scale: float,
    tau_matrix: np.ndarray,
    tau_offset: np.ndarray,
    C: np.ndarray,
    lower: np.ndarray,
    upper: np.ndarray,
) -> None:
    """The rows ``−τ_max − t₀ ≤ T x ≤ τ_max − t₀`` with ``τ_max = scale · limits``
    (:class:`wbc.constraints.TorqueLimits`): ``T`` into ``C``, the bounds into
    ``lower``, ``upper``."""
    for i in range(limits.shape[0]):
        bound = scale * limits[i]
        lower[i] = -bound - tau_offset[i]
        upper[i] = bound - tau_offset[i]
        for j in range(C.shape[1]):
            C[i, j] = tau_matrix[i, j]


@warms
def _warm_up() -> None:
    z1 = np.zeros(6)
    torque_rows(z1, 1.0, np.zeros((6, 12)), z1, np.zeros((6, 12)), z1.copy(), z1.copy())
