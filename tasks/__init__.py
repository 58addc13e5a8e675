"""Tasks of the whole-body QP: weighted least-squares terms on ``x = (q̈, λ)``."""

from wbc.task import pose_error

from .frame_pose import PadPose
from .internal_force import InternalForce
from .object_impedance import ObjectImpedance
from .posture import Posture
from .regularization import Regularization
from .repulsive_potential import CollisionPotential, JointLimitPotential

__all__ = [
    "CollisionPotential",
    "InternalForce",
    "JointLimitPotential",
    "ObjectImpedance",
    "PadPose",
    "Posture",
    "Regularization",
    "pose_error",
]
