"""Fault injectors for tests: a solver outage, a garbage solution, a non-finite state.

Small and public, for the fault matrix (``wbc faults``) and the fallback's
tests. Each injector acts in a window of time read from a ``clock`` (a
callable returning the current time [s], e.g. ``lambda: state.t``), so that it
works in any loop:

- :class:`SolverOutage`: a :class:`~wbc.solvers.Solver` that fails (status
  ``"outage"``, NaN ``x``) while the clock is in ``[start, start + duration)``
  and passes every other solve to its backend;
- :class:`GarbageSolution`: one that returns, in its window, the backend's
  result with ``x`` replaced by a point that violates the problem
  (``x + offset``), still reported as solved with the backend's residuals (a
  lying backend);
- :class:`NaNState`: called on the :class:`~wbc.state.State` right before
  the controller's step (e.g. from a scenario's ``on_tick``), it makes the
  state's ``q`` and ``v`` NaN for ``cycles`` calls from ``start`` on. The
  next :meth:`State.update` overwrites them: MuJoCo never sees the NaN.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import replace

import numpy as np

from .exceptions import ConfigurationError
from .qp import QuadraticProgram
from .solvers import Solver, SolverResult


def _check_window(start: float, length: float, name: str) -> None:
    if not (np.isfinite(start) and np.isfinite(length) and length >= 0):
        raise ConfigurationError(
            f"fault window needs a finite start and {name} >= 0, got start={start!r}, "
            f"{name}={length!r}"
        )


class _Faulty(Solver):
    """A backend wrapped by a fault in a time window (shared by the solver faults)."""

    def __init__(
        self, backend: Solver, *, start: float, duration: float, clock: Callable[[], float]
    ) -> None:
        if not isinstance(backend, Solver):
            raise ConfigurationError(
                f"backend must be a wbc.solvers.Solver, got {type(backend).__name__}"
            )
        _check_window(start, duration, "duration")
        super().__init__(feasibility_tol=backend.feasibility_tol)
        self.backend = backend
        self.name = backend.name
        self.start, self.duration, self.clock = float(start), float(duration), clock
        #: Solves the fault changed.
        self.faults = 0

    def active(self) -> bool:
        """Whether the clock is in the fault's window."""
        t = self.clock()
        return self.start <= t < self.start + self.duration

    def primal_tolerance(self, qp: QuadraticProgram) -> float:
        return self.backend.primal_tolerance(qp)

    def reset(self) -> None:
        self.backend.reset()

    def _backend_solve(self, qp: QuadraticProgram) -> SolverResult:
        self.backend.budget = self.budget
        return self.backend.solve(qp)


class SolverOutage(_Faulty):
    """A backend that fails in ``[start, start + duration)`` of ``clock`` (status ``"outage"``).

    Args:
        backend: The solver to wrap.

    Keyword Args:
        start: Start of the outage [s].
        duration: Its length [s], ``≥ 0``.
        clock: The current time [s].
    """

    def solve(self, qp: QuadraticProgram) -> SolverResult:
        if not self.active():
            return self._backend_solve(qp)
        self.faults += 1
        nan = np.full(qp.n, np.nan)
        return self._result(qp, nan, np.zeros(qp.n_eq), np.zeros(qp.n_in), "outage", -1, 0.0)


class GarbageSolution(_Faulty):
    """A backend whose solutions in the window are ``x + offset``, reported as solved.

    Args:
        backend: The solver to wrap.

    Keyword Args:
        start: Start of the window [s].
        duration: Its length [s], ``≥ 0``.
        clock: The current time [s].
        offset: Added to every entry of ``x`` (its units: m/s², N, N·m).
    """

    def __init__(
        self,
        backend: Solver,
        *,
        start: float,
        duration: float,
        clock: Callable[[], float],
        offset: float = 1.0,
    ) -> None:
        super().__init__(backend, start=start, duration=duration, clock=clock)
        if not np.isfinite(offset) or offset == 0:
            raise ConfigurationError(f"offset must be finite and nonzero, got {offset!r}")
        self.offset = float(offset)

    def solve(self, qp: QuadraticProgram) -> SolverResult:
        result = self._backend_solve(qp)
        if not self.active():
            return result
        self.faults += 1
        return replace(result, x=result.x + self.offset, success=True, status="solved")


class NaNState:
    """Make a state's ``q`` and ``v`` NaN for ``cycles`` calls from time ``start`` on.

    Call it with the :class:`~wbc.state.State` after :meth:`State.update` and
    before the controller's step; it returns whether it corrupted this one.

    Keyword Args:
        start: Time [s] (``state.t``) of the first corrupted cycle.
        cycles: How many cycles, ``≥ 0``.
    """

    def __init__(self, *, start: float, cycles: int) -> None:
        _check_window(start, cycles, "cycles")
        self.start, self.cycles = float(start), int(cycles)
        #: Cycles corrupted so far.
        self.faults = 0

    def __call__(self, state) -> bool:  # noqa: ANN001 - a wbc.state.State
        if state.t < self.start or self.faults >= self.cycles:
            return False
        self.faults += 1
        state.q = np.full(state.q.shape, np.nan)
        state.v = np.full(state.v.shape, np.nan)
        return True
