"""Backends by name: :func:`make_solver`, :func:`available_solvers`, :func:`check_solver`."""

from __future__ import annotations

import importlib.util
from collections.abc import Sequence
from typing import Any

from ..exceptions import ConfigurationError
from .base import Solver
from .daqp_ import DaqpSolver
from .osqp_ import OSQPSolver
from .proxsuite_ import ProxSuiteSolver
from .qpsolvers_ import QpsolversSolver
from .shortcut import ActiveSetShortcut

#: The backends wbc drives itself (the others go through qpsolvers).
DIRECT = ("proxsuite", "osqp", "daqp")


def _installed(module: str) -> bool:
    return importlib.util.find_spec(module) is not None


def available_solvers(qpsolvers_backends: Sequence[str] | None = None) -> list[str]:
    """Installed backend names: ``"proxsuite"``, ``"osqp"`` and ``"daqp"`` (direct) first,
    then qpsolvers' others.

    Args:
        qpsolvers_backends: ``qpsolvers.available_solvers`` as read elsewhere
            (``wbc list`` reads it in a second process); ``None``: import
            qpsolvers here, if it is installed.

    Returns:
        Names accepted by :func:`make_solver`.
    """
    names = [name for name in DIRECT if _installed(name)]
    if qpsolvers_backends is None and _installed("qpsolvers"):
        import qpsolvers

        qpsolvers_backends = qpsolvers.available_solvers
    names += [s for s in sorted(qpsolvers_backends or ()) if s not in names]
    return names


def check_solver(name: str) -> None:
    """Raise :class:`ConfigurationError` unless ``name`` is in :func:`available_solvers`.

    The message names ``name`` and lists the available backends. An installed
    direct backend is accepted without importing qpsolvers, which imports
    every backend it finds (about 0.3 s at each start).
    """
    if name in DIRECT and _installed(name):
        return
    available = available_solvers()
    if name not in available:
        raise ConfigurationError(
            f"Unknown QP solver {name!r}; available: {', '.join(available) or 'none'}"
        )


def make_solver(name: str = "proxsuite", *, shortcut: bool = True, **options: Any) -> Solver:
    """Create a QP backend by name.

    Args:
        name: ``"proxsuite"`` (persistent dense ProxQP), ``"osqp"`` (persistent
            OSQP), ``"daqp"`` (persistent DAQP model) or any other name in
            :func:`available_solvers` (qpsolvers).
        shortcut: Put the backend behind :class:`ActiveSetShortcut` (the
            default); ``False`` returns the backend alone, which then solves
            every problem.
        **options: Keyword options of :class:`ProxSuiteSolver`,
            :class:`OSQPSolver`, :class:`DaqpSolver` or :class:`QpsolversSolver`.

    Returns:
        A fresh solver with no warm start.

    Raises:
        ConfigurationError: If ``name`` is unknown or not installed (the message
            lists the available names), or an option is invalid.
    """
    check_solver(name)
    backend: Solver
    if name == "proxsuite":
        backend = ProxSuiteSolver(**options)
    elif name == "osqp":
        backend = OSQPSolver(**options)
    elif name == "daqp":
        backend = DaqpSolver(**options)
    else:
        backend = QpsolversSolver(name, **options)
    return ActiveSetShortcut(backend) if shortcut else backend
