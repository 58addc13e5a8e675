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

import numpy as np

from .constraint import Constraint, Equality, Inequality
from .exceptions import ConfigurationError
from .layout import Context, Layout
from .qp import QuadraticProgram
from .state import State
from .task import Task


@dataclass
class RowBlock:
    """Where one constraint's rows sit in the assembled QP."""

    name: str
    kind: str  # "eq" or "in"
    rows: slice


@dataclass
class Assembly:
    """An assembled QP with its context and row map."""

    qp: QuadraticProgram
    ctx: Context
    blocks: list[RowBlock] = field(default_factory=list)


class Formulation:
    """Builds the grasp QP each tick.

    Keyword Args:
        contact_stiffness: Baumgarte gain ``K_p`` on the hand–object pose drift [1/s²].
        contact_damping: Baumgarte gain ``K_d`` on the relative twist [1/s].
        regularization: Weight of the Tikhonov term on ``x`` that keeps the
            Hessian positive definite.
    """

    def __init__(
        self,
        *,
        contact_stiffness: float = 100.0,
        contact_damping: float = 20.0,
        regularization: float = 1e-8,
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
        self._context: Context | None = None
        self._context_tick = -1
        self._layout: Layout | None = None
        self._layout_grasp: tuple | None = None

    # ------------------------------------------------------------------ ctx

    def context(self, state: State, dt: float) -> Context:
        """Layout and torque map of this tick (computed once per tick and ``dt``)."""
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
        act = state.robot.actuated_v
        tau_matrix = np.zeros((act.size, layout.n))
        tau_matrix[:, layout.qdd] = state.M[act, :]
        for k, terms in enumerate(state.contacts):
            tau_matrix[:, layout.wrench(k)] = -terms.J[:, act].T
        self._context = Context(state, layout, tau_matrix, state.h[act].copy(), float(dt))
        self._context_tick = state.tick
        return self._context

    # ------------------------------------------------------------- assembly

    def equalities(self, ctx: Context) -> list[tuple[str, Equality]]:
        """Dynamics of the unactuated coordinates and the no-slip rows."""
        state, layout = ctx.state, ctx.layout
        rows: list[tuple[str, Equality]] = []
        un = state.robot.unactuated_v
        if un.size:
            A = np.zeros((un.size, layout.n))
            A[:, layout.qdd] = state.M[un, :]
            for k, terms in enumerate(state.contacts):
                A[:, layout.wrench(k)] = -terms.J[:, un].T
            rows.append(("dynamics", Equality(A, -state.h[un])))
        for k, terms in enumerate(state.contacts):
            A = np.zeros((6, layout.n))
            A[:, layout.qdd] = terms.J
            b = (
                -terms.drift
                - self.contact_damping * terms.velocity
                - self.contact_stiffness * terms.error
            )
            rows.append((f"grasp_{layout.contact_names[k]}", Equality(A, b)))
        return rows

    def assemble(
        self, ctx: Context, tasks: Sequence[Task], constraints: Sequence[Constraint]
    ) -> Assembly:
        """The QP of this tick."""
        n = ctx.layout.n
        H = self.regularization * np.eye(n)
        g = np.zeros(n)
        for task in tasks:
            A, b, w = task.compute(ctx)
            if A.shape[0] == 0:
                continue
            if A.shape[1] != n or b.shape != (A.shape[0],):
                raise ConfigurationError(
                    f"task {task.name!r} returned A {A.shape}, b {b.shape} for n = {n}"
                )
            WA = A * w if np.ndim(w) == 0 else A * np.asarray(w)[:, None]
            H += A.T @ WA
            g -= WA.T @ b

        eqs: list[tuple[str, Equality]] = self.equalities(ctx)
        ins: list[tuple[str, Inequality]] = []
        for constraint in constraints:
            rows = constraint.compute(ctx)
            if isinstance(rows, Equality):
                eqs.append((constraint.name, rows))
            else:
                ins.append((constraint.name, rows))

        blocks: list[RowBlock] = []
        start = 0
        for name, e in eqs:
            blocks.append(RowBlock(name, "eq", slice(start, start + e.A.shape[0])))
            start += e.A.shape[0]
        start = 0
        for name, i in ins:
            blocks.append(RowBlock(name, "in", slice(start, start + i.C.shape[0])))
            start += i.C.shape[0]

        qp = QuadraticProgram(
            H=H,
            g=g,
            A=np.vstack([e.A for _, e in eqs]) if eqs else np.zeros((0, n)),
            b=np.concatenate([e.b for _, e in eqs]) if eqs else np.zeros(0),
            C=np.vstack([i.C for _, i in ins]) if ins else np.zeros((0, n)),
            l=np.concatenate([i.l for _, i in ins]) if ins else np.zeros(0),
            u=np.concatenate([i.u for _, i in ins]) if ins else np.zeros(0),
        )
        return Assembly(qp, ctx, blocks)
