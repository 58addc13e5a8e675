"""The controller's window on the world: read what the robot measures, write ``τ``.

:class:`World` is the interface a robot's driver implements; :class:`MujocoWorld`
implements it on the MuJoCo model of a :class:`~wbc.model.RobotModel`, with a
:class:`~wbc.sensing.SensorModel` between the simulation and the controller,
and keeps the simulator's ground truth for judging runs (never for driving).
"""

from __future__ import annotations

import abc
from dataclasses import dataclass

import mujoco
import numpy as np
import pinocchio as pin

from .exceptions import ConfigurationError, StateError
from .jit import kernel, warm_up, warms
from .linalg import matmul, matvec
from .model import RobotModel
from .sensing import Measurement, SensorModel
from .state import GraspContact, State

#: ``mjtWarning.mjWARN_BADQACC``: MuJoCo's "simulation is unstable" (it then resets)
_BADQACC = int(mujoco.mjtWarning.mjWARN_BADQACC)
#: ``mjtCone.mjCONE_PYRAMIDAL`` as a plain int (comparing with the enum costs µs)
_PYRAMIDAL = int(mujoco.mjtCone.mjCONE_PYRAMIDAL)


class World(abc.ABC):
    """What the control loop (:func:`wbc.scenario.simulate`) talks to: a robot or a simulation.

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
        self._grasp_geometry = _GraspGeometry.of(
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

    def _geometry(self, grasp: tuple[GraspContact, ...]) -> _GraspGeometry:
        """The :class:`_GraspGeometry` of ``grasp``, rebuilt when the grasp changes.

        A grasp is an immutable tuple (:meth:`State.set_grasp` makes a new
        one), so its identity tells whether it changed.
        """
        if grasp is not self._grasp:
            self._grasp_geometry = _GraspGeometry.of(
                grasp, self._pad_geom_ids, self._pad_site_ids, self.model.ngeom
            )
            self._grasp = grasp
        return self._grasp_geometry


@dataclass(frozen=True)
class _GraspGeometry:
    """What :class:`MujocoWorld` measures a grasp with, as arrays and look-ups.

    Attributes:
        rotations: ``R_oc`` of each contact frame in the object frame, ``(k, 3, 3)``.
        translations: ``p_oc`` of each contact frame in the object frame, ``(k, 3)`` [m].
        slot: Per geom id, the index of its pad's contact in the grasp, ``-1``
            for a geom that is not a grasping pad, ``(ngeom,)``.
        site_ids: MuJoCo site id of each contact's pad, ``(k,)``.
    """

    rotations: np.ndarray
    translations: np.ndarray
    slot: np.ndarray
    site_ids: np.ndarray

    @classmethod
    def of(
        cls,
        grasp: tuple[GraspContact, ...],
        pad_geom_ids: dict[str, int],
        pad_site_ids: dict[str, int],
        n_geoms: int,
    ) -> _GraspGeometry:
        slot = np.full(n_geoms, -1, dtype=np.int64)
        for k, c in enumerate(grasp):
            slot[pad_geom_ids[c.pad.name]] = k
        return cls(
            rotations=np.array([c.T_object_contact.rotation for c in grasp]).reshape(-1, 3, 3),
            translations=np.array([c.T_object_contact.translation for c in grasp]).reshape(-1, 3),
            slot=slot,
            site_ids=np.array([pad_site_ids[c.pad.name] for c in grasp], dtype=int),
        )


# ---------------------------------------------------------------- kernels


@kernel
def measured_contact_wrenches(
    geom: np.ndarray,
    efc_address: np.ndarray,
    dim: np.ndarray,
    friction: np.ndarray,
    frame: np.ndarray,
    pos: np.ndarray,
    efc_force: np.ndarray,
    pyramidal: bool,
    slot: np.ndarray,
    is_object: np.ndarray,
    R_object: np.ndarray,
    p_object: np.ndarray,
    R_oc: np.ndarray,
    p_oc: np.ndarray,
    out: np.ndarray,
) -> None:
    r"""Wrench of each grasping pad on the object from MuJoCo's contacts.

    The measurement of :meth:`wbc.world.MujocoWorld.contact_wrenches`.

    For each active MuJoCo contact between a pad geom and an object geom: its
    force in the contact frame as ``mj_contactForce`` gives it (the
    ``efc_force`` rows of an elliptic cone as they are, a pyramid decoded as
    ``f_n = Σ p_i``, ``f_{t,j} = μ_j (p_{2j} − p_{2j+1})``), flipped to act on
    the object, rotated to world axes, moved to the origin of its grasp
    contact frame ``C_k`` (``R = R_o R_oc``, ``p = R_o p_oc + p_o``) and summed
    per pad; ``out[k]`` is that sum in ``C_k`` axes, force first.

    Args:
        geom, efc_address, dim, friction, frame, pos: The ``MjData.contact``
            fields of the ``ncon`` contacts.
        efc_force: ``MjData.efc_force``.
        pyramidal: Whether the model's friction cones are pyramids.
        slot: Per geom id, the index of its pad in the grasp, ``-1`` if none.
        is_object: Per geom id, whether it belongs to the object.
        R_object, p_object: World pose of the object body.
        R_oc, p_oc: Contact frames in the object frame ``(k, 3, 3)``, ``(k, 3)``.
        out: Written with the wrenches ``(k, 6)`` [N, N·m].
    """
    k_count = out.shape[0]
    world = np.zeros((k_count, 6))
    origin = np.empty((k_count, 3))
    for k in range(k_count):
        o = matvec(R_object, p_oc[k])
        for c in range(3):
            origin[k, c] = o[c] + p_object[c]
    local = np.empty(6)
    for i in range(geom.shape[0]):
        g1, g2 = geom[i, 0], geom[i, 1]
        if slot[g1] >= 0 and is_object[g2]:
            k, sign = slot[g1], 1.0
        elif slot[g2] >= 0 and is_object[g1]:
            k, sign = slot[g2], -1.0
        else:
            continue
        adr, d = efc_address[i], dim[i]
        if adr < 0:  # excluded from the constraint solver: no force
            continue
        local[:] = 0.0
        if pyramidal and d > 1:
            for j in range(2 * (d - 1)):
                local[0] += efc_force[adr + j]
            for j in range(d - 1):
                edges = efc_force[adr + 2 * j] - efc_force[adr + 2 * j + 1]
                local[j + 1] = friction[i, j] * edges
        else:
            for j in range(d):
                local[j] = efc_force[adr + j]
        # frame rows are (normal, tangent 1, tangent 2): v_world = frameᵀ v
        f = np.zeros(3)
        tau = np.zeros(3)
        for r in range(3):
            for c in range(3):
                f[c] += sign * frame[i, 3 * r + c] * local[r]
                tau[c] += sign * frame[i, 3 * r + c] * local[3 + r]
        a = pos[i] - origin[k]
        world[k, 0] += f[0]
        world[k, 1] += f[1]
        world[k, 2] += f[2]
        world[k, 3] += tau[0] + a[1] * f[2] - a[2] * f[1]
        world[k, 4] += tau[1] + a[2] * f[0] - a[0] * f[2]
        world[k, 5] += tau[2] + a[0] * f[1] - a[1] * f[0]
    for k in range(k_count):
        R = matmul(R_object, R_oc[k])
        for c in range(3):
            out[k, c] = R[0, c] * world[k, 0] + R[1, c] * world[k, 1] + R[2, c] * world[k, 2]
            out[k, 3 + c] = R[0, c] * world[k, 3] + R[1, c] * world[k, 4] + R[2, c] * world[k, 5]


@kernel
def pad_offsets(
    R_object: np.ndarray,
    p_object: np.ndarray,
    p_oc: np.ndarray,
    site_xmat: np.ndarray,
    site_xpos: np.ndarray,
    site_ids: np.ndarray,
    out: np.ndarray,
) -> None:
    """``R_padᵀ (R_o p_oc + p_o − p_pad)`` per grasp contact.

    The measurement of :meth:`wbc.world.MujocoWorld.pad_offsets`.

    Args:
        R_object, p_object: World pose of the object body.
        p_oc: Contact frame origins in the object frame ``(k, 3)``.
        site_xmat, site_xpos: ``MjData.site_xmat`` ``(nsite, 9)`` and ``site_xpos``.
        site_ids: The pad site of each contact ``(k,)``.
        out: Written with the offsets ``(k, 3)`` [m].
    """
    for k in range(out.shape[0]):
        s = site_ids[k]
        d = matvec(R_object, p_oc[k]) + p_object - site_xpos[s]
        for c in range(3):  # R_padᵀ d, R_pad row-major in site_xmat
            out[k, c] = (
                site_xmat[s, c] * d[0] + site_xmat[s, 3 + c] * d[1] + site_xmat[s, 6 + c] * d[2]
            )


@kernel
def pad_rotations(
    R_object: np.ndarray,
    R_oc: np.ndarray,
    site_xmat: np.ndarray,
    site_ids: np.ndarray,
    out: np.ndarray,
) -> None:
    """``R_padᵀ R_o R_oc`` per grasp contact.

    The measurement of :meth:`wbc.world.MujocoWorld.pad_rotations`.

    Args:
        R_object: World rotation of the object body ``(3, 3)``.
        R_oc: Contact frame rotations in the object frame ``(k, 3, 3)``.
        site_xmat: ``MjData.site_xmat`` ``(nsite, 9)``.
        site_ids: The pad site of each contact ``(k,)``.
        out: Written with the rotations ``(k, 3, 3)``.
    """
    for k in range(out.shape[0]):
        s = site_ids[k]
        R_c = matmul(R_object, R_oc[k])
        for i in range(3):  # (R_padᵀ R_c)[i, j] = Σ_r R_pad[r, i] R_c[r, j]
            for j in range(3):
                out[k, i, j] = (
                    site_xmat[s, i] * R_c[0, j]
                    + site_xmat[s, 3 + i] * R_c[1, j]
                    + site_xmat[s, 6 + i] * R_c[2, j]
                )


@warms
def _warm_up() -> None:
    # MjData.contact's fields are strided views of one record array (layout "A")
    z1 = np.zeros(6)
    ints, reals = np.zeros((2, 4), dtype=np.int32), np.zeros((2, 20))
    measured_contact_wrenches(
        ints[:, :2], ints[:, 2], ints[:, 3], reals[:, :5], reals[:, 5:14], reals[:, 14:17],
        z1, False, np.full(1, -1, dtype=np.int64), np.zeros(1, dtype=np.bool_), np.eye(3),
        z1[:3], np.eye(3)[None].copy(), np.zeros((1, 3)), np.zeros((1, 6)),
    )  # fmt: skip
    pad_offsets(np.eye(3), z1[:3], np.zeros((1, 3)), np.zeros((1, 9)), np.zeros((1, 3)),
                np.zeros(1, dtype=np.int64), np.zeros((1, 3)))  # fmt: skip
    pad_rotations(np.eye(3), np.eye(3)[None].copy(), np.zeros((1, 9)),
                  np.zeros(1, dtype=np.int64), np.zeros((1, 3, 3)))  # fmt: skip
