"""PlaCo peer of wbc's dual-arm grasp: ``placo.DynamicsSolver``, closed loop in MuJoCo.

Run inside the placo venv (``benchmarks/peers/setup.sh``)::

    .venvs/placo/bin/python placo_grasp.py --json out.json --duration 2.5

The scene and schedule are wbc's ``lift`` (see ``_scene.py``): two arms hold
the 1 kg box between their pads, the squeeze ramps to 30 N over 0.5 s, then
the box is lifted (5 cm by default) over 1.5 s. Each 1 kHz cycle reads MuJoCo's
``qpos, qvel`` into PlaCo's order, updates PlaCo's kinematics, solves, and
sends the torques; the cycle is timed from the read to the torques.

**The model.** PlaCo's ``RobotWrapper`` loads one tree (here the MJCF with
``Flags.mjcf``, Pinocchio's MJCF parser) and always puts a floating base at its
root; it has no second free body. So the box cannot be a free-flyer as in
wbc: it is the end of a 6-joint chain under the (masked, i.e. fixed) base,
three slides (x, y, z) and three hinges (x, y, z) with massless links, the
box's mass and inertia (read from MuJoCo) on the last link, and a hard
zero-torque task on those six joints, so they are passive. This chain has the
same dynamics as a free body, in other coordinates (Euler angles instead of a
quaternion; singular only at ±90° pitch); the script checks its mass matrix
against MuJoCo's at the start (``mass_matrix_error`` in the JSON). The
conversion MuJoCo → chain coordinates is in the timed cycle.

**Contacts** (``--contact``):

* ``planar`` (default, what PlaCo offers for a pad): ``add_planar_contact`` on
  each pad, a unilateral rectangular contact of the pads' size
  (0.1 x 0.1 m) with CoP limits and a friction pyramid of wbc's inner
  coefficient μ̃ = 0.8 cos(π/4) 0.9. A PlaCo planar contact is between a frame
  and the **world**: its Jacobian is the pad's alone, so in this QP the box is
  not coupled to the hands (its six rows only say that it falls) and the box
  frame task cannot act. The pads follow frame tasks (hard) whose targets are
  the box reference carried to each pad; the squeeze and each pad's share of
  the weight enter as a known wrench of the box on each pad
  (``add_external_wrench_contact``). What holds the box in MuJoCo is that
  feed-forward and the pad tracking: a decentralised law, not wbc's coupled
  one.
* ``relative``: the grasp as wbc writes it, ``J_c = J_box,C − J_pad,C``: a
  hard relative frame task between each pad and its contact frame on the box
  (the no-slip equality, with Baumgarte gains), and ``add_task_contact`` on its
  position and orientation parts (a 6-D wrench between pad and box). PlaCo
  puts no friction cone or CoP limit on a task contact, and its force
  regularisation pulls the wrench to zero, so the squeeze is imposed as a
  known internal wrench (an external wrench pair, +F on the box's contact
  frame and −F on the pad), around which the QP's own wrench stays small. The
  box frame task acts on the box through the hands, as in wbc.

Tasks and limits in both: a frame task on the box (position, velocity and
acceleration of the lift, initial orientation), a joints task (posture, the
grasp configuration), torque limits (87 / 12 N·m), PlaCo's own torque
regularisation. What differs from wbc's QP: no contact wrench cone (planar:
PlaCo's separate friction and CoP rows instead of the coupled 16-row cone;
relative: none), no energy tank, no null-space posture (weights instead),
acceleration-level PD gains instead of wbc's passive object impedance.
"""

from __future__ import annotations

import math
import sys
import tempfile
import time
import xml.etree.ElementTree as ET
from pathlib import Path

import mujoco
import numpy as np
import pinocchio as pin
import placo

sys.path.insert(0, str(Path(__file__).resolve().parent))
import _scene  # noqa: E402

