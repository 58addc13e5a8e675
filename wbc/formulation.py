r"""Assembly of the whole-body QP from the state, the tasks and the constraints.

Decision vector ``x = (q̈, λ_1, …, λ_k)`` (:mod:`wbc.layout`). With ``S`` the
actuated rows and ``u`` the unactuated ones (the object's free-flyer),

.. math::

    \begin{aligned}
    \min_x\ & \textstyle\sum_t \tfrac12 \|A_t x - b_t\|^2_{W_t} \\
    \text{s.t.}\ & M_u \ddot q + h_u = J_{c,u}^T \lambda
        && \text{(unactuated dynamics)} \\
    & J_c \ddot q + \dot J_c v = -K_d J_c v - K_p e
        && \text{(no slip, Baumgarte)} \\
    & l \le C x \le u && \text{(constraints)}
    \end{aligned}

and the torques follow from the actuated rows,
``τ = M_a q̈ + h_a − J_{c,a}ᵀ λ`` (TSID's elimination of ``τ``).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from .compiled import Plan, Tick, mark_bound, run_ticks, uses_tick, version
from .constraint import Constraint, Equality, Inequality, InequalityConstraint
from .exceptions import ConfigurationError
from .kernels import dynamics_rows, equality_rows, reset_cost
from .layout import Context, Layout
from .qp import QuadraticProgram
from .state import State
from .task import Task


@dataclass(slots=True)
class RowBlock:
    """Where one constraint's rows sit in the assembled QP."""

    name: str
    kind: str  # "eq" or "in"
    rows: slice


@dataclass(slots=True)
class Assembly:
    """An assembled QP with its context and row map."""

    qp: QuadraticProgram
    ctx: Context
    blocks: list[RowBlock] = field(default_factory=list)


#: :meth:`InequalityConstraint.compute`: a constraint that has not overridden it
#: computes exactly what its ``compute_into`` writes
_IN_PLACE = InequalityConstraint.compute
#: the methods a task's and a constraint's tick stand for (wbc.compiled.uses_tick)
_TASK = ("add_to",)
_CONSTRAINT = ("compute_into", "compute")


