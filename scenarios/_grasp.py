"""Shared setup, logging and metrics of the dual-arm box scenarios.

Two Panda-like arms hold a box between their pads (``assets/dual_panda.xml``).
The controller is the QP stack of ``wbc``: object impedance, squeeze
regulation, null-space posture and regularisation; contact wrench cones,
minimum normal force, torque limits and an energy tank. With the parameter
``controller`` an analytic baseline of :mod:`wbc.baselines` runs instead
(``constrained_osc``: Mistry–Righetti constrained operational-space control;
``decentralized_impedance``: one Cartesian impedance per arm), built from the
same parameters and driven by the same schedule.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import mujoco
import numpy as np
import pinocchio as pin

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
from wbc.estimation import OBJECT_STATES, make_object_state
from wbc.exceptions import ConfigurationError
from wbc.formulation import Formulation
from wbc.grasp import minimum_squeeze
from wbc.ik import solve_pad_poses
from wbc.log import Log
from wbc.metrics import Metric, at_least, at_most, controller_metrics, masked_max, masked_min
from wbc.model import RobotModel
from wbc.monitor import GraspMonitor, MonitorSettings
from wbc.scenario import Parameter, Scenario
from wbc.sensing import SensorModel
from wbc.solvers import Solver
from wbc.state import State
from wbc.tasks import InternalForce, ObjectImpedance, Posture, Regularization
from wbc.world import MujocoWorld
from wbc.wrench_cone import ConeMargins, contact_wrench_cone, inner_friction_coefficient

ASSET = Path(__file__).resolve().parent / "assets" / "dual_panda.xml"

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

#: Controllers a box scenario can run (parameter ``controller``): the QP stack,
#: the constrained operational-space law and the decentralized per-arm impedance.
CONTROLLERS = ("qp", "constrained_osc", "decentralized_impedance")

COMMON_PARAMETERS = (
    Parameter("object_mass", 1.0, "kg", "mass of the box", minimum=0.01, maximum=20.0),
    Parameter(
        "object_friction",
        0.8,
        "-",
        "friction coefficient of the box (pads and table)",
        minimum=1e-9,
        maximum=3.0,
    ),
    Parameter(
        "object_half_width",
        0.1,
        "m",
        "box half-size between the pads (y)",
        minimum=0.05,
        maximum=0.16,
    ),
    Parameter(
        "squeeze", 30.0, "N", "squeeze setpoint (mean pad normal force)", minimum=0.0, maximum=200.0
    ),
    Parameter(
        "stiffness_translational",
        1000.0,
        "N/m",
        "object impedance stiffness, translation",
        minimum=1e-6,
        maximum=1e4,
    ),
    Parameter(
        "stiffness_rotational",
        30.0,
        "N·m/rad",
        "object impedance stiffness, rotation",
        minimum=1e-6,
        maximum=300.0,
    ),
    Parameter(
        "damping_ratio",
        1.0,
        "-",
        "modal damping ratio of the object impedance",
        minimum=0.0,
        maximum=10.0,
    ),
    Parameter(
        "control_rate",
        1000.0,
        "Hz",
        "control rate (a divisor of the 1 kHz simulation)",
        minimum=10.0,
        maximum=1000.0,
    ),
    Parameter("tank", True, "-", "energy tank on (passivity constraint and gating)"),
    Parameter(
        "joint_limits",
        True,
        "-",
        "joint position and velocity limits as q̈ bounds (wbc.constraints.JointLimits)",
    ),
    Parameter(
        "collision_avoidance",
        False,
        "-",
        "distance dampers between the forearms and hands of the two arms and to the table "
        "(wbc.constraints.CollisionAvoidance)",
    ),
    Parameter("tank_initial", 1.0, "J", "initial tank energy", minimum=0.0, maximum=20.0),
    Parameter("tank_minimum", 0.1, "J", "tank floor T_min", minimum=0.0, maximum=10.0),
    Parameter(
        "friction_safety",
        0.9,
        "-",
        "safety factor on the inscribed friction pyramid",
        minimum=0.1,
        maximum=1.0,
    ),
    Parameter(
        "posture_stiffness", 25.0, "1/s²", "null-space posture gain", minimum=0.0, maximum=400.0
    ),
    Parameter(
        "cone_model",
        "wrench_cone",
        "-",
        "pad contact model of the QP: coupled 16-row wrench cone or plain friction pyramid",
        choices=("wrench_cone", "friction_pyramid"),
    ),
    Parameter(
        "controller",
        "qp",
        "-",
        "controller: the whole-body QP or an analytic baseline (wbc.baselines) built from the "
        "same parameters",
        choices=CONTROLLERS,
    ),
    Parameter(
        "deadline",
        0.0,
        "s",
        "CPU time budget of one QP solve, past which the cycle falls back; 0: the control period",
        minimum=0.0,
        maximum=1.0,
    ),
    Parameter(
        "object_state",
        "estimated",
        "-",
        "object pose and twist the controller gets: from the pads' kinematics since the grasp "
        "(a robot) or MuJoCo's (ground truth, for comparison)",
        choices=OBJECT_STATES,
    ),
    Parameter(
        "joint_noise_q",
        0.0,
        "rad",
        "standard deviation of the measured joint position noise",
        minimum=0.0,
        maximum=0.05,
    ),
    Parameter(
        "joint_noise_v",
        0.0,
        "rad/s",
        "standard deviation of the measured joint velocity noise",
        minimum=0.0,
        maximum=1.0,
    ),
    Parameter(
        "ft_noise",
        0.0,
        "N",
        "standard deviation of the pad F/T force noise (moments: 0.02 m times it, in N·m)",
        minimum=0.0,
        maximum=20.0,
    ),
    Parameter(
        "sensor_delay",
        0,
        "cycles",
        "control cycles between sampling the sensors and the controller's reading",
        minimum=0,
        maximum=50,
    ),
    Parameter(
        "encoder_resolution",
        0.0,
        "rad",
        "step of the joint position encoders (0: exact)",
        minimum=0.0,
        maximum=0.01,
    ),
    Parameter("monitor", True, "-", "grasp monitor on: events while running (wbc.monitor)"),
    Parameter(
        "monitor_ft",
        False,
        "-",
        "the monitor reads pad F/T sensors (ideal: MuJoCo's contact wrenches); off: joints only",
    ),
    Parameter(
        "sim_mass_scale",
        1.0,
        "-",
        "box mass and inertia in the simulation only, times object_mass (controller: nominal)",
        minimum=0.1,
        maximum=10.0,
    ),
    Parameter(
        "sim_friction_scale",
        1.0,
        "-",
        "box friction in the simulation only, times object_friction (controller: nominal)",
        minimum=0.01,
        maximum=3.0,
    ),
    Parameter(
        "torque_limit_scale",
        1.0,
        "-",
        "actuator torque limits (simulation and controller), times the model's",
        minimum=0.05,
        maximum=1.0,
    ),
)


def min_jerk(s: float) -> tuple[float, float, float]:
    """Minimum-jerk profile on ``s ∈ [0, 1]``: value, first and second derivative (per unit s)."""
    s = min(max(s, 0.0), 1.0)
    return (
        10 * s**3 - 15 * s**4 + 6 * s**5,
        30 * s**2 - 60 * s**3 + 30 * s**4,
        60 * s - 180 * s**2 + 120 * s**3,
    )


class GraspScenario(Scenario):
    """Base of the box scenarios: builds the scene, the stack and the grasp log."""

    parameters = COMMON_PARAMETERS
    units = {
        "object_position": "m",
        "object_rotation": "-",
        "target_position": "m",
        "target_rotation": "-",
        "wrench_measured": "N, N·m (contact frame)",
        "wrench_qp": "N, N·m (contact frame)",
        "pad_offset": "m",
        "squeeze_setpoint": "N",
        "tank": "J",
        "spring_energy": "J",
        "kinetic_energy": "J",
        "external": "N, N·m (world)",
    }
    #: Phases in which the grasp is "holding" (metrics windows), set by subclasses.
    hold_start: float = 0.5

    def check(self) -> None:
        p = self.params
        mu_tilde = inner_friction_coefficient(
            p["object_friction"], n_facets=4, safety=p["friction_safety"]
        )
        s_min = minimum_squeeze(p["object_mass"], mu_tilde)
        if p["squeeze"] < s_min:
            raise ConfigurationError(
                f"squeeze = {p['squeeze']:.3g} N cannot hold the box: with mass "
                f"{p['object_mass']:.3g} kg and inner friction {mu_tilde:.3g} it needs at least "
                f"{s_min:.3g} N per pad"
            )
        if p["tank_minimum"] >= p["tank_initial"]:
            raise ConfigurationError(
                f"tank_minimum = {p['tank_minimum']!r} J must be below tank_initial = "
                f"{p['tank_initial']!r} J"
            )
        steps = 1000.0 / p["control_rate"]
        if abs(steps - round(steps)) > 1e-9:
            raise ConfigurationError(
                f"control_rate = {p['control_rate']!r} Hz must divide the 1000 Hz simulation rate"
            )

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

    def build_robot(self) -> RobotModel:
        return RobotModel.from_mjcf(ASSET, edit=self.edit_model)

    def edit_simulation(self, robot: RobotModel) -> None:
        """Apply the simulation-only parameters to the MuJoCo model, after the
        controller's (Pinocchio) model was read from it: the box's mass and
        friction differ from what the controller knows; the torque limits are
        scaled for both."""
        p = self.params
        m = robot.mj_model
        body = m.body(robot.object_body).id
        m.body_mass[body] *= p["sim_mass_scale"]
        m.body_inertia[body] *= p["sim_mass_scale"]
        m.geom_friction[m.geom("box").id, 0] *= p["sim_friction_scale"]
        scale = p["torque_limit_scale"]
        if scale != 1.0:
            robot.torque_limit *= scale
            m.actuator_ctrlrange[robot.actuator_ids] *= scale

    def initial_configuration(self, robot: RobotModel) -> np.ndarray:
        """Pads on the box's ±y faces (0.05 mm inside), box resting on the table."""
        q0 = robot.neutral()
        cm = robot.coordinates
        for k, name in enumerate(("left", "right")):
            q0[cm.joint_q_pin[7 * k : 7 * (k + 1)]] = ARM_GUESS[name]
        m = robot.mj_model
        box = m.body(robot.object_body)
        centre = m.body_pos[box.id].copy()
        half = m.geom_size[m.geom("box").id]
        targets = {}
        for name, side in (("left", 1.0), ("right", -1.0)):
            z_axis = np.array([0.0, -side, 0.0])
            x_axis = PAD_X_AXIS[name]
            R = np.column_stack([x_axis, np.cross(z_axis, x_axis), z_axis])
            p = centre + np.array([0.0, side * (half[1] - 5e-5), 0.0])
            targets[name] = pin.SE3(R, p)
        return solve_pad_poses(robot, targets, q0)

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
        self.internal = InternalForce(0.0)
        posture = Posture(p["posture_stiffness"], null_space_of=[self.impedance])
        self.tank = EnergyTank(
            [self.impedance],
            initial=p["tank_initial"],
            minimum=p["tank_minimum"],
            maximum=max(2.0, 2 * p["tank_initial"]),
            enabled=p["tank"],
        )
        self.cone = ContactWrenchCone(
            p["object_friction"], friction_safety=p["friction_safety"], model=p["cone_model"]
        )
        return QPController(
            robot,
            [self.impedance, self.internal, posture, Regularization()],
            [
                self.cone,
                NormalForceLimits(1.0),
                TorqueLimits(),
                *([JointLimits()] if p["joint_limits"] else []),
                *([CollisionAvoidance(COLLISION_PAIRS)] if p["collision_avoidance"] else []),
                self.tank,
            ],
            solver=solver,
            dt=1.0 / p["control_rate"],
            deadline=p["deadline"] or None,  # 0: the control period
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
        self.initial_object = state.T_world_object.copy()  # type: ignore[union-attr]
        self._initial_rotation = self.initial_object.rotation.copy()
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
        # the judge's state: MuJoCo's (q, v), the pads fixed to the box where they truly
        # are, on which the log evaluates the springs' energy (the energy audit)
        judge = State(robot)
        judge.update(*world.true_state(), 0.0)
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
        wrenches when ``monitor_ft`` is on. A baseline has no requested-target
        record or cone: its monitor watches slip, pads and fallbacks."""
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
            sensor=world.contact_wrenches if p["monitor_ft"] else None,
        )

    # ------------------------------------------------------------ schedule helpers

    def set_reference(
        self,
        position: np.ndarray,
        velocity: np.ndarray | None = None,
        acceleration: np.ndarray | None = None,
    ) -> None:
        """Ask the object impedance for the box at ``position`` [m] in its initial
        orientation, with twist ``velocity`` and its derivative ``acceleration``
        ``(6,)`` (world frame); the log records what was asked."""
        R = self._initial_rotation
        self._reference = (position, R)
        self.impedance.set_target(pin.SE3(R, position), velocity, acceleration)

    def squeeze_setpoint(self, t: float, ramp: float = 0.5) -> float:
        """Squeeze ramps smoothly from 0 to its setpoint over ``ramp`` seconds."""
        return self.params["squeeze"] * min_jerk(t / ramp)[0]

    def push(self, world: MujocoWorld, force: np.ndarray, torque: np.ndarray) -> None:
        self._external = np.concatenate([force, torque])
        world.set_object_wrench(force, torque)

    # ------------------------------------------------------------ logging

    def record(self, t: float, state: State, world: MujocoWorld, controller: Controller) -> dict:
        """What MuJoCo measured and the controller did this cycle, as it is: the
        metrics derive cone margins, slip and squeeze from it after the run
        (:meth:`measured`), so the control loop pays for no more than the copies
        and the judge's state (one :meth:`State.update` at MuJoCo's ``(q, v)``,
        on which the controller's springs' energy is logged)."""
        R_object, p_object = world.object_frame()
        target_position, target_rotation = self._reference
        wrenches = controller.info.wrenches
        self._judge.state.update(*world.true_state(), t)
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
            squeeze_setpoint=self.internal.squeeze,
            tank=self.tank.energy,
            # the controller's springs (reference, stiffness) at MuJoCo's state: the
            # reading the tank books from would judge the controller by its own noise
            spring_energy=self.tank.spring_energy(self._judge),
            kinetic_energy=world.kinetic_energy(),
            external=self._external,  # the log copies arrays
        )

    def measured(self, log: Log) -> dict[str, np.ndarray]:
        """Per-cycle grasp quantities derived from the log's MuJoCo measurements.

        Returns:
            ``cone_margin`` ``(N, k)`` [-] of each pad's measured wrench in its
            contact wrench cone (true friction, full pad); ``squeeze`` ``(N,)``
            [N], the mean pad normal force; ``slip`` ``(N, k)`` [m], each pad's
            tangential displacement on the box since the grasp.
        """
        wrenches = log["wrench_measured"]
        n, k = wrenches.shape[:2]
        offset = log["pad_offset"]
        return {
            "cone_margin": self._cone_margins(wrenches.reshape(n * k, 6)).reshape(n, k),
            "squeeze": wrenches[:, :, 2].mean(axis=1),
            "slip": np.hypot(offset[:, :, 0], offset[:, :, 1]),
        }

    def derived(self, log: Log) -> dict[str, tuple[np.ndarray, str]]:
        """The grasp seen from MuJoCo (:meth:`measured`) and the tank's floor, per cycle."""
        measured = self.measured(log)
        return {
            "cone_margin": (measured["cone_margin"], "-"),
            "squeeze_measured": (measured["squeeze"], "N"),
            "slip": (measured["slip"], "m"),
            "tank_floor": (np.full(log.n, self.params["tank_minimum"]), "J"),
        }

    # ------------------------------------------------------------ metrics

    def grasp_metrics(self, log: Log, hold: np.ndarray) -> list[Metric]:
        """Metrics every box scenario shares (``hold``: mask of the holding cycles)."""
        measured = self.measured(log)
        squeeze_error = np.abs(measured["squeeze"] - log["squeeze_setpoint"]) / np.maximum(
            log["squeeze_setpoint"], 1e-9
        )
        return [
            at_most(
                "slip_max",
                1e3 * float(measured["slip"].max()),
                1.0,
                "mm",
                "largest tangential hand-box displacement since grasp (MuJoCo poses)",
            ),
            at_least(
                "cone_margin_min",
                masked_min(measured["cone_margin"].min(axis=1), hold),
                0.2,
                "-",
                "smallest contact wrench cone margin while holding (MuJoCo contact forces, "
                "true friction, full pad)",
            ),
            at_most(
                "squeeze_error_max",
                100.0 * masked_max(squeeze_error, hold),
                10.0,
                "%",
                "largest squeeze error while holding (MuJoCo normal forces)",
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
                "the springs' V at MuJoCo's state; "
                "with the tank off (or a baseline controller) the budget is still counted "
                "(the tank only keeps books)",
            ),
            *controller_metrics(log),
        ]


def port_work(log: Log) -> np.ndarray:
    """Cumulative work [J] of the external wrench on the box, from MuJoCo poses."""
    ext = log["external"]
    dp = np.diff(log["object_position"], axis=0)
    R = log["object_rotation"]
    dtheta = np.array([pin.log3(R[k + 1] @ R[k].T) for k in range(len(R) - 1)])
    power = np.einsum("ij,ij->i", ext[:-1, :3], dp) + np.einsum("ij,ij->i", ext[:-1, 3:], dtheta)
    return np.concatenate([[0.0], np.cumsum(power)])


def energy_audit(log: Log, params: dict[str, Any]) -> float:
    """``max_t [ΔKE + ΔV − W_port](t) − (T(0) − T_min)`` [J]: ≤ 0 for a passive controller."""
    storage = log["kinetic_energy"] + log["spring_energy"]
    injected = storage - storage[0] - port_work(log)
    return float(np.max(injected) - (params["tank_initial"] - params["tank_minimum"]))