BOX_JOINTS = ("box_x", "box_y", "box_z", "box_rx", "box_ry", "box_rz")
KP_BOX, KD_BOX = 400.0, 40.0  # box frame task [1/s²], [1/s]
KP_POSTURE, KD_POSTURE = 25.0, 10.0  # wbc posture_stiffness 25, critical damping
KP_CONTACT, KD_CONTACT = 400.0, 40.0  # pad frame / relative tasks (Baumgarte)
#: task weights; PlaCo's torque regularisation is 1e-3 (its default)
W_BOX, W_POSTURE = 100.0, 1.0
#: planar contacts: the world's wrench on a pad is fictitious (the box's push is
#: the external wrench), so it is made expensive; relative: the wrench around
#: the imposed squeeze is cheap (the dynamics decide it)
W_PLANAR, W_RELATIVE = 1.0, 1.0


def _fmt(v) -> str:
    return " ".join(f"{float(x):.17g}" for x in np.ravel(v))


def _quat_of(R: np.ndarray) -> np.ndarray:
    q = np.zeros(4)
    mujoco.mju_mat2Quat(q, np.ascontiguousarray(R).ravel())
    return q


def write_mjcf(scene: _scene.Scene, path: Path) -> None:
    """dual_panda.xml with the box as a 6-joint chain inside the robot tree."""
    tree = ET.parse(_scene.ASSET)
    root = tree.getroot()
    robot = root.find("./worldbody/body[@name='robot']")
    m = scene.model
    b = scene.box
    parent = robot
    axes = ("1 0 0", "0 1 0", "0 0 1")
    for k, name in enumerate(BOX_JOINTS):
        body = ET.SubElement(parent, "body", name=f"{name}_link" if k < 5 else "box_body")
        kind = "slide" if k < 3 else "hinge"
        ET.SubElement(
            body, "joint", name=name, type=kind, axis=axes[k % 3], armature="0", damping="0"
        )
        parent = body
    ET.SubElement(
        parent,
        "inertial",
        pos=_fmt(m.body_ipos[b]),
        quat=_fmt(m.body_iquat[b]),
        mass=_fmt(m.body_mass[b]),
        diaginertia=_fmt(m.body_inertia[b]),
    )
    # contact frames on the box: the pad sites at the grasp, in the box frame
    for k, side in enumerate(_scene.PADS):
        R, p = scene.T_box_pad0[k]
        ET.SubElement(
            parent, "site", name=f"box_{side}_contact", pos=_fmt(p), quat=_fmt(_quat_of(R))
        )
    # pad frames with z into the hand (a planar contact is unilateral along +z)
    for side in _scene.PADS:
        hand = root.find(f".//body[@name='{side}_hand']")
        site = hand.find(f"./site[@name='{side}_pad_site']")
        ET.SubElement(hand, "site", name=f"{side}_pad_contact", pos=site.get("pos"), quat="0 1 0 0")
    tree.write(path)


