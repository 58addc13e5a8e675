"""Exceptions raised by wbc.

Every error that wbc raises on purpose derives from :class:`WbcError`, so a
caller can catch them all at once. Messages name the offending value.
"""

from __future__ import annotations

from typing import Any


class WbcError(Exception):
    """Base class of every exception raised by wbc."""


class ConfigurationError(WbcError, ValueError):
    """A parameter, gain, frame or model description is invalid."""


class StateError(WbcError, ValueError):
    """A robot state is malformed (wrong shape, NaN, inf)."""


class NoSolutionFound(WbcError):
    """A QP solver did not return an acceptable solution.

    Attributes:
        solver: Name of the backend.
        status: Status string reported by the backend.
        problem: The problem that failed, kept for debugging.
    """

    def __init__(self, solver: str, status: str, problem: Any = None) -> None:
        super().__init__(f"QP solver {solver!r} found no acceptable solution (status: {status})")
        self.solver = solver
        self.status = status
        self.problem = problem
