r"""Assembly of the whole-body QP from the state, the tasks and the constraints.

Decision vector ``x = (q̈, λ_1, …, λ_k)`` (:mod:`wbc.layout`). With ``S`` the
actuated rows and ``u`` the unactuated ones (the object's free-flyer),

.. math::

    \begin{aligned}
    \min_x\ & \textstyle\sum_t \tfrac12 \|A_t x - b_t\|^2_{W_t} \\
    \text{s.t.}\ & M_u \ddot q + h_u - \sigma g_u = J_{c,u}^T \lambda
        && \text{(unactuated dynamics)} \\
    & J_c \ddot q + \dot J_c v = -K_d \tilde v_c - K_p e
        && \text{(no slip, Baumgarte)} \\
    & l \le C x \le u && \text{(constraints)}
    \end{aligned}

and the torques follow from the actuated rows,
``τ = M_a q̈ + h_a − J_{c,a}ᵀ λ`` (TSID's elimination of ``τ``);
``ṽ_c`` is the relative twist ``J_c v`` low-passed (:class:`Formulation`).

``σ ∈ [0, 1]`` (:attr:`Formulation.support`) is the share of the object's
weight ``g_u`` that a support it rests on (the table) carries: 0 while the
pads hold it up, 1 before a grasp and after a release. Between the two the
weight is handed over, so a contact made on an object at rest on the table
starts with ``λ = 0`` (the pads' wrench ramps in from nothing: no torque
jump at the switch) and one taken away ends with ``λ = 0``. The support is
a statement about the scene that the schedule makes (where the object rests
is planned), not a force the QP computes; the arms' rows are unchanged.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from .constraint import Constraint, Equality, Inequality, InequalityConstraint
from .exceptions import ConfigurationError, check_interval
from .gains import check_gain
from .jit import kernel, warms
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


class Formulation:
    """Builds the grasp QP each tick.

    Each tick: the cost starts as ``ε I``, every task adds its term
    (:meth:`wbc.task.Task.add_to`), every constraint writes its rows into its
    block of the QP's buffers (an :class:`~wbc.constraint.InequalityConstraint`
    in place, any other through a copy of its ``compute``), and the
    formulation writes its own equality rows. The buffers are laid out once
    per stack and grasp, so a tick allocates nothing.

    The no-slip rows damp the relative twist but, by default, leave the
    pose drift since the grasp alone (``K_p = 0``): a sticking pad holds
    the object where it is *now*. The drift ``e`` of a pad that sticks is
    slip that already happened (or, with the object estimated from the pads,
    :mod:`wbc.estimation`, the pads' disagreement about it, and the normal
    offset by which the squeeze presses the pad into the object); the pad
    never moves back, as that would mean sliding against its friction cone.
    A bias ``−K_p e`` asks for a relative acceleration the plant does not
    perform, so the QP plans ``λ`` and ``τ`` for a motion that does not
    happen: measured in ``lift`` with the simulator's object pose
    (``object_state=true``), ``K_p = 100 /s²`` against ``0.24 mm`` of slip
    holds the box ``0.6 mm`` off its target (``0.003 mm`` with ``K_p = 0``),
    and, with the estimated object, it pulls the pads off the squeeze
    (``0.37 %`` squeeze error instead of ``0.03 %``). Baumgarte's position
    term (Baumgarte 1972) stabilises a constraint that a simulation's
    *integration* lets drift; here the state is measured every tick, and
    what drifted is the contact itself, which the controller cannot undo.
    Use ``K_p > 0`` for a bilateral contact that can be pulled back (a weld
    or a suction cup).

    The damping acts on the relative twist low-passed with time constant
    ``T_f`` (:attr:`damped_velocity`, ``ṽ ← ṽ + Δt/(T_f + Δt) (v_c − ṽ)``,
    restarted from ``v_c`` at each new grasp). Read from the joints, the
    relative twist of a sticking pad is the arms' disagreement about the
    object, which at the control rate is mostly encoder noise: fed straight
    to ``K_d``, it asks the pads for opposite normal accelerations every
    tick, and the squeeze follows it (measured in ``push`` with 1e-2 rad/s of
    velocity noise: ±6 % of the squeeze from the damping rows alone, 0.06 %
    without them). ``T_f = 20 ms`` takes that to 1.1 % and leaves the
    damping of a slip or a rocking pad (below ``1/(2π T_f) ≈ 8 Hz``) as it
    was; without noise the metrics of ``lift``, ``push`` and ``pick_place``
    do not move by more than their run-to-run digits.

    Keyword Args:
        contact_stiffness: Baumgarte gain ``K_p`` on the hand–object pose drift
            [1/s²]; 0 (default): damping only, as a sticking pad is (above).
        contact_damping: Baumgarte gain ``K_d`` on the relative twist [1/s].
        contact_damping_filter: Time constant ``T_f`` [s] of the low-pass on
            the relative twist that ``K_d`` damps (above; 0: none), in ``[0, 1]``.
        regularization: Weight of the Tikhonov term on ``x`` that keeps the
            Hessian positive definite.
        support: Share ``σ ∈ [0, 1]`` of the object's weight that a support
            carries (module docstring), a plain attribute the schedule sets
            between ticks (:attr:`support`).
    """

    def __init__(
        self,
        *,
        contact_stiffness: float = 0.0,
        contact_damping: float = 20.0,
        contact_damping_filter: float = 0.02,
        regularization: float = 1e-8,
        support: float = 0.0,
    ) -> None:
        self.contact_stiffness = check_gain("contact_stiffness", contact_stiffness)
        self.contact_damping = check_gain("contact_damping", contact_damping)
        if not np.isfinite(regularization) or regularization <= 0:
            raise ConfigurationError(f"regularization must be > 0, got {regularization!r}")
        self.contact_damping_filter = check_interval(
            "contact_damping_filter", contact_damping_filter, 0.0, 1.0, "s"
        )
        self._damped = np.zeros(0)  # the low-passed relative twist (6 k,)
        self._damped_of: tuple[object, tuple, int] | None = None  # (state, grasp, tick)
        self.regularization = float(regularization)
        self.support = support
        self._h_supported = np.zeros(0)  # h − σ g, written in place when σ > 0
        self._context: Context | None = None
        self._context_tick = -1
        self._layout: Layout | None = None
        self._layout_grasp: tuple | None = None
        self._buffers: _Buffers | None = None

    @property
    def support(self) -> float:
        """Share ``σ ∈ [0, 1]`` of the object's weight a support carries [-]."""
        return self._support

    @support.setter
    def support(self, value: float) -> None:
        value = float(value)
        if not 0.0 <= value <= 1.0:  # NaN too
            raise ConfigurationError(f"support must be in [0, 1], got {value!r}")
        self._support = value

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

    def damped_velocity(self, ctx: Context) -> np.ndarray:
        """The relative twists ``ṽ`` ``(6 k,)`` [m/s, rad/s] the no-slip rows damp:
        ``state.contact_velocity`` low-passed with ``T_f`` (class docstring),
        advanced once per tick (a buffer the next tick overwrites)."""
        state = ctx.state
        velocity = state.contact_velocity
        T = self.contact_damping_filter
        if T == 0.0:
            return velocity
        seen = self._damped_of
        if (
            seen is None
            or seen[0] is not state
            or seen[1] is not state.grasp
            or self._damped.shape != velocity.shape
        ):
            self._damped = velocity.copy()  # a new grasp (or state): start from the reading
        elif seen[2] != state.tick:
            self._damped += (ctx.dt / (T + ctx.dt)) * (velocity - self._damped)
        self._damped_of = (state, state.grasp, state.tick)
        return self._damped

    # ------------------------------------------------------------- assembly

    def _dynamics_rows(self, state: State) -> int:
        return int(state.robot.unactuated_v.size) + 6 * len(state.grasp)

    def _write_equalities(self, ctx: Context, A: np.ndarray, b: np.ndarray) -> None:
        """Write the dynamics and no-slip rows into ``A``, ``b``
        (:func:`wbc.formulation.equality_rows`).

        Every entry of the dynamics rows is written; the no-slip rows' ``λ``
        columns are not (they are zero: the caller zeroes them once).
        """
        state = ctx.state
        h = state.h
        if self._support > 0.0:  # only the unactuated rows read it: h_u − σ g_u
            if self._h_supported.shape != h.shape:
                self._h_supported = np.empty(h.shape)
            np.multiply(state.g, -self._support, out=self._h_supported)
            self._h_supported += h
            h = self._h_supported
        equality_rows(
            state.M,
            h,
            state.J_contacts,
            state.robot.unactuated_v,
            state.contact_drift,
            self.damped_velocity(ctx),
            state.contact_error,
            self.contact_damping,
            self.contact_stiffness,
            A,
            b,
        )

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
        H, g = buffers.H, buffers.g
        reset_cost(H, g, self.regularization)  # the Tikhonov term: H = εI, g = 0
        for task in tasks:
            task.add_to(ctx, H, g)
        self._write_constraints(ctx, buffers, constraints)
        self._write_equalities(ctx, buffers.A, buffers.b)
        return Assembly(buffers.qp, ctx, buffers.blocks)

    def _buffers_for(self, ctx: Context) -> _Buffers:
        buffers = self._buffers
        if buffers is None or buffers.H.shape[0] != ctx.layout.n:
            buffers = self._buffers = _Buffers(ctx.layout.n, self.regularization)
        return buffers

    def _write_constraints(
        self, ctx: Context, buffers: _Buffers, constraints: Sequence[Constraint]
    ) -> None:
        """Each constraint's rows into its block: in place, or copied from ``compute``.

        The blocks are laid out again only when the stack, the grasp or a
        constraint's row count changes (the new buffers are zero).
        """
        n = ctx.layout.n
        items: list[tuple[str, str, int]] = []
        computed: list[Equality | Inequality | None] = []
        for constraint in constraints:
            if isinstance(constraint, InequalityConstraint):
                m = constraint.row_count(ctx)
                if not isinstance(m, int) or m < 0:
                    raise ConfigurationError(
                        f"constraint {constraint.name!r} counted {m!r} rows, expected an int >= 0"
                    )
                items.append((constraint.name, "in", m))
                computed.append(None)
            else:
                result = constraint.compute(ctx)
                items.append(_checked_rows(n, constraint, result))
                computed.append(result)
        key = (self._dynamics_rows(ctx.state), ctx.layout.contact_names, items)
        if buffers.rows_key != key:
            buffers.set_rows(key, self._row_names(ctx), items)  # zeroed, with views
        for constraint, rows, views in zip(constraints, computed, buffers.views, strict=True):
            if rows is None:  # an InequalityConstraint: it writes its own block
                constraint.compute_into(ctx, *views)
            else:
                for view, value in zip(views, rows, strict=True):
                    view[...] = value


