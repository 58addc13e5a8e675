r"""The Pinocchio state of a tick from what the robot measures: joints, and the object.

A robot measures its joints (:class:`~wbc.sensing.Measurement`), not the box
it holds. :class:`ObjectEstimator` gives the object's pose and twist from
the grasp: when :meth:`wbc.state.State.set_grasp` fixes the grasp, each pad's
contact frame ``C_k`` is put on the pad site, at ``T_object_contact,k`` in
the object (from the object pose known then: the scene's placement, as a
perception system gives it once). While the pads hold the box rigidly,
each pad's forward kinematics places the object:

.. math::

    T_{wo,k} = T_{w\,pad,k}\; T_{pad\,o,k}, \qquad
    T_{pad\,o,k} = T_{oc,k}^{-1}.

The ``k`` estimates differ by what the pads slipped since the grasp; they are
fused with equal weights (the pads are alike, and the slip is not measured):

.. math::

    \hat p = \frac1K \sum_k p_{o,k}, \qquad
    \hat R = \operatorname{proj}_{SO(3)}\Big(\frac1K \sum_k R_{o,k}\Big),

the chordal mean (the rotation nearest to the mean matrix in Frobenius
norm): the orthogonal polar factor, by Higham's Newton iteration
``X ← (X + X⁻ᵀ)/2``, which converges quadratically; the pads agree to
within milliradians, so it reaches round-off in 3 steps (at most 20 are
taken). For two pads it is the geodesic midpoint. The twist is the pads'
world-aligned twists ``(ṗ_k, ω_k)`` moved rigidly to the estimated origin
and averaged:

.. math::

    \hat ω = \frac1K \sum_k ω_k, \qquad
    \hat v = \frac1K \sum_k \big(ṗ_k + ω_k × (\hat p − p_k)\big),

and the object's part of Pinocchio's ``q`` and ``v`` is
``(p̂, quat(R̂))`` (quaternion ``x, y, z, w``) and the free-flyer's LOCAL
velocity ``(R̂ᵀ v̂, R̂ᵀ ω̂)`` (:mod:`wbc.conversions`). Without a grasp the
object keeps its last estimate (initially the perceived pose), at rest.

Cost: one ``pinocchio.forwardKinematics`` (positions and velocities) and one
compiled call (:func:`fuse_pads`) a tick.

:class:`TrueObject` gives the simulator's ground truth instead, for
comparison (``--set object_state=true``); both take the joints from the
measurement.
"""

from __future__ import annotations

import abc
from typing import TYPE_CHECKING

import numpy as np
import pinocchio as pin

from .exceptions import ConfigurationError, StateError
from .jit import kernel, warm_up, warms
from .linalg import all_finite
from .model import RobotModel
from .sensing import Measurement
from .state import GraspContact

if TYPE_CHECKING:
    from .world import MujocoWorld

#: The choices of a scenario's ``object_state`` parameter.
OBJECT_STATES = ("estimated", "true")


class ObjectState(abc.ABC):
    """Pinocchio ``(q, v)`` of robot and object from a :class:`~wbc.sensing.Measurement`.

    The joints are the measurement's; subclasses give the object's part.

    Args:
        robot: The setup.
    """

    def __init__(self, robot: RobotModel) -> None:
        self.robot = robot
        self._q_index = robot.actuated_q
        self._v_index = robot.actuated_v
        self._shape = (robot.na,)

    def estimate(
        self, measurement: Measurement, grasp: tuple[GraspContact, ...] = ()
    ) -> tuple[np.ndarray, np.ndarray]:
        """Configuration ``(nq,)`` and velocity ``(nv,)`` for :meth:`wbc.state.State.update`.

        Args:
            measurement: This cycle's reading.
            grasp: The state's grasp (``state.grasp``).

        Raises:
            StateError: If the measured ``q`` or ``v`` has the wrong shape or
                is not finite.
        """
        mq, mv = measurement.q, measurement.v
        if mq.shape != self._shape or mv.shape != self._shape:
            raise StateError(
                f"measured q, v have shapes {mq.shape}, {mv.shape}; expected {self._shape}"
            )
        if not all_finite(mq, mv):
            bad = "q" if not np.all(np.isfinite(mq)) else "v"
            values = mq if bad == "q" else mv
            raise StateError(f"measured joint {bad} contains NaN or inf: {values}")
        return self._state(measurement, grasp)

    @abc.abstractmethod
    def _state(
        self, measurement: Measurement, grasp: tuple[GraspContact, ...]
    ) -> tuple[np.ndarray, np.ndarray]:
        """New ``q``, ``v``: the measured joints and the object's part."""


