"""The controller's window on the world: read ``(q, v)``, write ``τ``.

:class:`World` is the interface; :class:`MujocoWorld` implements it on the
MuJoCo model of a :class:`~wbc.model.RobotModel`. A real robot's driver would
implement the same three methods.
"""

from __future__ import annotations

import abc

import mujoco
import numpy as np
import pinocchio as pin

from .exceptions import ConfigurationError
from .linalg import cross
from .model import RobotModel
from .state import State


class World(abc.ABC):
    """Where the controller's torques go."""

    @abc.abstractmethod
    def read(self) -> tuple[np.ndarray, np.ndarray]:
        """Pinocchio ``(q, v)`` of the robot and the object."""

    @abc.abstractmethod
    def write(self, tau: np.ndarray) -> None:
        """Send joint torques ``(na,)`` in actuator order [N·m]."""

    @abc.abstractmethod
    def advance(self) -> None:
        """Let one control period pass."""


class MujocoWorld(World):
    """MuJoCo simulation of a setup.

    Args:
        robot: The setup (its ``mj_model`` is simulated).

    Keyword Args:
        control_dt: Control period [s]; a multiple of the MuJoCo timestep.
    """

    def __init__(self, robot: RobotModel, *, control_dt: float | None = None) -> None:
        self.robot = robot
        self.model = robot.mj_model
        self.model.opt.enableflags |= int(mujoco.mjtEnableBit.mjENBL_ENERGY)
        self.data = mujoco.MjData(self.model)
        dt = self.model.opt.timestep
        control_dt = dt if control_dt is None else float(control_dt)
        n = round(control_dt / dt)
        if n < 1 or abs(n * dt - control_dt) > 1e-9:
            raise ConfigurationError(
                f"control_dt={control_dt!r} must be a positive multiple of the timestep {dt}"
            )
        self.substeps = n
        self.control_dt = n * dt
        self._object_body = (
            self.model.body(robot.object_body).id if robot.object_body is not None else -1
        )
        self._object_geoms = (
            set(np.flatnonzero(self.model.geom_bodyid == self._object_body).tolist())
            if self._object_body >= 0
            else set()
        )
        self._object_geom_ids = np.array(sorted(self._object_geoms), dtype=int)
        self._pad_geom_ids = {p.name: self.model.geom(p.geom).id for p in robot.pads}
        self._force = np.zeros(6)

    @property
    def time(self) -> float:
        """Simulation time [s]."""
        return float(self.data.time)

    def reset(self, q: np.ndarray, v: np.ndarray | None = None) -> None:
        """Set the state from a Pinocchio configuration (and velocity)."""
        mujoco.mj_resetData(self.model, self.data)
        cm = self.robot.coordinates
        cm.qpos_from_pinocchio(q, self.data.qpos)
        if v is not None:
            cm.qvel_from_pinocchio(q, v, self.data.qvel)
        mujoco.mj_forward(self.model, self.data)

    def reset_keyframe(self, name: str) -> None:
        """Set ``qpos`` from the MJCF custom numeric ``keyframe_NAME`` (zero velocity).

        MJCF ``<key>`` elements are not used because Pinocchio's parser
        rejects those that also cover the object.
        """
        m = self.model
        nid = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_NUMERIC, f"keyframe_{name}")
        if nid < 0:
            names = [
                m.numeric(i).name[len("keyframe_") :]
                for i in range(m.nnumeric)
                if m.numeric(i).name.startswith("keyframe_")
            ]
            raise ConfigurationError(f"unknown keyframe {name!r}; keyframes are {names}")
        qpos = np.asarray(m.numeric(nid).data, dtype=float)
        if qpos.shape != (m.nq,):
            raise ConfigurationError(
                f"keyframe {name!r} has {qpos.size} values, the model has nq = {m.nq}"
            )
        mujoco.mj_resetData(m, self.data)
        self.data.qpos[:] = qpos
        mujoco.mj_forward(m, self.data)

    def read(self) -> tuple[np.ndarray, np.ndarray]:
        cm = self.robot.coordinates
        return cm.q_from_mujoco(self.data.qpos), cm.v_from_mujoco(self.data.qpos, self.data.qvel)

    def write(self, tau: np.ndarray) -> None:
        self.data.ctrl[self.robot.actuator_ids] = tau

    def set_object_wrench(self, force: np.ndarray, torque: np.ndarray) -> None:
        """External wrench on the object at its centre of mass, world frame [N, N·m]."""
        if self._object_body < 0:
            raise ConfigurationError("the model has no object to push")
        self.data.xfrc_applied[self._object_body, :3] = force
        self.data.xfrc_applied[self._object_body, 3:] = torque

    def advance(self) -> None:
        for _ in range(self.substeps):
            mujoco.mj_step(self.model, self.data)
        # mj_step leaves the kinematics of the state *before* integration;
        # refresh poses for the new qpos (contacts and their forces stay those
        # that acted during the step)
        mujoco.mj_kinematics(self.model, self.data)

    # ------------------------------------------------------------ measurements

    def kinetic_energy(self) -> float:
        """MuJoCo's kinetic energy of everything [J]."""
        mujoco.mj_energyVel(self.model, self.data)
        return float(self.data.energy[1])

    def object_pose(self) -> pin.SE3:
        """World pose of the object body from MuJoCo."""
        b = self._object_body
        return pin.SE3(self.data.xmat[b].reshape(3, 3).copy(), self.data.xpos[b].copy())

    def pad_pose(self, k: int) -> pin.SE3:
        """World pose of pad ``k``'s site from MuJoCo."""
        sid = self.model.site(self.robot.pads[k].site).id
        return pin.SE3(
            self.data.site_xmat[sid].reshape(3, 3).copy(), self.data.site_xpos[sid].copy()
        )

    def contact_wrenches(self, state: State) -> np.ndarray:
        """Wrench each grasping pad applies to the object, from MuJoCo's contacts.

        Summed over all MuJoCo contacts between the pad geom and the object's
        geoms, about the origin of the grasp contact frame and expressed in it
        (same convention as the QP's ``λ``), shape ``(k, 6)`` [N, N·m].
        """
        out = np.zeros((len(state.grasp), 6))
        ncon = self.data.ncon
        if ncon == 0:
            return out
        contacts = self.data.contact
        geom1 = contacts.geom1[:ncon]
        geom2 = contacts.geom2[:ncon]
        on_object1 = np.isin(geom1, self._object_geom_ids)
        on_object2 = np.isin(geom2, self._object_geom_ids)
        frames = contacts.frame[:ncon].reshape(ncon, 3, 3)  # rows: normal, tangent 1, tangent 2
        positions = contacts.pos[:ncon]
        f6 = np.zeros(6)
        T_object = self.object_pose()
        for k, contact in enumerate(state.grasp):
            pad_geom = self._pad_geom_ids[contact.pad.name]
            # the normal points from geom1 to geom2: +1 when the pad is geom1
            sign = np.where((geom1 == pad_geom) & on_object2, 1.0, 0.0) - np.where(
                (geom2 == pad_geom) & on_object1, 1.0, 0.0
            )
            T_contact = T_object * contact.T_object_contact
            R, p = T_contact.rotation, T_contact.translation
            force, torque = np.zeros(3), np.zeros(3)
            for i in np.flatnonzero(sign):
                mujoco.mj_contactForce(self.model, self.data, int(i), f6)
                frame = frames[i]
                f_world = sign[i] * (frame.T @ f6[:3])
                force += f_world
                torque += sign[i] * (frame.T @ f6[3:]) + cross(positions[i] - p, f_world)
            out[k, :3] = R.T @ force
            out[k, 3:] = R.T @ torque
        return out