class Formulation:
    """Builds the grasp QP each tick.

    When every constraint of the stack is an
    :class:`~wbc.constraint.InequalityConstraint` (that does not override
    ``compute``), each writes its rows into the QP's buffers; otherwise every
    constraint's ``compute`` is called and its rows are copied in.

    Keyword Args:
        contact_stiffness: Baumgarte gain ``K_p`` on the hand–object pose drift [1/s²].
        contact_damping: Baumgarte gain ``K_d`` on the relative twist [1/s].
        regularization: Weight of the Tikhonov term on ``x`` that keeps the
            Hessian positive definite.
        fuse: Make the compiled calls of the stack's ticks (:meth:`wbc.task.Task.tick`,
            :meth:`wbc.constraint.InequalityConstraint.tick_into`) in one compiled
            call (:mod:`wbc.compiled`; compiled once per machine and sequence of
            calls, a few seconds, then loaded from Numba's cache); ``False``
            makes them one by one from Python, with the same results.
    """

    def __init__(
        self,
        *,
        contact_stiffness: float = 100.0,
        contact_damping: float = 20.0,
        regularization: float = 1e-8,
        fuse: bool = True,
    ) -> None:
        for name, value in (
            ("contact_stiffness", contact_stiffness),
            ("contact_damping", contact_damping),
        ):
            if not np.isfinite(value) or value < 0:
                raise ConfigurationError(f"{name} must be finite and >= 0, got {value!r}")
        if not np.isfinite(regularization) or regularization <= 0:
            raise ConfigurationError(f"regularization must be > 0, got {regularization!r}")
        self.contact_stiffness = float(contact_stiffness)
        self.contact_damping = float(contact_damping)
        self.regularization = float(regularization)
        self.fuse = bool(fuse)
        # (key, plan) of the last tick's stack; no plan if it could not be bound
        self._plan: tuple[tuple | None, Plan | None] = (None, None)
        self._context: Context | None = None
        self._context_tick = -1
        self._layout: Layout | None = None
        self._layout_grasp: tuple | None = None
        self._buffers: _Buffers | None = None

    # ------------------------------------------------------------------ ctx

    def context(self, state: State, dt: float) -> Context:
        """Layout and torque map of this tick (computed once per tick and ``dt``).

        While the state and the layout hold, the same :class:`Context` serves
        every tick, its torque map rewritten in place (as the QP's buffers
        are, :meth:`assemble`): copy ``tau_matrix`` and ``tau_offset`` if they
        must outlive the tick.
        """
        cached = self._context
        if (
            cached is not None
            and cached.state is state
            and self._context_tick == state.tick
            and cached.dt == dt
        ):
            return cached
        if self._layout is None or self._layout_grasp is not state.grasp:
            self._layout = Layout(state.model.nv, [c.pad.name for c in state.grasp])
            self._layout_grasp = state.grasp
        layout = self._layout
        robot = state.robot
        ctx = cached
        if ctx is None or ctx.state is not state or ctx.layout is not layout:
            tau_matrix, tau_offset = np.empty((robot.na, layout.n)), np.empty(robot.na)
            ctx = self._context = Context(state, layout, tau_matrix, tau_offset, float(dt))
        else:
            ctx.dt = float(dt)
        tau_matrix, tau_offset = ctx.tau_matrix, ctx.tau_offset
        dynamics_rows(
            state.M, state.h, state.J_contacts, robot.actuated_v, 1.0, tau_matrix, tau_offset
        )
        self._context_tick = state.tick
        return ctx

    # ------------------------------------------------------------- assembly

    def _dynamics_rows(self, state: State) -> int:
        return int(state.robot.unactuated_v.size) + 6 * len(state.grasp)

    def _write_equalities(self, ctx: Context, A: np.ndarray, b: np.ndarray) -> None:
        """Write the dynamics and no-slip rows into ``A``, ``b``.

        Every entry of the dynamics rows is written; the no-slip rows' ``λ``
        columns are not (they are zero: the caller zeroes them once).
        """
        self._equalities_tick(ctx, A, b).run(ctx)

    def _equalities_tick(self, ctx: Context, A: np.ndarray, b: np.ndarray) -> Tick:
        """:meth:`_write_equalities` as a compiled call (:func:`wbc.kernels.equality_rows`)."""
        state = ctx.state
        args = (
            state.M,
            state.h,
            state.J_contacts,
            state.robot.unactuated_v,
            state.contact_drift,
            state.contact_velocity,
            state.contact_error,
            self.contact_damping,
            self.contact_stiffness,
            A,
            b,
        )
        return Tick(((equality_rows, args),))

    def equalities(self, ctx: Context) -> list[tuple[str, Equality]]:
        """Dynamics of the unactuated coordinates and the no-slip rows."""
        state, layout = ctx.state, ctx.layout
        m = self._dynamics_rows(state)
        A, b = np.zeros((m, layout.n)), np.zeros(m)
        self._write_equalities(ctx, A, b)
        rows: list[tuple[str, Equality]] = []
        start = 0
        for name, size in self._row_names(ctx):
            rows.append((name, Equality(A[start : start + size], b[start : start + size])))
            start += size
        return rows

    def _row_names(self, ctx: Context) -> list[tuple[str, int]]:
        un = ctx.state.robot.unactuated_v.size
        names = [("dynamics", int(un))] if un else []
        return names + [(f"grasp_{name}", 6) for name in ctx.layout.contact_names]

    def assemble(
        self, ctx: Context, tasks: Sequence[Task], constraints: Sequence[Constraint]
    ) -> Assembly:
        """The QP of this tick.

        The arrays of the returned :class:`QuadraticProgram` are buffers that
        the next call overwrites (no allocation per tick); keep
        :meth:`QuadraticProgram.copy` of a problem that must outlive its tick,
        and do not write into them: the rows of an
        :class:`~wbc.constraint.InequalityConstraint` that did not change since
        the last tick are not written again.

        Raises:
            ConfigurationError: If a task's or constraint's rows do not fit ``x``.
        """
        buffers = self._buffers_for(ctx)
        bound = self.fuse  # whether to bind this tick's calls into a plan
        if bound:  # the plan of the last tick, if nothing it was bound for changed
            key, plan = self._plan
            if key == self._plan_key(ctx, buffers, tasks, constraints):
                if plan is not None:
                    state = ctx.state
                    plan.run(ctx, state.q, state.v, ctx.tau_matrix, ctx.tau_offset)
                    return Assembly(buffers.qp, ctx, buffers.blocks)
                bound = False  # the same stack did not bind: not again
        elif self._plan[1] is not None:
            self._plan = (None, None)  # fuse was turned off: the plan is dropped
        ticks, every_tick = self._prepare(ctx, buffers, tasks, constraints, dry=False)
        assert ticks is not None
        run_ticks(ctx, ticks)
        if self.fuse:  # if every item made its tick's calls, bind them for the next ticks
            self._bind(ctx, buffers, tasks, constraints, ticks if bound and every_tick else None)
        return Assembly(buffers.qp, ctx, buffers.blocks)

    def prepare(
        self, ctx: Context, tasks: Sequence[Task], constraints: Sequence[Constraint]
    ) -> Plan | None:
        """Bind the plan of this stack now, without assembling (no kernel call is made).

        The compiled function of a stack is generated and loaded (from Numba's
        cache: tens of ms, or compiled: seconds) when its plan is bound, which
        is otherwise at its first :meth:`assemble`: call this before a control
        loop (:meth:`wbc.controller.QPController.reset` does) and no cycle
        pays it. The ticks are prepared as an assembly prepares them (their
        constant rows written, say); the plan then serves the first assembly
        if nothing it was bound for changes in between.

        Returns:
            The plan; ``None`` with ``fuse=False``, if an item has no compiled
            tick, or if the calls cannot be bound (with a warning).
        """
        if not self.fuse:
            return None
        buffers = self._buffers_for(ctx)
        ticks, _ = self._prepare(ctx, buffers, tasks, constraints, dry=True)
        if ticks is None:
            return None
        return self._bind(ctx, buffers, tasks, constraints, ticks)

    def _buffers_for(self, ctx: Context) -> _Buffers:
        buffers = self._buffers
        if buffers is None or buffers.H.shape[0] != ctx.layout.n:
            buffers = self._buffers = _Buffers(ctx.layout.n, self.regularization)
        return buffers

    def _bind(
        self,
        ctx: Context,
        buffers: _Buffers,
        tasks: Sequence[Task],
        constraints: Sequence[Constraint],
        ticks: list[Tick] | None,
    ) -> Plan | None:
        """The plan of ``ticks`` for the key of this tick (``None``: this stack
        is not bound, and is not tried again while the key holds)."""
        key = self._plan_key(ctx, buffers, tasks, constraints)
        slots = (ctx.state.q, ctx.state.v, ctx.tau_matrix, ctx.tau_offset)
        plan = None if ticks is None else Plan.bind(ticks, slots, key)
        if plan is not None:
            mark_bound(tasks)
            mark_bound(constraints)
        self._plan = (key, plan)
        return plan

    def _prepare(
        self,
        ctx: Context,
        buffers: _Buffers,
        tasks: Sequence[Task],
        constraints: Sequence[Constraint],
        *,
        dry: bool,
    ) -> tuple[list[Tick] | None, bool]:
        """The ticks of the stack, in order, and whether every item made one.

        In an assembly (``dry=False``) an item without a tick is assembled
        from Python in its turn, after the calls of the ticks before it,
        which are then not returned. ``dry=True`` (:meth:`prepare`) returns
        ``(None, False)`` at the first such item instead.
        """
        H, g = buffers.H, buffers.g
        every = True
        # the Tikhonov term, H = εI, g = 0, then the tasks
        ticks = [Tick(((reset_cost, (H, g, self.regularization)),))]
        for task in tasks:
            tick = task.tick(ctx, H, g) if uses_tick(type(task), "tick", _TASK) else None
            if tick is None:  # its add_to runs after the earlier ticks' calls
                if dry:
                    return None, False
                _flush(ctx, ticks)
                every = False
                task.add_to(ctx, H, g)
            else:
                ticks.append(tick)

        m_own = self._dynamics_rows(ctx.state)
        counts: list[int] = []  # the rows' counts, if every constraint writes in place
        for constraint in constraints:
            if type(constraint).compute is not _IN_PLACE:
                if dry:
                    return None, False
                _flush(ctx, ticks)
                every = False
                self._copy_rows(ctx, buffers, m_own, constraints)
                break
            counts.append(constraint.row_count(ctx))  # type: ignore[attr-defined]
        else:
            self._lay_out(ctx, buffers, m_own, constraints, counts)
            for constraint, rows in zip(constraints, buffers.views, strict=True):
                tick = (
                    constraint.tick_into(ctx, *rows)  # type: ignore[attr-defined]
                    if uses_tick(type(constraint), "tick_into", _CONSTRAINT)
                    else None
                )
                if tick is None:
                    if dry:
                        return None, False
                    _flush(ctx, ticks)
                    every = False
                    constraint.compute_into(ctx, *rows)  # type: ignore[attr-defined]
                else:
                    ticks.append(tick)
        ticks.append(self._equalities_tick(ctx, buffers.A, buffers.b))
        return ticks, every

    def _plan_key(
        self,
        ctx: Context,
        buffers: _Buffers,
        tasks: Sequence[Task],
        constraints: Sequence[Constraint],
    ) -> tuple:
        """What a :class:`~wbc.compiled.Plan` is valid for: no setting of any item
        changed (:func:`wbc.compiled.version`), the same state terms, layout,
        buffers and items, the same own settings. Arrays by identity (the plan
        keeps them alive)."""
        state = ctx.state
        return (
            version(),
            state,
            id(state.M),
            ctx.layout,
            ctx.dt,
            id(buffers.H),
            tuple(map(id, tasks)),
            tuple(map(id, constraints)),
            self.regularization,
            self.contact_damping,
            self.contact_stiffness,
        )

    def _lay_out(
        self,
        ctx: Context,
        buffers: _Buffers,
        m_own: int,
        constraints: Sequence[Constraint],
        counts: list[int],
    ) -> None:
        """Lay the rows out from the constraints' counts (each then writes its own)."""
        key = (m_own, ctx.layout.contact_names, [c.name for c in constraints], counts)
        if buffers.rows_key != key:
            for constraint, m in zip(constraints, counts, strict=True):
                if not isinstance(m, int) or m < 0:
                    raise ConfigurationError(
                        f"constraint {constraint.name!r} counted {m!r} rows, expected an int >= 0"
                    )
            items = [(c.name, "in", m) for c, m in zip(constraints, counts, strict=True)]
            buffers.set_rows(key, self._row_names(ctx), items)  # zeroed, with views

    def _copy_rows(
        self, ctx: Context, buffers: _Buffers, m_own: int, constraints: Sequence[Constraint]
    ) -> None:
        """Each constraint's :meth:`~wbc.constraint.Constraint.compute`, copied in."""
        n = ctx.layout.n
        computed: list[Any] = [constraint.compute(ctx) for constraint in constraints]
        try:  # the rows were checked and laid out for this key
            key = (
                m_own,
                ctx.layout.contact_names,
                [constraint.name for constraint in constraints],
                [type(rows) for rows in computed],
                [a.shape for rows in computed for a in rows],
            )
        except (AttributeError, TypeError):
            key = None  # not arrays: _checked_rows names the constraint
        if key is None or buffers.rows_key != key:
            items = _checked_rows(n, constraints, computed)
            buffers.set_rows(key, self._row_names(ctx), items)  # zeroed
        A, b, C, l, u = buffers.A, buffers.b, buffers.C, buffers.l, buffers.u
        # each kind's rows in one copy per array, by field: Equality (A, b), Inequality (C, l, u)
        if buffers.equalities:
            eqs = [computed[i] for i in buffers.equalities]
            np.concatenate([e[0] for e in eqs], out=A[m_own:])
            np.concatenate([e[1] for e in eqs], out=b[m_own:])
        if buffers.inequalities:
            ins = [computed[i] for i in buffers.inequalities]
            np.concatenate([i[0] for i in ins], out=C)
            np.concatenate([i[1] for i in ins], out=l)
            np.concatenate([i[2] for i in ins], out=u)