class ObjectEstimator(ObjectState):
    """The object's pose and twist estimated from the grasping pads (module docstring).

    Args:
        robot: The setup.
        T_world_object: The object's pose before any grasp (perception);
            the model's placement when ``None``. Ignored without an object.
    """

    def __init__(self, robot: RobotModel, T_world_object: pin.SE3 | None = None) -> None:
        warm_up()
        super().__init__(robot)
        model = robot.model
        self._model, self._data = model, model.createData()
        pads = robot.pads
        joints = [model.frames[p.frame_id].parentJoint for p in pads] or [0]
        placements = [model.frames[p.frame_id].placement for p in pads]
        # views of the estimator's own Data, written in place by forwardKinematics
        self._views = (
            tuple(self._data.oMi[j].rotation for j in joints),
            tuple(self._data.oMi[j].translation for j in joints),
            tuple(self._data.v[j].vector for j in joints),
            np.array([X.rotation for X in placements]).reshape(-1, 3, 3),
            np.array([X.translation for X in placements]).reshape(-1, 3),
        )
        self._has_object = robot.has_object
        cm = robot.coordinates
        self._iq = cm.object_q_pin if robot.has_object else 0
        self._iv = cm.object_v_pin if robot.has_object else 0
        self._held = np.zeros(7)  # the pose without a grasp: (p, quaternion x y z w)
        self.reset(T_world_object)
        self._grasp: tuple[GraspContact, ...] | None = None
        self._grasp_arrays = self._arrays_of(())
        if self._has_object:  # load the kernel for this number of pads, on scratch
            self._fuse(pin.neutral(model), np.zeros(model.nv), self._grasp_arrays)

    def reset(self, T_world_object: pin.SE3 | None = None) -> None:
        """Hold the object at ``T_world_object`` (the model's placement when ``None``)
        until a grasp places it."""
        if not self._has_object:
            return
        if T_world_object is None:
            i = self._iq
            self._held[:] = self.robot.neutral()[i : i + 7]
        else:
            self._held[:] = pin.SE3ToXYZQUAT(T_world_object)

    def _arrays_of(self, grasp: tuple[GraspContact, ...]) -> tuple[np.ndarray, ...]:
        """Per grasp contact: its pad's index, and ``R``, ``p`` of ``T_pad_object = T_oc⁻¹``."""
        pads = self.robot.pads
        inverse = [c.T_object_contact.inverse() for c in grasp]
        return (
            np.array([pads.index(c.pad) for c in grasp], dtype=np.int64),
            np.array([T.rotation for T in inverse]).reshape(-1, 3, 3),
            np.array([T.translation for T in inverse]).reshape(-1, 3),
        )

    def _fuse(self, q: np.ndarray, v: np.ndarray, arrays: tuple[np.ndarray, ...]) -> None:
        fuse_pads(*self._views, *arrays, self._held, q, v, self._iq, self._iv)

    def _state(
        self, measurement: Measurement, grasp: tuple[GraspContact, ...]
    ) -> tuple[np.ndarray, np.ndarray]:
        model = self._model
        q, v = np.empty(model.nq), np.zeros(model.nv)
        q[self._q_index] = measurement.q
        v[self._v_index] = measurement.v
        if not self._has_object:
            return q, v
        i = self._iq
        q[i : i + 7] = self._held  # any valid pose: the pads' kinematics do not depend on it
        if grasp is not self._grasp:  # an immutable tuple: new identity, new grasp
            self._grasp_arrays, self._grasp = self._arrays_of(grasp), grasp
        pin.forwardKinematics(model, self._data, q, v)
        self._fuse(q, v, self._grasp_arrays)
        return q, v


class TrueObject(ObjectState):
    """The object's pose and twist from the simulator (ground truth, for comparison).

    Args:
        world: The simulation.
    """

    def __init__(self, world: MujocoWorld) -> None:
        super().__init__(world.robot)
        self.world = world

    def _state(
        self, measurement: Measurement, grasp: tuple[GraspContact, ...]
    ) -> tuple[np.ndarray, np.ndarray]:
        q, v = self.world.true_state()
        q[self._q_index] = measurement.q
        v[self._v_index] = measurement.v
        return q, v


def make_object_state(kind: str, world: MujocoWorld) -> ObjectState:
    """The :class:`ObjectState` named ``kind`` (:data:`OBJECT_STATES`) for ``world``.

    ``"estimated"``: an :class:`ObjectEstimator` holding the object at the pose
    the world shows now (the one perception gives at the start);
    ``"true"``: :class:`TrueObject`.

    Raises:
        ConfigurationError: If ``kind`` is not one of :data:`OBJECT_STATES`.
    """
    if kind == "estimated":
        robot = world.robot
        return ObjectEstimator(robot, world.object_pose() if robot.has_object else None)
    if kind == "true":
        return TrueObject(world)
    raise ConfigurationError(f"object_state = {kind!r} is not one of {list(OBJECT_STATES)}")


