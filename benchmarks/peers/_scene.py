"""What the peer scripts share: wbc's ``lift`` scene, schedule, timing and JSON.

Runs inside a peer's virtual environment: it needs only numpy and mujoco (and
Pinocchio for :func:`time_compute_all_terms`), never ``wbc``.

The scene is wbc's ``lift`` scenario with its default parameters
(``scenarios/lift.py``, ``scenarios/_grasp.py``): the MJCF
``scenarios/assets/dual_panda.xml`` (two 7-DoF arms with 0.05 x 0.05 m pads,
a 1 kg box of half-sizes 0.075 x 0.1 x 0.075 m on a table, pad/box friction
0.8), started from its ``keyframe_grasp`` (the pads 0.05 mm inside the box's
±y faces, the solution of wbc's grasp IK for the default box), simulated at
1 kHz with one control cycle per MuJoCo step. The schedule is lift's: the
squeeze ramps to 30 N over 0.5 s (minimum jerk) while the box is held where
it is, then the box is lifted by ``--lift-height`` (default 5 cm; ``lift``
itself lifts 15 cm) over ``--lift-time`` (1.5 s) and held.
"""

from __future__ import annotations

import argparse
import math
import os
import platform
import sys
import time
from pathlib import Path

import mujoco
import numpy as np
from run import output_path, write_json  # the launcher beside this file: standard library only

REPO = Path(__file__).resolve().parents[2]
ASSET = REPO / "scenarios" / "assets" / "dual_panda.xml"

#: wbc lift defaults (scenarios/_grasp.py COMMON_PARAMETERS, scenarios/lift.py)
OBJECT_FRICTION = 0.8
FRICTION_SAFETY = 0.9
#: wbc's facet coefficient of the square pyramid inside the circular cone
#: (wbc.wrench_cone.inner_friction_coefficient: μ cos(π/4) · safety)
MU_INNER = OBJECT_FRICTION * math.cos(math.pi / 4) * FRICTION_SAFETY
SQUEEZE = 30.0  # N, mean pad normal force
SQUEEZE_TIME = 0.5  # s, ramp of the squeeze (= start of the lift)
GRAVITY = 9.81
PADS = ("left", "right")
#: below this pad-box distance a pad counts as touching the box [m]
TOUCH_DISTANCE = 2e-3
#: a pad slid more than this on the box since the grasp: the box left the hands [m]
SLIP_LIMIT = 5e-3
DEFAULT_DURATION = 2.5  # s, as `wbc bench`
CAT_CALLS = 2000


def min_jerk(s: float) -> tuple[float, float, float]:
    """Minimum-jerk profile on ``s ∈ [0, 1]``: value, first and second derivative."""
    s = min(max(s, 0.0), 1.0)
    return (
        10 * s**3 - 15 * s**4 + 6 * s**5,
        30 * s**2 - 60 * s**3 + 30 * s**4,
        60 * s - 180 * s**2 + 120 * s**3,
    )


def parser(description: str, contacts: tuple[str, ...]) -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(description=description)
    p.add_argument("--json", metavar="PATH", type=output_path, help="write the result as JSON here")
    g = p.add_mutually_exclusive_group()
    g.add_argument("--cycles", type=int, help="number of control cycles (1 kHz)")
    g.add_argument(
        "--duration", type=float, help=f"simulated time [s] (default {DEFAULT_DURATION})"
    )
    p.add_argument("--lift-height", type=float, default=0.05, help="lift [m] (default 0.05)")
    p.add_argument("--lift-time", type=float, default=1.5, help="lift duration [s] (default 1.5)")
    p.add_argument(
        "--contact",
        choices=contacts,
        default=contacts[0],
        help=f"contact model (default {contacts[0]}; see the module docstring)",
    )
    return p


def cycles_of(args: argparse.Namespace) -> int:
    if args.cycles is not None:
        return max(1, int(args.cycles))
    duration = DEFAULT_DURATION if args.duration is None else float(args.duration)
    return max(1, round(duration * 1000.0))


