"""The parameters every box scenario shares (``wbc list`` shows them with their
units and ranges): the robot and the box, the controller's stack and gains,
the sensing model, the fault knobs of the simulation, the monitor, the grip
reflex and force feedback. ``_grasp.GraspScenario`` reads them; a scenario
adds its own schedule's parameters after them.
"""

from __future__ import annotations

from wbc.estimation import OBJECT_STATES
from wbc.robots import ROBOTS
from wbc.scenario import Parameter
from wbc.sim_contacts import FRICTION_TIMECONST

#: Controllers a box scenario can run (parameter ``controller``): the QP stack,
#: the constrained operational-space law and the decentralized per-arm impedance.
CONTROLLERS = ("qp", "constrained_osc", "decentralized_impedance")

#: The default robot: the hand-written MJCF of two capsule Pandas (``ASSET``).
CAPSULE_PANDA = "panda_capsule"

COMMON_PARAMETERS = (
    Parameter(
        "robot",
        CAPSULE_PANDA,
        "-",
        f"the two arms: {CAPSULE_PANDA} (assets/dual_panda.xml), a robot of `wbc list` "
        f"({', '.join(ROBOTS)}; needs example-robot-data) or a URDF/MJCF file (set flange)",
    ),
    Parameter("flange", "", "-", "flange body of a robot file (robot=PATH); named robots know it"),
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
        "squeeze",
        30.0,
        "N",
        "squeeze setpoint (mean pad normal force); auto: from the mass, the friction and the "
        "planned accelerations (scenarios/_requests.py)",
        minimum=0.0,
        maximum=200.0,
        keywords=("auto",),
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
    Parameter(
        "contact_stiffness",
        0.0,
        "1/s²",
        "Baumgarte gain K_p of the no-slip rows on the pad drift since the grasp "
        "(0: damping only, wbc.formulation.Formulation)",
        minimum=0.0,
        maximum=1e4,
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
        "CPU time budget of one QP solve, past which the cycle falls back; 0: the control "
        "period; none: no budget (the solve runs to its iteration caps, alike on any machine)",
        minimum=0.0,
        maximum=1.0,
        keywords=("none",),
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
    Parameter(
        "preflight",
        True,
        "-",
        "refuse a request the plan shows infeasible before the run (squeeze, torques, reach; "
        "scenarios/_requests.py); off: run it anyway, as a fault",
    ),
    Parameter("monitor", True, "-", "grasp monitor on: events while running (wbc.monitor)"),
    Parameter(
        "monitor_ft",
        True,
        "-",
        "the monitor also reads the pads' F/T sensors (their load taken out, wbc.pad_load), "
        "where every pad has one; off: joints only",
    ),
    Parameter(
        "force_feedback",
        False,
        "-",
        "the QP closes the squeeze and internal wrenches on the pads' F/T readings "
        "(wbc.force_control; the cone bounds the predicted real wrench); off: open loop",
    ),
    Parameter(
        "grip_reflex",
        True,
        "-",
        "grip reflex: the QP's squeeze target rises at once to what the pads' measured load "
        "needs (F/T, friction_safety times the friction, margin 0.2), up to "
        "reflex_max_squeeze, and decays back with 0.5 s (wbc.grip_reflex); only where every "
        "pad has an F/T sensor and the controller is the QP; off: the target is the setpoint",
    ),
    Parameter(
        "reflex_max_squeeze",
        80.0,
        "N",
        "largest squeeze the grip reflex asks for",
        minimum=1.0,
        maximum=200.0,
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
        "sim_friction_timeconst",
        FRICTION_TIMECONST,
        "s",
        "time constant of MuJoCo's pad-box friction (wbc.sim_contacts): longer, the held box "
        "creeps in proportion to it",
        minimum=0.002,
        maximum=0.1,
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