def _checked_rows(n: int, constraint: Constraint, rows: object) -> tuple[str, str, int]:
    """``(name, kind, rows)`` of a constraint's ``compute``, checked against ``n``.

    Raises:
        ConfigurationError: Naming the constraint if its result is not an
            :class:`Equality` or :class:`Inequality` of arrays fitting ``x``.
    """
    name = constraint.name
    if isinstance(rows, Equality):
        shape_A, shape_b = np.shape(rows.A), np.shape(rows.b)
        m = shape_b[0] if len(shape_b) == 1 else -1
        if shape_A != (m, n):
            raise ConfigurationError(
                f"constraint {name!r} returned A {shape_A}, b {shape_b} for n = {n}"
            )
        return name, "eq", m
    if isinstance(rows, Inequality):
        shape_C, shape_l, shape_u = np.shape(rows.C), np.shape(rows.l), np.shape(rows.u)
        m = shape_C[0] if len(shape_C) == 2 else -1
        if shape_C != (m, n) or shape_l != (m,) or shape_u != (m,):
            raise ConfigurationError(
                f"constraint {name!r} returned C {shape_C}, l {shape_l}, u {shape_u} for n = {n}"
            )
        return name, "in", m
    raise ConfigurationError(
        f"constraint {name!r} returned {type(rows).__name__}, "
        "expected wbc.constraint.Equality or Inequality"
    )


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
        m_eq = sum(m for _, m in own) + sum(m for _, kind, m in items if kind == "eq")
        m_in = sum(m for _, kind, m in items if kind == "in")
        self.A, self.b = np.zeros((m_eq, n)), np.zeros(m_eq)
        self.C, self.l, self.u = np.zeros((m_in, n)), np.zeros(m_in), np.zeros(m_in)
        self.qp = QuadraticProgram(self.H, self.g, self.A, self.b, self.C, self.l, self.u)
        own_blocks, eq_blocks, in_blocks = [], [], []
        #: per constraint, in order, views of its rows: ``(A, b)`` or ``(C, l, u)``
        #: (kept while the layout holds)
        self.views: list[tuple[np.ndarray, ...]] = []
        start = {"eq": 0, "in": 0}
        for name, m in own:
            own_blocks.append(RowBlock(name, "eq", slice(start["eq"], start["eq"] + m)))
            start["eq"] += m
        for name, kind, m in items:
            rows = slice(start[kind], start[kind] + m)
            start[kind] += m
            if kind == "eq":
                eq_blocks.append(RowBlock(name, kind, rows))
                self.views.append((self.A[rows], self.b[rows]))
            else:
                in_blocks.append(RowBlock(name, kind, rows))
                self.views.append((self.C[rows], self.l[rows], self.u[rows]))
        self.blocks: list[RowBlock] = [*own_blocks, *eq_blocks, *in_blocks]
        self.rows_key = key