# ---------------------------------------------------------------- kernels


@kernel
def fuse_pads(
    joint_rotation: tuple,
    joint_translation: tuple,
    joint_velocity: tuple,
    R_joint_pad: np.ndarray,
    p_joint_pad: np.ndarray,
    pad_index: np.ndarray,
    R_pad_object: np.ndarray,
    p_pad_object: np.ndarray,
    held: np.ndarray,
    q: np.ndarray,
    v: np.ndarray,
    iq: int,
    iv: int,
) -> None:
    r"""The object's pose and twist from the pads' kinematics (:mod:`wbc.estimation`).

    Pad ``k``'s pose from its parent joint's ``(R_j, p_j)`` and its placement
    ``(R_jp, p_jp)``: ``R = R_j R_jp``, ``p = R_j p_jp + p_j``; its world
    velocity from the joint's LOCAL twist ``(v_j, ω_j)``:
    ``ṗ = R_j (v_j + ω_j × p_jp)``, ``ω = R_j ω_j``. With no contact, the
    object is ``held`` at rest; else ``held`` is set to the fused pose.

    Args:
        joint_rotation, joint_translation: Per pad, views of ``data.oMi[j]``'s
            ``rotation`` ``(3, 3)`` and ``translation`` ``(3,)`` (tuples).
        joint_velocity: Per pad, a view of ``data.v[j].vector`` ``(6,)``.
        R_joint_pad, p_joint_pad: Pad placements in their joints ``(P, 3, 3)``, ``(P, 3)``.
        pad_index: The pad of each grasp contact ``(K,)``.
        R_pad_object, p_pad_object: ``T_pad_object`` of each contact ``(K, 3, 3)``, ``(K, 3)``.
        held: The object's pose without a grasp ``(7,)`` (``p``, quaternion
            ``x, y, z, w``); written with the estimate when ``K > 0``.
        q, v: Written at ``q[iq : iq + 7]`` and ``v[iv : iv + 6]``.
        iq, iv: The object free-flyer's indices in ``q`` and ``v``.
    """
    K = pad_index.shape[0]
    if K == 0:
        for c in range(7):
            q[iq + c] = held[c]
        for c in range(6):
            v[iv + c] = 0.0
        return
    M = np.zeros((3, 3))
    p_hat = np.zeros(3)
    p_pad = np.empty((K, 3))
    pdot = np.empty((K, 3))
    omega = np.empty((K, 3))
    for k in range(K):
        P = pad_index[k]
        Rj, pj, vj = joint_rotation[P], joint_translation[P], joint_velocity[P]
        R = np.zeros((3, 3))
        for r in range(3):
            for c in range(3):
                for m in range(3):
                    R[r, c] += Rj[r, m] * R_joint_pad[P, m, c]
        a = p_joint_pad[P]
        # velocity of the pad point in the joint frame: v_j + ω_j × a
        u0 = vj[0] + vj[4] * a[2] - vj[5] * a[1]
        u1 = vj[1] + vj[5] * a[0] - vj[3] * a[2]
        u2 = vj[2] + vj[3] * a[1] - vj[4] * a[0]
        for r in range(3):
            p_pad[k, r] = Rj[r, 0] * a[0] + Rj[r, 1] * a[1] + Rj[r, 2] * a[2] + pj[r]
            pdot[k, r] = Rj[r, 0] * u0 + Rj[r, 1] * u1 + Rj[r, 2] * u2
            omega[k, r] = Rj[r, 0] * vj[3] + Rj[r, 1] * vj[4] + Rj[r, 2] * vj[5]
        b = p_pad_object[k]
        for r in range(3):
            p_hat[r] += R[r, 0] * b[0] + R[r, 1] * b[1] + R[r, 2] * b[2] + p_pad[k, r]
            for c in range(3):
                acc = 0.0
                for m in range(3):
                    acc += R[r, m] * R_pad_object[k, m, c]
                M[r, c] += acc
    for r in range(3):
        p_hat[r] /= K
        for c in range(3):
            M[r, c] /= K
    # orthogonal polar factor of M (Higham): X ← (X + X⁻ᵀ)/2, X⁻ᵀ = cof(X)/det X
    X = M
    for _ in range(20):
        C = np.empty((3, 3))
        C[0, 0] = X[1, 1] * X[2, 2] - X[1, 2] * X[2, 1]
        C[0, 1] = X[1, 2] * X[2, 0] - X[1, 0] * X[2, 2]
        C[0, 2] = X[1, 0] * X[2, 1] - X[1, 1] * X[2, 0]
        C[1, 0] = X[0, 2] * X[2, 1] - X[0, 1] * X[2, 2]
        C[1, 1] = X[0, 0] * X[2, 2] - X[0, 2] * X[2, 0]
        C[1, 2] = X[0, 1] * X[2, 0] - X[0, 0] * X[2, 1]
        C[2, 0] = X[0, 1] * X[1, 2] - X[0, 2] * X[1, 1]
        C[2, 1] = X[0, 2] * X[1, 0] - X[0, 0] * X[1, 2]
        C[2, 2] = X[0, 0] * X[1, 1] - X[0, 1] * X[1, 0]
        det = X[0, 0] * C[0, 0] + X[0, 1] * C[0, 1] + X[0, 2] * C[0, 2]
        Y = np.empty((3, 3))
        change = 0.0
        for r in range(3):
            for c in range(3):
                Y[r, c] = 0.5 * (X[r, c] + C[r, c] / det)
                change = max(change, abs(Y[r, c] - X[r, c]))
        X = Y
        if change < 1e-9:  # the error is about the change, squared by this step: round-off
            break
    R = X
    # quaternion (x, y, z, w) of R (Shepperd: from the largest of w², x², y², z²)
    tr = R[0, 0] + R[1, 1] + R[2, 2]
    if tr >= R[0, 0] and tr >= R[1, 1] and tr >= R[2, 2]:
        s = 2.0 * np.sqrt(1.0 + tr)
        qw, qx = 0.25 * s, (R[2, 1] - R[1, 2]) / s
        qy, qz = (R[0, 2] - R[2, 0]) / s, (R[1, 0] - R[0, 1]) / s
    elif R[0, 0] >= R[1, 1] and R[0, 0] >= R[2, 2]:
        s = 2.0 * np.sqrt(1.0 + R[0, 0] - R[1, 1] - R[2, 2])
        qw, qx = (R[2, 1] - R[1, 2]) / s, 0.25 * s
        qy, qz = (R[0, 1] + R[1, 0]) / s, (R[0, 2] + R[2, 0]) / s
    elif R[1, 1] >= R[2, 2]:
        s = 2.0 * np.sqrt(1.0 + R[1, 1] - R[0, 0] - R[2, 2])
        qw, qx = (R[0, 2] - R[2, 0]) / s, (R[0, 1] + R[1, 0]) / s
        qy, qz = 0.25 * s, (R[1, 2] + R[2, 1]) / s
    else:
        s = 2.0 * np.sqrt(1.0 + R[2, 2] - R[0, 0] - R[1, 1])
        qw, qx = (R[1, 0] - R[0, 1]) / s, (R[0, 2] + R[2, 0]) / s
        qy, qz = (R[1, 2] + R[2, 1]) / s, 0.25 * s
    n = np.sqrt(qw * qw + qx * qx + qy * qy + qz * qz)
    for c in range(3):
        held[c] = p_hat[c]
    held[3], held[4], held[5], held[6] = qx / n, qy / n, qz / n, qw / n
    for c in range(7):
        q[iq + c] = held[c]
    # twist at p̂, world-aligned, then LOCAL: (R̂ᵀ v̂, R̂ᵀ ω̂)
    w_hat = np.zeros(3)
    v_hat = np.zeros(3)
    for k in range(K):
        d0, d1, d2 = p_hat[0] - p_pad[k, 0], p_hat[1] - p_pad[k, 1], p_hat[2] - p_pad[k, 2]
        w0, w1, w2 = omega[k, 0], omega[k, 1], omega[k, 2]
        v_hat[0] += pdot[k, 0] + w1 * d2 - w2 * d1
        v_hat[1] += pdot[k, 1] + w2 * d0 - w0 * d2
        v_hat[2] += pdot[k, 2] + w0 * d1 - w1 * d0
        w_hat[0] += w0
        w_hat[1] += w1
        w_hat[2] += w2
    for c in range(3):
        v[iv + c] = (R[0, c] * v_hat[0] + R[1, c] * v_hat[1] + R[2, c] * v_hat[2]) / K
        v[iv + 3 + c] = (R[0, c] * w_hat[0] + R[1, c] * w_hat[1] + R[2, c] * w_hat[2]) / K


@warms
def _warm_up() -> None:
    # the types of a two-pad robot's call: views of Pinocchio's column-major rotations
    R, p, z = np.asfortranarray(np.eye(3)), np.zeros(3), np.zeros(6)
    for k in (0, 2):
        fuse_pads(
            (R, R), (p, p), (z, z), np.tile(R, (2, 1, 1)), np.zeros((2, 3)),
            np.zeros(k, dtype=np.int64), np.tile(R, (k, 1, 1)), np.zeros((k, 3)),
            np.array([0.0, 0, 0, 0, 0, 0, 1]), np.zeros(7), np.zeros(6), 0, 0,
        )  # fmt: skip