class Chain:
    """MuJoCo free joint <-> PlaCo chain coordinates (slides, then hinges x, y, z)."""

    def __init__(self, model: pin.Model, scene: _scene.Scene) -> None:
        ids = [model.getJointId(n) for n in BOX_JOINTS]
        self.q = np.array([model.joints[i].idx_q for i in ids])
        self.v = np.array([model.joints[i].idx_v for i in ids])
        as_slice = _scene.as_slice
        self.q_lin, self.q_ang = as_slice(self.q[:3]), as_slice(self.q[3:])
        self.v_lin, self.v_ang = as_slice(self.v[:3]), as_slice(self.v[3:])
        arm = [model.getJointId(f"{s}_joint{i}") for s in _scene.PADS for i in range(1, 8)]
        self.arm_q = as_slice([model.joints[i].idx_q for i in arm])
        self.arm_v = as_slice([model.joints[i].idx_v for i in arm])
        self.qa, self.va = scene.box_qpos, scene.box_dof
        self.mj_arm_q, self.mj_arm_v = as_slice(scene.arm_qpos), as_slice(scene.arm_dof)
        self._R = np.empty(9)

    def angles(self, R: np.ndarray) -> tuple[float, float, float]:
        # R = Rx(a) Ry(b) Rz(c)
        b = math.asin(max(-1.0, min(1.0, R[0, 2])))
        a = math.atan2(-R[1, 2], R[2, 2])
        c = math.atan2(-R[0, 1], R[0, 0])
        return a, b, c

    def rate_map(self, a: float, b: float) -> np.ndarray:
        """E with ω_world = E (ȧ, ḃ, ċ)."""
        ca, sa, cb, sb = math.cos(a), math.sin(a), math.cos(b), math.sin(b)
        return np.array([[1.0, 0.0, sb], [0.0, ca, -sa * cb], [0.0, sa, ca * cb]])

    def read(self, qpos: np.ndarray, qvel: np.ndarray, q: np.ndarray, v: np.ndarray) -> None:
        """Write MuJoCo's state into PlaCo's ``q``, ``v`` (base untouched)."""
        q[self.arm_q] = qpos[self.mj_arm_q]
        v[self.arm_v] = qvel[self.mj_arm_v]
        a0, v0 = self.qa, self.va
        mujoco.mju_quat2Mat(self._R, qpos[a0 + 3 : a0 + 7])
        R = self._R.reshape(3, 3)
        a, b, c = self.angles(R)
        q[self.q_lin] = qpos[a0 : a0 + 3]
        q[self.q_ang] = (a, b, c)
        v[self.v_lin] = qvel[v0 : v0 + 3]  # MuJoCo: world linear velocity
        wx, wy, wz = R @ qvel[v0 + 3 : v0 + 6]  # MuJoCo: body angular velocity
        # (ȧ, ḃ, ċ) = E⁻¹ ω_world, E of rate_map (det E = cos b)
        ca, sa, cb, sb = math.cos(a), math.sin(a), math.cos(b), math.sin(b)
        dc = (-sa * wy + ca * wz) / cb
        v[self.v_ang] = (wx - sb * dc, ca * wy + sa * wz, dc)

    def velocity_map(self, q: np.ndarray, nv_mj: int, scene: _scene.Scene) -> np.ndarray:
        """T with v_mj = T v_placo (PlaCo's base columns dropped)."""
        a, b, _ = q[self.q[3]], q[self.q[4]], q[self.q[5]]
        R = np.empty(9)
        mujoco.mju_quat2Mat(R, scene.data.qpos[self.qa + 3 : self.qa + 7])
        T = np.zeros((nv_mj, len(q) - 1))
        T[_scene.indices(self.mj_arm_v), _scene.indices(self.arm_v)] = 1.0
        T[self.va : self.va + 3, self.v[:3]] = np.eye(3)
        T[self.va + 3 : self.va + 6, self.v[3:]] = R.reshape(3, 3).T @ self.rate_map(a, b)
        return T[:, 6:]