# ---------------------------------------------------------------- kernels


@kernel
def dynamics_rows(
    M: np.ndarray,
    h: np.ndarray,
    J_contacts: np.ndarray,
    rows: np.ndarray,
    sign: float,
    out: np.ndarray,
    offset: np.ndarray,
) -> None:
    """Rows ``i`` of ``M q̈ + h − J_cᵀ λ``, affine in ``x = (q̈, λ)`` (:mod:`wbc.formulation`).

    Row ``r`` of ``out`` is ``[M_i, −(J_cᵀ)_i]`` and ``offset[r] = sign · h_i``
    for ``i = rows[r]``: with ``sign = 1`` the torque map of the actuated rows
    (``τ = out x + offset``), with ``sign = −1`` the unactuated rows
    ``out x = offset``.

    Args:
        M: Joint-space inertia ``(nv, nv)``.
        h: Nonlinear effects ``(nv,)``.
        J_contacts: Stacked contact Jacobians ``(6 k, nv)``.
        rows: Velocity indices ``(m,)``.
        sign: ``±1``.
        out: Written, first ``m`` rows of ``(≥ m, nv + 6 k)``.
        offset: Written, first ``m`` entries.
    """
    nv, m = M.shape[0], J_contacts.shape[0]
    for r in range(rows.shape[0]):
        i = rows[r]
        for j in range(nv):
            out[r, j] = M[i, j]
        for j in range(m):
            out[r, nv + j] = -J_contacts[j, i]
        offset[r] = sign * h[i]


