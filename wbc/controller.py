"""Controllers: state in, joint torques out, with one safety contract.

Every controller (the QP whole-body controller here, the analytic laws in
:mod:`wbc.baselines`) derives from :class:`Controller`, whose :meth:`~Controller.step`
wraps the law's :meth:`~Controller.compute` and guarantees that the torque it
returns is finite and within the actuator limits. On any failure (solver,
NaN, exception in the law) it returns the safe torque, gravity compensation
plus joint damping, and says so in :attr:`Controller.info`.
"""

from __future__ import annotations

import abc
import time
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from .constraint import Constraint
from .exceptions import ConfigurationError, NoSolutionFound, WbcError
from .formulation import Assembly, Formulation
from .jit import kernel, warm_up, warms
from .model import RobotModel
from .solvers import Solver, SolverResult, make_solver
from .state import State
from .task import Task

#: Defaults of :class:`StepInfo`'s solution fields for laws without them (read-only, shared).
_NO_QDD = np.zeros(0)
_NO_WRENCHES = np.zeros((0, 6))
_NO_QDD.flags.writeable = _NO_WRENCHES.flags.writeable = False

#: The base constraint's ``after_step``, which does nothing (a task may have none).
_NO_HOOK = Constraint.after_step


@dataclass(slots=True)
class StepInfo:
    """What one control step did.

    Attributes:
        tau: Torques sent, actuator order ``(na,)`` [N·m].
        fallback: Whether the safe torque was sent instead of the law's.
        reason: Why the fallback was taken (empty otherwise).
        clipped: Largest amount [N·m] by which the law's torque exceeded a
            limit before clipping (0 when within limits).
        success: Whether the law (and its solver) succeeded.
        status: Solver status (``"n/a"`` for analytic laws).
        iterations: Solver iterations (``-1`` if none, ``0`` when the
            solver's certified active-set guess served the solve).
        shortcut: Whether that guess served the solve
            (:class:`~wbc.solvers.ActiveSetShortcut`).
        primal_residual, dual_residual, duality_gap: KKT residuals of the solve.
        qdd: Accelerations of the solution ``(nv,)`` (empty for analytic laws).
        wrenches: Contact wrenches of the solution, ``(k, 6)`` in contact frames.
        t_assembly: Time spent assembling the QP [s].
        t_solve: Time spent in the solver [s].
        t_step: Total time of :meth:`Controller.step` [s].
    """

    tau: np.ndarray
    fallback: bool = False
    reason: str = ""
    clipped: float = 0.0
    success: bool = True
    status: str = "n/a"
    iterations: int = -1
    shortcut: bool = False
    primal_residual: float = 0.0
    dual_residual: float = 0.0
    duality_gap: float = 0.0
    qdd: np.ndarray = field(default_factory=lambda: _NO_QDD)
    wrenches: np.ndarray = field(default_factory=lambda: _NO_WRENCHES)
    t_assembly: float = 0.0
    t_solve: float = 0.0
    t_step: float = 0.0


class Controller(abc.ABC):
    """Base class of every controller.

    Args:
        robot: The setup.

    Keyword Args:
        fallback_damping: Joint damping of the safe torque [N·m·s/rad].
        clip_tolerance: Torque excess [N·m] above which a clipped law output
            counts as a failure (and triggers the fallback) rather than
            rounding noise.
    """

    name: str = "controller"

    def __init__(
        self,
        robot: RobotModel,
        *,
        fallback_damping: float = 5.0,
        clip_tolerance: float = 1e-3,
    ) -> None:
        if not np.isfinite(fallback_damping) or fallback_damping < 0:
            raise ConfigurationError(f"fallback_damping must be >= 0, got {fallback_damping!r}")
        self.robot = robot
        self.fallback_damping = float(fallback_damping)
        self.clip_tolerance = float(clip_tolerance)
        self.info = StepInfo(tau=np.zeros(robot.na))
        # the torques a step's info holds until the step sets its own (read-only, shared)
        self._no_tau = np.zeros(robot.na)
        self._no_tau.flags.writeable = False

    def reset(self, state: State) -> None:  # noqa: B027 - optional hook
        """Called once before the first step."""

    @abc.abstractmethod
    def compute(self, state: State) -> np.ndarray:
        """The law's torques ``(na,)``; any exception it raises triggers the safe torque."""

    def after_step(self, state: State) -> None:  # noqa: B027 - optional hook
        """Called with the state measured after the torques were applied."""

    def safe_torque(self, state: State) -> np.ndarray:
        """Gravity compensation plus joint damping, clipped to the limits."""
        act = self.robot.actuated_v
        tau = state.g[act] - self.fallback_damping * state.v[act]
        return np.clip(tau, -self.robot.torque_limit, self.robot.torque_limit)

    def step(self, state: State) -> np.ndarray:
        """Torques to send: the law's, or the safe torque if the law fails."""
        t0 = time.perf_counter()
        self.info = StepInfo(tau=self._no_tau)
        try:
            raw = np.ascontiguousarray(self.compute(state), dtype=float)
            if raw.shape != self._no_tau.shape:
                raise WbcError(f"{self.name} returned torques of shape {raw.shape}")
            tau = np.empty(raw.shape)
            finite, excess = clip_torques(raw, self.robot.torque_limit, tau)
            if not finite:
                raise WbcError(f"{self.name} returned non-finite torques")
            self.info.clipped = max(excess, 0.0)
            if excess > self.clip_tolerance:
                raise WbcError(f"{self.name} exceeded a torque limit by {excess:.3g} N·m")
        except Exception as exc:  # noqa: BLE001 - any failure of the law means the safe torque
            tau = self.safe_torque(state)
            self.info.fallback = True
            self.info.success = False
            self.info.reason = (
                str(exc) if isinstance(exc, WbcError) else f"{type(exc).__name__}: {exc}"
            )
        self.info.tau = tau
        self.info.t_step = time.perf_counter() - t0
        return tau