def _flush(ctx: Context, ticks: list[Tick]) -> None:
    """Make the prepared ticks' calls and finish them, then forget them (an
    item without a tick comes next: the stack is not bound into a plan)."""
    run_ticks(ctx, ticks)
    ticks.clear()


def _checked_rows(
    n: int, constraints: Sequence[Constraint], computed: list
) -> list[tuple[str, str, int]]:
    """``(name, kind, rows)`` of each constraint's result, checked against ``n``.

    Raises:
        ConfigurationError: Naming the constraint whose result is not an
            :class:`Equality` or :class:`Inequality` of arrays fitting ``x``.
    """
    items = []
    for constraint, rows in zip(constraints, computed, strict=True):
        name = constraint.name
        if isinstance(rows, Equality):
            shape_A, shape_b = np.shape(rows.A), np.shape(rows.b)
            m = shape_b[0] if len(shape_b) == 1 else -1
            if shape_A != (m, n):
                raise ConfigurationError(
                    f"constraint {name!r} returned A {shape_A}, b {shape_b} for n = {n}"
                )
            items.append((name, "eq", m))
        elif isinstance(rows, Inequality):
            shape_C, shape_l, shape_u = np.shape(rows.C), np.shape(rows.l), np.shape(rows.u)
            m = shape_C[0] if len(shape_C) == 2 else -1
            if shape_C != (m, n) or shape_l != (m,) or shape_u != (m,):
                raise ConfigurationError(
                    f"constraint {name!r} returned C {shape_C}, l {shape_l}, "
                    f"u {shape_u} for n = {n}"
                )
            items.append((name, "in", m))
        else:
            raise ConfigurationError(
                f"constraint {name!r} returned {type(rows).__name__}, "
                "expected wbc.constraint.Equality or Inequality"
            )
    return items


