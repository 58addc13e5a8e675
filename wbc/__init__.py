"""wbc: a convex-optimisation whole-body controller for dual-arm grasping.

Each control cycle assembles a QP from stacked tasks (:mod:`wbc.tasks`) and
constraints (:mod:`wbc.constraints`) with the rigid-body terms of one
:class:`State`, solves it with ProxSuite, OSQP or any ``qpsolvers`` backend,
and sends the joint torques to a :class:`World` (MuJoCo here).
"""

from . import _env  # noqa: F401 - first: sets MUJOCO_GL and BLAS threads
from .constraint import Constraint, Equality, Inequality, InequalityConstraint
from .controller import Controller, QPController, StepInfo
from .exceptions import ConfigurationError, NoSolutionFound, StateError, WbcError
from .formulation import Formulation
from .ik import solve_pad_poses
from .layout import Context, Layout
from .model import Pad, RobotModel
from .qp import QuadraticProgram
from .scenario import simulate
from .solvers import SolverResult, available_solvers, make_solver
from .state import State
from .task import AccelerationTask, Objective, Task
from .world import MujocoWorld, World

__version__ = "0.1.0"

__all__ = [
    "AccelerationTask",
    "ConfigurationError",
    "Constraint",
    "Context",
    "Controller",
    "Equality",
    "Formulation",
    "Inequality",
    "InequalityConstraint",
    "Layout",
    "MujocoWorld",
    "NoSolutionFound",
    "Objective",
    "Pad",
    "QPController",
    "QuadraticProgram",
    "RobotModel",
    "SolverResult",
    "State",
    "StateError",
    "StepInfo",
    "Task",
    "WbcError",
    "World",
    "available_solvers",
    "make_solver",
    "simulate",
    "solve_pad_poses",
]
