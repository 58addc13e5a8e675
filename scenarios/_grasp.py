"""Shared setup, logging and metrics of the dual-arm box scenarios.

Two arms hold a box between their pads: by default the capsule Pandas of
``assets/dual_panda.xml``; with the parameter ``robot`` two copies of a
robot of :mod:`wbc.robots` (``ur5``, ``xarm7``, ``panda``, ...) or of a
URDF/MJCF file, assembled by :func:`wbc.setup.build_setup` with the bases
spaced for the arm's reach (:meth:`GraspScenario.arms`; override it to place
the arms anywhere).
The controller is the QP stack of ``wbc``: object impedance, squeeze
regulation, null-space posture and regularisation; contact wrench cones,
minimum normal force, torque limits and an energy tank. With the parameter
``controller`` an analytic baseline of :mod:`wbc.baselines` runs instead
(``constrained_osc``: Mistry–Righetti constrained operational-space control;
``decentralized_impedance``: one Cartesian impedance per arm), built from the
same parameters and driven by the same schedule.

Why one file of ~700 lines: it is the one base class every box scenario
derives from, and its parts (building the setup, the stack, the monitor, the
schedule helpers, the log row and the metrics) read and write the same
parameters and run state; the parameters themselves are in
``_grasp_parameters.py``, the pre-run checks in ``_requests.py``.
"""

from __future__ import annotations

import functools
import math
from pathlib import Path

import mujoco
import numpy as np
import pinocchio as pin
from _grasp_parameters import CAPSULE_PANDA, COMMON_PARAMETERS

from _requests import Plan, check_request
from wbc.baselines import ConstrainedOSC, DecentralizedImpedance
from wbc.constraints import (
    CollisionAvoidance,
    ContactWrenchCone,
    EnergyTank,
    JointLimits,
    NormalForceLimits,
    TorqueLimits,
)
from wbc.controller import Controller, QPController
from wbc.estimation import make_object_state
from wbc.exceptions import ConfigurationError
from wbc.force_control import InternalWrenchFeedback
from wbc.formulation import Formulation
from wbc.grasp_pose import (
    arm_collision_pairs,
    arm_reach,
    best_grasp,
    pad_axis_choices,
)
from wbc.grip_reflex import GripReflex
from wbc.ik import solve_pad_poses
from wbc.log import Log
from wbc.metrics import (
    Metric,
    at_least,
    at_most,
    controller_metrics,
    energy_audit,
    masked_max,
    masked_min,
    windowed,
)
from wbc.model import RobotModel
from wbc.monitor import GraspMonitor, MonitorSettings
from wbc.pad_load import PadLoadCompensation, has_pad_sensors
from wbc.scenario import Scenario
from wbc.se3 import rotation_angles
from wbc.sensing import Measurement, SensorModel
from wbc.setup import Arm, Box, Table, build_setup
from wbc.sim_contacts import pairs_of, scale_object_friction
from wbc.solvers import Solver
from wbc.state import State
from wbc.tasks import InternalForce, ObjectImpedance, Posture, Regularization
from wbc.trajectory import min_jerk
from wbc.world import MujocoWorld
from wbc.wrench_cone import ConeMargins, contact_wrench_cone, inner_friction_coefficient

ASSET = Path(__file__).resolve().parent / "assets" / "dual_panda.xml"
#: The pad wrenches of the judge's noise-free reading (its object state reads none).
_NO_WRENCHES = np.zeros((0, 6))

#: Initial guess of each arm's joints for the grasp IK [rad] (a multi-start IK
#: solution for the default box, far from the joint limits; mirror images).
ARM_GUESS = {
    "left": np.array([0.97, 0.7, -1.38, -2.23, -1.36, 2.31, 0.08]),
    "right": np.array([-0.98, 0.73, 1.4, -2.23, 1.34, 2.33, -0.07]),
}
#: World direction of each pad's x axis at the grasp (its z axis faces the box).
PAD_X_AXIS = {"left": np.array([0.0, 0.0, -1.0]), "right": np.array([1.0, 0.0, 0.0])}