class _Buffers:
    """Preallocated arrays of the assembled QP, reused every tick while its shape holds."""

    def __init__(self, n: int, regularization: float) -> None:
        self.H = regularization * np.eye(n)
        self.g = np.zeros(n)
        self.rows_key: tuple | None = None
        self.set_rows(None, [], [])

    def set_rows(
        self, key: tuple | None, own: list[tuple[str, int]], items: list[tuple[str, str, int]]
    ) -> None:
        """Zeroed row buffers for the formulation's own rows and the constraints' ``items``."""
        n = self.H.shape[0]
        eqs = [(name, m) for name, kind, m in items if kind == "eq"]
        ins = [(name, m) for name, kind, m in items if kind == "in"]
        #: indices of the constraints with equality and inequality rows, in order
        self.equalities = [k for k, (_, kind, _) in enumerate(items) if kind == "eq"]
        self.inequalities = [k for k, (_, kind, _) in enumerate(items) if kind == "in"]
        m_eq = sum(m for _, m in own) + sum(m for _, m in eqs)
        m_in = sum(m for _, m in ins)
        self.A, self.b = np.zeros((m_eq, n)), np.zeros(m_eq)
        self.C, self.l, self.u = np.zeros((m_in, n)), np.zeros(m_in), np.zeros(m_in)
        self.qp = QuadraticProgram(self.H, self.g, self.A, self.b, self.C, self.l, self.u)
        self.blocks: list[RowBlock] = []
        for kind, rows in (("eq", [*own, *eqs]), ("in", ins)):
            start = 0
            for name, m in rows:
                self.blocks.append(RowBlock(name, kind, slice(start, start + m)))
                start += m
        #: per inequality block, views ``(C, l, u)`` of its rows (kept while the layout holds)
        self.views = [
            (self.C[block.rows], self.l[block.rows], self.u[block.rows])
            for block in self.blocks
            if block.kind == "in"
        ]
        self.rows_key = key
