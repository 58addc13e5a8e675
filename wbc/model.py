"""One MJCF file, two engines: the MuJoCo model and the Pinocchio model of a setup.

The robot is the first top-level body tree of the MJCF (Pinocchio's MJCF
parser reads only that one); every 1-DoF joint in it that a MuJoCo ``motor``
drives is actuated. An optional free-floating object (a top-level body with a
free joint) is added to the Pinocchio model as a free-flyer whose mass and
inertia are read from the compiled MuJoCo model. Pads are MJCF sites on the
robot whose ``z`` axis points out of the pad (into the grasped object), each
with a box geom giving its half-sizes.

Nothing here assumes two arms, seven joints or a Panda.
"""

from __future__ import annotations

import os
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from functools import cached_property
from pathlib import Path

import mujoco
import numpy as np
import pinocchio as pin

from .conversions import CoordinateMap
from .exceptions import ConfigurationError
from .pinocchio_from_mujoco import pinocchio_from_mujoco
from .sim_contacts import FRICTION_TIMECONST, add_pad_object_pairs


@dataclass(frozen=True)
class Pad:
    """A flat rectangular contact pad on the robot.

    Attributes:
        name: Short name (``"left"``).
        site: MJCF site at the pad surface centre, ``z`` out of the pad.
        geom: MJCF box geom of the pad.
        frame_id: Pinocchio frame id of the site.
        half_length: Pad half-size along the site ``x`` axis [m].
        half_width: Pad half-size along the site ``y`` axis [m].
    """

    name: str
    site: str
    geom: str
    frame_id: int
    half_length: float
    half_width: float


