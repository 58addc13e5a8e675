"""TSID peer of wbc's dual-arm grasp: ``InverseDynamicsFormulationAccForce``, closed loop.

Run inside the tsid venv (``benchmarks/peers/setup.sh``)::

    .venvs/tsid/bin/python tsid_grasp.py --json out.json --duration 2.5

The scene and schedule are wbc's ``lift`` (see ``_scene.py``): two arms hold
the 1 kg box between their pads, the squeeze ramps to 30 N over 0.5 s, then
the box is lifted (5 cm by default) over 1.5 s. Each 1 kHz cycle reads MuJoCo's
``qpos, qvel`` into Pinocchio's order, calls ``computeProblemData``, solves
with ``SolverHQuadProgFast`` (eiquadprog) and takes ``getActuatorForces``; that
is the timed cycle. ``pinocchio.computeAllTerms`` is timed alone on the same
model.

**The model** is wbc's: ``pinocchio.buildModelFromMJCF`` of both arms plus the
box as a free-flyer whose mass and inertia are read from MuJoCo, and contact
frames on the box at the pads' poses at the grasp. One difference of order:
TSID takes the first six velocity components as the unactuated floating base
(``FLOATING_BASE_SYSTEM``), so the box's free-flyer comes first here
(``pinocchio.appendModel``), last in wbc. The mass matrix is checked against
MuJoCo's (``mass_matrix_error`` in the JSON).

**Contacts** (``--contact``):

* ``6d`` (default): two ``Contact6d`` on the pads, four corner points of the
  0.1 x 0.1 m pad, a friction pyramid of wbc's inner coefficient
  μ̃ = 0.8 cos(π/4) 0.9 at each corner, a minimum total normal force of 1 N
  (wbc's ``NormalForceLimits(1.0)``). This gives the QP size of DESIGN.md
  §6's peer anchor: 44 variables (20 accelerations, 2 x 12 corner forces),
  18 equalities (6 of the box's dynamics, 2 x 6 contact), 48 inequalities
  (2 x 17 contact, 14 torque). But a TSID ``Contact6d`` is between a frame
  and the **world** (its Jacobian is the pad's alone): the box is not coupled
  to the hands in this QP (its six dynamics rows only say that it falls) and
  the SE(3) task on the box cannot act. The pads track their grasp poses
  carried along the box's reference (the contacts' motion tasks), and the
  squeeze plus each pad's share of the weight is the contact force reference
  (``setForceReference``), which the QP then applies: a decentralised law in
  wbc's QP shape.
* ``two-frame``: the only TSID contact between two moving frames,
  ``ContactTwoFramePositions`` (box contact frame, pad), at each pad's centre.
  It couples box and hands as wbc does (``J = J_box − J_pad``), but it is a
  3-D point contact (a ball joint: no moments, the box free to turn about the
  line between the pads in the QP) with box bounds on the force instead of a
  friction cone. The squeeze and the weight share are its force reference;
  a soft ``TaskTwoFramesEquality`` on the relative orientation keeps each pad
  aligned with the box. The SE(3) task on the box drives the box through the
  hands. QP: 26 variables, 12 equalities, 20 inequalities.

Tasks and limits in both: ``TaskSE3Equality`` on the box's free-flyer frame
(position, velocity and acceleration of the lift; initial orientation),
``TaskJointPosture`` (the grasp configuration), ``TaskActuationBounds``
(87 / 12 N·m). What differs from wbc's QP: no 16-row contact wrench cone
(``6d``: corner pyramids, which couple friction and CoP but not the same way;
``two-frame``: none), no internal-force task (the force reference plays its
role), no energy tank, a weighted posture instead of a null-space one, and
acceleration-level PD gains instead of wbc's passive object impedance.
"""

from __future__ import annotations

import sys
import time
import warnings
from pathlib import Path

import mujoco
import numpy as np
import pinocchio as pin

# tsid registers a converter that pinocchio already has (harmless)
warnings.filterwarnings("ignore", message="to-Python converter", category=RuntimeWarning)
import tsid  # noqa: E402

sys.path.insert(0, str(Path(__file__).resolve().parent))
import _scene  # noqa: E402

KP_BOX, KD_BOX = 400.0, 40.0  # SE(3) task on the box [1/s²], [1/s]
KP_POSTURE, KD_POSTURE = 25.0, 10.0  # wbc posture_stiffness 25, critical damping
KP_CONTACT, KD_CONTACT = 400.0, 40.0  # contact motion tasks (Baumgarte)
W_BOX, W_POSTURE, W_ALIGN = 1.0, 1e-2, 1e-1
W_FORCE_REG = 1e-5  # TSID's usual force regularisation weight
F_MIN, F_MAX = 1.0, 1000.0


