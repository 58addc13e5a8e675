"""Controllers: state in, joint torques out, with one safety contract.

Every controller (the QP whole-body controller here, the analytic laws in
:mod:`wbc.baselines`) derives from :class:`Controller`, whose :meth:`~Controller.step`
wraps the law's :meth:`~Controller.compute` and guarantees that the torque it
returns is finite and within the controller's torque limits
(:attr:`Controller.torque_limit`). On any failure (a non-finite state, a
failed, late or inconsistent solve, NaN, an exception in the law) it sends
the grasp-keeping fallback of :mod:`wbc.fallback` and says so in
:attr:`Controller.info`; when the law is back it blends back to it.
"""

from __future__ import annotations

import abc
import math
import time
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from .constraint import Constraint
from .exceptions import ConfigurationError, NoSolutionFound, StateError, WbcError
from .fallback import Episode, GraspHold
from .formulation import Assembly, Formulation
from .gains import check_period
from .jit import kernel, warm_up, warms
from .linalg import all_finite
from .model import RobotModel
from .solvers import Solver, SolverResult, make_solver
from .solvers.base import DATA_FAULTS, cpu_clock, data_fault, primal_violation
from .state import State
from .task import Task

#: Defaults of :class:`StepInfo`'s solution fields for laws without them (read-only, shared).
_NO_QDD = np.zeros(0)
_NO_WRENCHES = np.zeros((0, 6))
_NO_QDD.flags.writeable = _NO_WRENCHES.flags.writeable = False


@dataclass(slots=True)
class StepInfo:
    """What one control step did.

    Attributes:
        tau: Torques sent, actuator order ``(na,)`` [N·m].
        fallback: Whether the fallback torque (:mod:`wbc.fallback`) was sent
            instead of the law's.
        reason: Why the fallback was taken (empty otherwise).
        blend: Weight of the fallback torque in the torque sent: 1 in a
            fallback cycle, from 1 down to 0 while blending back to the law,
            0 otherwise.
        overrun: Whether the law's solve ran past its deadline
            (:class:`QPController`'s ``deadline``; a fallback cycle).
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
        t_step: Total time of :meth:`Controller.step` [s] (wall clock).
        cpu_step: CPU time of the calling thread in :meth:`Controller.step` [s]
            (:data:`~wbc.solvers.base.cpu_clock`): the step's own work, which a
            preemption by other processes does not lengthen.
    """

    tau: np.ndarray
    fallback: bool = False
    reason: str = ""
    blend: float = 0.0
    overrun: bool = False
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
    cpu_step: float = 0.0


#: Default excess [N·m] of a law's torque over its limit that clipping treats as
#: rounding (above it the cycle falls back): 1e-3 N·m is far above a QP
#: solver's feasibility tolerance on the torque rows and far below any torque
#: that moves an arm.
CLIP_TOLERANCE = 1e-3