class QPController(Controller):
    """The whole-body QP controller.

    Args:
        robot: The setup.
        tasks: Least-squares tasks (:mod:`wbc.tasks`).
        constraints: Constraints (:mod:`wbc.constraints`).

    Keyword Args:
        solver: Backend name (see :func:`wbc.solvers.available_solvers`),
            made by :func:`~wbc.solvers.make_solver` with ``solver_options``,
            so behind the active-set shortcut unless they say
            ``shortcut=False``; or a :class:`~wbc.solvers.Solver` instance,
            used as it is.
        dt: Control period [s].
        formulation: QP formulation (default :class:`~wbc.formulation.Formulation`).
        solver_options: Options passed to :func:`~wbc.solvers.make_solver`.
        fallback_damping: See :class:`Controller`.
    """

    def __init__(
        self,
        robot: RobotModel,
        tasks: Sequence[Task],
        constraints: Sequence[Constraint] = (),
        *,
        solver: str | Solver = "proxsuite",
        dt: float = 1e-3,
        formulation: Formulation | None = None,
        solver_options: dict | None = None,
        fallback_damping: float = 5.0,
    ) -> None:
        super().__init__(robot, fallback_damping=fallback_damping)
        if not np.isfinite(dt) or dt <= 0:
            raise ConfigurationError(f"dt must be > 0, got {dt!r}")
        self.tasks = list(tasks)
        self.constraints = list(constraints)
        self.dt = float(dt)
        self.formulation = formulation or Formulation()
        self.solver = (
            solver if isinstance(solver, Solver) else make_solver(solver, **(solver_options or {}))
        )
        self.last_assembly: Assembly | None = None
        self.last_result: SolverResult | None = None
        # (ids of the stack's items, those with an after_step hook)
        self._hooks: tuple[tuple[int, ...], list] = ((), [])
        warm_up()  # no control cycle loads a compiled kernel

    @property
    def name(self) -> str:  # type: ignore[override]
        return f"qp[{self.solver.name}]"

    def reset(self, state: State) -> None:
        ctx = self.formulation.context(state, self.dt)
        for task in self.tasks:
            task.reset(ctx)
        for constraint in self.constraints:
            constraint.reset(ctx)
        self.solver.reset()

    def compute(self, state: State) -> np.ndarray:
        t0 = time.perf_counter()
        ctx = self.formulation.context(state, self.dt)
        assembly = self.formulation.assemble(ctx, self.tasks, self.constraints)
        t1 = time.perf_counter()
        result = self.solver.solve(assembly.qp)
        t2 = time.perf_counter()
        self.last_assembly, self.last_result = assembly, result
        info = self.info
        info.t_assembly, info.t_solve = t1 - t0, t2 - t1
        info.status, info.iterations = result.status, result.iterations
        info.shortcut = result.shortcut
        info.primal_residual = result.primal_residual
        info.dual_residual = result.dual_residual
        info.duality_gap = result.duality_gap
        if not result.success:
            raise NoSolutionFound(self.solver.name, result.status, assembly.qp)
        x = result.x
        layout = ctx.layout
        info.qdd = x[layout.qdd].copy()
        info.wrenches = x[layout.wrenches].reshape(-1, 6).copy()
        return ctx.torques(x)

    def after_step(self, state: State) -> None:
        if self.last_assembly is None:
            return
        ctx = self.formulation.context(state, self.dt)
        items = (*self.tasks, *self.constraints)
        key = tuple(map(id, items))  # the stack's items, by identity (they are alive)
        if self._hooks[0] != key:
            hooks = [i for i in items if getattr(type(i), "after_step", _NO_HOOK) is not _NO_HOOK]
            self._hooks = (key, hooks)
        for item in self._hooks[1]:
            item.after_step(ctx, self.info)


# ---------------------------------------------------------------- kernels


@kernel
def clip_torques(tau: np.ndarray, limit: np.ndarray, out: np.ndarray) -> tuple[bool, float]:
    """Clip ``tau`` to ``±limit`` into ``out``; whether ``tau`` is finite, and its excess.

    Returns:
        ``(finite, excess)`` with ``excess = max_i (|τ_i| − τ_max,i)`` (negative
        when every torque is within its limit); ``out`` is only meaningful
        when ``finite``.
    """
    excess = -np.inf
    for i in range(tau.shape[0]):
        t = tau[i]
        if not np.isfinite(t):
            return False, np.nan
        excess = max(excess, abs(t) - limit[i])
        out[i] = min(max(t, -limit[i]), limit[i])
    return True, excess


@warms
def _warm_up() -> None:
    z1 = np.zeros(6)
    clip_torques(z1, z1, z1.copy())
