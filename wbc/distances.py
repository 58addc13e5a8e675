r"""Distances between bodies of the MuJoCo model, at the controller's measured ``q``.

The controller keeps its own copy of the MuJoCo model (never the simulator's
data), puts it at the measured configuration and asks MuJoCo's
``mj_geomDistance`` for the smallest distance between every geom of one body
and every geom of another, with the witness points ``p_a``, ``p_b`` (world).
Geom pairs whose bounding spheres are farther apart than the distance of
interest are skipped first (:func:`candidates`). The point Jacobian of a
witness point follows from its body's frame in the Pinocchio model; a body
that is not in it (a table, the world) is fixed: its Jacobian is zero.

Used by :class:`wbc.constraints.CollisionAvoidance` (velocity dampers) and
:class:`wbc.tasks.CollisionPotential` (a repulsive potential).
"""

from __future__ import annotations

from collections.abc import Sequence

import mujoco
import numpy as np
import pinocchio as pin

from .exceptions import ConfigurationError
from .jit import kernel, used


class BodyDistances:
    """The controller's copy of the MuJoCo model, placed at its measured ``q``,
    and what each pair of bodies needs: its geom pairs, Pinocchio frames,
    bounding spheres.

    Args:
        robot: The :class:`wbc.model.RobotModel` (its ``mj_model`` and Pinocchio model).
        pairs: ``(body_a, body_b)`` MuJoCo body names.

    Raises:
        ConfigurationError: If a body is unknown or has no geom, or a pair names
            one body twice.
    """

    def __init__(self, robot, pairs: Sequence[tuple[str, str]]) -> None:
        used(_warm_up)  # its kernel, for this process's warm-ups (wbc.jit)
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

    def distance_rows(
        self, state, beyond: float, distances: np.ndarray
    ) -> list[tuple[int, float, np.ndarray]]:
        """At ``state`` (its ``q`` and Pinocchio data), the pairs nearer than
        ``beyond`` [m] as ``(pair, d, row)``: the distance ``d`` [m] and the row
        ``nᵀ(J_b − J_a)`` ``(nv,)`` with ``ḋ = row · v``, ``n`` the unit normal from
        ``p_a`` to ``p_b`` (reversed when the bodies overlap, ``d < 0``, so that
        ``ḋ > 0`` still separates them); every pair's distance into ``distances``.
        A pair touching at one point (no normal) is left out."""
        self.place(state.q)
        rows = []
        for k, (d, p_a, p_b) in self.measure(beyond, distances).items():
            gap = p_b - p_a
            length = float(np.linalg.norm(gap))
            if length < 1e-9:
                continue
            n = gap / length if d >= 0.0 else -gap / length
            J = self.point_jacobian(state, k, 1, p_b) - self.point_jacobian(state, k, 0, p_a)
            rows.append((k, d, n @ J))
        return rows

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


def _warm_up() -> None:
    index = np.zeros(1, dtype=np.int64)
    candidates(np.zeros((2, 3)), index, index + 1, np.zeros(1), 1.0, index.copy())