@kernel
def grasp_rows(
    J_contacts: np.ndarray,
    drift: np.ndarray,
    velocity: np.ndarray,
    error: np.ndarray,
    damping: float,
    stiffness: float,
    out: np.ndarray,
    rhs: np.ndarray,
) -> None:
    """No-slip rows ``J_c q̈ = −J̇_c v − K_d ṽ_c − K_p e`` (:mod:`wbc.formulation`),
    ``velocity`` the damped relative twist ``ṽ_c``.

    Writes ``J_c`` into the first ``nv`` columns of ``out`` ``(6 k, ≥ nv)``
    (the other columns are left as they are) and the right-hand side into
    ``rhs`` ``(6 k,)``.
    """
    m, nv = J_contacts.shape
    for i in range(m):
        for j in range(nv):
            out[i, j] = J_contacts[i, j]
        rhs[i] = -drift[i] - damping * velocity[i] - stiffness * error[i]


@kernel
def equality_rows(
    M: np.ndarray,
    h: np.ndarray,
    J_contacts: np.ndarray,
    unactuated: np.ndarray,
    drift: np.ndarray,
    velocity: np.ndarray,
    error: np.ndarray,
    damping: float,
    stiffness: float,
    A: np.ndarray,
    b: np.ndarray,
) -> None:
    """The equality rows of :class:`wbc.formulation.Formulation` in one call.

    The unactuated dynamics rows (:func:`dynamics_rows` with ``sign = −1``)
    first, then the no-slip rows (:func:`grasp_rows`) below them, in the
    first ``nv`` columns (the no-slip rows' ``λ`` columns are left as they are).
    """
    m = unactuated.shape[0]
    dynamics_rows(M, h, J_contacts, unactuated, -1.0, A, b)
    grasp_rows(J_contacts, drift, velocity, error, damping, stiffness, A[m:], b[m:])


@kernel
def reset_cost(H: np.ndarray, g: np.ndarray, diagonal: float) -> None:
    """``H ← diagonal · I``, ``g ← 0`` in place: the cost before the tasks add theirs."""
    n = H.shape[0]
    for i in range(n):
        for j in range(n):
            H[i, j] = 0.0
        H[i, i] = diagonal
        g[i] = 0.0


@warms
def _warm_up() -> None:
    z1, z2, e = np.zeros(6), np.zeros((6, 6)), np.eye(6)
    index = np.arange(6, dtype=np.int64)
    dynamics_rows(e, z1, z2, index, 1.0, np.zeros((6, 12)), z1.copy())  # n = nv + 6
    equality_rows(e, z1, z2, index, z1, z1, z1, 1.0, 1.0, np.zeros((12, 12)), np.zeros(12))
    reset_cost(z2.copy(), z1.copy(), 1.0)