def build_model(scene: _scene.Scene) -> pin.Model:
    """Box free-flyer first, then both arms from the MJCF; contact frames on the box."""
    m, b = scene.model, scene.box
    arms = pin.buildModelFromMJCF(str(_scene.ASSET))
    flat = np.zeros(9)
    mujoco.mju_quat2Mat(flat, m.body_iquat[b])
    R = flat.reshape(3, 3)
    inertia = pin.Inertia(
        float(m.body_mass[b]), m.body_ipos[b].copy(), R @ np.diag(m.body_inertia[b]) @ R.T
    )
    box = pin.Model()
    jid = box.addJoint(0, pin.JointModelFreeFlyer(), pin.SE3.Identity(), "box")
    box.appendBodyToJoint(jid, inertia, pin.SE3.Identity())
    box.addBodyFrame("box", jid, pin.SE3.Identity(), 0)
    model = pin.appendModel(box, arms, 0, pin.SE3.Identity())
    # appendModel leaves the armature out: copy it joint by joint
    for j in range(1, arms.njoints):
        src, dst = arms.joints[j], model.joints[model.getJointId(arms.names[j])]
        model.armature[dst.idx_v : dst.idx_v + dst.nv] = arms.armature[
            src.idx_v : src.idx_v + src.nv
        ]
    jid = model.getJointId("box")
    fid = model.getFrameId("box")
    for k, side in enumerate(_scene.PADS):
        Rk, pk = scene.T_box_pad0[k]
        model.addFrame(
            pin.Frame(f"box_{side}_contact", jid, fid, pin.SE3(Rk, pk), pin.FrameType.OP_FRAME)
        )
    return model


class StateMap:
    """MuJoCo qpos/qvel -> Pinocchio q, v of the box-first model."""

    def __init__(self, model: pin.Model, scene: _scene.Scene) -> None:
        box = model.joints[model.getJointId("box")]
        self.bq, self.bv = box.idx_q, box.idx_v
        ids = [model.getJointId(f"{s}_joint{i}") for s in _scene.PADS for i in range(1, 8)]
        self.arm_q = _scene.as_slice([model.joints[i].idx_q for i in ids])
        self.arm_v = _scene.as_slice([model.joints[i].idx_v for i in ids])
        self.mj_arm_q, self.mj_arm_v = (
            _scene.as_slice(scene.arm_qpos),
            _scene.as_slice(scene.arm_dof),
        )
        self.a, self.d = scene.box_qpos, scene.box_dof
        self.R = np.empty(9)

    def read(self, qpos: np.ndarray, qvel: np.ndarray, q: np.ndarray, v: np.ndarray) -> None:
        a, d, bq, bv = self.a, self.d, self.bq, self.bv
        q[self.arm_q] = qpos[self.mj_arm_q]
        v[self.arm_v] = qvel[self.mj_arm_v]
        q[bq : bq + 3] = qpos[a : a + 3]
        q[bq + 3 : bq + 6] = qpos[a + 4 : a + 7]  # MuJoCo w x y z -> Pinocchio x y z w
        q[bq + 6] = qpos[a + 3]
        mujoco.mju_quat2Mat(self.R, qpos[a + 3 : a + 7])
        # MuJoCo: linear velocity in the world, angular in the body; Pinocchio: both local
        v[bv : bv + 3] = self.R.reshape(3, 3).T @ qvel[d : d + 3]
        v[bv + 3 : bv + 6] = qvel[d + 3 : d + 6]

    def velocity_map(self, q: np.ndarray, nv_mj: int) -> np.ndarray:
        """T with v_mj = T v_pin."""
        T = np.zeros((nv_mj, len(q) - 1))
        T[_scene.indices(self.mj_arm_v), _scene.indices(self.arm_v)] = 1.0
        x, y, z, w = q[self.bq + 3 : self.bq + 7]
        R = np.empty(9)
        mujoco.mju_quat2Mat(R, np.array([w, x, y, z]))
        T[self.d : self.d + 3, self.bv : self.bv + 3] = R.reshape(3, 3)
        T[self.d + 3 : self.d + 6, self.bv + 3 : self.bv + 6] = np.eye(3)
        return T