class Controller(abc.ABC):
    """Base class of every controller.

    Args:
        robot: The setup.

    Keyword Args:
        fallback_damping: Joint damping of the fallback torque [N·m·s/rad].
        fallback_stiffness: Joint stiffness of the fallback's hold about the
            configuration at the failure [N·m/rad].
        fallback_decay_time: Time over which the fallback's feedforward goes from
            the last valid wrenches to the static hold [s].
        fallback_blend_time: Time over which the law's torque is blended back in [s].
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
        fallback_stiffness: float = 100.0,
        fallback_decay_time: float = 0.2,
        fallback_blend_time: float = 0.02,
        clip_tolerance: float = CLIP_TOLERANCE,
    ) -> None:
        self.robot = robot
        #: The fallback law (:class:`~wbc.fallback.GraspHold`).
        self.hold = GraspHold(
            damping=fallback_damping,
            stiffness=fallback_stiffness,
            decay_time=fallback_decay_time,
            blend_time=fallback_blend_time,
        )
        self.clip_tolerance = float(clip_tolerance)
        self.info = StepInfo(tau=np.zeros(robot.na))
        # the torques a step's info holds until the step sets its own (read-only, shared)
        self._no_tau = np.zeros(robot.na)
        self._no_tau.flags.writeable = False
        self._torque_limit = robot.torque_limit.copy()
        self.episode: Episode | None = None  # the fallback's, while failing or blending back
        # the last valid step: its time, torque and wrenches (the step's own arrays)
        self._valid: tuple[float, np.ndarray, np.ndarray] | None = None
        self._finite_q: np.ndarray | None = None  # q of the last finite state (its own copy)
        self._scratch = State(robot)  # terms at the last finite q, for a non-finite state

    @property
    def fallback_damping(self) -> float:
        """Joint damping of the fallback [N·m·s/rad]."""
        return self.hold.damping

    @property
    def torque_limit(self) -> np.ndarray:
        """The controller's torque limit ``(na,)`` [N·m]: the hardware limit, lowered by
        the law's own (:class:`QPController`: its stack's ``TorqueLimits``). The one
        limit of clipping, of the fallback and of the log's ``tau_ratio``."""
        return self._torque_limit

    def reset(self, state: State) -> None:  # noqa: B027 - optional hook
        """Called once before the first step."""

    @abc.abstractmethod
    def compute(self, state: State) -> np.ndarray:
        """The law's torques ``(na,)``; any exception it raises triggers the fallback."""

    def after_step(self, state: State) -> None:  # noqa: B027 - optional hook
        """Called with the state measured after the torques were applied."""

    def safe_torque(self, state: State) -> np.ndarray:
        """The fallback torque in ``state``, clipped to :attr:`torque_limit`.

        That of the current episode (:mod:`wbc.fallback`), or, when none is
        running, of one that would start now (without starting it). A state
        that is not finite gives the torque of the last finite one, undamped.
        """
        episode = self.episode
        if not all_finite(state.q, state.v):
            if self._finite_q is None:
                return np.zeros(self.robot.na)
            state, damped = self._finite_terms(state), False
        else:
            damped = True
        if episode is None:
            episode = self._new_episode(state)
        tau = self.hold.torque(state, episode, damped=damped)
        return np.clip(tau, -self._torque_limit, self._torque_limit)

    def _finite_terms(self, state: State) -> State:
        """The scratch state at the last finite ``q`` with ``v = 0`` and ``state``'s grasp."""
        scratch = self._scratch
        scratch.grasp = state.grasp
        scratch.update(self._finite_q, np.zeros(self.robot.model.nv), scratch.t)
        return scratch

    def _new_episode(self, state: State) -> Episode:
        valid = self._valid
        tau, wrenches = (None, None) if valid is None else valid[1:]
        t = state.t if np.isfinite(state.t) else (valid[0] if valid else 0.0)
        return self.hold.episode(state, t, tau, wrenches)

    def step(self, state: State) -> np.ndarray:
        """Torques to send: the law's, or the fallback's if the law fails.

        Raises:
            StateError: If ``state`` was last updated by
                :meth:`~wbc.state.State.update_poses` (its dynamics are stale).
        """
        if state.poses_only:
            raise StateError(
                "the state was last updated with update_poses (poses only): "
                "a controller steps on State.update"
            )
        t0, c0 = time.perf_counter(), cpu_clock()
        info = self.info = StepInfo(tau=self._no_tau)
        limit = self._torque_limit
        finite = all_finite(state.q, state.v)
        tau: np.ndarray | None = None
        if not finite:
            bad = "q" if not np.all(np.isfinite(state.q)) else "v"
            info.reason = f"non-finite state: {bad} contains NaN or inf"
        else:
            self._finite_q = state.q
            try:
                raw = np.ascontiguousarray(self.compute(state), dtype=float)
                if raw.shape != self._no_tau.shape:
                    raise WbcError(f"{self.name} returned torques of shape {raw.shape}")
                tau = np.empty(raw.shape)
                ok, excess = clip_torques(raw, limit, tau)
                if not ok:
                    raise WbcError(f"{self.name} returned non-finite torques")
                info.clipped = max(excess, 0.0)
                if excess > self.clip_tolerance:
                    raise WbcError(f"{self.name} exceeded a torque limit by {excess:.3g} N·m")
            except Exception as exc:  # noqa: BLE001 - any failure of the law means the fallback
                tau = None
                info.reason = (
                    str(exc) if isinstance(exc, WbcError) else f"{type(exc).__name__}: {exc}"
                )
        if tau is None:
            tau = self._fallback(state, finite)
        elif self.episode is not None:
            tau = self._blend_back(state, tau)
        if not info.fallback:
            self._valid = (state.t, tau, info.wrenches)
        info.tau = tau
        info.t_step = time.perf_counter() - t0
        info.cpu_step = cpu_clock() - c0
        return tau

    def _fallback(self, state: State, finite: bool) -> np.ndarray:
        """A fallback cycle: start or continue the episode, the clipped fallback torque."""
        info = self.info
        info.fallback, info.success, info.blend = True, False, 1.0
        episode = self.episode
        if not finite and self._finite_q is None:
            return np.zeros(self.robot.na)  # nothing measured yet to hold with
        terms = state if finite else self._finite_terms(state)
        valid = self._valid
        if episode is None or (
            episode.returned is not None and valid is not None and valid[0] > episode.start
        ):
            episode = self.episode = self._new_episode(terms)
        episode.returned = None
        if np.isfinite(state.t):
            episode.elapsed = max(state.t - episode.start, 0.0)
        tau = self.hold.torque(terms, episode, damped=finite)
        out = np.empty(tau.shape)
        clip_torques(tau, self._torque_limit, out)
        return out

    def _blend_back(self, state: State, tau: np.ndarray) -> np.ndarray:
        """A valid step after an episode: blend the law's ``tau`` in (:mod:`wbc.fallback`)."""
        episode = self.episode
        assert episode is not None
        t = state.t
        if episode.returned is None:
            episode.returned = t
        w = self.hold.blend_weight(episode, t)
        if w <= 0.0:
            self.episode = None
            return tau
        episode.elapsed = max(t - episode.start, 0.0)
        fallback = self.hold.torque(state, episode)
        mixed = (1.0 - w) * tau + w * fallback
        out = np.empty(mixed.shape)
        clip_torques(mixed, self._torque_limit, out)
        self.info.blend = w
        return out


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
        deadline: CPU time [s] one cycle's solve may take (default ``dt``), the
            solver's :attr:`~wbc.solvers.Solver.budget`, to which it bounds its
            work; a solve past it is a fallback cycle with
            :attr:`StepInfo.overrun` set, even when its solution is valid (on a
            robot it would come too late). Measured as the thread's CPU time
            (:data:`wbc.solvers.base.cpu_clock`), so that the other processes of
            a shared machine do not count (the wall time is logged as ``t_step``).
            ``math.inf``: no deadline, for runs judged on their physics alone
            (the solver then runs to its own iteration caps, the same however
            loaded the machine).
        formulation: QP formulation (default :class:`~wbc.formulation.Formulation`).
        solver_options: Options passed to :func:`~wbc.solvers.make_solver`.
        **fallback: ``fallback_damping``, ``fallback_stiffness``,
            ``fallback_decay_time``, ``fallback_blend_time``, ``clip_tolerance``:
            see :class:`Controller`.

    Before the solver is called, the QP's data is checked (one pass,
    :func:`~wbc.solvers.base.data_fault`): a NaN or infinite matrix entry, a
    NaN bound or ``l > u`` is refused with its reason (a fallback cycle). A
    solution the solver reports as solved is checked against its own
    problem's rows: its primal residual
    (:func:`~wbc.solvers.base.primal_violation`) must be within the solver's
    acceptance tolerance :meth:`~wbc.solvers.Solver.primal_tolerance`
    (``feasibility_tol · (1 + largest finite bound)``, the test every backend
    applies to its own result), else it is refused as inconsistent.

    The torque limit (:attr:`Controller.torque_limit`) is the hardware limit
    lowered by the stack's :class:`~wbc.constraints.TorqueLimits` (its
    ``scale`` times its limits, :meth:`~wbc.constraint.Constraint.torque_limit`),
    read when the controller is made and at :meth:`reset`.
    """

    def __init__(
        self,
        robot: RobotModel,
        tasks: Sequence[Task],
        constraints: Sequence[Constraint] = (),
        *,
        solver: str | Solver = "proxsuite",
        dt: float = 1e-3,
        deadline: float | None = None,
        formulation: Formulation | None = None,
        solver_options: dict | None = None,
        **fallback: float,
    ) -> None:
        super().__init__(robot, **fallback)
        check_period(dt)
        deadline = dt if deadline is None else deadline
        if not deadline > 0:  # NaN too
            raise ConfigurationError(f"deadline must be > 0 s (inf: none), got {deadline!r}")
        self.deadline = float(deadline)
        self.tasks = list(tasks)
        self.constraints = list(constraints)
        self.dt = float(dt)
        self.formulation = formulation or Formulation()
        self.solver = (
            solver if isinstance(solver, Solver) else make_solver(solver, **(solver_options or {}))
        )
        self.last_assembly: Assembly | None = None
        self.last_result: SolverResult | None = None
        self._torque_limit = self.stack_torque_limit()
        warm_up()  # no control cycle loads a compiled kernel

    @property
    def name(self) -> str:  # type: ignore[override]
        return f"qp[{self.solver.name}]"

    def stack_torque_limit(self) -> np.ndarray:
        """The hardware limit lowered by every constraint's
        :meth:`~wbc.constraint.Constraint.torque_limit` ``(na,)`` [N·m]."""
        limit = self.robot.torque_limit.copy()
        for constraint in self.constraints:
            own = constraint.torque_limit(self.robot.torque_limit)
            if own is not None:
                np.minimum(limit, own, out=limit)
        return limit

    def reset(self, state: State) -> None:
        self._torque_limit = self.stack_torque_limit()
        ctx = self.formulation.context(state, self.dt)
        for task in self.tasks:
            task.reset(ctx)
        for constraint in self.constraints:
            constraint.reset(ctx)
        self.solver.reset()
        # one solve of the first cycle's problem, unbudgeted and outside any cycle: the
        # first cycle is then warm (a cold ProxSuite start took about 1 ms of CPU here)
        if all_finite(state.q, state.v):
            qp = self.formulation.assemble(ctx, self.tasks, self.constraints).qp
            if not data_fault(qp.H, qp.g, qp.A, qp.b, qp.C, qp.l, qp.u):
                self.solver.budget = None
                self.solver.solve(qp)

    def compute(self, state: State) -> np.ndarray:
        t0 = time.perf_counter()
        ctx = self.formulation.context(state, self.dt)
        assembly = self.formulation.assemble(ctx, self.tasks, self.constraints)
        qp = assembly.qp
        info = self.info
        fault = data_fault(qp.H, qp.g, qp.A, qp.b, qp.C, qp.l, qp.u)
        t1 = time.perf_counter()
        info.t_assembly = t1 - t0
        self.last_assembly = assembly
        if fault:
            raise WbcError(f"QP data refused before the solve: {DATA_FAULTS[fault]}")
        c1 = cpu_clock()
        self.solver.budget = self.deadline if self.deadline != math.inf else None
        result = self.solver.solve(qp)
        t2 = time.perf_counter()
        # the solve's CPU time, a workspace set up not counted; a thread's CPU time is at
        # most its wall time, so the clock (a system call, about 1 µs) is read again only
        # when the wall time leaves an overrun possible
        used = t2 - t1
        if used > self.deadline:
            used = cpu_clock() - c1 - self.solver.setup_time
        self.last_result = result
        info.t_solve = t2 - t1
        info.status, info.iterations = result.status, result.iterations
        info.shortcut = result.shortcut
        info.primal_residual = result.primal_residual
        info.dual_residual = result.dual_residual
        info.duality_gap = result.duality_gap
        if not result.success:
            info.overrun = used > self.deadline
            raise NoSolutionFound(self.solver.name, result.status, qp)
        if used > self.deadline:
            info.overrun = True
            raise WbcError(
                f"deadline overrun: the solve took {1e3 * used:.3g} ms of a "
                f"{1e3 * self.deadline:.3g} ms budget"
            )
        x = result.x
        if x.shape != (qp.n,):
            raise WbcError(f"{self.solver.name} returned x of shape {x.shape}, expected ({qp.n},)")
        violation = primal_violation(qp.A, qp.b, qp.C, qp.l, qp.u, x)
        tolerance = self.solver.primal_tolerance(qp)
        if not violation <= tolerance:  # NaN too
            raise WbcError(
                f"{self.solver.name} reported {result.status!r} but x violates its QP by "
                f"{violation:.3g} (tolerance {tolerance:.3g})"
            )
        layout = ctx.layout
        info.qdd = x[layout.qdd].copy()
        info.wrenches = x[layout.wrenches].reshape(-1, 6).copy()
        return ctx.torques(x)

    def after_step(self, state: State) -> None:
        """Every task's and constraint's ``after_step``, in the stack's order."""
        if self.last_assembly is None:
            return
        ctx = self.formulation.context(state, self.dt)
        info = self.info
        for task in self.tasks:
            task.after_step(ctx, info)
        for constraint in self.constraints:
            constraint.after_step(ctx, info)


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
