r"""Repulsive potentials: soft joint-limit and collision avoidance (seed 003).

Seed 003's recipe for a passive controller: a task coordinate ``p = h(q)``, a
positive potential ``U(p)``, the generalised force ``F = −∂U/∂p`` and a
damping term ``−D ṗ``. For avoidance the coordinate is a distance ``d`` (of a
joint to its nearer limit, or between two bodies) and the potential acts only
within an influence distance ``ρ``:

.. math::

    U(d) = \tfrac12\, k\, (\rho - d)^2 \quad (d < \rho), \qquad U = 0 \quad (d \ge \rho),

    F = -\frac{\partial U}{\partial d} - c\, \dot d = k\, (\rho - d) - c\, \dot d,
    \qquad c = 2 \zeta \sqrt{k}.

On the acceleration level of the QP, with a unit inertia along ``d`` (as the
posture's gains, [1/s²]), the task asks ``d̈ = F``: one least-squares row per
coordinate, ``J_d q̈ = k (ρ − d) − c ḋ`` (the curvature ``J̇_d v`` is left out,
as in :class:`wbc.constraints.CollisionAvoidance`). Its weight fades in with
the intrusion, ``w σ²`` with ``σ = (ρ − d)/ρ`` clipped to ``[0, 1]``, so the
row enters the cost continuously as ``d`` crosses ``ρ``, damping included.

These are soft: they trade against the other tasks by their weight and
keep nothing exactly. :class:`wbc.constraints.JointLimits` and
:class:`wbc.constraints.CollisionAvoidance` are the hard counterparts; the
potentials shape how the arms approach a limit or each other before the
hard rows bind (seed 003: "collision avoidance, avoidance of joint limits").
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from wbc.distances import BodyDistances
from wbc.exceptions import ConfigurationError, check_interval
from wbc.layout import Context
from wbc.task import Objective, Task


def _check_potential(stiffness: float, influence: float, damping_ratio: float, unit: str) -> None:
    """One-line errors for the shared settings (``unit``: of the distance)."""
    check_interval("stiffness", stiffness, 0.0, 1e5, "1/s²", "(]")
    check_interval("influence", influence, 0.0, 1.0, unit, "(]")
    check_interval("damping_ratio", damping_ratio, 0.0, 10.0)


def repulsion(
    d: np.ndarray, d_dot: np.ndarray, stiffness: float, influence: float, damping_ratio: float
) -> tuple[np.ndarray, np.ndarray]:
    """The potential's acceleration ``F = k (ρ − d) − c ḋ`` ``(m,)`` and its row
    activation ``σ² = ((ρ − d)/ρ)²`` clipped to ``[0, 1]`` ``(m,)`` (zero beyond ``ρ``).

    Args:
        d: Distances ``(m,)`` [m or rad].
        d_dot: Their rates ``(m,)`` [m/s or rad/s].
        stiffness: ``k`` [1/s²].
        influence: ``ρ`` [m or rad].
        damping_ratio: ``ζ`` [-], ``c = 2 ζ √k``.
    """
    intrusion = np.clip(influence - d, 0.0, None)
    accel = stiffness * intrusion - 2.0 * damping_ratio * np.sqrt(stiffness) * d_dot
    sigma = np.minimum(intrusion / influence, 1.0)
    return accel, sigma**2


class JointLimitPotential(Task):
    """A repulsive potential on each actuated joint's distance to its nearer limit.

    For joint ``i`` with limits ``[q_lo, q_hi]``, ``d = min(q − q_lo, q_hi − q)``
    and ``ḋ = ± v_i`` (the sign of the nearer limit's side); row ``± q̈_i``.

    Args:
        stiffness: ``k`` [1/s²].

    Keyword Args:
        influence: ``ρ`` [rad] (or [m] for a prismatic joint), where the potential starts.
        damping_ratio: ``ζ`` [-].
        weight: Weight of a fully active row (``d ≤ 0``).
        lower, upper: Position limits of the actuated joints ``(na,)``;
            default: the model's.

    Attributes:
        distances: Each actuated joint's distance to its nearer limit at the
            last tick ``(na,)``.

    Raises:
        ConfigurationError: If a setting is outside its range (the message names it).
    """

    name = "joint_limit_potential"

    def __init__(
        self,
        stiffness: float = 100.0,
        *,
        influence: float = 0.2,
        damping_ratio: float = 1.0,
        weight: float = 1.0,
        lower: np.ndarray | None = None,
        upper: np.ndarray | None = None,
    ) -> None:
        _check_potential(stiffness, influence, damping_ratio, "rad")
        super().__init__(weight=weight)
        self.stiffness, self.influence = float(stiffness), float(influence)
        self.damping_ratio = float(damping_ratio)
        self.lower = None if lower is None else np.array(lower, dtype=float)
        self.upper = None if upper is None else np.array(upper, dtype=float)
        self.distances = np.zeros(0)
        self._limits: tuple[np.ndarray, np.ndarray] | None = None

    def reset(self, ctx: Context) -> None:
        self._limits = ctx.state.robot.position_limits(self.lower, self.upper)

    def compute(self, ctx: Context) -> Objective:
        if self._limits is None:
            self.reset(ctx)
        assert self._limits is not None
        lower, upper = self._limits
        state, layout = ctx.state, ctx.layout
        robot = state.robot
        q, v = state.q[robot.actuated_q], state.v[robot.actuated_v]
        to_lower, to_upper = q - lower, upper - q
        sign = np.where(to_lower <= to_upper, 1.0, -1.0)  # +: the lower limit is nearer
        self.distances = np.minimum(to_lower, to_upper)
        accel, activation = repulsion(
            self.distances, sign * v, self.stiffness, self.influence, self.damping_ratio
        )
        m = q.size
        A = np.zeros((m, layout.n))
        A[np.arange(m), layout.qdd.start + robot.actuated_v] = sign
        return Objective(A, accel, self.weight * activation)


class CollisionPotential(Task):
    """A repulsive potential on the distance between pairs of bodies.

    For a pair at distance ``d`` with witness points ``p_a``, ``p_b`` and unit
    normal ``n`` (:class:`wbc.distances.BodyDistances`), ``ḋ = nᵀ(J_b − J_a) v``
    and the row is ``nᵀ(J_b − J_a) q̈``.

    Args:
        pairs: ``(body_a, body_b)`` MuJoCo body names.
        stiffness: ``k`` [1/s²].

    Keyword Args:
        influence: ``ρ`` [m], where the potential starts.
        damping_ratio: ``ζ`` [-].
        weight: Weight of a fully active row (``d ≤ 0``).

    Attributes:
        distances: Each pair's distance at the last tick ``(p,)`` [m]
            (``influence`` for a pair out of range).

    Raises:
        ConfigurationError: If a setting is outside its range, or a body is
            unknown (the message names it).
    """

    name = "collision_potential"

    def __init__(
        self,
        pairs: Sequence[tuple[str, str]],
        stiffness: float = 100.0,
        *,
        influence: float = 0.1,
        damping_ratio: float = 1.0,
        weight: float = 1.0,
    ) -> None:
        self.pairs = [(str(a), str(b)) for a, b in pairs]
        if not self.pairs:
            raise ConfigurationError("a collision potential needs at least one (body, body) pair")
        _check_potential(stiffness, influence, damping_ratio, "m")
        super().__init__(weight=weight)
        self.stiffness, self.influence = float(stiffness), float(influence)
        self.damping_ratio = float(damping_ratio)
        self.distances = np.full(len(self.pairs), float(influence))
        self._scene: BodyDistances | None = None

    def reset(self, ctx: Context) -> None:
        self._scene = BodyDistances(ctx.state.robot, self.pairs)

    def compute(self, ctx: Context) -> Objective:
        if self._scene is None:
            self.reset(ctx)
        scene = self._scene
        assert scene is not None
        state, layout = ctx.state, ctx.layout
        p = len(self.pairs)
        A = np.zeros((p, layout.n))
        d, d_dot = np.full(p, self.influence), np.zeros(p)
        for k, dist, row in scene.distance_rows(state, self.influence, self.distances):
            A[k, layout.qdd] = row
            d[k], d_dot[k] = dist, float(row @ state.v)
        accel, activation = repulsion(d, d_dot, self.stiffness, self.influence, self.damping_ratio)
        return Objective(A, accel, self.weight * activation)
