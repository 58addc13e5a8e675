r"""Joint position and velocity limits as bounds on the joint accelerations.

A torque controller commands ``q̈``, not ``q``: a position limit is kept by
never accelerating towards it faster than the joint can still stop. For each
actuated joint with position ``q``, velocity ``v``, limits
``q_min + m ≤ q ≤ q_max − m`` (``m`` a margin), velocity limit ``v_max`` and
braking deceleration ``a_b``, over one control period ``Δt`` with ``q̈``
held and the semi-implicit Euler step of MuJoCo (and of a sampled robot),
``v⁺ = v + Δt q̈``, ``q⁺ = q + Δt v⁺``, the upper bound of ``q̈`` is the
smallest of

.. math::

    \frac{q_{max} - m - q - \Delta t\, v}{\Delta t^2}
        \quad\text{(the limit is not crossed within the step)},\qquad
    \frac{v_{max} - v}{\Delta t}
        \quad\text{(the velocity limit)},\qquad
    \frac{w_{max} - v}{\Delta t},

where ``w_max`` is the largest ``v⁺`` from which braking at ``a_b`` still
stops before the limit. Braking from ``v⁺`` in steps of ``a_b Δt`` covers
``v⁺²/(2 a_b) + Δt v⁺/2`` after ``q⁺``, so with ``r = q_max − m − q``,

.. math::

    \frac{w^2}{2 a_b} + \tfrac32 \Delta t\, w \le r
    \;\Longleftrightarrow\;
    w \le w_{max} = a_b\left(\sqrt{\tfrac94 \Delta t^2 + 2 r / a_b} - \tfrac32 \Delta t\right).

The lower bound is the mirror image. This is the viability bound of Del
Prete ("Joint position and velocity bounds in discrete-time
acceleration/torque control of robot manipulators", IEEE RA-L 2018, as in
TSID), written for the semi-implicit step; seed 003's joint-limit potential is
its soft counterpart. From any state it admits, braking at ``a_b`` stops the
joint within a step's rounding (``a_b Δt²``) of ``q_max − m``.

A joint already past what it can stop from (a start outside the margin, a
push) could get crossed bounds and an infeasible QP; its bounds are then
widened to include braking at ``a_b``, so the QP stays feasible and brakes as
hard as it was told it can.
"""

from __future__ import annotations

import numpy as np

from wbc.constraint import InequalityConstraint
from wbc.exceptions import ConfigurationError
from wbc.jit import kernel, warms
from wbc.layout import Context


class JointLimits(InequalityConstraint):
    """Position and velocity limits of the actuated joints, as ``q̈`` bounds.

    Keyword Args:
        margin: Distance kept from each position limit [rad] (or [m] for a
            prismatic joint).
        braking: Largest deceleration ``a_b`` the joints are asked to brake
            with [rad/s²]; smaller is more cautious (it starts braking
            earlier).
        velocity_scale: Fraction ``∈ (0, 1]`` of the model's velocity limits
            that is allowed (infinite limits stay infinite).
        lower, upper: Position limits of the actuated joints ``(na,)``;
            default: the model's (Pinocchio's ``lowerPositionLimit``,
            ``upperPositionLimit``, from the MJCF joint ranges).

    Rows: one per actuated joint, ``l ≤ q̈_i ≤ u``.
    """

    name = "joint_limits"

    def __init__(
        self,
        *,
        margin: float = 0.02,
        braking: float = 20.0,
        velocity_scale: float = 1.0,
        lower: np.ndarray | None = None,
        upper: np.ndarray | None = None,
    ) -> None:
        if not (np.isfinite(margin) and 0.0 <= margin <= 0.5):
            raise ConfigurationError(f"joint limit margin = {margin!r} rad is outside [0, 0.5]")
        if not (np.isfinite(braking) and 0.1 <= braking <= 1e4):
            raise ConfigurationError(f"braking = {braking!r} rad/s² is outside [0.1, 10000]")
        if not 0.0 < velocity_scale <= 1.0:
            raise ConfigurationError(f"velocity_scale = {velocity_scale!r} is outside (0, 1]")
        self.margin, self.braking = float(margin), float(braking)
        self.velocity_scale = float(velocity_scale)
        self.lower = None if lower is None else np.array(lower, dtype=float)
        self.upper = None if upper is None else np.array(upper, dtype=float)
        self._bounds: tuple[np.ndarray, np.ndarray, np.ndarray] | None = None
        self._columns = 0  # the column of q̈_0 in x

    def reset(self, ctx: Context) -> None:
        robot = ctx.state.robot
        lower, upper = robot.position_limits(self.lower, self.upper)
        if not np.all(lower + 2 * self.margin < upper):
            bad = int(np.argmin(upper - lower))
            raise ConfigurationError(
                f"joint {bad}: range [{lower[bad]:.4g}, {upper[bad]:.4g}] is not wider than "
                f"twice the margin {self.margin:g}"
            )
        vmax = self.velocity_scale * robot.velocity_limit
        self._bounds = (
            np.ascontiguousarray(lower + self.margin),
            np.ascontiguousarray(upper - self.margin),
            np.ascontiguousarray(vmax),
        )
        self._columns = ctx.layout.qdd.start

    def row_count(self, ctx: Context) -> int:
        return ctx.state.robot.actuated_v.size

    def compute_into(self, ctx: Context, C: np.ndarray, l: np.ndarray, u: np.ndarray) -> None:
        """The ``q̈`` bounds of every actuated joint, in one kernel call
        (:func:`wbc.constraints.joint_limits.joint_limit_rows`)."""
        if self._bounds is None:
            self.reset(ctx)
        assert self._bounds is not None
        state = ctx.state
        joint_limit_rows(
            state.q,
            state.v,
            state.robot.actuated_q,
            state.robot.actuated_v,
            self._columns,
            *self._bounds,
            self.braking,
            ctx.dt,
            C,
            l,
            u,
        )


