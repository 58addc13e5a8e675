r"""Pick and place: approach, guarded contact, squeeze, lift, carry, place, release, retreat.

The box (issue 20) turns by ``carry_yaw`` = −90° about the vertical and tilts
by up to ``carry_tilt`` = 20° while it is carried 0.2 m (``place_offset``).
A Panda wrist cannot turn a side grasp that far from its natural pose: the
grasp IK, followed from the scene's box (yaw 0, ``y = 0``), reaches yaws of
about ±42° on the table and ±40° lifted before a fifth joint
(``left_joint5`` for positive yaws, ``right_joint5`` for negative ones) meets
its ±2.90 rad limit; turning the pads about their normals changes only the
seventh joint, which is far from its limits. So the box starts on the table
already turned by ``start_yaw`` = +45° and ``start_offset_y`` = 0.1 m toward
the left arm (its pose set in the simulation before the box is perceived;
the pads go on its turned ±y faces) and is placed turned by −45°, 0.2 m away
toward the right arm: each wrist turns only through ±45° from its natural
grasp, where each arm has the most room (measured: on the table, +50° at
``y = 0.1`` and −50° at ``y = −0.1``, about ±48° lifted). The elbows help:
the arms' postures along the plan come from the IK with a null-space push
off the joint limits (:func:`wbc.ik.solve_pad_poses`, ``limit_gain``); the
approach brings the elbows to the plan's grasp posture and the posture task
follows the plan while the box is held (measured: with the posture held as
before, the tank empties, 5 cycles fall back and the place misses by 111 mm
and 48°; with the approach alone, slip 0.90 mm; with both 0.78 mm, every
joint 0.18 rad or more inside its limits). The
pre-run reach check solves that IK along the plan (once: the postures are
its solutions) and refuses what it cannot reach (−95° from +45°; −90° from
the natural grasp, ``start_yaw = 0``). The carry takes 8 s: in 4 s the arms' kinetic energy
reaches 0.88 J at the middle of the turn and empties the 1 J tank to its
floor, and the pads creep on the box with the square of the speed
(:mod:`wbc.sim_contacts`; measured slip 0.35 mm in 4 s, 0.25 mm in 6 s,
0.19 mm in 8 s; before the sticking pad pairs 1.43, 1.01 and 0.78 mm, the
slips the comparisons above were measured with).

The arms start with their pads ``approach_distance`` from the box's faces
(7 cm: from the turned box the right pad cannot back off 8 cm along its
normal).

1. **approach**: each pad follows a minimum-jerk path in free space to
   ``guard_distance`` outside its face (:class:`~wbc.tasks.PadPose` tasks; the
   box is no part of the controlled dynamics: no contact, the QP's box rests
   on its support, ``Formulation.support = 1``);
2. **guarded contact**: each pad moves on along its normal at
   ``guard_speed`` until its F/T sensor, the pad's weight taken out
   (:mod:`wbc.contact_sensing`), reads ``contact_threshold`` for a few
   cycles; that pad then stops where it is (and the touch settles for
   0.1 s);
3. **squeeze**: with both pads touching, the grasp is made
   (:meth:`~wbc.state.State.set_grasp`: the QP grows two wrench blocks) and
   the box's weight is handed from the table to the pads while the squeeze
   ramps to its setpoint (``σ: 1 → 0``) from what the pads measure (at
   least ``contact_squeeze``, 1 N), so the new wrenches start from about
   what the pads already push, with no weight on them;
4. **lift** by ``lift_height``; **carry** to the placement position
   ``place_offset`` away while the box turns by ``carry_yaw`` about the
   vertical and tilts by up to ``carry_tilt`` about the world ``x`` axis and
   back; the object impedance tracks the reference (seed 000);
5. **place**: the box goes down to ``guard_distance`` above its resting
   height, then on at ``guard_speed`` (at most ``press_depth`` below it);
   touch-down is detected from the pads' F/T (the vertical load they carry
   drops below half the box's weight);
6. **release**: the weight goes back to the table and the squeeze down to
   ``contact_squeeze`` (``σ: 0 → 1``), then the contacts are removed (the QP
   shrinks back): the wrench the removal drops is that small squeeze, with
   no weight (at exactly zero every cone row is active at its apex, where
   OSQP ran out of time);
7. **retreat**: each pad backs off ``retreat_distance`` along its normal.

Every phase switch is an ``info`` event of the monitor, time first.

Metrics, from MuJoCo: final box pose against the placement target, slip and
rotation slip of the pads on the box while it is held, the peak pad force
while contact is made and the peak table force at touch-down, the torque
change at each contact switch against the ramp beside it, the released box
and the pads' distance to it at the end, plus the box scenarios' own.

Run: ``python scenarios/pick_place.py`` or ``wbc run pick_place``.

Why one file of ~880 lines: it is one schedule of eight phases whose
switches hand state to each other (touch poses, grasp offsets, the weight
handover); kept together it reads top to bottom as the manipulation does.
"""

from __future__ import annotations

import contextlib
import dataclasses
import math
from functools import cached_property

import mujoco
import numpy as np
import pinocchio as pin

