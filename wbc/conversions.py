"""Every conversion between MuJoCo and Pinocchio coordinates, in one place.

MuJoCo and Pinocchio describe the same mechanism with different conventions:

* **Joint order.** Pinocchio orders the robot joints depth-first as parsed from
  the MJCF and appends the free-floating object last; MuJoCo orders joints as
  they appear in the file. The maps below go by joint name.
* **Quaternions.** MuJoCo ``qpos`` stores ``(w, x, y, z)``, Pinocchio
  ``(x, y, z, w)``.
* **Free-joint velocity.** MuJoCo's free joint velocity is (linear velocity of
  the body origin in the *world* frame, angular velocity in the *body* frame);
  Pinocchio's free-flyer velocity is (linear, angular), both in the *local*
  (body) frame. So ``v_lin_pin = Rᵀ v_lin_mj`` and ``ω_pin = ω_mj``.

Because the velocity maps are linear, ``v_mj = T(q) v_pin`` with a
block-diagonal ``T``; generalized forces map with ``Tᵀ`` and mass matrices
with ``M_pin = Tᵀ M_mj T``.
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np

from .jit import kernel, warms


def quat_wxyz_to_xyzw(quat: np.ndarray) -> np.ndarray:
    """Reorder a MuJoCo quaternion ``(w, x, y, z)`` to Pinocchio ``(x, y, z, w)``."""
    return np.array([quat[1], quat[2], quat[3], quat[0]])


def quat_xyzw_to_wxyz(quat: np.ndarray) -> np.ndarray:
    """Reorder a Pinocchio quaternion ``(x, y, z, w)`` to MuJoCo ``(w, x, y, z)``."""
    return np.array([quat[3], quat[0], quat[1], quat[2]])


def rotation_from_wxyz(quat: np.ndarray) -> np.ndarray:
    """Rotation matrix ``(3, 3)`` of a unit quaternion in MuJoCo order ``(w, x, y, z)``."""
    R = np.empty(9)
    mujoco.mju_quat2Mat(R, quat / np.linalg.norm(quat))
    return R.reshape(3, 3)


@dataclass(frozen=True)
class CoordinateMap:
    """Index maps between MuJoCo and Pinocchio state vectors.

    Attributes:
        joint_qpos_mj: MuJoCo ``qpos`` address of each 1-DoF robot joint, in
            Pinocchio order, shape ``(n_joints,)``.
        joint_dof_mj: MuJoCo ``qvel`` address of each robot joint, shape ``(n_joints,)``.
        joint_q_pin: Pinocchio ``q`` index of each robot joint.
        joint_v_pin: Pinocchio ``v`` index of each robot joint.
        object_qpos_mj: MuJoCo ``qpos`` address of the object's free joint (7
            entries follow), or ``-1`` without object.
        object_dof_mj: MuJoCo ``qvel`` address of the object's free joint (6 follow).
        object_q_pin: Pinocchio ``q`` index of the object free-flyer (7 follow).
        object_v_pin: Pinocchio ``v`` index of the object free-flyer (6 follow).
        nq_pin: Pinocchio configuration size.
        nv_pin: Pinocchio velocity size.
    """

    joint_qpos_mj: np.ndarray
    joint_dof_mj: np.ndarray
    joint_q_pin: np.ndarray
    joint_v_pin: np.ndarray
    object_qpos_mj: int
    object_dof_mj: int
    object_q_pin: int
    object_v_pin: int
    nq_pin: int
    nv_pin: int

    @property
    def has_object(self) -> bool:
        """Whether the model has a free-floating object."""
        return self.object_qpos_mj >= 0

    def state_from_mujoco(
        self, qpos: np.ndarray, qvel: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray]:
        """Pinocchio ``(q, v)`` from MuJoCo ``qpos``, ``qvel`` in one compiled call.

        The same as :meth:`q_from_mujoco` and :meth:`v_from_mujoco` (the
        quaternion's norm is not stored, it is normalised for ``R`` only).
        """
        q, v = np.empty(self.nq_pin), np.empty(self.nv_pin)
        state_from_mujoco(
            qpos,
            qvel,
            self.joint_qpos_mj,
            self.joint_dof_mj,
            self.joint_q_pin,
            self.joint_v_pin,
            self.object_qpos_mj,
            self.object_dof_mj,
            self.object_q_pin,
            self.object_v_pin,
            q,
            v,
        )
        return q, v

    def q_from_mujoco(self, qpos: np.ndarray) -> np.ndarray:
        """Pinocchio configuration ``(nq_pin,)`` from MuJoCo ``qpos``."""
        q = np.empty(self.nq_pin)
        q[self.joint_q_pin] = qpos[self.joint_qpos_mj]
        if self.has_object:
            a, i = self.object_qpos_mj, self.object_q_pin
            q[i : i + 3] = qpos[a : a + 3]
            q[i + 3 : i + 7] = quat_wxyz_to_xyzw(qpos[a + 3 : a + 7])
        return q

    def v_from_mujoco(self, qpos: np.ndarray, qvel: np.ndarray) -> np.ndarray:
        """Pinocchio velocity ``(nv_pin,)`` from MuJoCo ``qpos``, ``qvel``."""
        v = np.empty(self.nv_pin)
        v[self.joint_v_pin] = qvel[self.joint_dof_mj]
        if self.has_object:
            R = rotation_from_wxyz(qpos[self.object_qpos_mj + 3 : self.object_qpos_mj + 7])
            a, i = self.object_dof_mj, self.object_v_pin
            v[i : i + 3] = R.T @ qvel[a : a + 3]
            v[i + 3 : i + 6] = qvel[a + 3 : a + 6]
        return v

    def qpos_from_pinocchio(self, q: np.ndarray, qpos: np.ndarray) -> None:
        """Write a Pinocchio configuration into MuJoCo ``qpos`` (in place)."""
        qpos[self.joint_qpos_mj] = q[self.joint_q_pin]
        if self.has_object:
            a, i = self.object_qpos_mj, self.object_q_pin
            qpos[a : a + 3] = q[i : i + 3]
            qpos[a + 3 : a + 7] = quat_xyzw_to_wxyz(q[i + 3 : i + 7])

    def qvel_from_pinocchio(self, q: np.ndarray, v: np.ndarray, qvel: np.ndarray) -> None:
        """Write a Pinocchio velocity into MuJoCo ``qvel`` (in place)."""
        qvel[self.joint_dof_mj] = v[self.joint_v_pin]
        if self.has_object:
            R = self.object_rotation(q)
            a, i = self.object_dof_mj, self.object_v_pin
            qvel[a : a + 3] = R @ v[i : i + 3]
            qvel[a + 3 : a + 6] = v[i + 3 : i + 6]

    def object_rotation(self, q: np.ndarray) -> np.ndarray:
        """World rotation ``(3, 3)`` of the object from a Pinocchio configuration."""
        x, y, z, w = q[self.object_q_pin + 3 : self.object_q_pin + 7]
        return rotation_from_wxyz(np.array([w, x, y, z]))

    def velocity_map(self, q: np.ndarray, nv_mj: int) -> np.ndarray:
        """Matrix ``T`` with ``v_mj = T v_pin``, shape ``(nv_mj, nv_pin)``.

        Generalized forces map as ``f_pin = Tᵀ f_mj`` and mass matrices as
        ``M_pin = Tᵀ M_mj T``.
        """
        T = np.zeros((nv_mj, self.nv_pin))
        T[self.joint_dof_mj, self.joint_v_pin] = 1.0
        if self.has_object:
            a, i = self.object_dof_mj, self.object_v_pin
            T[a : a + 3, i : i + 3] = self.object_rotation(q)
            T[a + 3 : a + 6, i + 3 : i + 6] = np.eye(3)
        return T


# ---------------------------------------------------------------- kernels


@kernel
def state_from_mujoco(
    qpos: np.ndarray,
    qvel: np.ndarray,
    joint_qpos_mj: np.ndarray,
    joint_dof_mj: np.ndarray,
    joint_q_pin: np.ndarray,
    joint_v_pin: np.ndarray,
    object_qpos_mj: int,
    object_dof_mj: int,
    object_q_pin: int,
    object_v_pin: int,
    q: np.ndarray,
    v: np.ndarray,
) -> None:
    """Pinocchio ``q``, ``v`` from MuJoCo ``qpos``, ``qvel`` (see :mod:`wbc.conversions`).

    The object's quaternion goes from ``(w, x, y, z)`` to ``(x, y, z, w)`` and
    its linear velocity from the world frame to the body frame
    (``v_pin = Rᵀ v_mj``); its angular velocity is in the body frame in both.
    No object when ``object_qpos_mj < 0``.
    """
    for k in range(joint_qpos_mj.shape[0]):
        q[joint_q_pin[k]] = qpos[joint_qpos_mj[k]]
        v[joint_v_pin[k]] = qvel[joint_dof_mj[k]]
    if object_qpos_mj < 0:
        return
    a, i = object_qpos_mj, object_q_pin
    w, x, y, z = qpos[a + 3], qpos[a + 4], qpos[a + 5], qpos[a + 6]
    n = np.sqrt(w * w + x * x + y * y + z * z)
    w, x, y, z = w / n, x / n, y / n, z / n
    for j in range(3):
        q[i + j] = qpos[a + j]
    q[i + 3], q[i + 4], q[i + 5], q[i + 6] = qpos[a + 4], qpos[a + 5], qpos[a + 6], qpos[a + 3]
    R = np.empty((3, 3))
    R[0, 0], R[0, 1], R[0, 2] = 1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)
    R[1, 0], R[1, 1], R[1, 2] = 2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)
    R[2, 0], R[2, 1], R[2, 2] = 2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)
    d, i = object_dof_mj, object_v_pin
    for r in range(3):
        v[i + r] = R[0, r] * qvel[d] + R[1, r] * qvel[d + 1] + R[2, r] * qvel[d + 2]
        v[i + 3 + r] = qvel[d + 3 + r]


@warms
def _warm_up() -> None:
    qpos = np.array([0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0])  # an object at rest, unit quaternion
    none = np.arange(0, dtype=np.int64)
    state_from_mujoco(
        qpos, np.zeros(6), none, none, none, none, 0, 0, 0, 0, np.zeros(7), np.zeros(6)
    )