class Scene:
    """The MuJoCo side of the benchmark: model, data at the grasp, schedule, checks."""

    def __init__(self, lift_height: float, lift_time: float) -> None:
        self.model = mujoco.MjModel.from_xml_path(str(ASSET))
        self.data = mujoco.MjData(self.model)
        m = self.model
        nid = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_NUMERIC, "keyframe_grasp")
        mujoco.mj_resetData(m, self.data)
        self.data.qpos[:] = np.asarray(m.numeric(nid).data, dtype=float)
        mujoco.mj_forward(m, self.data)
        self.dt = float(m.opt.timestep)
        self.lift_height = float(lift_height)
        self.lift_time = float(lift_time)
        self.box = m.body("box").id
        self.box_geom = m.geom("box").id
        self.box_mass = float(m.body_mass[self.box])
        self.box_jnt = m.body_jntadr[self.box]
        self.box_qpos = int(m.jnt_qposadr[self.box_jnt])
        self.box_dof = int(m.jnt_dofadr[self.box_jnt])
        # robot joints in MJCF order (= Pinocchio's depth-first order here)
        self.arm_joints = [m.joint(f"{s}_joint{i}").id for s in PADS for i in range(1, 8)]
        self.arm_qpos = np.array([m.jnt_qposadr[j] for j in self.arm_joints])
        self.arm_dof = np.array([m.jnt_dofadr[j] for j in self.arm_joints])
        self.actuators = np.array(
            [m.actuator(f"{s}_joint{i}").id for s in PADS for i in range(1, 8)]
        )
        self.torque_limit = m.actuator_ctrlrange[self.actuators, 1].copy()
        self.pad_geoms = [m.geom(f"{s}_pad").id for s in PADS]
        self.pad_sites = [m.site(f"{s}_pad_site").id for s in PADS]
        half = m.geom_size[self.pad_geoms[0]]
        self.pad_half = (float(half[0]), float(half[1]))
        self.box_half = m.geom_size[self.box_geom].copy()
        self.box_p0 = self.data.xpos[self.box].copy()
        self.box_R0 = self.data.xmat[self.box].reshape(3, 3).copy()
        # each pad's pose in the box frame at the grasp (the contact frames)
        self.T_box_pad0 = [self._box_local(s) for s in self.pad_sites]

    # ------------------------------------------------------------ state

    def _box_local(self, site: int) -> tuple[np.ndarray, np.ndarray]:
        R_b, p_b = self.data.xmat[self.box].reshape(3, 3), self.data.xpos[self.box]
        R_s, p_s = self.data.site_xmat[site].reshape(3, 3), self.data.site_xpos[site]
        return R_b.T @ R_s, R_b.T @ (p_s - p_b)

    def pad_pose(self, k: int) -> tuple[np.ndarray, np.ndarray]:
        s = self.pad_sites[k]
        return self.data.site_xmat[s].reshape(3, 3).copy(), self.data.site_xpos[s].copy()

    def box_pose(self) -> tuple[np.ndarray, np.ndarray]:
        return self.data.xmat[self.box].reshape(3, 3).copy(), self.data.xpos[self.box].copy()

    # ------------------------------------------------------------ schedule

    def squeeze(self, t: float) -> float:
        """Squeeze setpoint [N] at ``t``: ramps to 30 N over 0.5 s, as in lift."""
        return SQUEEZE * min_jerk(t / SQUEEZE_TIME)[0]

    def reference(self, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Box position, linear velocity and acceleration targets (world) at ``t``."""
        s, ds, dds = min_jerk((t - SQUEEZE_TIME) / self.lift_time)
        h, T = self.lift_height, self.lift_time
        p = self.box_p0 + np.array([0.0, 0.0, h * s])
        return p, np.array([0.0, 0.0, h * ds / T]), np.array([0.0, 0.0, h * dds / T**2])

    # ------------------------------------------------------------ stepping

    def step(self, tau: np.ndarray) -> None:
        self.data.ctrl[self.actuators] = tau
        mujoco.mj_step(self.model, self.data)

    # ------------------------------------------------------------ checks

    def pad_slip(self) -> list[float]:
        """Tangential displacement [m] of each pad on the box since the grasp."""
        out = []
        for k, s in enumerate(self.pad_sites):
            R0, p0 = self.T_box_pad0[k]
            R, p = self._box_local(s)
            d = R0.T @ (p - p0)  # in the pad frame at grasp: x, y tangential
            out.append(float(math.hypot(d[0], d[1])))
        return out

    def pads_touching(self) -> list[bool]:
        """Whether each pad is within TOUCH_DISTANCE of the box (MuJoCo geometry)."""
        out = []
        fromto = np.zeros(6)
        for g in self.pad_geoms:
            dist = mujoco.mj_geomDistance(self.model, self.data, g, self.box_geom, 0.05, fromto)
            out.append(bool(dist < TOUCH_DISTANCE))
        return out


def as_slice(index) -> slice | np.ndarray:
    """A slice where the indices run in order (cheaper to index with), else the array."""
    index = np.asarray(index, dtype=int)
    if index.size and np.array_equal(index, np.arange(index[0], index[0] + index.size)):
        return slice(int(index[0]), int(index[0]) + index.size)
    return index


def indices(index: slice | np.ndarray) -> np.ndarray:
    """The indices of a slice made by :func:`as_slice` (or the array itself)."""
    if isinstance(index, slice):
        return np.arange(index.start, index.stop)
    return np.asarray(index)


def time_stats(us: np.ndarray) -> dict[str, float]:
    us = np.asarray(us, dtype=float)
    if us.size == 0:
        return {k: float("nan") for k in ("median", "p90", "p99", "max", "mean")}
    p50, p90, p99 = np.percentile(us, [50, 90, 99])
    return {
        "median": float(p50),
        "p90": float(p90),
        "p99": float(p99),
        "max": float(us.max()),
        "mean": float(us.mean()),
    }


def time_compute_all_terms(pin, model, q: np.ndarray, v: np.ndarray, calls: int = CAT_CALLS):
    """Median wall time [µs] of ``pinocchio.computeAllTerms`` on ``model`` (as wbc bench)."""
    data = model.createData()
    for _ in range(100):
        pin.computeAllTerms(model, data, q, v)
    times = np.empty(calls)
    clock = time.perf_counter
    for i in range(calls):
        t0 = clock()
        pin.computeAllTerms(model, data, q, v)
        times[i] = clock() - t0
    return float(1e6 * np.median(times))


def physics_summary(scene: Scene, z0: float, target_dz: float, dropped_at: float | None) -> dict:
    z = float(scene.data.xpos[scene.box][2])
    slip = scene.pad_slip()
    touching = scene.pads_touching()
    dz = z - z0
    in_hands = bool(all(touching) and max(slip) < SLIP_LIMIT and dropped_at is None)
    return {
        "box_height_change_m": dz,
        "box_height_target_m": target_dz,
        "box_height_error_m": dz - target_dz,
        "pad_slip_m": slip,
        "pads_touching": touching,
        "in_hands": in_hands,
        "left_hands_at_s": dropped_at,
    }


def finish(result: dict, path: str | None) -> None:
    """Print a summary line and write the JSON result."""
    result.setdefault("machine", {})
    result["machine"].update(
        python=platform.python_version(),
        platform=platform.platform(),
        cpu_count=os.cpu_count(),
    )
    t = result["cycle_us"]
    ph = result["physics"]
    print(
        f"{result['peer']} ({result['contact']}): cycle median {t['median']:.1f} µs, "
        f"p99 {t['p99']:.1f} µs over {result['cycles']} cycles; computeAllTerms "
        f"{result['compute_all_terms_us']:.1f} µs; QP n={result['qp']['n']} "
        f"n_eq={result['qp']['n_eq']} n_in={result['qp']['n_in']}; box dz "
        f"{1e3 * ph['box_height_change_m']:.1f} mm (target "
        f"{1e3 * ph['box_height_target_m']:.1f}), in hands: {ph['in_hands']}",
        file=sys.stderr,
    )
    if path:
        write_json(path, result)
