"""Baselines: the analytic interaction controllers of the seeds.

Each is a sibling of :class:`wbc.controller.QPController` behind the same
:class:`wbc.controller.Controller` interface: state in
(:class:`wbc.state.State`), joint torques out, with the same safety contract
(:meth:`~wbc.controller.Controller.step`: finite, within the torque limits,
safe fallback) and therefore the same log and metrics in
:func:`wbc.loop.simulate`. They read every rigid-body term from the
state and solve no QP, so they show what the whole-body QP adds.
"""

from __future__ import annotations

# --- single arm: joint PD, Hogan impedance, stiffness control, Khatib OSC (seeds 000-003)
from .impedance import CartesianImpedance, JointImpedance
from .joint_pd import JointPD, scaled_mass_model
from .operational_space import (
    OperationalSpace,
    OperationalSpaceTerms,
    PadController,
    PadTerms,
    operational_space_terms,
    pad_terms,
)
from .stiffness import StiffnessControl

# --- end single arm
# isort: split

# --- dual-arm grasp, force control, 1-DoF interaction (seeds 000-003)
from .admittance import Admittance, second_order_response
from .constrained_osc import ConstrainedOSC, constrained_dynamics
from .decentralized import DecentralizedImpedance, PadSprings
from .force import ContactForceSensor, ExplicitForce, ForceIntegrator, Sensor, terminal_velocity
from .grasp_law import GraspLaw, ObjectReference, SqueezeSetpoint
from .hybrid import HybridForcePosition
from .interaction_1dof import (
    PDPosition,
    PIPosition,
    envelope_growth_rate,
    pi_closed_loop_poles,
    pi_stability_limit,
)

# --- end dual-arm grasp, force control, 1-DoF interaction

__all__ = [
    # --- single arm
    "CartesianImpedance",
    "JointImpedance",
    "JointPD",
    "OperationalSpace",
    "OperationalSpaceTerms",
    "PadController",
    "PadTerms",
    "StiffnessControl",
    "operational_space_terms",
    "pad_terms",
    "scaled_mass_model",
    # --- end single arm
    # --- dual-arm grasp, force control, 1-DoF interaction
    "Admittance",
    "ConstrainedOSC",
    "GraspLaw",
    "ContactForceSensor",
    "DecentralizedImpedance",
    "ExplicitForce",
    "ForceIntegrator",
    "HybridForcePosition",
    "ObjectReference",
    "PDPosition",
    "PIPosition",
    "PadSprings",
    "Sensor",
    "SqueezeSetpoint",
    "constrained_dynamics",
    "envelope_growth_rate",
    "pi_closed_loop_poles",
    "pi_stability_limit",
    "second_order_response",
    "terminal_velocity",
    # --- end dual-arm grasp, force control, 1-DoF interaction
]
