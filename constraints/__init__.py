"""Constraints of the whole-body QP: rows on ``x = (q̈, λ)``."""

from .collision_avoidance import CollisionAvoidance
from .contact_wrench_cone import ContactWrenchCone
from .energy_tank import EnergyTank, Spring
from .joint_limits import JointLimits
from .normal_force import NormalForceLimits
from .torque_limits import TorqueLimits

__all__ = [
    "CollisionAvoidance",
    "ContactWrenchCone",
    "EnergyTank",
    "JointLimits",
    "NormalForceLimits",
    "Spring",
    "TorqueLimits",
]