class RobotModel:
    """MuJoCo and Pinocchio models of one setup, built from one MJCF.

    Attributes:
        mj_model: Compiled MuJoCo model.
        model: Pinocchio model (robot joints, then the object free-flyer).
        coordinates: Index maps between the two engines' state vectors.
        actuated_v: Pinocchio velocity indices of the actuated joints, in
            actuator order, shape ``(na,)``.
        actuated_q: Pinocchio configuration indices of the same joints, ``(na,)``.
        actuator_ids: MuJoCo actuator id of each actuated joint, shape ``(na,)``.
        actuator_gear: Gear of each actuator, ``(na,)``: the joint torque is
            ``gear · ctrl`` (:meth:`wbc.world.MujocoWorld.write` divides).
        torque_limit: Symmetric torque limit of each actuated joint [N·m], ``(na,)``:
            ``|gear| · min(−ctrl_lo, ctrl_hi)`` (the smaller side of an asymmetric
            ``ctrlrange``).
        velocity_limit: Velocity limit of each actuated joint [rad/s], ``(na,)``
            (``inf`` where the MJCF gives none).
        pads: The contact pads.
        object_body: Name of the object body, or ``None``.
        object_frame_id: Pinocchio frame id of the object body (``-1`` without).
    """

    def __init__(
        self,
        mj_model: mujoco.MjModel,
        model: pin.Model,
        *,
        pad_names: Sequence[str],
        object_body: str | None,
    ) -> None:
        self.mj_model = mj_model
        self.model = model
        self.object_body = object_body
        self._build_joint_maps()
        self.pads = tuple(self._make_pad(name) for name in pad_names)

    # ------------------------------------------------------------------ build

    @classmethod
    def from_mjcf(
        cls,
        path: str | os.PathLike[str],
        *,
        pads: Sequence[str] = ("left", "right"),
        object_body: str | None = "box",
        edit: Callable[[mujoco.MjSpec], None] | None = None,
        friction_timeconst: float | None = FRICTION_TIMECONST,
    ) -> RobotModel:
        """Build both models from an MJCF file.

        Args:
            path: MJCF file.
            pads: Pad names; pad ``NAME`` is the site ``NAME_pad_site`` and the
                box geom ``NAME_pad``.
            object_body: Top-level body with a free joint that the pads grasp,
                or ``None`` for a scene without object.
            edit: Optional function that edits the ``mujoco.MjSpec`` before
                compilation (object size, mass, friction, ...). Both engines
                see the edited model.
            friction_timeconst: Friction time constant [s] of the explicit
                pad–object contact pairs added to the MuJoCo model after
                ``edit`` (:func:`wbc.sim_contacts.add_pad_object_pairs`: a held
                object does not creep); ``None`` keeps the file's contacts.

        Raises:
            ConfigurationError: If the file, a pad, the object or a joint is not
                as described above.
        """
        path = Path(path)
        if not path.is_file():
            raise ConfigurationError(f"MJCF file not found: {str(path)!r}")
        spec = mujoco.MjSpec.from_file(str(path))
        if edit is not None:
            edit(spec)
        cls._add_pairs(spec, pads, object_body, friction_timeconst)
        try:
            mj_model = spec.compile()
        except ValueError as exc:  # mujoco reports compile errors as ValueError
            raise ConfigurationError(f"MuJoCo could not compile {str(path)!r}: {exc}") from exc
        # Pinocchio parses the file itself (MjSpec.to_xml() rounds numbers to
        # 6 digits). It reads only the robot tree, which `edit` must leave
        # alone; _check_agreement() verifies that.
        model = pin.buildModelFromMJCF(str(path))
        if object_body is not None:
            cls._add_free_object(model, mj_model, object_body)
        robot = cls(mj_model, model, pad_names=pads, object_body=object_body)
        robot._check_agreement()
        return robot

    @classmethod
    def from_spec(
        cls,
        spec: mujoco.MjSpec,
        *,
        pads: Sequence[str] = ("left", "right"),
        object_body: str | None = "box",
        friction_timeconst: float | None = FRICTION_TIMECONST,
    ) -> RobotModel:
        """Build both models from one ``mujoco.MjSpec`` (a scene assembled in code).

        MuJoCo compiles the spec; the Pinocchio model is read from the
        compiled model (:func:`~wbc.pinocchio_from_mujoco.pinocchio_from_mujoco`),
        so every body outside the object is robot, wherever it sits in the
        tree, and the two engines share every number. Pads and the object
        follow the conventions of :meth:`from_mjcf`.

        Args:
            spec: The scene, compiled here; its only change is the pad–object
                contact pairs of ``friction_timeconst``.
            pads: Pad names, as in :meth:`from_mjcf`.
            object_body: Top-level body with a free joint, or ``None``.
            friction_timeconst: As in :meth:`from_mjcf`.

        Raises:
            ConfigurationError: If the spec does not compile, or a body, joint,
                actuator or pad is not as :meth:`from_mjcf` describes.
        """
        cls._add_pairs(spec, pads, object_body, friction_timeconst)
        try:
            mj_model = spec.compile()
        except ValueError as exc:  # mujoco reports compile errors as ValueError
            raise ConfigurationError(f"MuJoCo could not compile the scene: {exc}") from exc
        exclude = [object_body] if object_body is not None else []
        model = pinocchio_from_mujoco(mj_model, exclude=exclude)
        if object_body is not None:
            cls._add_free_object(model, mj_model, object_body)
        robot = cls(mj_model, model, pad_names=pads, object_body=object_body)
        robot._check_agreement(hint="the scene has a body or joint wbc cannot read")
        return robot

    def _check_agreement(
        self,
        tol: float = 1e-8,
        hint: str = "the robot tree must be the first top-level body and must not be "
        "changed by `edit`",
    ) -> None:
        """Raise if MuJoCo's and Pinocchio's mass matrices differ at ``qpos0``
        (``hint``: what the builder requires, for the message)."""
        data = mujoco.MjData(self.mj_model)
        mujoco.mj_forward(self.mj_model, data)
        M_mj = np.zeros((self.mj_model.nv, self.mj_model.nv))
        mujoco.mj_fullM(self.mj_model, data, M_mj)
        q = self.coordinates.q_from_mujoco(data.qpos)
        T = self.coordinates.velocity_map(q, self.mj_model.nv)
        M = pin.crba(self.model, self.model.createData(), q)
        M = np.triu(M) + np.triu(M, 1).T
        err = float(np.abs(T.T @ M_mj @ T - M).max())
        if err > tol * max(1.0, float(np.abs(M).max())):
            raise ConfigurationError(
                f"MuJoCo and Pinocchio mass matrices differ by {err:.3g}: {hint}"
            )

    @staticmethod
    def _add_pairs(
        spec: mujoco.MjSpec,
        pads: Sequence[str],
        object_body: str | None,
        friction_timeconst: float | None,
    ) -> None:
        """The sticking pad–object contact pairs, unless there is no object
        or ``friction_timeconst`` is ``None``."""
        if object_body is None or friction_timeconst is None or spec.body(object_body) is None:
            return  # a missing object is refused after compilation, by _add_free_object
        # a pad without its geom is refused after compilation, by _make_pad
        geoms = [f"{n}_pad" for n in pads if spec.geom(f"{n}_pad") is not None]
        add_pad_object_pairs(spec, geoms, object_body, friction_timeconst)

    @staticmethod
    def _add_free_object(model: pin.Model, mj_model: mujoco.MjModel, body: str) -> None:
        body_id = mujoco.mj_name2id(mj_model, mujoco.mjtObj.mjOBJ_BODY, body)
        if body_id < 0:
            raise ConfigurationError(f"object body {body!r} not found in the MJCF")
        jnt = mj_model.body_jntadr[body_id]
        if (
            mj_model.body_jntnum[body_id] != 1
            or mj_model.jnt_type[jnt] != mujoco.mjtJoint.mjJNT_FREE
            or mj_model.body_parentid[body_id] != 0
        ):
            raise ConfigurationError(
                f"object body {body!r} must be a top-level body with exactly one free joint"
            )
        flat = np.zeros(9)
        mujoco.mju_quat2Mat(flat, mj_model.body_iquat[body_id])
        R = flat.reshape(3, 3)
        inertia = pin.Inertia(
            float(mj_model.body_mass[body_id]),
            mj_model.body_ipos[body_id].copy(),
            R @ np.diag(mj_model.body_inertia[body_id]) @ R.T,
        )
        joint_id = model.addJoint(0, pin.JointModelFreeFlyer(), pin.SE3.Identity(), body)
        model.appendBodyToJoint(joint_id, inertia, pin.SE3.Identity())
        model.addBodyFrame(body, joint_id, pin.SE3.Identity(), 0)

    def _build_joint_maps(self) -> None:
        m, model = self.mj_model, self.model
        qpos_mj, dof_mj, q_pin, v_pin = [], [], [], []
        obj = (-1, -1, -1, -1)
        for jid in range(1, model.njoints):
            name = model.names[jid]
            joint = model.joints[jid]
            mj_id = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, name)
            if name == self.object_body:
                obj_mj = m.body_jntadr[m.body(name).id]
                obj = (m.jnt_qposadr[obj_mj], m.jnt_dofadr[obj_mj], joint.idx_q, joint.idx_v)
                continue
            if mj_id < 0:
                raise ConfigurationError(f"Pinocchio joint {name!r} has no MuJoCo joint")
            if joint.nq != 1 or joint.nv != 1:
                raise ConfigurationError(
                    f"robot joint {name!r} has nq={joint.nq}, nv={joint.nv}; "
                    "only 1-DoF hinge and slide joints are supported"
                )
            qpos_mj.append(m.jnt_qposadr[mj_id])
            dof_mj.append(m.jnt_dofadr[mj_id])
            q_pin.append(joint.idx_q)
            v_pin.append(joint.idx_v)
        self.coordinates = CoordinateMap(
            joint_qpos_mj=np.array(qpos_mj, dtype=int),
            joint_dof_mj=np.array(dof_mj, dtype=int),
            joint_q_pin=np.array(q_pin, dtype=int),
            joint_v_pin=np.array(v_pin, dtype=int),
            object_qpos_mj=int(obj[0]),
            object_dof_mj=int(obj[1]),
            object_q_pin=int(obj[2]),
            object_v_pin=int(obj[3]),
            nq_pin=model.nq,
            nv_pin=model.nv,
        )
        self.object_frame_id = (
            model.getFrameId(self.object_body) if self.object_body is not None else -1
        )

        # Actuators: one motor per robot joint, any gear, in any order.
        dof_to_v = dict(zip(dof_mj, v_pin, strict=True))
        actuated_v, actuator_ids, limits, gears = [], [], [], []
        for a in range(m.nu):
            name = m.actuator(a).name
            if m.actuator_trntype[a] != mujoco.mjtTrn.mjTRN_JOINT:
                raise ConfigurationError(f"actuator {name!r} is not a joint actuator")
            if (
                m.actuator_gaintype[a] != mujoco.mjtGain.mjGAIN_FIXED
                or m.actuator_biastype[a] != mujoco.mjtBias.mjBIAS_NONE
                or m.actuator_dyntype[a] != mujoco.mjtDyn.mjDYN_NONE
                or m.actuator_gainprm[a, 0] != 1.0
            ):
                raise ConfigurationError(
                    f"actuator {name!r} is not a torque motor (<motor>: gain 1, no bias, "
                    "no activation dynamics)"
                )
            dof = int(m.jnt_dofadr[m.actuator_trnid[a, 0]])
            if dof not in dof_to_v:
                raise ConfigurationError(f"actuator {name!r} drives a joint outside the robot tree")
            gear = float(m.actuator_gear[a, 0])
            if gear == 0.0 or np.any(m.actuator_gear[a, 1:] != 0.0):
                raise ConfigurationError(
                    f"actuator {name!r} has gear {m.actuator_gear[a].tolist()}; "
                    "expected one non-zero scalar gear"
                )
            lo, hi = m.actuator_ctrlrange[a]
            if not m.actuator_ctrllimited[a] or not lo < 0.0 < hi:
                raise ConfigurationError(
                    f"actuator {name!r} needs a ctrlrange with lo < 0 < hi, got "
                    f"{(float(lo), float(hi)) if m.actuator_ctrllimited[a] else 'none'}"
                )
            actuated_v.append(dof_to_v[dof])
            actuator_ids.append(a)
            # torque = gear * ctrl; the symmetric limit is the smaller side
            limits.append(abs(gear) * min(-lo, hi))
            gears.append(gear)
        if len(set(actuated_v)) != len(v_pin) or len(actuated_v) != len(v_pin):
            raise ConfigurationError("every robot joint must be driven by exactly one motor")
        self.actuated_v = np.array(actuated_v, dtype=int)
        self.actuator_ids = np.array(actuator_ids, dtype=int)
        self.torque_limit = np.array(limits, dtype=float)
        self.actuator_gear = np.array(gears, dtype=float)
        vel = np.full(len(actuated_v), np.inf)
        nid = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_NUMERIC, "velocity_limit")
        if nid >= 0:
            data = np.asarray(m.numeric(nid).data, dtype=float)
            if data.shape != (len(v_pin),):
                raise ConfigurationError(
                    f"numeric 'velocity_limit' has {data.size} entries, expected {len(v_pin)}"
                )
            # data is in robot joint (Pinocchio) order; reorder to actuator order
            order = {v: i for i, v in enumerate(v_pin)}
            vel = data[[order[v] for v in actuated_v]]
        self.velocity_limit = vel
        self.unactuated_v = np.setdiff1d(np.arange(model.nv), self.actuated_v)
        # configuration index of each actuated joint, in actuator order
        q_of_v = dict(zip(v_pin, q_pin, strict=True))
        self.actuated_q = np.array([q_of_v[v] for v in actuated_v], dtype=int)

    def _make_pad(self, name: str) -> Pad:
        site, geom = f"{name}_pad_site", f"{name}_pad"
        if not self.model.existFrame(site):
            raise ConfigurationError(f"pad {name!r}: site {site!r} not found in the model")
        gid = mujoco.mj_name2id(self.mj_model, mujoco.mjtObj.mjOBJ_GEOM, geom)
        if gid < 0 or self.mj_model.geom_type[gid] != mujoco.mjtGeom.mjGEOM_BOX:
            raise ConfigurationError(f"pad {name!r}: box geom {geom!r} not found in the MJCF")
        half = self.mj_model.geom_size[gid]
        return Pad(
            name=name,
            site=site,
            geom=geom,
            frame_id=self.model.getFrameId(site),
            half_length=float(half[0]),
            half_width=float(half[1]),
        )

    # -------------------------------------------------------------- accessors

    @property
    def nv(self) -> int:
        """Pinocchio velocity dimension."""
        return int(self.model.nv)

    @cached_property
    def na(self) -> int:
        """Number of actuated joints (read per control cycle: kept after the first)."""
        return int(self.actuated_v.size)

    @property
    def has_object(self) -> bool:
        """Whether the setup has a free-floating object."""
        return self.object_body is not None

    @property
    def object_mass(self) -> float:
        """Mass of the object [kg] (0 without object)."""
        if not self.has_object:
            return 0.0
        return float(self.mj_model.body_mass[self.mj_model.body(self.object_body).id])

    def pad(self, name: str) -> Pad:
        """The pad called ``name``."""
        for p in self.pads:
            if p.name == name:
                return p
        raise ConfigurationError(f"unknown pad {name!r}; pads are {[p.name for p in self.pads]}")

    def position_limits(
        self, lower: np.ndarray | None = None, upper: np.ndarray | None = None
    ) -> tuple[np.ndarray, np.ndarray]:
        """Position limits of the actuated joints ``(na,)``, ``(na,)`` [rad or m]:
        ``lower``/``upper`` where given, else the model's (Pinocchio's
        ``lowerPositionLimit``/``upperPositionLimit``, from the joint ranges); copies.

        Raises:
            ConfigurationError: If a given limit is not ``(na,)``.
        """
        q_index = self.actuated_q
        lo = self.model.lowerPositionLimit[q_index] if lower is None else np.asarray(lower, float)
        hi = self.model.upperPositionLimit[q_index] if upper is None else np.asarray(upper, float)
        if lo.shape != q_index.shape or hi.shape != q_index.shape:
            raise ConfigurationError(
                f"joint limits have shapes {lo.shape} and {hi.shape}, expected ({q_index.size},)"
            )
        return lo.copy(), hi.copy()

    def neutral(self) -> np.ndarray:
        """A Pinocchio configuration with joints at zero and the object at its MJCF pose."""
        q = pin.neutral(self.model)
        if self.has_object:
            qpos = self.mj_model.qpos0.copy()
            q = self.coordinates.q_from_mujoco(qpos)
        return q
