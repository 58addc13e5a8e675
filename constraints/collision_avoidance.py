r"""Collision avoidance between bodies, as velocity dampers on their distance.

For a pair of bodies at distance ``d`` (the smallest over their geoms, from
MuJoCo's ``mj_geomDistance`` on the controller's own copy of the model at the
measured ``q``, :class:`wbc.distances.BodyDistances`), with witness points
``p_a``, ``p_b`` and the unit normal ``n = (p_b − p_a)/|p_b − p_a|``, the
distance changes at

.. math::

    \dot d = n^T (J_b - J_a)\, v, \qquad
    \ddot d \approx n^T (J_b - J_a)\, \ddot q

(the point Jacobians of the witness points; the curvature term ``J̇ v`` is
left out, as in TSID's and mc_rtc's dampers, so it acts on the next step).
Within the influence distance ``d_i`` the approach speed is bounded by a
velocity damper (Faverjon & Tournassoud 1987; Kanoun et al. 2011), imposed on
the velocity after one control period ``Δt``:

.. math::

    \dot d + \Delta t\, \ddot d \;\ge\; -\xi\, \frac{d - d_s}{d_i - d_s},

with ``d_s`` the safety distance and ``ξ`` the largest approach speed, at
``d_i``: the bodies may approach, ever slower, down to ``d_s``, and are pushed
apart below it. One row per pair; a pair farther than ``d_i`` gets an
inactive row (``−∞ ≤ 0 ≤ ∞``). The row's lower bound is capped at
``max_acceleration`` so that a pair found already too close and fast (a
push) asks for a bounded separation instead of making the QP infeasible.

Bodies that are not in the controller's Pinocchio model (a table, the
world) are fixed: their Jacobian is zero.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from wbc.constraint import InequalityConstraint
from wbc.distances import BodyDistances
from wbc.exceptions import ConfigurationError
from wbc.layout import Context


class CollisionAvoidance(InequalityConstraint):
    """Distance constraints between pairs of bodies of the MuJoCo model.

    Args:
        pairs: ``(body_a, body_b)`` MuJoCo body names; the distance of a pair
            is the smallest over every geom of ``body_a`` and every geom of
            ``body_b``.

    Keyword Args:
        safety: ``d_s`` [m], the distance kept.
        influence: ``d_i`` [m] ``> d_s``, where the damper starts acting.
        approach_speed: ``ξ`` [m/s], the largest approach speed at ``d_i``.
        max_acceleration: Cap of the separation acceleration a row may ask for [m/s²].

    Attributes:
        distances: Each pair's distance at the last tick ``(p,)`` [m] (``influence``
            or more for a pair out of range).
    """

    name = "collision_avoidance"

    def __init__(
        self,
        pairs: Sequence[tuple[str, str]],
        *,
        safety: float = 0.02,
        influence: float = 0.08,
        approach_speed: float = 0.3,
        max_acceleration: float = 50.0,
    ) -> None:
        self.pairs = [(str(a), str(b)) for a, b in pairs]
        if not self.pairs:
            raise ConfigurationError("collision avoidance needs at least one (body, body) pair")
        if not (np.isfinite(safety) and 0.0 <= safety <= 0.5):
            raise ConfigurationError(f"safety = {safety!r} m is outside [0, 0.5]")
        if not (np.isfinite(influence) and safety < influence <= 1.0):
            raise ConfigurationError(f"influence = {influence!r} m is outside ({safety:g}, 1]")
        if not (np.isfinite(approach_speed) and 0.0 < approach_speed <= 10.0):
            raise ConfigurationError(f"approach_speed = {approach_speed!r} m/s is outside (0, 10]")
        if not (np.isfinite(max_acceleration) and 0.0 < max_acceleration <= 1e4):
            raise ConfigurationError(
                f"max_acceleration = {max_acceleration!r} m/s² is outside (0, 10000]"
            )
        self.safety, self.influence = float(safety), float(influence)
        self.approach_speed = float(approach_speed)
        self.max_acceleration = float(max_acceleration)
        self.distances = np.full(len(self.pairs), np.inf)
        self._scene: BodyDistances | None = None

    def reset(self, ctx: Context) -> None:
        self._scene = BodyDistances(ctx.state.robot, self.pairs)

    def row_count(self, ctx: Context) -> int:
        return len(self.pairs)

    def compute_into(self, ctx: Context, C: np.ndarray, l: np.ndarray, u: np.ndarray) -> None:
        """One damper row per pair (inactive beyond ``influence``)."""
        if self._scene is None:
            self.reset(ctx)
        scene = self._scene
        assert scene is not None
        state = ctx.state
        span = self.influence - self.safety
        columns = ctx.layout.qdd
        C.fill(0.0)  # every row inactive but those of the pairs in range
        l.fill(-np.inf)
        u.fill(np.inf)
        for k, d, row in scene.distance_rows(state, self.influence, self.distances):
            speed = float(row @ state.v)
            wanted = -self.approach_speed * (d - self.safety) / span
            C[k, columns] = row
            l[k] = min((wanted - speed) / ctx.dt, self.max_acceleration)