def main(argv: list[str] | None = None) -> int:
    args = _scene.parser(__doc__.splitlines()[0], ("planar", "relative")).parse_args(argv)
    cycles = _scene.cycles_of(args)
    scene = _scene.Scene(args.lift_height, args.lift_time)
    tmp = tempfile.TemporaryDirectory(prefix="placo-grasp-")
    mjcf = Path(tmp.name) / "dual_panda_chain.xml"
    write_mjcf(scene, mjcf)
    robot = placo.RobotWrapper(str(mjcf), placo.Flags.mjcf | placo.Flags.ignore_collisions)
    model = robot.model
    chain = Chain(model, scene)
    nq, nv = model.nq, model.nv

    # state at the grasp; the floating base stays at the identity (masked)
    q = robot.state.q.copy()
    q[:7] = (0, 0, 0, 0, 0, 0, 1)
    v = np.zeros(nv)
    chain.read(scene.data.qpos, scene.data.qvel, q, v)
    robot.state.q, robot.state.qd = q, v
    robot.update_kinematics()

    # mass matrix agreement with MuJoCo (arms + box, base excluded)
    M_mj = np.zeros((scene.model.nv, scene.model.nv))
    mujoco.mj_fullM(scene.model, scene.data, M_mj)
    T = chain.velocity_map(q, scene.model.nv, scene)
    M = robot.mass_matrix()[6:, 6:]
    mass_error = float(np.abs(T.T @ M_mj @ T - M).max())

    solver = placo.DynamicsSolver(robot)
    solver.dt = scene.dt
    solver.mask_fbase(True)
    solver.enable_torque_limits(True)
    for name, limit in zip(
        [f"{s}_joint{i}" for s in _scene.PADS for i in range(1, 8)], scene.torque_limit, strict=True
    ):
        solver.set_torque_limit(name, float(limit))
    for name in BOX_JOINTS:
        solver.set_torque_limit(name, 1e6)  # passive: the torque task below holds them at 0
    passive = solver.add_torque_task()
    for name in BOX_JOINTS:
        passive.set_torque(name, 0.0)
    passive.configure("passive_box", "hard", 1.0)

    # box frame task
    R0, p0 = scene.box_pose()
    T_box = np.eye(4)
    T_box[:3, :3], T_box[:3, 3] = R0, p0
    box_task = solver.add_frame_task("box_body", T_box)
    box_task.configure("box", "soft", W_BOX, W_BOX)
    box_pos, box_ori = box_task.position(), box_task.orientation()
    for t_ in (box_pos, box_ori):
        t_.kp, t_.kd = KP_BOX, KD_BOX

    posture = solver.add_joints_task()
    arm_names = [f"{s}_joint{i}" for s in _scene.PADS for i in range(1, 8)]
    q_arm0 = q[chain.arm_q]
    posture.set_joints({n: float(q_arm0[k]) for k, n in enumerate(arm_names)})
    posture.configure("posture", "soft", W_POSTURE)
    posture.kp, posture.kd = KP_POSTURE, KD_POSTURE

    half_x, half_y = scene.pad_half
    # pads' offsets from the box (world) and their orientations, at the grasp
    pad_ref = []
    for k in range(2):
        Rk, pk = scene.pad_pose(k)
        pad_ref.append((Rk, pk - p0))
    ext = []
    if args.contact == "planar":
        pad_tasks = []
        for k, side in enumerate(_scene.PADS):
            Rk, dk = pad_ref[k]
            Tk = np.eye(4)
            Rc = Rk @ np.diag([1.0, -1.0, -1.0])  # the _pad_contact frame, z into the hand
            Tk[:3, :3], Tk[:3, 3] = Rc, p0 + dk
            ft = solver.add_frame_task(f"{side}_pad_contact", Tk)
            ft.configure(f"{side}_pad", "hard", 1.0, 1.0)
            for t_ in (ft.position(), ft.orientation()):
                t_.kp, t_.kd = KP_CONTACT, KD_CONTACT
            c = solver.add_planar_contact(ft)
            c.length, c.width = 2 * half_x, 2 * half_y
            c.mu = _scene.MU_INNER
            c.weight_forces = c.weight_moments = W_PLANAR
            pad_tasks.append(ft)
            e = solver.add_external_wrench_contact(f"{side}_pad_site", "world")
            ext.append((e, None))
    else:
        for side in _scene.PADS:
            rel = solver.add_relative_frame_task(
                f"{side}_pad_site", f"box_{side}_contact", np.eye(4)
            )
            rel.configure(f"{side}_grasp", "hard", 1.0, 1.0)
            for t_ in (rel.position(), rel.orientation()):
                t_.kp, t_.kd = KP_CONTACT, KD_CONTACT
                c = solver.add_task_contact(t_)
                c.weight_forces = W_RELATIVE
            e_pad = solver.add_external_wrench_contact(f"{side}_pad_site", "world")
            e_box = solver.add_external_wrench_contact(f"box_{side}_contact", "world")
            ext.append((e_pad, e_box))

    def set_wrenches(t: float) -> None:
        s = scene.squeeze(t)
        for k in range(2):
            Rk, _ = pad_ref[k]
            # force of pad k on the box (world): squeeze along the pad's z, half the weight up
            F = s * Rk[:, 2] + np.array([0.0, 0.0, 0.5 * scene.box_mass * _scene.GRAVITY])
            e_pad, e_box = ext[k]
            e_pad.w_ext = np.concatenate([-F, np.zeros(3)])  # the box pushes back on the pad
            if e_box is not None:
                e_box.w_ext = np.concatenate([F, np.zeros(3)])

    def set_targets(t: float) -> None:
        p, dp, ddp = scene.reference(t)
        box_pos.target_world, box_pos.dtarget_world, box_pos.ddtarget_world = p, dp, ddp
        if args.contact == "planar":
            for k, ft in enumerate(pad_tasks):
                pt = ft.position()
                pt.target_world = p + pad_ref[k][1]
                pt.dtarget_world, pt.ddtarget_world = dp, ddp
        set_wrenches(t)

    # one solve for the sizes
    set_targets(0.0)
    first = solver.solve(False)
    if not first.success:
        print("placo: first solve failed", file=sys.stderr)
    prob = solver.problem
    # PlaCo eliminates its hard equalities before calling eiquadprog
    # (rewrite_equalities) and reports the problem after that; the rows it
    # eliminated: the masked base (6), the passive box joints (6), the hard
    # pad / relative frame tasks (2 x 6) and the external wrenches (6 each)
    n_eq = 6 + 6 + 12 + 6 * sum(1 for pair in ext for e in pair if e is not None)
    qp = {
        "n": int(prob.n_variables),
        "n_eq": n_eq,
        "n_in": int(prob.n_inequalities),
        "solved": {
            "n": int(prob.free_variables),
            "n_eq": int(prob.n_equalities),
            "n_in": int(prob.n_inequalities),
        },
        "note": "n: qdd (26: base 6, arms 14, box chain 6) and the contact wrenches; "
        "solved: the QP eiquadprog gets once the hard equalities are eliminated",
    }

    cat_us = _scene.time_compute_all_terms(pin, model, q, v)

    data = scene.data
    times = np.empty(cycles)
    reads = np.empty(cycles)
    models = np.empty(cycles)
    z0 = float(data.xpos[scene.box][2])
    dropped_at = None
    failures = 0
    first_failure = None
    tau_last = np.zeros(14)
    clock = time.perf_counter
    q_buf, v_buf = q.copy(), v.copy()
    t = 0.0
    for i in range(cycles):
        t = i * scene.dt
        set_targets(t)  # the schedule (wbc: the scenario's on_tick, not in its cycle)
        t0 = clock()
        chain.read(data.qpos, data.qvel, q_buf, v_buf)
        t_read = clock()
        robot.state.q = q_buf
        robot.state.qd = v_buf
        robot.update_kinematics()
        t_model = clock()
        res = solver.solve(False)
        ok = res.success
        tau = res.tau[chain.arm_v] if ok else tau_last
        times[i] = clock() - t0
        reads[i] = t_read - t0
        models[i] = t_model - t_read
        if not ok:
            failures += 1
            if first_failure is None:
                first_failure = t
        tau_last = tau
        scene.step(np.clip(tau, -scene.torque_limit, scene.torque_limit))
        if dropped_at is None and i % 50 == 0 and max(scene.pad_slip()) > _scene.SLIP_LIMIT:
            dropped_at = t
    us = 1e6 * times
    warm = us[1:]
    target_dz = scene.reference(t)[0][2] - scene.box_p0[2]
    result = {
        "peer": "placo",
        "version": getattr(placo, "__version__", "0.10.2"),
        "pinocchio": pin.__version__,
        "mujoco": mujoco.__version__,
        "contact": args.contact,
        "cycles": cycles,
        "duration_s": cycles * scene.dt,
        "cycle_us": {**_scene.time_stats(warm), "first": float(us[0])},
        "cycle_times_us": [round(float(x), 3) for x in us],
        "read_us": _scene.time_stats(1e6 * reads[1:]),
        "parts_us": {
            "read": _scene.time_stats(1e6 * reads[1:])["median"],
            "update_kinematics": _scene.time_stats(1e6 * models[1:])["median"],
            "solve": _scene.time_stats(1e6 * (times - reads - models)[1:])["median"],
        },
        "compute_all_terms_us": cat_us,
        "model": {"nq": nq, "nv": nv, "mass_matrix_error": mass_error},
        "qp": qp,
        "solve_failures": failures,
        "first_failure_s": first_failure,
        "physics": _scene.physics_summary(scene, z0, target_dz, dropped_at),
        "cycle_definition": "MuJoCo qpos/qvel -> PlaCo q, qd (chain coordinates), "
        "update_kinematics, DynamicsSolver.solve, tau of the arms",
    }
    _scene.finish(result, args.json)
    tmp.cleanup()
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
