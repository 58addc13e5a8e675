"""wbc: a convex-optimisation whole-body controller for dual-arm grasping.

Each control cycle assembles a QP from stacked tasks (:mod:`wbc.tasks`) and
constraints (:mod:`wbc.constraints`) with the rigid-body terms of one
:class:`State`, solves it with ProxSuite, OSQP or any ``qpsolvers`` backend,
and sends the joint torques to a :class:`World` (MuJoCo here).
"""

import importlib
from typing import Any

from . import _env  # noqa: F401 - first: sets MUJOCO_GL and BLAS threads

# The names below load their module on first use (PEP 562), so that
# `import wbc` -- and with it `wbc --help` -- loads neither MuJoCo, Pinocchio
# nor the compiled kernels until something needs them.
_EXPORTS = {
    "Constraint": "constraint",
    "Equality": "constraint",
    "Inequality": "constraint",
    "InequalityConstraint": "constraint",
    "Controller": "controller",
    "QPController": "controller",
    "StepInfo": "controller",
    "ConfigurationError": "exceptions",
    "NoSolutionFound": "exceptions",
    "StateError": "exceptions",
    "WbcError": "exceptions",
    "Formulation": "formulation",
    "solve_pad_poses": "ik",
    "Context": "layout",
    "Layout": "layout",
    "ObjectEstimator": "estimation",
    "Measurement": "sensing",
    "SensorModel": "sensing",
    "Pad": "model",
    "RobotModel": "model",
    "QuadraticProgram": "qp",
    "simulate": "loop",
    "SolverResult": "solvers",
    "available_solvers": "solvers",
    "make_solver": "solvers",
    "State": "state",
    "AccelerationTask": "task",
    "Objective": "task",
    "Task": "task",
    "MujocoWorld": "world",
    "World": "world",
}


def _version() -> str:
    """The installed distribution's version (the source tree's when not installed)."""
    from importlib import metadata

    try:
        return metadata.version("wbc")
    except metadata.PackageNotFoundError:
        return "0.1.0"


def __getattr__(name: str) -> Any:
    if name == "__version__":
        value: Any = _version()
    elif name in _EXPORTS:
        value = getattr(importlib.import_module(f".{_EXPORTS[name]}", __name__), name)
    else:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted({*globals(), *_EXPORTS, "__version__"})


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
    "Measurement",
    "MujocoWorld",
    "NoSolutionFound",
    "ObjectEstimator",
    "Objective",
    "Pad",
    "QPController",
    "QuadraticProgram",
    "RobotModel",
    "SensorModel",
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
