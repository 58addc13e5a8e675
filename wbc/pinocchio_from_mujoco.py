"""The Pinocchio model of a compiled MuJoCo model: one source of truth for both engines.

Pinocchio's own MJCF parser reads a file (only its first top-level body
tree); a scene assembled with ``mujoco.MjSpec`` from several robot
descriptions has no such file, and ``MjSpec.to_xml()`` rounds numbers to six
digits. So the Pinocchio model is read here from the *compiled*
``mujoco.MjModel``, in double precision, body by body:

* a body's placement in its parent is ``T_parent_body = (R(body_quat), body_pos)``;
* a hinge (slide) joint of axis ``a`` through the point ``p`` of its body
  becomes a Pinocchio revolute (prismatic) joint placed at
  ``T_joint_parent · T_parent_body · (I, p)`` about ``a``; the body then sits
  at ``(I, −p)`` in the joint frame;
* a body without joint is welded to its parent's joint (its inertia is
  appended to that joint, and it gets a body frame);
* the spatial inertia of a body is ``(m, c = body_ipos, I_c = R_i diag(body_inertia) R_iᵀ)``
  with ``R_i = R(body_iquat)``, expressed in the body frame;
* each joint's armature (reflected rotor inertia, ``dof_armature``) goes to
  ``model.armature``; ``jnt_range`` to the position limits;
* each site becomes an operational frame of its body's joint.

Joints are added in MuJoCo's body order (depth first), so Pinocchio's joint
order is MuJoCo's. Bodies listed in ``exclude`` (the free object) and their
subtrees are left out: :mod:`wbc.model` adds the object as a free-flyer.
"""

from __future__ import annotations

from collections.abc import Collection

import mujoco
import numpy as np
import pinocchio as pin

from .exceptions import ConfigurationError

_HINGE = int(mujoco.mjtJoint.mjJNT_HINGE)
_SLIDE = int(mujoco.mjtJoint.mjJNT_SLIDE)


def _rotation(quat_wxyz: np.ndarray) -> np.ndarray:
    flat = np.zeros(9)
    mujoco.mju_quat2Mat(flat, np.asarray(quat_wxyz, dtype=float))
    return flat.reshape(3, 3)


def _joint_model(kind: int, axis: np.ndarray) -> pin.JointModel:
    """Pinocchio joint about (along) the unit ``axis`` ``(3,)``: an aligned
    joint model where the axis is a positive coordinate axis (faster), else
    the unaligned one."""
    aligned = {
        _HINGE: (pin.JointModelRX, pin.JointModelRY, pin.JointModelRZ),
        _SLIDE: (pin.JointModelPX, pin.JointModelPY, pin.JointModelPZ),
    }[kind]
    for k in range(3):
        if axis[k] == 1.0 and not axis[(k + 1) % 3] and not axis[(k + 2) % 3]:
            return aligned[k]()
    if kind == _HINGE:
        return pin.JointModelRevoluteUnaligned(*axis)
    return pin.JointModelPrismaticUnaligned(*axis)


def pinocchio_from_mujoco(m: mujoco.MjModel, *, exclude: Collection[str] = ()) -> pin.Model:
    """Pinocchio model of the bodies of ``m`` (all but ``exclude`` and their subtrees).

    Args:
        m: Compiled MuJoCo model.
        exclude: Names of bodies to leave out with their subtrees.

    Returns:
        The model, with gravity ``m.opt.gravity``, one joint per MuJoCo hinge
        or slide joint (same names), a body frame per body and an
        operational frame per site.

    Raises:
        ConfigurationError: If a body outside ``exclude`` has a free or ball
            joint, more than one joint, or gravity compensation.
    """
    model = pin.Model()
    model.name = m.names[: m.names.find(b"\0")].decode() if m.names else "mujoco"
    model.gravity = pin.Motion(np.asarray(m.opt.gravity, dtype=float), np.zeros(3))
    skipped = set()
    for name in exclude:
        bid = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, name)
        if bid < 0:
            raise ConfigurationError(f"body {name!r} not found in the MuJoCo model")
        skipped.add(bid)
    # per body: supporting Pinocchio joint, placement of the body in it, body frame id
    joint_of = {0: 0}
    in_joint = {0: pin.SE3.Identity()}
    frame_of = {0: 0}
    for b in range(1, m.nbody):
        parent = int(m.body_parentid[b])
        if b in skipped or parent in skipped:
            skipped.add(b)
            continue
        name = m.body(b).name
        if m.body_gravcomp[b] != 0:
            raise ConfigurationError(
                f"body {name!r} has gravcomp={float(m.body_gravcomp[b])!r}; only 0 is supported"
            )
        T = in_joint[parent] * pin.SE3(_rotation(m.body_quat[b]), m.body_pos[b].copy())
        joint = joint_of[parent]
        frame = frame_of[parent]
        njnt = int(m.body_jntnum[b])
        if njnt > 1:
            raise ConfigurationError(
                f"body {name!r} has {njnt} joints; one hinge or slide joint per body is supported"
            )
        if njnt == 1:
            j = int(m.body_jntadr[b])
            kind = int(m.jnt_type[j])
            jname = m.joint(j).name
            if kind not in (_HINGE, _SLIDE):
                raise ConfigurationError(
                    f"joint {jname!r} of body {name!r} is not a hinge or slide joint "
                    "(free joints are for the object only)"
                )
            anchor = m.jnt_pos[j].copy()
            joint = model.addJoint(
                joint,
                _joint_model(kind, m.jnt_axis[j].copy()),
                T * pin.SE3(np.eye(3), anchor),
                jname,
            )
            jm = model.joints[joint]
            if m.jnt_limited[j]:
                model.lowerPositionLimit[jm.idx_q] = m.jnt_range[j, 0]
                model.upperPositionLimit[jm.idx_q] = m.jnt_range[j, 1]
            else:
                model.lowerPositionLimit[jm.idx_q] = -np.inf
                model.upperPositionLimit[jm.idx_q] = np.inf
            model.armature[jm.idx_v] = m.dof_armature[m.jnt_dofadr[j]]
            frame = model.addJointFrame(joint, frame)
            T = pin.SE3(np.eye(3), -anchor)
        R_inertia = _rotation(m.body_iquat[b])
        inertia = pin.Inertia(
            float(m.body_mass[b]),
            m.body_ipos[b].copy(),
            R_inertia @ np.diag(m.body_inertia[b]) @ R_inertia.T,
        )
        model.appendBodyToJoint(joint, inertia, T)
        frame_of[b] = model.addBodyFrame(name, joint, T, frame)
        joint_of[b] = joint
        in_joint[b] = T
    for s in range(m.nsite):
        b = int(m.site_bodyid[s])
        if b in skipped:
            continue
        placement = in_joint[b] * pin.SE3(_rotation(m.site_quat[s]), m.site_pos[s].copy())
        model.addFrame(
            pin.Frame(m.site(s).name, joint_of[b], frame_of[b], placement, pin.FrameType.OP_FRAME)
        )
    return model
