r"""Collision avoidance between bodies, as velocity dampers on their distance.

For a pair of bodies at distance ``d`` (the smallest over their geoms, from
MuJoCo's ``mj_geomDistance`` on the controller's own copy of the model at the
measured ``q``), with witness points ``p_a``, ``p_b`` and the unit normal
``n = (p_b − p_a)/|p_b − p_a|``, the distance changes at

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

import mujoco
import numpy as np
import pinocchio as pin

from wbc.constraint import InequalityConstraint
from wbc.exceptions import ConfigurationError
from wbc.jit import kernel, warms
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
        self._scene: _Scene | None = None

    def reset(self, ctx: Context) -> None:
        self._scene = _Scene(ctx.state.robot, self.pairs)

    def row_count(self, ctx: Context) -> int:
        return len(self.pairs)

    def compute_into(self, ctx: Context, C: np.ndarray, l: np.ndarray, u: np.ndarray) -> None:
        """One damper row per pair (inactive beyond ``influence``)."""
        if self._scene is None:
            self.reset(ctx)
        scene = self._scene
        assert scene is not None
        state = ctx.state
        scene.place(state.q)
        span = self.influence - self.safety
        columns = ctx.layout.qdd
        near = scene.measure(self.influence, self.distances)
        C.fill(0.0)  # every row inactive but those of the pairs in range
        l.fill(-np.inf)
        u.fill(np.inf)
        for k, (d, p_a, p_b) in near.items():
            gap = p_b - p_a
            length = float(np.linalg.norm(gap))
            if length < 1e-9:  # touching at one point: no direction to keep apart along
                continue
            n = gap / length if d >= 0.0 else -gap / length  # from a to b, also when inside
            J = scene.point_jacobian(state, k, 1, p_b) - scene.point_jacobian(state, k, 0, p_a)
            row = n @ J
            speed = float(row @ state.v)
            wanted = -self.approach_speed * (d - self.safety) / span
            C[k, columns] = row
            l[k] = min((wanted - speed) / ctx.dt, self.max_acceleration)


class _Scene:
    """The controller's copy of the MuJoCo model, placed at its measured ``q``,
    and what each pair needs: its geom pairs, Pinocchio frames, bounding spheres."""

    def __init__(self, robot, pairs: list[tuple[str, str]]) -> None:
        m = robot.mj_model
        self.model, self.data = m, mujoco.MjData(m)
        self.coordinates = robot.coordinates
        self.pin_model = robot.model
        self.frames: list[tuple[int, int]] = []
        names = [m.body(i).name for i in range(m.nbody)]
        first, second, owner = [], [], []  # every geom pair, and the body pair it is of
        for k, pair in enumerate(pairs):
            geoms, frames = [], []
            for body in pair:
                if body not in names:
                    raise ConfigurationError(
                        f"unknown body {body!r} in a collision pair; bodies are {names}"
                    )
                ids = np.flatnonzero(m.geom_bodyid == names.index(body))
                if ids.size == 0:
                    raise ConfigurationError(f"body {body!r} has no geom to measure distances to")
                geoms.append(ids)
                frames.append(robot.model.getFrameId(body) if robot.model.existFrame(body) else -1)
            if pair[0] == pair[1]:
                raise ConfigurationError(f"collision pair {pair} names one body twice")
            for i in geoms[0]:
                for j in geoms[1]:
                    first.append(i), second.append(j), owner.append(k)
            self.frames.append((frames[0], frames[1]))
        self.first = np.array(first, dtype=np.int64)
        self.second = np.array(second, dtype=np.int64)
        self.owner = np.array(owner)
        self.reach = m.geom_rbound[self.first] + m.geom_rbound[self.second]
        self._near = np.zeros(self.first.size, dtype=np.int64)
        self._fromto = np.zeros(6)

    def place(self, q: np.ndarray) -> None:
        """Put the copy at ``q`` (Pinocchio order) and compute its geom poses."""
        self.coordinates.qpos_from_pinocchio(q, self.data.qpos)
        mujoco.mj_kinematics(self.model, self.data)

    def measure(
        self, beyond: float, distances: np.ndarray
    ) -> dict[int, tuple[float, np.ndarray, np.ndarray]]:
        """The pairs nearer than ``beyond`` [m]: ``{pair: (distance, p_a, p_b)}`` with
        the witness points (world), and every pair's distance into ``distances``
        (``beyond`` for those out of range). Geom pairs whose bounding spheres are
        ``beyond`` apart are skipped before MuJoCo is asked."""
        m, d = self.model, self.data
        count = candidates(d.geom_xpos, self.first, self.second, self.reach, beyond, self._near)
        distances.fill(beyond)
        near: dict[int, tuple[float, np.ndarray, np.ndarray]] = {}
        for g in self._near[:count]:
            k = int(self.owner[g])
            dist = mujoco.mj_geomDistance(
                m, d, int(self.first[g]), int(self.second[g]), beyond, self._fromto
            )
            if dist < distances[k]:
                distances[k] = dist
                near[k] = (dist, self._fromto[:3].copy(), self._fromto[3:].copy())
        return near

    def point_jacobian(self, state, k: int, side: int, point: np.ndarray) -> np.ndarray:
        """``(3, nv)`` Jacobian of a point fixed to body ``side`` of pair ``k`` (zero
        if that body is not in the Pinocchio model)."""
        frame = self.frames[k][side]
        if frame < 0:
            return np.zeros((3, self.pin_model.nv))
        J = pin.getFrameJacobian(
            self.pin_model, state.data, frame, pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
        )
        r = point - state.data.oMf[frame].translation
        return J[:3] - pin.skew(r) @ J[3:]


# ---------------------------------------------------------------- kernels


@kernel
def candidates(
    xpos: np.ndarray,
    first: np.ndarray,
    second: np.ndarray,
    reach: np.ndarray,
    beyond: float,
    out: np.ndarray,
) -> int:
    """Geom pairs ``g`` whose bounding spheres are nearer than ``beyond`` [m]:
    ``|x_first − x_second| − reach < beyond``; their indices into ``out[:count]``,
    the count returned (``xpos``: geom centres ``(ngeom, 3)``)."""
    count = 0
    for g in range(first.shape[0]):
        a, b = first[g], second[g]
        dx = xpos[a, 0] - xpos[b, 0]
        dy = xpos[a, 1] - xpos[b, 1]
        dz = xpos[a, 2] - xpos[b, 2]
        if np.sqrt(dx * dx + dy * dy + dz * dz) - reach[g] < beyond:
            out[count] = g
            count += 1
    return count


@warms
def _warm_up() -> None:
    index = np.zeros(1, dtype=np.int64)
    candidates(np.zeros((2, 3)), index, index + 1, np.zeros(1), 1.0, index.copy())
