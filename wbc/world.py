"""The controller's window on the world: read what the robot measures, write ``τ``.

:class:`World` is the interface a robot's driver implements; :class:`MujocoWorld`
implements it on the MuJoCo model of a :class:`~wbc.model.RobotModel`, with a
:class:`~wbc.sensing.SensorModel` between the simulation and the controller,
and keeps the simulator's ground truth for judging runs (never for driving).
"""

from __future__ import annotations

import abc

import mujoco
import numpy as np
import pinocchio as pin

from .contact_readout import (
    GraspGeometry,
    measured_contact_wrenches,
    pad_offsets,
    pad_rotations,
)
from .exceptions import ConfigurationError, StateError
from .jit import warm_up
from .model import RobotModel
from .sensing import Measurement, SensorModel
from .state import GraspContact, State

#: ``mjtWarning.mjWARN_BADQACC``: MuJoCo's "simulation is unstable" (it then resets)
_BADQACC = int(mujoco.mjtWarning.mjWARN_BADQACC)
#: ``mjtCone.mjCONE_PYRAMIDAL`` as a plain int (comparing with the enum costs µs)
_PYRAMIDAL = int(mujoco.mjtCone.mjCONE_PYRAMIDAL)


class World(abc.ABC):
    """What the control loop (:func:`wbc.loop.simulate`) talks to: a robot or a simulation.

    A robot's driver implements three methods, called in this order once per
    control cycle:

    * :meth:`read`: the latest :class:`~wbc.sensing.Measurement`: the
      actuated joints' positions ``q`` and velocities ``v`` ``(na,)`` in
      actuator order (``robot.actuator_ids``), and, where pad force–torque
      sensors are fitted, each pad's wrench on what it touches ``(P, 6)``
      (pad site frame, about its origin, force first; ``(0, 6)`` without),
      stamped with its sample time. Nothing about the object: the loop
      estimates it (:mod:`wbc.estimation`).
    * :meth:`write`: joint torques ``(na,)`` [N·m] in actuator order, held
      until the next write.
    * :meth:`advance`: return when the next control period starts (a robot
      waits for its clock; a simulation integrates).

    Attributes:
        robot: The setup.
        control_dt: Control period [s].
    """

    robot: RobotModel
    control_dt: float

    @property
    @abc.abstractmethod
    def time(self) -> float:
        """Time [s] since the start."""

    @abc.abstractmethod
    def read(self) -> Measurement:
        """This cycle's measurement of the robot's joints (and pad F/T sensors)."""

    @abc.abstractmethod
    def write(self, tau: np.ndarray) -> None:
        """Send joint torques ``(na,)`` in actuator order [N·m]."""

    @abc.abstractmethod
    def advance(self) -> None:
        """Let one control period pass."""