# ---------------------------------------------------------------- kernels


@kernel
def joint_limit_rows(
    q: np.ndarray,
    v: np.ndarray,
    q_index: np.ndarray,
    v_index: np.ndarray,
    column0: int,
    q_low: np.ndarray,
    q_high: np.ndarray,
    v_max: np.ndarray,
    braking: float,
    dt: float,
    C: np.ndarray,
    lower: np.ndarray,
    upper: np.ndarray,
) -> None:
    """The rows ``lower ≤ q̈_i ≤ upper`` of :class:`wbc.constraints.JointLimits`.

    Joint ``i`` is at ``q[q_index[i]]``, ``v[v_index[i]]``; its ``q̈`` is
    column ``column0 + v_index[i]`` of ``C``. ``q_low``, ``q_high``: the
    limits less the margin [rad]; ``v_max`` [rad/s]; ``braking`` [rad/s²].
    """
    for i in range(q_index.shape[0]):
        c = column0 + v_index[i]
        qi = q[q_index[i]]
        vi = v[v_index[i]]
        room_up = q_high[i] - qi
        room_down = qi - q_low[i]
        step = 1.5 * dt
        w_up = braking * (np.sqrt(step * step + 2.0 * max(room_up, 0.0) / braking) - step)
        w_down = braking * (np.sqrt(step * step + 2.0 * max(room_down, 0.0) / braking) - step)
        up = (room_up - dt * vi) / (dt * dt)
        up = min(up, (v_max[i] - vi) / dt)
        up = min(up, (w_up - vi) / dt)
        low = -(room_down + dt * vi) / (dt * dt)
        low = max(low, (-v_max[i] - vi) / dt)
        low = max(low, (-w_down - vi) / dt)
        if low > up:  # not viable any more: brake as hard as allowed, stay feasible
            brake = -braking if vi > 0.0 else braking
            low, up = min(low, up, brake), max(low, up, brake)
        for j in range(C.shape[1]):
            C[i, j] = 0.0
        C[i, c] = 1.0
        lower[i] = low
        upper[i] = up


@warms
def _warm_up() -> None:
    z = np.zeros(3)
    index = np.arange(3)
    frozen = z.copy()
    frozen.setflags(write=False)  # as State.q and State.v are
    joint_limit_rows(
        frozen,
        frozen,
        index,
        index,
        0,
        -np.ones(3),
        np.ones(3),
        np.full(3, np.inf),
        10.0,
        1e-3,
        np.zeros((3, 5)),
        z.copy(),
        z.copy(),
    )