from _grasp import GraspScenario
from _requests import Plan, follow_plan
from wbc.constraints import NormalForceLimits
from wbc.contact_sensing import ContactDetector
from wbc.controller import Controller
from wbc.exceptions import ConfigurationError
from wbc.ik import solve_pad_poses
from wbc.log import Log
from wbc.metrics import Metric, at_least, at_most, masked_max, windowed
from wbc.model import RobotModel
from wbc.monitor import GraspMonitor
from wbc.scenario import Parameter
from wbc.solvers import Solver
from wbc.state import State
from wbc.tasks import PadPose, Posture
from wbc.trajectory import min_jerk
from wbc.world import MujocoWorld

#: The schedule's phases, in order (logged as their index).
PHASES = ("approach", "guarded", "squeeze", "lift", "carry", "place", "release", "retreat")


def _with_default(parameters: tuple[Parameter, ...], **defaults: object) -> tuple[Parameter, ...]:
    """``parameters`` with the defaults of some replaced."""
    return tuple(
        dataclasses.replace(p, default=defaults[p.name]) if p.name in defaults else p
        for p in parameters
    )


class PickPlace(GraspScenario):
    name = "pick_place"
    description = (
        "approach, guarded contact from F/T, squeeze, lift, carry with yaw and tilt, "
        "place 0.2 m away, release, retreat"
    )
    parameters = _with_default(GraspScenario.parameters, object_half_width=0.075) + (
        Parameter(
            "approach_distance",
            0.07,
            "m",
            "distance of each pad from its face at the start",
            minimum=0.03,
            maximum=0.3,
        ),
        Parameter("approach_time", 1.5, "s", "free-space approach", minimum=0.3, maximum=10.0),
        Parameter(
            "guard_distance", 0.01, "m", "where the guarded motion starts, outside each face",
            minimum=0.002, maximum=0.05,
        ),
        Parameter(
            "guard_speed", 0.005, "m/s", "pad and box speed of the guarded motions",
            minimum=1e-3,
            maximum=0.05,
        ),
        Parameter(
            "contact_threshold", 2.0, "N", "pad normal force (F/T) that counts as contact",
            minimum=0.2, maximum=20.0,
        ),
        Parameter("pad_stiffness", 100.0, "1/s²", "pad pose gain", minimum=1.0, maximum=2500.0),
        Parameter(
            "contact_squeeze", 1.0, "N",
            "squeeze at which a contact enters and leaves the QP (clear of the cones' apex, "
            "where a first-order solver crawls)", minimum=0.0, maximum=10.0,
        ),
        Parameter(
            "handover_time", 0.5, "s", "weight handover and squeeze ramp at grasp and release",
            minimum=0.05, maximum=5.0,
        ),
        Parameter("lift_height", 0.15, "m", "lift height", minimum=0.02, maximum=0.3),
        Parameter("lift_time", 1.5, "s", "duration of the lift", minimum=0.2, maximum=20.0),
        Parameter("carry_time", 8.0, "s", "duration of the carry", minimum=0.5, maximum=60.0),
        Parameter(
            "carry_yaw", -90.0, "deg", "box rotation about the vertical, start to place",
            minimum=-180.0, maximum=180.0,
        ),
        Parameter(
            "start_yaw", 45.0, "deg",
            "box yaw on the table at the start, from the arms' natural grasp (the wrists turn "
            "by start_yaw at the grasp and start_yaw + carry_yaw at the place)",
            minimum=-90.0, maximum=90.0,
        ),
        Parameter(
            "start_offset_y", 0.1, "m", "box start position on the table minus the scene's, y",
            minimum=-0.15, maximum=0.15,
        ),
        Parameter(
            "carry_tilt", 20.0, "deg", "largest tilt about the world x axis during the carry",
            minimum=-45.0, maximum=45.0,
        ),
        Parameter("place_offset_x", 0.0, "m", "placement position minus start, x",
                  minimum=-0.2, maximum=0.2),
        Parameter("place_offset_y", -0.2, "m", "placement position minus start, y",
                  minimum=-0.25, maximum=0.25),
        Parameter("lower_time", 1.5, "s", "duration of the lowering", minimum=0.2, maximum=20.0),
        Parameter(
            "press_depth", 0.003, "m", "how far below its resting height the box is asked to go",
            minimum=0.0, maximum=0.02,
        ),
        Parameter("retreat_distance", 0.035, "m", "pad retreat", minimum=0.02, maximum=0.2),
        Parameter("retreat_time", 1.0, "s", "duration of the retreat", minimum=0.2, maximum=10.0),
    )  # fmt: skip
    units = {
        **GraspScenario.units,
        "phase": "-",
        "held": "-",
        "pad_force_true": "N",
        "table_force": "N",
        "pad_distance": "m",
        "contact_torque": "N·m",
    }
    settle_time = 0.2
    #: Time [s] the pads hold still once both touch, before the grasp is made (the
    #: touch's transient dies out; the squeeze then starts from a steady reading).
    contact_settle = 0.1
    hold_time = 0.5
    #: The reach check's IK and the posture plan push the elbows away from the
    #: joint limits (the wrists' fifth joint binds first as the box turns).
    reach_limit_gain = 0.3

    def check(self) -> None:
        super().check()
        p = self.params
        if p["controller"] != "qp":
            raise ConfigurationError(
                f"controller = {p['controller']!r}: pick_place runs the QP only (the baselines "
                "have no free-space pad tasks and no contact switching)"
            )
        if p["guard_distance"] >= p["approach_distance"]:
            raise ConfigurationError(
                f"guard_distance = {p['guard_distance']!r} m must be below approach_distance = "
                f"{p['approach_distance']!r} m"
            )

    @cached_property
    def nominal(self) -> dict[str, float]:
        """Nominal durations [s] of the phases (contact and touch-down set the real ones)."""
        p = self.params
        guarded = 2 * p["guard_distance"] / p["guard_speed"]
        return {
            "approach": p["approach_time"],
            "guarded": guarded,
            "squeeze": p["handover_time"] + self.settle_time,
            "lift": p["lift_time"],
            "carry": p["carry_time"],
            "place": p["lower_time"] + (p["guard_distance"] + p["press_depth"]) / p["guard_speed"],
            "release": p["handover_time"],
            "retreat": p["retreat_time"] + self.hold_time,
        }

    @property
    def default_duration(self) -> float:  # type: ignore[override]
        return float(sum(self.nominal.values()))

    # ------------------------------------------------------------ setup

    def setup(self, *, solver: str | Solver, seed: int) -> tuple[MujocoWorld, State, Controller]:
        world, state, controller = super().setup(solver=solver, seed=seed)
        p = self.params
        robot = state.robot
        self.robot = robot
        # the grasp pose of each pad (IK on the perceived box), then the start: each
        # pad approach_distance back along its normal
        q_grasp = state.q.copy()
        self.T_grasp = [T.copy() for T in state.T_world_pad]
        # (backing off in 1 cm steps, the elbows pushed off the joint limits)
        q_start = q_grasp
        steps = math.ceil(p["approach_distance"] / 0.01)
        for k in range(1, steps + 1):
            back = pin.SE3(np.eye(3), np.array([0.0, 0.0, -p["approach_distance"] * k / steps]))
            starts = {pad.name: T * back for pad, T in zip(robot.pads, self.T_grasp, strict=True)}
            q_start = solve_pad_poses(robot, starts, q_start, limit_gain=self.reach_limit_gain)
        world.reset(q_start)
        state.set_grasp([])
        state.update(*self.object_state.estimate(world.read()), 0.0)
        self.judge_grasp(0.0, world, [])  # the energy audit's judge starts free too
        self.formulation = controller.formulation
        self.formulation.support = 1.0  # the box rests on the table
        self.normal_force = next(
            c for c in controller.constraints if isinstance(c, NormalForceLimits)
        )
        self.normal_force.minimum = 0.0
        self.posture = next(t for t in controller.tasks if isinstance(t, Posture))
        self.pad_tasks = [
            PadPose(pad.name, stiffness=p["pad_stiffness"], damping_ratio=1.0) for pad in robot.pads
        ]
        for task, T in zip(self.pad_tasks, state.T_world_pad, strict=True):
            task.set_target(T)
        self._grasp_tasks = list(controller.tasks)
        self._use_pads(controller, True)
        self.controller = controller
        self.internal.set_squeeze(0.0)
        self.pad_load = self.pad_load_compensation(robot)  # the reflex's and monitor's too
        self.detector = ContactDetector(len(robot.pads), threshold=p["contact_threshold"])
        # the schedule: phase index, its start time, and what the switches fixed
        self.phase, self.phase_start = 0, 0.0
        self.T_start = [T.copy() for T in state.T_world_pad]
        self.T_pre = [
            T * pin.SE3(np.eye(3), np.array([0.0, 0.0, -p["guard_distance"]])) for T in self.T_grasp
        ]
        self.T_hold = list(self.T_pre)  # where each pad stopped (guarded) or was released
        self.T_object_grasp = self.initial_object.copy()
        self.squeeze_start = 0.0
        self.switch_ticks: list[tuple[str, int]] = []
        self._tick = 0
        self.target = self.placement_target()
        self._reference = (self.initial_object.translation.copy(), self.initial_object.rotation)
        self._monitor: GraspMonitor | None = None
        self._touchdown_load = 0.5 * p["object_mass"] * 9.81  # [N]
        # ground-truth geometry for the metrics (MuJoCo ids)
        m = robot.mj_model
        self._box_geom = m.geom("box").id
        self._table_geom = m.geom("table").id
        self._pad_geoms = [m.geom(pad.geom).id for pad in robot.pads]
        self._grasp_offsets = np.zeros((len(robot.pads), 3))
        self._grasp_rotations = np.tile(np.eye(3), (len(robot.pads), 1, 1))
        self._fromto = np.zeros(6)
        self._world = world
        self._plan_postures(robot)
        self._posture_start = state.q_actuated.copy()
        return world, state, controller

    def _plan_postures(self, robot: RobotModel) -> None:
        """The arms' postures along the nominal plan (:func:`_requests.follow_plan`,
        elbows pushed off the joint limits): the approach brings the elbows to
        the plan's grasp posture and, while the box is held, the posture task
        follows the plan's change since the grasp, so the self-motion that keeps
        the wrists within their limits is planned, not left to the null space.

        They are the reach check's IK along the plan it judged
        (:attr:`_requests.Request.postures`), solved once; with
        ``preflight=false`` (no check) the same IK runs here."""
        request = self.request
        q_grasp, plan = request.q0, request.plan
        samples = list(request.postures)
        if not samples:
            # preflight=false runs an unreachable plan anyway: its postures stop where
            # the IK did
            with contextlib.suppress(ConfigurationError):
                samples.extend(follow_plan(self, robot, q_grasp, request.T_object_pad, plan))
        samples = samples or [(0, q_grasp)]
        self._posture_times = plan.t[[k for k, _ in samples]]
        self._postures = np.array([q[robot.actuated_q] for _, q in samples])
        nominal = self.nominal
        self._plan_grasp = nominal["approach"] + nominal["guarded"] + nominal["squeeze"]
        self._posture_grasp = self._postures[0]

    def _planned_posture(self, plan_time: float) -> np.ndarray:
        """The posture plan at ``plan_time`` [s] (linear between samples) ``(na,)``."""
        return np.array(
            [np.interp(plan_time, self._posture_times, column) for column in self._postures.T]
        )

    def _follow_posture(self, plan_time: float) -> None:
        """Posture target: the grasp's, plus the plan's change since the grasp."""
        change = self._planned_posture(plan_time) - self._planned_posture(self._plan_grasp)
        self.posture.target = self._posture_grasp + change

    def initial_box_pose(self, T_world_box: pin.SE3) -> pin.SE3:
        """The box starts ``start_offset_y`` from its MJCF position, turned by
        ``start_yaw`` about the vertical."""
        p = self.params
        R = pin.exp3(np.array([0.0, 0.0, math.radians(p["start_yaw"])])) @ T_world_box.rotation
        return pin.SE3(R, T_world_box.translation + np.array([0.0, p["start_offset_y"], 0.0]))

    def request_text(self) -> str:
        p = self.params
        return (
            f"carry_yaw = {p['carry_yaw']:g} deg from start_yaw = {p['start_yaw']:g} deg "
            f"with carry_tilt = {p['carry_tilt']:g} deg"
        )

    def planned_motion(self, T_world_object: pin.SE3) -> Plan:
        """The box's nominal schedule every 10 ms, for the pre-run checks: held
        on the table until the grasp is made, lift, carry, lower onto the
        table (to ``guard_distance`` above its resting height), held for the release
        and retreat."""
        nominal = self.nominal
        target = self.placement_target()
        dt = 0.01
        t0 = nominal["approach"] + nominal["guarded"] + nominal["squeeze"]
        t_lift, t_carry = t0 + nominal["lift"], t0 + nominal["lift"] + nominal["carry"]
        t_place = t_carry + self.params["lower_time"]
        end = float(self.default_duration)
        samples = []
        for t in np.arange(0.0, end + 1e-9, dt):
            if t < t0:
                zero = np.zeros(6)
                sample = (T_world_object.translation, T_world_object.rotation, zero, zero)
            elif t < t_lift:
                sample = self._lift_reference(t - t0, T_world_object)
            elif t < t_carry:
                sample = self._carry_reference(t - t_lift, T_world_object, target)
            else:
                sample = self._lower_reference(min(t - t_carry, t_place - t_carry), target)
            samples.append(sample)
        position, rotation, twist, acceleration = (np.array(c) for c in zip(*samples, strict=True))
        t = np.arange(len(samples)) * dt
        return Plan(t, position, rotation, twist, acceleration, np.zeros_like(twist))

    def placement_target(self) -> pin.SE3:
        """Where the box is to end: ``place_offset`` from its start, turned by
        ``carry_yaw`` about the vertical, on the table."""
        p = self.params
        start = self.initial_object
        R = pin.exp3(np.array([0.0, 0.0, math.radians(p["carry_yaw"])])) @ start.rotation
        return pin.SE3(
            R, start.translation + np.array([p["place_offset_x"], p["place_offset_y"], 0.0])
        )

    def _use_pads(self, controller: Controller, pads: bool) -> None:
        """The free-space stack (pad poses, posture beside them) or the grasp stack."""
        if pads:
            controller.tasks[:] = [*self.pad_tasks, *self._grasp_tasks]
            self.posture.null_space_of = list(self.pad_tasks)
        else:
            controller.tasks[:] = list(self._grasp_tasks)
            self.posture.null_space_of = [self.impedance]

    def monitor(self, world: MujocoWorld, state: State, controller: Controller):
        self._monitor = super().monitor(world, state, controller)
        return self._monitor

    def _note(self, t: float, kind: str, message: str) -> None:
        if self._monitor is not None:
            self._monitor.note(t, kind, message)

    def _enter(self, t: float, phase: str, message: str) -> None:
        self.phase, self.phase_start = PHASES.index(phase), t
        self._note(t, phase, message)

    # ------------------------------------------------------------ schedule

    def on_tick(self, t: float, state: State, world: MujocoWorld) -> None:
        p = self.params
        phase = PHASES[self.phase]
        elapsed = t - self.phase_start
        self._tick += 1
        if self._tick == 1:
            self._note(t, "approach", f"pads {p['approach_distance']:.3f} m from the box")
        wrenches = self.pad_load.pads(state)  # F/T, the pads' load taken out
        touching = self.detector.update(wrenches[:, 2])
        if phase == "approach":
            s, ds, dds = min_jerk(elapsed / p["approach_time"])
            T = p["approach_time"]
            for task, a, b in zip(self.pad_tasks, self.T_start, self.T_pre, strict=True):
                self._pad_between(task, a, b, s, ds / T, dds / T**2)
            start, grasp = self._posture_start, self._posture_grasp
            self.posture.target = start + s * (grasp - start)  # the elbows to the plan's
            if elapsed >= T:
                self._enter(t, "guarded", f"guarded approach at {p['guard_speed']:.3g} m/s")
        elif phase == "guarded":
            depth = min(p["guard_speed"] * elapsed, 2 * p["guard_distance"])
            for k, task in enumerate(self.pad_tasks):
                if k in self._stopped_pads:
                    continue
                if touching[k]:  # stop where the pad is
                    self.T_hold[k] = state.T_world_pad[k].copy()
                    task.set_target(pin.SE3(self.T_pre[k].rotation, self.T_hold[k].translation))
                    self._stopped_pads = self._stopped_pads | {k}
                    self._note(
                        t, "contact", f"{self.robot.pads[k].name} pad touches: "
                        f"{wrenches[k, 2]:.2f} N (F/T, pad load removed)"
                    )  # fmt: skip
                else:
                    task.set_target(
                        self.T_pre[k] * pin.SE3(np.eye(3), np.array([0.0, 0.0, depth])),
                        self._normal_velocity(k, p["guard_speed"]),
                    )
            if len(self._stopped_pads) == len(self.pad_tasks):  # every pad has touched
                if self._all_touched is None:
                    self._all_touched = t
                elif t - self._all_touched >= self.contact_settle:  # the touch has settled
                    self._grasp(t, state, wrenches)
            elif elapsed > self.nominal["guarded"] and not self._missed:
                self._missed = True
                self._note(t, "contact", "no contact within the guarded distance")
        elif phase == "squeeze":
            s = min_jerk(elapsed / p["handover_time"])[0]
            self.formulation.support = 1.0 - s
            self.internal.set_squeeze(self.squeeze_start + (p["squeeze"] - self.squeeze_start) * s)
            self.normal_force.minimum = s
            if elapsed >= p["handover_time"] + self.settle_time:
                self._enter(t, "lift", f"lift {p['lift_height']:.3f} m")
        elif phase == "lift":
            position, rotation, velocity, acceleration = self._lift_reference(
                elapsed, self.T_object_grasp
            )
            self._object_reference(position, rotation, velocity, acceleration)
            self._follow_posture(self._plan_grasp + elapsed)
            if elapsed >= p["lift_time"]:
                self._enter(
                    t,
                    "carry",
                    f"carry {math.hypot(p['place_offset_x'], p['place_offset_y']):.3f}"
                    f" m, yaw {p['carry_yaw']:.3g} deg, tilt {p['carry_tilt']:.3g} deg",
                )
        elif phase == "carry":
            self._object_reference(
                *self._carry_reference(elapsed, self.T_object_grasp, self.target)
            )
            self._follow_posture(self._plan_grasp + p["lift_time"] + elapsed)
            if elapsed >= p["carry_time"]:
                self._enter(t, "place", f"lower onto the table, {p['press_depth']:.3f} m below")
        elif phase == "place":
            # down to guard_distance above the table (minimum jerk), then on at
            # guard_speed until the pads feel the table take the box, at most
            # press_depth below its resting height
            T = p["lower_time"]
            position, _, velocity, acceleration = self._lower_reference(elapsed, self.target)
            self._follow_posture(self._plan_grasp + p["lift_time"] + p["carry_time"] + elapsed)
            if elapsed > T:
                z = max(p["guard_distance"] - p["guard_speed"] * (elapsed - T), -p["press_depth"])
                velocity[2] = -p["guard_speed"] if z > -p["press_depth"] else 0.0
                acceleration[2] = 0.0
                position = self.target.translation + np.array([0.0, 0.0, z])
            load = self._vertical_load(state, wrenches)
            self._touchdown = self._touchdown + 1 if load < self._touchdown_load else 0
            if self._touchdown >= 3 or elapsed >= self.nominal["place"]:
                reason = (
                    f"touch-down: the pads carry {load:.2f} N (F/T)"
                    if self._touchdown >= 3
                    else "no touch-down detected by the end of the lowering"
                )
                here = self.impedance.requested_target
                assert here is not None
                self._object_reference(here.translation, self.target.rotation, None, None)
                self._enter(t, "release", f"{reason}; hand the box to the table")
            else:
                self._object_reference(position, self.target.rotation, velocity, acceleration)
        elif phase == "release":
            s = min_jerk(elapsed / p["handover_time"])[0]
            self.formulation.support = s
            end = p["contact_squeeze"]
            self.internal.set_squeeze(p["squeeze"] + (end - p["squeeze"]) * s)
            self.normal_force.minimum = min(1.0 - s, end)
            if elapsed >= p["handover_time"]:
                self._release(t, state)
        elif phase == "retreat":
            T = p["retreat_time"]
            s, ds, dds = min_jerk(elapsed / T)
            for k, task in enumerate(self.pad_tasks):
                back = pin.SE3(np.eye(3), np.array([0.0, 0.0, -p["retreat_distance"] * s]))
                task.set_target(
                    self.T_hold[k] * back,
                    self._normal_velocity(k, -p["retreat_distance"] * ds / T),
                    self._normal_velocity(k, -p["retreat_distance"] * dds / T**2),
                )
            if elapsed >= T and not self._retreated:
                self._retreated = True
                self._note(t, "retreat", "pads back")

    _touchdown = 0  # consecutive cycles of a touch-down reading
    _retreated = False
    _missed = False  # no contact by the end of the guarded motion (said once)
    _all_touched: float | None = None  # when the last pad touched [s]
    _stopped_pads: frozenset = frozenset()  # pads that touched and stopped

    def _normal_velocity(self, k: int, speed: float) -> np.ndarray:
        """Twist ``(6,)`` of pad ``k`` moving at ``speed`` [m/s] along its grasp normal."""
        twist = np.zeros(6)
        twist[:3] = speed * self.T_grasp[k].rotation[:, 2]
        return twist

    @staticmethod
    def _pad_between(
        task: PadPose, a: pin.SE3, b: pin.SE3, s: float, ds: float, dds: float
    ) -> None:
        """Pad target on the straight line from ``a`` to ``b`` at ``s`` (rotation by slerp)."""
        d = b.translation - a.translation
        w = pin.log3(b.rotation @ a.rotation.T)
        R = pin.exp3(s * w) @ a.rotation
        task.set_target(
            pin.SE3(R, a.translation + s * d),
            np.concatenate([ds * d, ds * w]),
            np.concatenate([dds * d, dds * w]),
        )

    def _object_reference(
        self,
        position: np.ndarray,
        rotation: np.ndarray,
        velocity: np.ndarray | None,
        acceleration: np.ndarray | None,
    ) -> None:
        self._reference = (position, rotation)
        self.impedance.set_target(pin.SE3(rotation, position), velocity, acceleration)

    def _lift_reference(
        self, elapsed: float, start: pin.SE3
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """Lift reference ``elapsed`` [s] into the lift from ``start``: position
        ``(3,)`` [m], rotation ``(3, 3)``, twist and its derivative ``(6,)`` (world)."""
        p = self.params
        T, h = p["lift_time"], p["lift_height"]
        s, ds, dds = min_jerk(elapsed / T)
        velocity, acceleration = np.zeros(6), np.zeros(6)
        velocity[2], acceleration[2] = h * ds / T, h * dds / T**2
        position = start.translation + np.array([0.0, 0.0, h * s])
        return position, start.rotation, velocity, acceleration

    def _lower_reference(
        self, elapsed: float, target: pin.SE3
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """Minimum-jerk lowering from ``lift_height`` to ``guard_distance`` above
        ``target`` over ``lower_time`` (the guarded motion follows it), as
        :meth:`_lift_reference`."""
        p = self.params
        T = p["lower_time"]
        s, ds, dds = min_jerk(elapsed / T)
        h = p["lift_height"] - p["guard_distance"]
        velocity, acceleration = np.zeros(6), np.zeros(6)
        velocity[2], acceleration[2] = -h * ds / T, -h * dds / T**2
        position = target.translation + np.array([0.0, 0.0, p["lift_height"] - h * s])
        return position, target.rotation, velocity, acceleration

    def _carry_reference(
        self, elapsed: float, start: pin.SE3, target: pin.SE3
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        r"""Carry reference from above ``start`` to above ``target``, as
        :meth:`_lift_reference`: position on a line, yaw ``ψ = ψ_f s``, tilt
        ``θ = θ_m sin(π s)`` about the world ``x`` axis, ``R = R_z(ψ) R_x(θ) R_0``.

        Angular velocity and acceleration (world): ``ω = ψ̇ e_z + θ̇ R_z e_x``,
        ``ω̇ = ψ̈ e_z + θ̈ R_z e_x + ψ̇ θ̇ e_z × R_z e_x``.
        """
        p = self.params
        T = p["carry_time"]
        s, ds, dds = min_jerk(elapsed / T)
        ds, dds = ds / T, dds / T**2
        lift = np.array([0.0, 0.0, p["lift_height"]])
        a, d = start.translation + lift, target.translation - start.translation
        yaw, tilt = math.radians(p["carry_yaw"]), math.radians(p["carry_tilt"])
        psi, dpsi, ddpsi = yaw * s, yaw * ds, yaw * dds
        c = math.pi * s
        theta = tilt * math.sin(c)
        dtheta = tilt * math.pi * math.cos(c) * ds
        ddtheta = tilt * math.pi * (math.cos(c) * dds - math.pi * math.sin(c) * ds**2)
        Rz = pin.exp3(np.array([0.0, 0.0, psi]))
        Rx = pin.exp3(np.array([theta, 0.0, 0.0]))
        ez, ex = np.array([0.0, 0.0, 1.0]), Rz[:, 0]
        omega = dpsi * ez + dtheta * ex
        alpha = ddpsi * ez + ddtheta * ex + dpsi * dtheta * np.cross(ez, ex)
        return (
            a + s * d,
            Rz @ Rx @ start.rotation,
            np.concatenate([ds * d, omega]),
            np.concatenate([dds * d, alpha]),
        )

    def _vertical_load(self, state: State, wrenches: np.ndarray) -> float:
        """Upward force [N] the pads apply to the box (F/T, world ``z``)."""
        R = state.pad_arrays[0][:, :3, :3]
        return float(np.einsum("kj,kj->", R[:, 2, :], wrenches[:, :3]))

    def _grasp(self, t: float, state: State, wrenches: np.ndarray) -> None:
        """Both pads touch: add the contacts; the squeeze starts from what they push."""
        state.set_grasp()
        self.judge_grasp(t, self._world)
        self.T_object_grasp = state.T_world_object.copy()  # type: ignore[union-attr]
        self._object_reference(
            self.T_object_grasp.translation, self.T_object_grasp.rotation, None, None
        )
        self.squeeze_start = float(max(wrenches[:, 2].mean(), self.params["contact_squeeze"]))
        self.internal.set_squeeze(self.squeeze_start)
        self.formulation.support = 1.0
        self._use_pads(self.controller, False)
        self.posture.target = state.q_actuated.copy()  # no posture torque jumps at the switch
        self._posture_grasp = self.posture.target.copy()
        self.switch_ticks.append(("grasp", self._tick))
        self._grasp_state(state)
        self._enter(
            t,
            "squeeze",
            f"both pads touch: grasp made, squeeze {self.squeeze_start:.2f} N "
            f"-> {self.params['squeeze']:.3g} N while the table hands over the box",
        )

    def _release(self, t: float, state: State) -> None:
        """Squeeze at zero and weight on the table: remove the contacts, pads take over."""
        state.set_grasp([])
        self.judge_grasp(t, self._world, [])
        self.formulation.support = 1.0
        self.normal_force.minimum = 0.0
        self.T_hold = [T.copy() for T in state.T_world_pad]
        for task, T in zip(self.pad_tasks, self.T_hold, strict=True):
            task.set_target(T)
        self._use_pads(self.controller, True)
        self.posture.target = state.q_actuated.copy()
        self.switch_ticks.append(("release", self._tick))
        self._enter(t, "retreat", "contacts removed: box released, pads retreat")

    # ------------------------------------------------------------ logging

    def _grasp_state(self, state: State) -> None:
        """MuJoCo's pad offsets and rotations on the box at the grasp (slip is measured
        from them)."""
        self._grasp_offsets, self._grasp_rotations = self._pad_on_box(state)

    def _pad_on_box(self, state: State) -> tuple[np.ndarray, np.ndarray]:
        """Per pad (all pads): the grasp contact frame's origin in the pad frame ``(P, 3)``
        and its rotation relative to the pad ``(P, 3, 3)``, from MuJoCo; zero and
        identity for a pad not in the grasp."""
        P = len(self.robot.pads)
        offsets, rotations = np.zeros((P, 3)), np.tile(np.eye(3), (P, 1, 1))
        if state.grasp:
            world = self._world
            k = [self.robot.pads.index(c.pad) for c in state.grasp]
            offsets[k] = world.pad_offsets(state)
            rotations[k] = world.pad_rotations(state)
        return offsets, rotations

    def record(self, t: float, state: State, world: MujocoWorld, controller: Controller) -> dict:
        """Fixed-shape per-pad columns (zero for a pad out of the grasp), and MuJoCo's
        pad–box and box–table forces and pad–box distances (ground truth)."""
        self._world = world
        P = len(self.robot.pads)
        R_object, p_object = world.object_frame()
        target_position, target_rotation = self._reference
        held = bool(state.grasp)
        measured, planned = np.zeros((P, 6)), np.zeros((P, 6))
        offsets, rotations = self._pad_on_box(state)
        if held:
            k = [self.robot.pads.index(c.pad) for c in state.grasp]
            measured[k] = world.contact_wrenches(state)
            if controller.info.wrenches.shape == (len(k), 6):
                planned[k] = controller.info.wrenches
            offsets = offsets - self._grasp_offsets
            rotations = np.einsum("kij,kil->kjl", self._grasp_rotations, rotations)
        pad_force, table_force = self._contact_forces(world)
        return dict(
            object_position=p_object,
            object_rotation=R_object,
            target_position=target_position,
            target_rotation=target_rotation,
            wrench_measured=measured,
            wrench_qp=planned,
            pad_offset=offsets if held else np.zeros((P, 3)),
            pad_rotation_offset=rotations if held else np.tile(np.eye(3), (P, 1, 1)),
            squeeze_setpoint=self.internal.squeeze,
            squeeze_target=self.internal.squeeze_target,
            tank=self.tank.energy,
            spring_energy=self.judged_spring_energy(t, world),
            kinetic_energy=world.kinetic_energy(),
            external=self._external,
            phase=self.phase,
            held=held,
            pad_force_true=pad_force,
            table_force=table_force,
            pad_distance=self._pad_distances(world),
            contact_torque=self._contact_torque(state, controller),
        )

    def _contact_torque(self, state: State, controller: Controller) -> float:
        """``‖J_{c,a}ᵀ λ‖∞`` [N·m]: the largest joint torque the step's contact wrenches
        account for (0 without contacts)."""
        wrenches = controller.info.wrenches
        if not state.grasp or wrenches.shape != (len(state.grasp), 6):
            return 0.0
        J = state.J_contacts[:, self.robot.actuated_v]
        return float(np.abs(J.T @ wrenches.ravel()).max())

    def _contact_forces(self, world: MujocoWorld) -> tuple[np.ndarray, float]:
        """Normal force [N] of each pad on the box, and of the table on the box (MuJoCo)."""
        m, d = world.model, world.data
        pads = np.zeros(len(self._pad_geoms))
        table = 0.0
        force = np.zeros(6)
        box = self._box_geom
        for i in range(d.ncon):
            c = d.contact[i]
            pair = (int(c.geom1), int(c.geom2))
            if box not in pair:
                continue
            other = pair[1] if pair[0] == box else pair[0]
            if other == self._table_geom:
                mujoco.mj_contactForce(m, d, i, force)
                table += force[0]
            elif other in self._pad_geoms:
                mujoco.mj_contactForce(m, d, i, force)
                pads[self._pad_geoms.index(other)] += force[0]
        return pads, table

    def _pad_distances(self, world: MujocoWorld) -> np.ndarray:
        """Distance [m] of each pad geom to the box geom (MuJoCo, up to 0.1 m)."""
        m, d = world.model, world.data
        return np.array(
            [mujoco.mj_geomDistance(m, d, g, self._box_geom, 0.1, self._fromto)
             for g in self._pad_geoms]
        )  # fmt: skip

    # ------------------------------------------------------------ metrics

    def _switch_jumps(self, log: Log) -> tuple[float, float]:
        """Largest joint torque change at a contact switch ``|Δτ|∞`` [N·m], and what
        the switch allows: the torque ``‖J_{c,a}ᵀ λ‖∞`` of the contacts' first wrench
        (grasp) or last one (release), which the new (or removed) constraint
        requires, plus the largest tick-to-tick change in the handover ramp beside it.
        Taken over the switches, the largest excess decides: returns the jump and
        the allowance of the switch with the largest ``jump − allowance``."""
        jumps = np.abs(np.diff(log["tau"], axis=0)).max(axis=1)
        contact = log["contact_torque"]
        ramp = int(round(self.params["handover_time"] / (log["t"][1] - log["t"][0])))
        worst = (0.0, 0.0)
        for kind, k in self.switch_ticks:
            # ticks count from 1: the switch acts from log row k − 1 on, jumps[k − 2]
            i = k - 2
            if not 0 <= i < jumps.size:
                continue
            if kind == "grasp":
                window, wrench = jumps[i + 1 : i + 1 + ramp], contact[i + 1]
            else:
                window, wrench = jumps[max(i - ramp, 0) : i], contact[i]
            allowance = wrench + (float(window.max()) if window.size else 0.0)
            if jumps[i] - allowance > worst[0] - worst[1] or worst == (0.0, 0.0):
                worst = (float(jumps[i]), float(allowance))
        return worst

    def holding(self, log: Log) -> tuple[np.ndarray, str]:
        """While grasped, from the lift to the end of the carry."""
        phase, held = log["phase"], log["held"].astype(bool)
        hold = held & (phase >= PHASES.index("lift")) & (phase <= PHASES.index("carry"))
        return hold, "the hold (grasped, from the lift to the carry)"

    def metrics(self, log: Log) -> list[Metric]:
        p = self.params
        phase, held = log["phase"], log["held"].astype(bool)
        R_end, p_end = log["object_rotation"][-1], log["object_position"][-1]
        position_error = float(np.linalg.norm(p_end - self.target.translation))
        angle_error = float(np.linalg.norm(pin.log3(self.target.rotation.T @ R_end)))
        making = phase <= PHASES.index("squeeze")
        placing = (phase >= PHASES.index("place")) & (phase <= PHASES.index("release"))
        at_switch, beside = self._switch_jumps(log)
        weight = p["object_mass"] * 9.81
        released = not held[-1] and float(log["pad_force_true"][-1].max()) == 0.0
        return [
            at_most(
                "place_position_error",
                1e3 * position_error,
                5.0,
                "mm",
                "final box position against the placement target (MuJoCo)",
            ),
            at_most(
                "place_orientation_error",
                math.degrees(angle_error),
                2.0,
                "deg",
                "final box orientation against the placement target (MuJoCo)",
            ),
            at_most(
                "contact_force_peak",
                masked_max(log["pad_force_true"].max(axis=1), making),
                1.5 * p["squeeze"],
                "N",
                "largest pad normal force from the approach to the end of the squeeze ramp "
                "(MuJoCo contacts), against 1.5 x the squeeze setpoint",
            ),
            windowed(
                at_most(
                    "touchdown_force_peak",
                    masked_max(log["table_force"], placing),
                    2.0 * weight,
                    "N",
                    "largest table force on the box while placing and releasing (MuJoCo), "
                    "against twice the box's weight",
                ),
                placing,
                "the place and release phases",
            ),
            at_most(
                "switch_torque_jump",
                at_switch,
                beside,
                "N·m",
                "joint torque change at a contact switch (grasp, release), against the "
                "torque of the contacts' first (last) wrench plus the largest tick-to-tick "
                "change in the handover ramp beside it (the switch with the largest excess)",
            ),
            at_least(
                "released",
                1.0 if released else 0.0,
                1.0,
                "-",
                "1 when the run ends with no contact in the QP and no pad force on the box",
            ),
            at_least(
                "pad_distance_end",
                1e3 * float(log["pad_distance"][-1].min()),
                20.0,
                "mm",
                "distance of the nearest pad to the box at the end (MuJoCo geoms)",
            ),
            *self.grasp_metrics(log, *self.holding(log)),
        ]


SCENARIO = PickPlace

if __name__ == "__main__":
    from wbc.tools.cli import main

    raise SystemExit(main(["run", __file__, *__import__("sys").argv[1:]]))