class MujocoWorld(World):
    """MuJoCo simulation of a setup.

    :meth:`read` measures what the robot's sensors would: the actuated
    joints and, if the MJCF has them, the pads' ``force`` and ``torque``
    sensors (named ``NAME_pad_force``, ``NAME_pad_torque`` for pad ``NAME``;
    MuJoCo's reading, the force on the sensor's body from its parent, is
    the wrench the pad applies to what it touches plus the pad's own weight
    and inertia), through :attr:`sensors`. The ground truth
    (:meth:`true_state`, :meth:`object_frame`, :meth:`contact_wrenches`, …)
    is exact.

    Args:
        robot: The setup (its ``mj_model`` is simulated).

    Keyword Args:
        control_dt: Control period [s]; a multiple of the MuJoCo timestep.
        sensors: What corrupts the measurement; none when ``None``.
    """

    def __init__(
        self,
        robot: RobotModel,
        *,
        control_dt: float | None = None,
        sensors: SensorModel | None = None,
    ) -> None:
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
        self._is_object_geom = (self.model.geom_bodyid == self._object_body) & (
            self._object_body >= 0
        )
        self._pad_geom_ids = {p.name: self.model.geom(p.geom).id for p in robot.pads}
        self._pad_site_ids = {p.name: self.model.site(p.site).id for p in robot.pads}
        # the actuators' controls, as a slice where their ids run in order (a
        # view of MjData's buffer, which stays put: written every cycle)
        ids = robot.actuator_ids
        contiguous = ids.size > 0 and np.array_equal(ids, np.arange(ids[0], ids[0] + ids.size))
        self._controls = self.data.ctrl
        self._actuators: slice | np.ndarray = (
            slice(int(ids[0]), int(ids[0]) + ids.size) if contiguous else ids
        )
        # control per unit torque (1 / gear), or None where every gear is 1
        gear = robot.actuator_gear
        self._control_per_torque: np.ndarray | None = None if np.all(gear == 1.0) else 1.0 / gear
        self.sensors = sensors
        # the actuated joints' qpos and qvel addresses, in actuator order
        cm = robot.coordinates
        qpos_of = dict(zip(cm.joint_q_pin.tolist(), cm.joint_qpos_mj.tolist(), strict=True))
        dof_of = dict(zip(cm.joint_v_pin.tolist(), cm.joint_dof_mj.tolist(), strict=True))
        self._joint_qpos = np.array([qpos_of[i] for i in robot.actuated_q.tolist()], dtype=int)
        self._joint_dof = np.array([dof_of[i] for i in robot.actuated_v.tolist()], dtype=int)
        self._ft = self._pad_sensors()
        self._grasp: tuple[GraspContact, ...] = ()
        self._grasp_geometry = GraspGeometry.of(
            (), self._pad_geom_ids, self._pad_site_ids, self.model.ngeom
        )
        warm_up()

    def _pad_sensors(self) -> np.ndarray:
        """``sensordata`` addresses of each pad's force then torque ``(P * 6,)``;
        empty when the MJCF fits none. All pads or none.

        Raises:
            ConfigurationError: If some pads have F/T sensors and others not, or
                one has only a force or only a torque sensor.
        """
        m = self.model
        found: list[list[int]] = []
        for pad in self.robot.pads:
            ids = [
                mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SENSOR, f"{pad.name}_pad_{kind}")
                for kind in ("force", "torque")
            ]
            found.append(ids)
        present = [min(ids) >= 0 for ids in found]
        if not any(max(ids) >= 0 for ids in found):
            return np.zeros(0, dtype=int)
        if not all(present):
            missing = [p.name for p, ok in zip(self.robot.pads, present, strict=True) if not ok]
            raise ConfigurationError(
                f"pads {missing} lack a force or torque sensor (NAME_pad_force, NAME_pad_torque); "
                "fit both to every pad or to none"
            )
        return np.array(
            [m.sensor_adr[i] + c for ids in found for i in ids for c in range(3)], dtype=int
        )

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
        if self.sensors is not None:
            self.sensors.reset()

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
        if self.sensors is not None:
            self.sensors.reset()

    def read(self) -> Measurement:
        """The joints and pad F/T sensors now, through :attr:`sensors` (copies)."""
        d = self.data
        exact = Measurement(
            float(d.time),
            d.qpos.take(self._joint_qpos),
            d.qvel.take(self._joint_dof),
            d.sensordata.take(self._ft).reshape(-1, 6),
        )
        return exact if self.sensors is None else self.sensors(exact)

    def true_state(self) -> tuple[np.ndarray, np.ndarray]:
        """Pinocchio ``(q, v)`` of the robot and the object, exact (ground truth, new arrays)."""
        return self.robot.coordinates.state_from_mujoco(self.data.qpos, self.data.qvel)

    def write(self, tau: np.ndarray) -> None:
        per_torque = self._control_per_torque
        self._controls[self._actuators] = tau if per_torque is None else tau * per_torque

    def set_object_wrench(self, force: np.ndarray, torque: np.ndarray) -> None:
        """External wrench on the object at its centre of mass, world frame [N, N·m]."""
        if self._object_body < 0:
            raise ConfigurationError("the model has no object to push")
        self.data.xfrc_applied[self._object_body, :3] = force
        self.data.xfrc_applied[self._object_body, 3:] = torque

    def advance(self) -> None:
        """Step the simulation one control period.

        Raises:
            StateError: If MuJoCo found the simulation unstable (a bad
                acceleration, after which it resets its state): the run is
                over, it does not go on from a reset.
        """
        warnings = self.data.warning
        unstable = warnings[_BADQACC].number
        for _ in range(self.substeps):
            mujoco.mj_step(self.model, self.data)
        if warnings[_BADQACC].number != unstable:
            raise StateError(
                f"MuJoCo found the simulation unstable at t = {self.data.time:.4f} s "
                "(bad acceleration; it reset its state)"
            )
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
        return pin.SE3(*self.object_frame())

    def object_frame(self) -> tuple[np.ndarray, np.ndarray]:
        """World rotation ``(3, 3)`` and position ``(3,)`` [m] of the object body (copies)."""
        b = self._object_body
        return self.data.xmat[b].reshape(3, 3).copy(), self.data.xpos[b].copy()

    def pad_pose(self, k: int) -> pin.SE3:
        """World pose of pad ``k``'s site from MuJoCo."""
        sid = self._pad_site_ids[self.robot.pads[k].name]
        return pin.SE3(
            self.data.site_xmat[sid].reshape(3, 3).copy(), self.data.site_xpos[sid].copy()
        )

    def pad_frames(self, state: State) -> tuple[np.ndarray, np.ndarray]:
        """World rotations ``(k, 3, 3)`` and positions ``(k, 3)`` [m] of the grasping pads' sites.

        One per contact of ``state.grasp``, in its order, from MuJoCo (copies).
        """
        sites = self._geometry(state.grasp).site_ids
        return (
            self.data.site_xmat.take(sites, axis=0).reshape(-1, 3, 3),
            self.data.site_xpos.take(sites, axis=0),
        )

    def contact_frames(self, state: State) -> tuple[np.ndarray, np.ndarray]:
        """World rotations ``(k, 3, 3)`` and origins ``(k, 3)`` [m] of the grasp contact frames.

        The frames ``C`` of ``state.grasp`` (fixed to the object since the
        grasp), placed by MuJoCo's object pose: ``R = R_o R_oc``,
        ``p = R_o p_oc + p_o``.
        """
        geometry = self._geometry(state.grasp)
        b = self._object_body
        R_object = self.data.xmat[b].reshape(3, 3)
        p = (R_object @ geometry.translations[:, :, None])[:, :, 0] + self.data.xpos[b]
        return R_object @ geometry.rotations, p

    def pad_offsets(self, state: State) -> np.ndarray:
        """Origin of each grasp contact frame in its pad's site frame, ``(k, 3)`` [m].

        Zero when the grasp is taken (:meth:`State.set_grasp` puts the contact
        frames on the pad sites); then ``x, y`` is the pad's tangential slip on
        the object and ``z`` its normal offset, from MuJoCo's poses:
        ``R_padᵀ (R_o p_oc + p_o − p_pad)``.
        """
        geometry = self._geometry(state.grasp)
        out = np.empty((len(state.grasp), 3))
        b = self._object_body
        pad_offsets(
            self.data.xmat[b].reshape(3, 3),
            self.data.xpos[b],
            geometry.translations,
            self.data.site_xmat,
            self.data.site_xpos,
            geometry.site_ids,
            out,
        )
        return out

    def pad_rotations(self, state: State) -> np.ndarray:
        """Orientation of each grasp contact frame in its pad's site frame,
        ``R_padᵀ R_o R_oc``, ``(k, 3, 3)``, from MuJoCo's poses.

        The identity when the grasp is taken (:meth:`State.set_grasp` puts the
        contact frames on the pad sites); then the rotation by which the pad
        turned on the object (:func:`wbc.se3.rotation_angles` gives its angle).
        """
        geometry = self._geometry(state.grasp)
        out = np.empty((len(state.grasp), 3, 3))
        b = self._object_body
        pad_rotations(
            self.data.xmat[b].reshape(3, 3),
            geometry.rotations,
            self.data.site_xmat,
            geometry.site_ids,
            out,
        )
        return out

    def contact_wrenches(self, state: State) -> np.ndarray:
        """Wrench each grasping pad applies to the object, from MuJoCo's contacts.

        Summed over all MuJoCo contacts between the pad geom and the object's
        geoms, about the origin of the grasp contact frame and expressed in it
        (same convention as the QP's ``λ``), shape ``(k, 6)`` [N, N·m].
        """
        geometry = self._geometry(state.grasp)
        out = np.zeros((len(state.grasp), 6))
        if self.data.ncon == 0 or not len(out):
            return out
        contacts, b = self.data.contact, self._object_body
        measured_contact_wrenches(
            contacts.geom,
            contacts.efc_address,
            contacts.dim,
            contacts.friction,
            contacts.frame,
            contacts.pos,
            self.data.efc_force,
            self.model.opt.cone == _PYRAMIDAL,
            geometry.slot,
            self._is_object_geom,
            self.data.xmat[b].reshape(3, 3),
            self.data.xpos[b],
            geometry.rotations,
            geometry.translations,
            out,
        )
        return out

    def _geometry(self, grasp: tuple[GraspContact, ...]) -> GraspGeometry:
        """The :class:`GraspGeometry` of ``grasp``, rebuilt when the grasp changes.

        A grasp is an immutable tuple (:meth:`State.set_grasp` makes a new
        one), so its identity tells whether it changed.
        """
        if grasp is not self._grasp:
            self._grasp_geometry = GraspGeometry.of(
                grasp, self._pad_geom_ids, self._pad_site_ids, self.model.ngeom
            )
            self._grasp = grasp
        return self._grasp_geometry