#: Body pairs kept apart with ``collision_avoidance``: each arm's forearm, wrist and
#: hand against the other arm's, and the forearm and wrist against the table (not
#: the hands: they hold the box where it rests on the table, and the right hand's
#: visual box reaches into the table at the grasp).
_FOREARMS = {side: [f"{side}_link{i}" for i in (5, 6, 7)] for side in ARM_GUESS}
COLLISION_PAIRS = [
    (a, b) for a in [*_FOREARMS["left"], "left_hand"] for b in [*_FOREARMS["right"], "right_hand"]
] + [(a, "table") for side in ("left", "right") for a in _FOREARMS[side]]

#: Where the capsule Pandas stand (``ASSET``): bases at ``y = ±0.42`` m, the box
#: centre at ``x = 0.5`` m; other arms get this layout scaled by their reach.
BASE_SPACING, BOX_X = 0.42, 0.5

#: Largest rotation [rad] and translation [m] steps of the grasp IK that follows
#: a box moved from its MJCF pose from the known grasp
#: (:meth:`GraspScenario.initial_configuration`).
IK_TURN_STEP, IK_SHIFT_STEP = math.radians(5.0), 0.01


class GraspScenario(Scenario):
    """Base of the box scenarios: builds the scene, the stack and the grasp log."""

    parameters = COMMON_PARAMETERS
    #: The arms of :meth:`arms`, once :meth:`build_robot` or the grasp IK asked
    #: (``None`` before; empty for the capsule Pandas).
    _arms: list[Arm] | None = None
    #: The run's one pad load compensation (:meth:`pad_load_compensation`).
    _pad_load: PadLoadCompensation | None = None
    units = {
        "object_position": "m",
        "object_rotation": "-",
        "target_position": "m",
        "target_rotation": "-",
        "wrench_measured": "N, N·m (contact frame)",
        "wrench_qp": "N, N·m (contact frame)",
        "pad_offset": "m",
        "pad_rotation_offset": "-",
        "squeeze_setpoint": "N",
        "squeeze_target": "N",
        "tank": "J",
        "spring_energy": "J",
        "kinetic_energy": "J",
        "external": "N, N·m (world)",
    }
    #: [s] end of the squeeze ramp the run starts with; the pads hold the box from
    #: then on (:meth:`holding`; a scenario that grasps later has its own phases)
    squeeze_time: float = 0.5
    #: Null-space push of the reach check's IK away from the joint limits
    #: (``limit_gain`` of :func:`wbc.ik.solve_pad_poses`); 0: none. A scenario
    #: whose posture follows that IK sets it (:mod:`pick_place`).
    reach_limit_gain: float = 0.0

    def check(self) -> None:
        """The parameters together, then the request: squeeze, torques and reach
        along :meth:`planned_motion` (:func:`_requests.check_request`, which
        resolves ``squeeze=auto``)."""
        p = self.params
        if p["tank_minimum"] >= p["tank_initial"]:
            raise ConfigurationError(
                f"tank_minimum = {p['tank_minimum']!r} J must be below tank_initial = "
                f"{p['tank_initial']!r} J"
            )
        if p["force_feedback"] and p["controller"] != "qp":
            raise ConfigurationError(
                f"force_feedback = true needs controller = qp, got controller = {p['controller']}"
            )
        steps = 1000.0 / p["control_rate"]
        if abs(steps - round(steps)) > 1e-9:
            raise ConfigurationError(
                f"control_rate = {p['control_rate']!r} Hz must divide the 1000 Hz simulation rate"
            )
        self.request = check_request(self)

    def planned_motion(self, T_world_object: pin.SE3) -> Plan:
        """Samples of the box's planned motion from ``T_world_object``, for the
        pre-run checks; here: held still for the run. Subclasses that move it
        sample their schedule."""
        return Plan.hold(T_world_object, float(self.default_duration))

    def request_text(self) -> str:
        """The parameters that set the planned motion, for a refusal's message."""
        return "the grasp"

    def notes(self) -> list[str]:
        """The run header's lines: the squeeze and what the plan needs."""
        return [self.request.line()]

    # ------------------------------------------------------------ building

    def edit_model(self, spec: mujoco.MjSpec) -> None:
        """Apply the object parameters to the MJCF."""
        p = self.params
        geom = spec.geom("box")
        size = np.array(geom.size)
        size[1] = p["object_half_width"]
        geom.size = size
        geom.mass = p["object_mass"]
        friction = np.array(geom.friction)
        friction[0] = p["object_friction"]
        geom.friction = friction

    def arms(self) -> list[Arm]:
        """The arms of the scene; empty for the capsule Pandas (``ASSET``).

        For another ``robot``: two of it, bases at ``y = ±s`` facing ``x``,
        with ``s`` the capsule Pandas' spacing scaled by the arm's reach
        (:func:`arm_scale`). Override to bring any arms, placed anywhere.
        """
        p = self.params
        if p["robot"] == CAPSULE_PANDA:
            return []
        flange = p["flange"] or None
        spacing = BASE_SPACING * arm_scale(p["robot"], flange)
        return [
            Arm(p["robot"], "left_", base=((0.0, spacing, 0.0), (0.0, 0.0, 0.0)), flange=flange),
            Arm(p["robot"], "right_", base=((0.0, -spacing, 0.0), (0.0, 0.0, 0.0)), flange=flange),
        ]

    def box_position(self, arms: list[Arm]) -> np.ndarray:
        """Initial box centre [m] for ``arms``: at the capsule Pandas' ``x``
        scaled by the arms' mean reach, on the table."""
        scale = float(np.mean([arm_scale(str(a.description), a.flange) for a in arms]))
        return np.array([BOX_X * scale, 0.0, 0.325])

    def build_robot(self) -> RobotModel:
        self._arms = self.arms()
        if not self._arms:
            return RobotModel.from_mjcf(ASSET, edit=self.edit_model)
        box = self.box_position(self._arms)
        table = Table(position=(float(box[0]), float(box[1]), 0.125))
        return build_setup(
            self._arms, box=Box(position=tuple(box)), table=table, edit=self.edit_model
        )

    def edit_simulation(self, robot: RobotModel) -> None:
        """Apply the simulation-only parameters to the MuJoCo model, after the
        controller's (Pinocchio) model was read from it: the box's mass and
        friction differ from what the controller knows, its pads' friction
        time constant is set; the torque limits are scaled for both."""
        p = self.params
        m = robot.mj_model
        body = m.body(robot.object_body).id
        m.body_mass[body] *= p["sim_mass_scale"]
        m.body_inertia[body] *= p["sim_mass_scale"]
        box = m.geom("box").id
        scale_object_friction(m, box, p["sim_friction_scale"])
        m.pair_solreffriction[pairs_of(m, box), 0] = p["sim_friction_timeconst"]
        scale = p["torque_limit_scale"]
        if scale != 1.0:
            robot.torque_limit *= scale
            m.actuator_ctrlrange[robot.actuator_ids] *= scale

    def initial_box_pose(self, T_world_box: pin.SE3) -> pin.SE3:
        """Pose of the box on the table at the start, given its MJCF pose
        ``T_world_box``; here that pose (override to start it elsewhere on the
        table, or turned about the vertical)."""
        return T_world_box

    def initial_configuration(self, robot: RobotModel) -> np.ndarray:
        """Pads on the box's ±y faces (0.05 mm inside), box resting on the table
        at :meth:`initial_box_pose` (its pose in the configuration, so the
        simulation starts with it there).

        The capsule Pandas start from their known grasp (``ARM_GUESS``) and,
        for a box moved from its MJCF pose, follow it there in steps of at
        most :data:`IK_TURN_STEP` and :data:`IK_SHIFT_STEP` (each IK warm-started
        from the last, so the arms stay on one branch); other arms from each
        arm's home posture (:attr:`wbc.robots.Robot.home`, else mid-range), its
        first joint also turned toward the box, with every pad x axis of
        ``wbc.grasp_pose.PAD_X_CANDIDATES`` (turned with the box): the IK solution farthest
        from singularity and joint limits wins (score: the pads' smallest
        Jacobian singular value times the joint-limit margin, capped at 0.3 rad).
        """
        m = robot.mj_model
        half = m.geom_size[m.geom("box").id]
        sides = (("left", 1.0), ("right", -1.0))
        cm = robot.coordinates
        q0 = robot.neutral()
        i = cm.object_q_pin
        T_mjcf = pin.XYZQUATToSE3(q0[i : i + 7])
        T_start = self.initial_box_pose(T_mjcf)

        def targets(x_axes: dict[str, np.ndarray], T_box: pin.SE3) -> dict[str, pin.SE3]:
            """Pad poses on the faces of the box at ``T_box``: each pad's z axis
            along the box's ∓y axis, its x axis ``x_axes`` turned with the box."""
            turn = T_box.rotation @ T_mjcf.rotation.T
            y_axis = T_box.rotation[:, 1]
            out = {}
            for name, side in sides:
                z_axis = -side * y_axis
                x_axis = turn @ x_axes[name]
                R = np.column_stack([x_axis, np.cross(z_axis, x_axis), z_axis])
                out[name] = pin.SE3(R, T_box.translation + side * (half[1] - 5e-5) * y_axis)
            return out

        q0[i : i + 7] = pin.SE3ToXYZQUAT(T_start)
        arms = self._arms
        if arms is None:
            arms = self._arms = self.arms()
        if not arms:
            for k, name in enumerate(("left", "right")):
                q0[cm.joint_q_pin[7 * k : 7 * (k + 1)]] = ARM_GUESS[name]
            move = pin.log6(T_mjcf.actInv(T_start)).vector
            steps = max(
                1,
                math.ceil(np.linalg.norm(move[3:]) / IK_TURN_STEP),
                math.ceil(np.linalg.norm(move[:3]) / IK_SHIFT_STEP),
            )
            for k in range(1, steps + 1):
                T_box = T_mjcf * pin.exp6(pin.Motion(move * k / steps))
                try:
                    q0 = solve_pad_poses(robot, targets(PAD_X_AXIS, T_box), q0)
                except ConfigurationError as exc:
                    yaw = math.degrees(math.atan2(T_box.rotation[1, 0], T_box.rotation[0, 0]))
                    raise ConfigurationError(
                        f"the box's start pose is out of the pads' reach: at "
                        f"{T_box.translation.round(3).tolist()} m, yaw {yaw:.3g} deg, followed "
                        f"from the scene's pose ({exc})"
                    ) from None
            return q0
        q = best_grasp(
            robot, [targets(x, T_start) for x in pad_axis_choices()], arms, T_start.translation
        )
        q[i : i + 7] = q0[i : i + 7]  # the box where it starts (the IK starts from neutral)
        return q

    def pad_load_compensation(self, robot: RobotModel) -> PadLoadCompensation:
        """The one :class:`~wbc.pad_load.PadLoadCompensation` of the run: the pads'
        raw F/T readings to the wrenches they apply, shared by the force feedback
        and the monitor (each tick's second call reuses its accelerations)."""
        pad_load = self._pad_load
        if pad_load is None or pad_load.robot is not robot:
            pad_load = self._pad_load = PadLoadCompensation(robot)
        return pad_load

    @property
    def tank_active(self) -> bool:
        """Whether an energy tank gates the controller (the QP with ``tank`` on).

        The baselines have no passivity row: their tank only keeps the books.
        """
        return bool(self.params["tank"]) and self.params["controller"] == "qp"

    def build_stack(self, robot: RobotModel, *, solver: str | Solver) -> Controller:
        p = self.params
        if p["controller"] != "qp":
            return self.build_baseline(robot)
        self.impedance = ObjectImpedance(
            p["stiffness_translational"],
            p["stiffness_rotational"],
            damping_ratio=p["damping_ratio"],
        )
        self.feedback = (
            InternalWrenchFeedback(self.pad_load_compensation(robot))
            if p["force_feedback"]
            else None
        )
        self.reflex = (
            GripReflex(
                self.pad_load_compensation(robot),
                p["object_friction"],
                friction_safety=p["friction_safety"],
                maximum_squeeze=p["reflex_max_squeeze"],
            )
            if p["grip_reflex"] and has_pad_sensors(robot)
            else None
        )
        self.internal = InternalForce(0.0, feedback=self.feedback, reflex=self.reflex)
        posture = Posture(p["posture_stiffness"], null_space_of=[self.impedance])
        self.tank = EnergyTank(
            [self.impedance],
            initial=p["tank_initial"],
            minimum=p["tank_minimum"],
            maximum=max(2.0, 2 * p["tank_initial"]),
            enabled=p["tank"],
        )
        self.cone = ContactWrenchCone(
            p["object_friction"],
            friction_safety=p["friction_safety"],
            model=p["cone_model"],
            feedback=self.feedback,
        )
        return QPController(
            robot,
            [self.impedance, self.internal, posture, Regularization()],
            [
                self.cone,
                NormalForceLimits(1.0),
                TorqueLimits(),
                *([JointLimits()] if p["joint_limits"] else []),
                *(
                    [
                        CollisionAvoidance(
                            arm_collision_pairs(robot, self._arms or []) or COLLISION_PAIRS
                        )
                    ]
                    if p["collision_avoidance"]
                    else []
                ),
                self.tank,
            ],
            solver=solver,
            dt=1.0 / p["control_rate"],
            # 0: the control period (the controller's default); none: no deadline
            deadline=math.inf if p["deadline"] == "none" else (p["deadline"] or None),
            formulation=Formulation(contact_stiffness=p["contact_stiffness"]),
        )

    def build_baseline(self, robot: RobotModel) -> Controller:
        """The analytic baseline named by ``controller``, from the same parameters.

        Its object reference and squeeze setpoint take the places of the QP's
        tasks (``self.impedance``, ``self.internal``), so ``on_tick`` drives it
        unchanged; its tank only keeps the books (``enabled=False``), so
        ``energy_audit`` shows the energy it injects.
        """
        p = self.params
        common = dict(
            translational_stiffness=p["stiffness_translational"],
            rotational_stiffness=p["stiffness_rotational"],
            damping_ratio=p["damping_ratio"],
            posture_stiffness=p["posture_stiffness"],
            dt=1.0 / p["control_rate"],
        )
        controller: ConstrainedOSC | DecentralizedImpedance
        if p["controller"] == "constrained_osc":
            controller = ConstrainedOSC(robot, **common)
        else:
            controller = DecentralizedImpedance(robot, **common)
        self.impedance = controller.impedance
        self.internal = controller.internal
        self.feedback = self.reflex = None  # the QP's: a baseline keeps its squeeze setpoint
        self.tank = EnergyTank(
            [controller.spring],
            initial=p["tank_initial"],
            minimum=p["tank_minimum"],
            maximum=max(2.0, 2 * p["tank_initial"]),
            enabled=False,
        )
        controller.tank = self.tank
        return controller

    def setup(self, *, solver: str | Solver, seed: int) -> tuple[MujocoWorld, State, Controller]:
        self.rng = np.random.default_rng(seed)
        robot = self.build_robot()
        self.edit_simulation(robot)
        q0 = self.initial_configuration(robot)
        p = self.params
        sensors = SensorModel(
            joint_noise_q=p["joint_noise_q"],
            joint_noise_v=p["joint_noise_v"],
            ft_noise=p["ft_noise"],
            delay=p["sensor_delay"],
            encoder_resolution=p["encoder_resolution"],
            seed=seed,
        )
        world = MujocoWorld(robot, control_dt=1.0 / p["control_rate"], sensors=sensors)
        world.reset(q0)
        state = State(robot)
        # the box where the scene placed it (perception, once), then held by the pads
        self.object_state = make_object_state(p["object_state"], world)
        state.update(*self.object_state.estimate(world.read()), 0.0)
        state.set_grasp()
        controller = self.build_stack(robot, solver=solver)
        self.set_initial_object(state.T_world_object)  # type: ignore[arg-type]
        self.set_reference(self.initial_object.translation)
        self._cone_margins = ConeMargins(
            contact_wrench_cone(
                inner_friction_coefficient(self.params["object_friction"]),
                robot.pads[0].half_length,
                robot.pads[0].half_width,
            )
        )
        self._external = np.zeros(6)
        self._no_wrenches = np.zeros((len(state.grasp), 6))  # logged for a law without any
        # the judge's state: MuJoCo's joints, read without noise, and the object where the
        # controller's own estimator places it from them (the pads fixed to the box where
        # they truly are at the grasp), on which the log evaluates the springs' energy
        # (the energy audit): the springs are functions of that pose, not of the box's
        judge = State(robot)
        self._judge_object = make_object_state(p["object_state"], world)
        judge.update(*self._judge_reading(world, judge.grasp), 0.0)
        judge.set_grasp([contact.pad.name for contact in state.grasp])
        self._judge = Formulation().context(judge, world.control_dt)
        return world, state, controller

    # ------------------------------------------------------------ monitor

    def monitor_settings(self) -> MonitorSettings:
        """Thresholds of the grasp monitor for this scenario (defaults here)."""
        return MonitorSettings()

    def monitor(
        self, world: MujocoWorld, state: State, controller: Controller
    ) -> GraspMonitor | None:
        """The grasp monitor (parameter ``monitor``), fed with the pads' measured
        wrenches (their F/T readings, load compensated) when ``monitor_ft`` is on.
        A baseline has no requested-target record or cone: its monitor watches
        slip, pads and fallbacks."""
        p = self.params
        if not p["monitor"]:
            return None
        qp = p["controller"] == "qp"
        return GraspMonitor(
            1.0 / p["control_rate"],
            impedance=self.impedance if qp else None,
            tank=self.tank if self.tank_active else None,
            internal=self.internal,
            cone=self.cone if qp else None,
            settings=self.monitor_settings(),
            sensor=(
                self.pad_load_compensation(state.robot).update
                if p["monitor_ft"] and has_pad_sensors(state.robot)
                else None
            ),
        )

    # ------------------------------------------------------------ schedule helpers

    def set_initial_object(self, T_world_object: pin.SE3) -> None:
        """Make the box pose ``T_world_object`` the origin of the schedule: a copy as
        :attr:`initial_object`, and its rotation as the one :meth:`set_reference`
        keeps when given none (:meth:`setup` calls it with the perceived pose,
        the pre-run checks with the planned one)."""
        self.initial_object = T_world_object.copy()
        self._initial_rotation = self.initial_object.rotation.copy()

    def set_reference(
        self,
        position: np.ndarray,
        velocity: np.ndarray | None = None,
        acceleration: np.ndarray | None = None,
        rotation: np.ndarray | None = None,
    ) -> None:
        """Ask the object impedance for the box at ``position`` [m] in ``rotation``
        ``(3, 3)`` (default: its initial orientation), with twist ``velocity`` and
        its derivative ``acceleration`` ``(6,)`` (world frame); the log records
        what was asked."""
        R = self._initial_rotation if rotation is None else rotation
        self._reference = (position, R)
        self.impedance.set_target(pin.SE3(R, position), velocity, acceleration)

    def squeeze_setpoint(self, t: float, ramp: float = 0.5) -> float:
        """Squeeze ramps smoothly from 0 to its setpoint over ``ramp`` seconds."""
        return self.params["squeeze"] * min_jerk(t / ramp)[0]

    def push(self, world: MujocoWorld, force: np.ndarray, torque: np.ndarray) -> None:
        self._external = np.concatenate([force, torque])
        world.set_object_wrench(force, torque)

    # ------------------------------------------------------------ logging

    def judged_spring_energy(self, t: float, world: MujocoWorld) -> float:
        """The controller's springs' energy ``V`` [J] (reference, stiffness) at MuJoCo's
        joints, the object placed by the pads as the controller places it (the
        judge's state, updated here): the energy audit's ``V``. The reading the
        tank books from would judge the controller by its own noise, and
        MuJoCo's box pose by a spring the controller does not have where the
        box moves on the pads."""
        judge = self._judge.state
        judge.update_poses(*self._judge_reading(world, judge.grasp), t)  # V: poses alone
        return self.tank.spring_energy(self._judge)

    def judge_grasp(self, t: float, world: MujocoWorld, pads: list[str] | None = None) -> None:
        """Make (``pads``: names, ``None`` all) or release (``[]``) the judge's grasp
        where the controller's is made or released, at MuJoCo's joints now.

        Released first, then read: the object keeps the judge's last estimate
        (where the pads held it), not one from pads that have moved on."""
        judge = self._judge.state
        release = pads is not None and not pads
        if release:
            judge.set_grasp([])
        judge.update(*self._judge_reading(world, judge.grasp), t)
        if not release:
            judge.set_grasp(pads)

    def _judge_reading(self, world: MujocoWorld, grasp: tuple) -> tuple[np.ndarray, np.ndarray]:
        """``(q, v)`` of the judge's state: MuJoCo's joints, noise-free, and the object
        as the controller's kind of object state gives it from them."""
        q, v = world.true_state()
        robot = world.robot
        reading = Measurement(world.time, q[robot.actuated_q], v[robot.actuated_v], _NO_WRENCHES)
        return self._judge_object.estimate(reading, grasp)

    def record(self, t: float, state: State, world: MujocoWorld, controller: Controller) -> dict:
        """What MuJoCo measured and the controller did this cycle, as it is: the
        metrics derive cone margins, slip and squeeze from it after the run
        (:meth:`measured`), so the control loop pays for no more than the copies
        and the judge's poses (:meth:`State.update_poses` at MuJoCo's joints and
        the object estimated from them, on which the controller's springs'
        energy is logged)."""
        R_object, p_object = world.object_frame()
        target_position, target_rotation = self._reference
        wrenches = controller.info.wrenches
        return dict(
            object_position=p_object,
            object_rotation=R_object,
            target_position=target_position,
            target_rotation=target_rotation,
            wrench_measured=world.contact_wrenches(state),
            wrench_qp=wrenches if wrenches.size else self._no_wrenches,
            # origin of each contact frame in its pad's frame: x, y the tangential
            # slip of the pad on the box since the grasp, z its normal offset [m]
            pad_offset=world.pad_offsets(state),
            # orientation of each contact frame in its pad's frame, R_padᵀ R_C:
            # the identity at the grasp, then the pad's rotation on the box
            pad_rotation_offset=world.pad_rotations(state),
            squeeze_setpoint=self.internal.squeeze,
            squeeze_target=self.internal.squeeze_target,
            tank=self.tank.energy,
            spring_energy=self.judged_spring_energy(t, world),
            kinetic_energy=world.kinetic_energy(),
            external=self._external,  # the log copies arrays
        )

    def measured(self, log: Log) -> dict[str, np.ndarray]:
        """Per-cycle grasp quantities derived from the log's MuJoCo measurements.

        Returns:
            ``cone_margin`` ``(N, k)`` [-] of each pad's measured wrench in its
            contact wrench cone (true friction, full pad); ``squeeze`` ``(N,)``
            [N], the mean pad normal force; ``slip`` ``(N, k)`` [m], each pad's
            tangential displacement on the box since the grasp;
            ``rotation_slip`` ``(N, k)`` [rad], the angle by which each pad
            turned on the box since the grasp (:func:`wbc.se3.rotation_angles`).
        """
        wrenches = log["wrench_measured"]
        n, k = wrenches.shape[:2]
        offset = log["pad_offset"]
        return {
            "cone_margin": self._cone_margins(wrenches.reshape(n * k, 6)).reshape(n, k),
            "squeeze": wrenches[:, :, 2].mean(axis=1),
            "slip": np.hypot(offset[:, :, 0], offset[:, :, 1]),
            "rotation_slip": rotation_angles(log["pad_rotation_offset"]),
        }

    def derived(self, log: Log) -> dict[str, tuple[np.ndarray, str]]:
        """The grasp seen from MuJoCo (:meth:`measured`) and the tank's floor, per cycle."""
        measured = self.measured(log)
        return {
            "cone_margin": (measured["cone_margin"], "-"),
            "squeeze_measured": (measured["squeeze"], "N"),
            "slip": (measured["slip"], "m"),
            "rotation_slip": (measured["rotation_slip"], "rad"),
            "tank_floor": (np.full(log.n, self.params["tank_minimum"]), "J"),
        }

    # ------------------------------------------------------------ metrics

    def holding(self, log: Log) -> tuple[np.ndarray, str]:
        """From the end of the squeeze ramp (see :meth:`Scenario.holding`)."""
        return log["t"] >= self.squeeze_time, f"the hold (t >= {self.squeeze_time:g} s)"

    def grasp_metrics(self, log: Log, hold: np.ndarray, holding: str) -> list[Metric]:
        """Metrics every box scenario shares (``hold``: mask of the holding cycles,
        which ``holding`` names; a run with none has its holding metrics not
        applicable, :func:`wbc.metrics.windowed`)."""
        measured = self.measured(log)
        # against what the squeeze row asked for: the setpoint, or the grip reflex's raise
        asked = log["squeeze_target"] if "squeeze_target" in log else log["squeeze_setpoint"]
        squeeze_error = np.abs(measured["squeeze"] - asked) / np.maximum(asked, 1e-9)
        return [
            at_most(
                "slip_max",
                1e3 * float(measured["slip"].max()),
                1.0,
                "mm",
                "largest tangential hand-box displacement since grasp (MuJoCo poses)",
            ),
            windowed(
                at_most(
                    "rotation_slip_max",
                    1e3 * masked_max(measured["rotation_slip"].max(axis=1), hold),
                    5.0,
                    "mrad",
                    "largest hand-box rotation since grasp, any axis, while holding (MuJoCo "
                    "poses): what the pads turned on the box and kept; their rocking while the "
                    "box still rests on the table and the squeeze ramps up is not counted",
                ),
                hold,
                holding,
            ),
            windowed(
                at_least(
                    "cone_margin_min",
                    masked_min(measured["cone_margin"].min(axis=1), hold),
                    0.2,
                    "-",
                    "smallest contact wrench cone margin while holding (MuJoCo contact forces, "
                    "true friction, full pad)",
                ),
                hold,
                holding,
            ),
            windowed(
                at_most(
                    "squeeze_error_max",
                    100.0 * masked_max(squeeze_error, hold),
                    10.0,
                    "%",
                    "largest squeeze error while holding (MuJoCo normal forces), against the "
                    "squeeze asked for (the setpoint, or the grip reflex's target)",
                ),
                hold,
                holding,
            ),
            at_least(
                "tank_min",
                float(log["tank"].min()),
                self.params["tank_minimum"] if self.tank_active else -np.inf,
                "J",
                "lowest tank energy",
            ),
            at_most(
                "energy_audit",
                energy_audit(log, self.params),
                1e-2,
                "J",
                "largest energy the controller put into the storage KE + V beyond the tank's "
                "budget T(0) - T_min: max_t [dKE + dV - W_port] - (T(0) - T_min), KE and "
                "the springs' V at MuJoCo's joints (the object placed by the pads, as the "
                "controller places it); "
                "with the tank off (or a baseline controller) the budget is still counted "
                "(the tank only keeps books)",
            ),
            *controller_metrics(log),
        ]


@functools.lru_cache(maxsize=32)
def arm_scale(description: str, flange: str | None = None) -> float:
    """Reach of an arm over the capsule Panda's (:func:`arm_reach`; 1.0 for it)."""
    if description == CAPSULE_PANDA:
        return 1.0
    arm = build_setup([Arm(description, "a_", flange=flange)], box=None, table=None)
    return arm_reach(arm) / arm_reach(RobotModel.from_mjcf(ASSET, pads=("left",), object_body=None))