def se3_sample(M: pin.SE3, vel: np.ndarray, acc: np.ndarray) -> tsid.TrajectorySample:
    s = tsid.TrajectorySample(12, 6)
    s.value(M)
    s.derivative(vel)
    s.second_derivative(acc)
    return s


def main(argv: list[str] | None = None) -> int:
    args = _scene.parser(__doc__.splitlines()[0], ("6d", "two-frame")).parse_args(argv)
    cycles = _scene.cycles_of(args)
    scene = _scene.Scene(args.lift_height, args.lift_time)
    model = build_model(scene)
    smap = StateMap(model, scene)
    q, v = pin.neutral(model), np.zeros(model.nv)
    smap.read(scene.data.qpos, scene.data.qvel, q, v)

    M_mj = np.zeros((scene.model.nv, scene.model.nv))
    mujoco.mj_fullM(scene.model, scene.data, M_mj)
    T = smap.velocity_map(q, scene.model.nv)
    M = pin.crba(model, model.createData(), q)
    M = np.triu(M) + np.triu(M, 1).T
    mass_error = float(np.abs(T.T @ M_mj @ T - M).max())

    robot = tsid.RobotWrapper(model, tsid.FLOATING_BASE_SYSTEM, False)
    assert robot.na == 14, robot.na
    invdyn = tsid.InverseDynamicsFormulationAccForce("tsid", robot, False)
    invdyn.computeProblemData(0.0, q, v)

    # SE(3) task on the box's free-flyer frame
    box_task = tsid.TaskSE3Equality("box", robot, "box")
    box_task.setKp(KP_BOX * np.ones(6))
    box_task.setKd(KD_BOX * np.ones(6))
    invdyn.addMotionTask(box_task, W_BOX, 1, 0.0)
    R0, p0 = scene.box_pose()

    posture = tsid.TaskJointPosture("posture", robot)
    posture.setKp(KP_POSTURE * np.ones(robot.na))
    posture.setKd(KD_POSTURE * np.ones(robot.na))
    q_arm0 = q[smap.arm_q].copy()  # actuated joints = the tail of q, in this order
    s = tsid.TrajectorySample(robot.na)
    s.value(q_arm0)
    s.derivative(np.zeros(robot.na))
    s.second_derivative(np.zeros(robot.na))
    posture.setReference(s)
    invdyn.addMotionTask(posture, W_POSTURE, 1, 0.0)

    bounds = tsid.TaskActuationBounds("torque_limits", robot)
    bounds.setBounds(-scene.torque_limit, scene.torque_limit)
    invdyn.addActuationTask(bounds, 1.0, 0, 0.0)

    hx, hy = scene.pad_half
    pad_ref = []  # pad rotation and offset from the box (world), at the grasp
    for k in range(2):
        Rk, pk = scene.pad_pose(k)
        pad_ref.append((Rk, pk - p0))
    contacts = []
    keep = []
    if args.contact == "6d":
        corners = np.array([[hx, hx, -hx, -hx], [hy, -hy, hy, -hy], [0.0, 0.0, 0.0, 0.0]])
        normal = np.array([0.0, 0.0, -1.0])  # the box pushes the pad back along -z_pad
        for k, side in enumerate(_scene.PADS):
            c = tsid.Contact6d(
                f"{side}_contact",
                robot,
                f"{side}_pad_site",
                corners,
                normal,
                _scene.MU_INNER,
                F_MIN,
                F_MAX,
            )
            c.setKp(KP_CONTACT * np.ones(6))
            c.setKd(KD_CONTACT * np.ones(6))
            c.setReference(pin.SE3(pad_ref[k][0], p0 + pad_ref[k][1]))
            invdyn.addRigidContact(c, W_FORCE_REG, 1.0, 0)
            contacts.append(c)
    else:
        for side in _scene.PADS:
            c = tsid.ContactTwoFramePositions(
                f"{side}_contact", robot, f"box_{side}_contact", f"{side}_pad_site", -F_MAX, F_MAX
            )
            c.setKp(KP_CONTACT * np.ones(3))
            c.setKd(KD_CONTACT * np.ones(3))
            invdyn.addRigidContact(c, W_FORCE_REG, 1.0, 0)
            contacts.append(c)
            align = tsid.TaskTwoFramesEquality(
                f"{side}_align", robot, f"box_{side}_contact", f"{side}_pad_site"
            )
            align.setKp(KP_CONTACT * np.ones(6))
            align.setKd(KD_CONTACT * np.ones(6))
            align.setMask(np.array([0.0, 0.0, 0.0, 1.0, 1.0, 1.0]))
            invdyn.addMotionTask(align, W_ALIGN, 1, 0.0)
            keep.append(align)  # TSID holds references: the task must outlive the loop

    weight = 0.5 * scene.box_mass * _scene.GRAVITY

    def set_targets(t: float) -> None:
        p, dp, ddp = scene.reference(t)
        box_task.setReference(se3_sample(pin.SE3(R0, p), np.r_[dp, 0, 0, 0], np.r_[ddp, 0, 0, 0]))
        sq = scene.squeeze(t)
        for k, c in enumerate(contacts):
            Rk, dk = pad_ref[k]
            F = sq * Rk[:, 2] + np.array([0.0, 0.0, weight])  # pad k on the box, world
            if args.contact == "6d":
                c.setReference(pin.SE3(Rk, p + dk))
                # the world's wrench on the pad (what the box does to it), pad frame
                c.setForceReference(np.r_[-Rk.T @ F, 0.0, 0.0, 0.0])
            else:
                c.setForceReference(F)  # +f on the box's contact frame, -f on the pad

    solver = tsid.SolverHQuadProgFast("eiquadprog-fast")
    set_targets(0.0)
    hqp = invdyn.computeProblemData(0.0, q, v)
    solver.resize(invdyn.nVar, invdyn.nEq, invdyn.nIn)
    qp = {"n": int(invdyn.nVar), "n_eq": int(invdyn.nEq), "n_in": int(invdyn.nIn)}
    sol = solver.solve(hqp)
    if sol.status != 0:
        print(f"tsid: first solve status {sol.status}", file=sys.stderr)

    cat_us = _scene.time_compute_all_terms(pin, model, q, v)

    mjd = scene.data
    times = np.empty(cycles)
    reads = np.empty(cycles)
    models = np.empty(cycles)
    z0 = float(mjd.xpos[scene.box][2])
    dropped_at = None
    failures = 0
    first_failure = None
    tau = np.zeros(14)
    clock = time.perf_counter
    t = 0.0
    for i in range(cycles):
        t = i * scene.dt
        set_targets(t)  # the schedule (wbc: the scenario's on_tick, not in its cycle)
        t0 = clock()
        smap.read(mjd.qpos, mjd.qvel, q, v)
        t_read = clock()
        hqp = invdyn.computeProblemData(t, q, v)
        t_model = clock()
        sol = solver.solve(hqp)
        ok = sol.status == 0
        if ok:
            tau = invdyn.getActuatorForces(sol)
        times[i] = clock() - t0
        reads[i] = t_read - t0
        models[i] = t_model - t_read
        if not ok:
            failures += 1
            if first_failure is None:
                first_failure = t
        scene.step(np.clip(tau, -scene.torque_limit, scene.torque_limit))
        if dropped_at is None and i % 50 == 0 and max(scene.pad_slip()) > _scene.SLIP_LIMIT:
            dropped_at = t
    us = 1e6 * times
    target_dz = scene.reference(t)[0][2] - scene.box_p0[2]
    result = {
        "peer": "tsid",
        "version": getattr(tsid, "__version__", "1.10.0"),
        "pinocchio": pin.__version__,
        "mujoco": mujoco.__version__,
        "contact": args.contact,
        "cycles": cycles,
        "duration_s": cycles * scene.dt,
        "cycle_us": {**_scene.time_stats(us[1:]), "first": float(us[0])},
        "cycle_times_us": [round(float(x), 3) for x in us],
        "read_us": _scene.time_stats(1e6 * reads[1:]),
        "parts_us": {
            "read": _scene.time_stats(1e6 * reads[1:])["median"],
            "computeProblemData": _scene.time_stats(1e6 * models[1:])["median"],
            "solve": _scene.time_stats(1e6 * (times - reads - models)[1:])["median"],
        },
        "compute_all_terms_us": cat_us,
        "model": {"nq": model.nq, "nv": model.nv, "mass_matrix_error": mass_error},
        "qp": qp,
        "solve_failures": failures,
        "first_failure_s": first_failure,
        "physics": _scene.physics_summary(scene, z0, target_dz, dropped_at),
        "cycle_definition": "MuJoCo qpos/qvel -> Pinocchio q, v, computeProblemData, "
        "SolverHQuadProgFast.solve, getActuatorForces",
    }
    del keep
    _scene.finish(result, args.json)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
