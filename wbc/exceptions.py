"""Exceptions raised by wbc.

Every error that wbc raises on purpose derives from :class:`WbcError`, so a
caller can catch them all at once. Messages name the offending value.
"""

from __future__ import annotations

import math
import numbers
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


def check_interval(
    name: str,
    value: Any,
    low: float,
    high: float,
    unit: str = "",
    brackets: str = "[]",
    *,
    prefix: str = "",
) -> float:
    """``value`` as a float if it lies in the interval from ``low`` to ``high``.

    ``brackets`` is two of ``[ ( ] )``: closed or open at each end. A value
    must be finite, except ``+inf`` where the interval is closed at
    ``high = inf``.

    Raises:
        ConfigurationError: ``"{prefix}{name} = {value!r} {unit} is outside
            {interval} {unit}"`` (without the units when ``unit`` is empty),
            also for a value that is not a number.
    """
    try:
        v = float(value)
    except (TypeError, ValueError):
        v = math.nan
    above = v > low if brackets[0] == "(" else v >= low
    below = v < high if brackets[1] == ")" else v <= high
    finite = math.isfinite(v) or (v == high == math.inf and brackets[1] == "]")
    if not (finite and above and below):
        u = f" {unit}" if unit else ""
        raise ConfigurationError(
            f"{prefix}{name} = {value!r}{u} is outside "
            f"{brackets[0]}{low:g}, {high:g}{brackets[1]}{u}"
        )
    return v


def check_count(name: str, value: Any, low: int, unit: str = "", *, prefix: str = "") -> int:
    """``value`` as an int if it is a whole number ``>= low``: an int, a NumPy
    integer or a float without a fraction (``2.0``, as a parsed setting gives),
    never a bool.

    Raises:
        ConfigurationError: ``"{prefix}{name} = {value!r} must be an integer >=
            {low} ({unit})"`` (without the unit when ``unit`` is empty).
    """
    whole = (
        isinstance(value, numbers.Real)
        and not isinstance(value, bool)
        and float(value).is_integer()  # False for inf and NaN
    )
    if not (whole and value >= low):
        u = f" ({unit})" if unit else ""
        raise ConfigurationError(f"{prefix}{name} = {value!r} must be an integer >= {low}{u}")
    return int(value)
