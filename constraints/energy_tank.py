r"""Energy tank that keeps the controller passive (seed 000, "virtual energy tanks").

Storage ``H = ½ vᵀ M v + V + T``: kinetic energy, the energy ``V`` of the
tasks' virtual springs, and the tank ``T``. The tank pays for every joule the
controller injects beyond gravity compensation and the springs,

.. math::

    \dot T = -\left(v_a^T \tau - v^T g(q) + \dot V\right),

so that ``Ḣ = v_objᵀ F_ext``: the closed loop is passive at the interaction
port as long as ``T ≥ T_min``. ``T`` is capped at ``T_max`` (the excess is
dissipated). Each cycle adds the row (zero-order hold, ``δ`` covers its error)

.. math::

    \Delta t\, v_a^T \tau \le \Delta t\,(v^T g - \dot V) + T_k - T_{min} - \delta,

linear in ``x`` through ``τ = T_x x + t₀``. A passive impedance law meets it
with margin, so it binds only on non-passive actions. Changes that no decision
variable affects (a spring's stiffness raised, its reference moved) are gated
instead: each spring asks the tank's :attr:`EnergyTank.gate` (a
:class:`wbc.tank.EnergyGate`) before injecting energy, and
gets only what the tank holds, so the row can never make the QP infeasible.

The tank is updated after every step from the measured motion, exactly for a
torque held over the step: ``ΔT = −(τᵀ Δq_a − ΔU + ΔV)``, with ``U`` the
gravitational potential energy.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Protocol

import numpy as np

from wbc.compiled import Plan, Tick, mark_bound, quietly, version
from wbc.constraint import InequalityConstraint
from wbc.exceptions import ConfigurationError
from wbc.kernels import book_energy, tank_after_step, tank_step, tank_tick
from wbc.layout import Context
from wbc.state import State
from wbc.tank import FLOOR, LEVEL, MARGIN, EnergyGate


class Spring(Protocol):
    """A task with a virtual spring whose energy the tank accounts for."""

    energy_gate: object

    def potential_energy(self, ctx: Context) -> float: ...

    def error(self, ctx: Context) -> np.ndarray: ...

    def error_rate(self, ctx: Context) -> np.ndarray: ...

    def power(self, ctx: Context) -> float:
        """``eᵀ K ė`` [W], the rate of :meth:`potential_energy` at the current velocity."""
        ...


class EnergyTank(InequalityConstraint):
    """Energy tank constraint and its state.

    Args:
        springs: Tasks with a virtual spring (:class:`Spring`: ``potential_energy``,
            ``power``, ``error``, ``error_rate``), e.g. :class:`wbc.tasks.ObjectImpedance`.

    Keyword Args:
        initial: ``T(0)`` [J].
        minimum: ``T_min`` [J].
        maximum: ``T_max`` [J].
        margin: ``δ`` [J], the zero-order-hold allowance of the row.
        enabled: With ``False`` the tank only keeps its books (no row, no
            gating): the energy the controller injects then shows as ``T``
            falling below ``T_min``.
    """

    name = "energy_tank"

    def __init__(
        self,
        springs: Sequence[Spring],
        *,
        initial: float = 1.0,
        minimum: float = 0.1,
        maximum: float = 2.0,
        margin: float = 1e-3,
        enabled: bool = True,
    ) -> None:
        values = {"initial": initial, "minimum": minimum, "maximum": maximum, "margin": margin}
        for key, value in values.items():
            if not np.isfinite(value):
                raise ConfigurationError(f"tank {key} must be finite, got {value!r}")
        if not 0 <= minimum < initial <= maximum:
            raise ConfigurationError(
                f"tank needs 0 <= minimum < initial <= maximum, got minimum={minimum!r}, "
                f"initial={initial!r}, maximum={maximum!r}"
            )
        if margin < 0:
            raise ConfigurationError(f"tank margin must be >= 0, got {margin!r}")
        self.springs = list(springs)
        self.initial, self.maximum = float(initial), float(maximum)
        self.enabled = bool(enabled)
        self.gate = EnergyGate(self.initial, float(minimum), float(margin))
        self.dissipated = 0.0  # [J] spilled at the cap
        self._last: tuple[np.ndarray, float] | None = None  # (q, U) at the last compute
        self._booked = np.zeros(1)  # V of the springs at the last booking (the kernels write it)
        self._change = np.zeros(1)  # ΔU of the step being booked (read by the after-step plan)
        self._after: tuple = (None, None)  # (key, plan) of the after-step booking
        for spring in self.springs:
            spring.energy_gate = self.gate if self.enabled else None

    # ------------------------------------------------------------ books

    @property
    def energy(self) -> float:
        """Tank level ``T`` [J] (kept in the books of :attr:`gate`)."""
        return float(self.gate.books[LEVEL])

    @energy.setter
    def energy(self, value: float) -> None:
        self.gate.books[LEVEL] = value

    @property
    def minimum(self) -> float:
        """Floor ``T_min`` [J]."""
        return float(self.gate.books[FLOOR])

    @property
    def margin(self) -> float:
        """``δ`` [J], the zero-order-hold allowance of the row."""
        return float(self.gate.books[MARGIN])

    @property
    def booked_spring_energy(self) -> float:
        """``V`` [J] of the springs at the last booking (the tick's row or ``after_step``)."""
        return float(self._booked[0])

    def spring_energy(self, ctx: Context) -> float:
        """``V`` [J]: sum of the springs' energies."""
        V = 0.0
        for spring in self.springs:
            V += spring.potential_energy(ctx)
        return float(V)

    def spring_power(self, ctx: Context) -> float:
        """``V̇ ≈ Σ eᵀ K ė`` [W] at the current velocity."""
        P = 0.0
        for spring in self.springs:
            P += spring.power(ctx)
        return float(P)

    def _book(self, delta: float) -> None:
        """Add ``delta`` [J] to the level, spill what exceeds the cap."""
        spilled = book_energy(self.gate.books, delta, self.maximum)
        quietly(self, "dissipated", self.dissipated + spilled)

    def reset(self, ctx: Context) -> None:
        self.energy = self.initial
        self.dissipated = 0.0
        self._last = None
        self._booked[0] = self.spring_energy(ctx)
        self._after_plan(ctx.state)  # bound now, so no step loads it

    def after_step(self, ctx: Context, info: object) -> None:
        """Book the energy of the step just taken (measured motion, applied torque).

        One compiled call (:func:`wbc.kernels.tank_after_step`, bound into a
        :class:`~wbc.compiled.Plan`) when every spring gives its arrays
        (``spring_arrays``, as :class:`wbc.tasks.ObjectImpedance` does); else
        the springs are asked for their energy.
        """
        if self._last is None:
            return
        q_before, U = self._last
        tau = np.ascontiguousarray(info.tau, dtype=np.float64)  # type: ignore[attr-defined]
        state = ctx.state
        q_index = state.robot.actuated_q
        if tau.shape != q_index.shape:
            raise ConfigurationError(
                f"the step's torques have shape {tau.shape}, expected {q_index.shape}"
            )
        self._change[0] = state.potential_energy - U
        plan = self._after_plan(state)
        if plan is not None:
            spilled = plan(tau, state.q, q_before)[0]
        else:
            V = self.spring_energy(ctx)
            books, maximum = self.gate.books, self.maximum
            booked, self._booked[0] = self._booked[0], V
            spilled = tank_step(
                tau, state.q, q_before, q_index, self._change[0], V, booked, books, maximum
            )
        quietly(self, "dissipated", self.dissipated + spilled)  # bookkeeping, not a setting

    def _after_plan(self, state: State) -> Plan | None:
        """The after-step booking's plan for ``state`` and the springs' arrays, bound
        while no setting of the tank or a spring changes (``None`` if a spring
        gives no arrays, or there is no object)."""
        key = (version(), state, tuple(map(id, self.springs)))
        cached, plan = self._after
        if cached == key:
            return plan
        getters = [getattr(spring, "spring_arrays", None) for spring in self.springs]
        plan = None
        if getters and state.robot.has_object and all(get is not None for get in getters):
            arrays = [get() for get in getters]  # type: ignore[misc]
            if any(a is None for a in arrays):
                return None  # a spring without a reference yet: asked again next tick
            # stand-ins of this tick's torque, q and last q, of their types
            tau = np.zeros(state.robot.na)
            q, q_before = state.q.copy(), state.q.copy()
            q.setflags(write=False)
            q_before.setflags(write=False)
            args = (
                tau,
                q,
                q_before,
                state.robot.actuated_q,
                self._change,
                state.T_world_object_homogeneous,
                tuple(a[0] for a in arrays),
                tuple(a[1] for a in arrays),
                self._booked,
                self.gate.books,
                self.maximum,
            )
            plan = Plan.bind([Tick(((tank_after_step, args),))], (tau, q, q_before), None)
            if plan is not None:  # it holds their settings: a change must count
                mark_bound([self, *self.springs])
        quietly(self, "_after", (key, plan))
        return plan

    # ------------------------------------------------------------ row

    def row_count(self, ctx: Context) -> int:
        return 1 if self.enabled else 0

    def tick_into(self, ctx: Context, C: np.ndarray, l: np.ndarray, u: np.ndarray) -> Tick | None:
        """The row in one compiled call (:func:`wbc.kernels.tank_tick`) when the
        tank is enabled and every spring's compiled call of this tick writes
        its energy and power (:meth:`wbc.tasks.ObjectImpedance.ticked`); else
        ``None`` (:meth:`compute_into` asks the springs)."""
        state = ctx.state
        terms = []
        for spring in self.springs:
            ticked = getattr(spring, "ticked", None)
            if ticked is None or not ticked(state):
                return None
            terms.append(spring.terms)  # type: ignore[attr-defined]
        if not self.enabled or not terms:  # (Numba cannot iterate an empty tuple)
            return None
        return self._tick(ctx, tuple(terms), C, l, u)

    def _tick(
        self, ctx: Context, terms: tuple, C: np.ndarray, l: np.ndarray, u: np.ndarray
    ) -> Tick:
        """The row's call on the springs' ``terms`` (``[·, ·, V, P]`` each)."""
        state = ctx.state
        # one compiled call books the spring energy that stiffness or reference
        # updates changed since the last booking, starts the gate's tick and
        # writes the row; the budget is never below "inject nothing": if the
        # zero-order-hold error left the tank a hair under its floor, the row
        # stays feasible
        args = (
            self.gate.books,
            self._booked,
            terms,
            self.maximum,
            ctx.dt,
            state.v,
            state.g,
            state.robot.actuated_v,
            ctx.tau_matrix,
            ctx.tau_offset,
            C,
            l,
            u,
        )
        return Tick(((tank_tick, args),), self._finish)

    def _finish(self, ctx: Context, results: tuple) -> None:
        quietly(self, "dissipated", self.dissipated + results[0])
        quietly(self, "_last", (ctx.state.q, ctx.state.potential_energy))  # q: the tick's own copy

    def compute_into(self, ctx: Context, C: np.ndarray, l: np.ndarray, u: np.ndarray) -> None:
        tick = self.tick_into(ctx, C, l, u)
        if tick is None and self.enabled:  # springs that are asked (Spring)
            spring = np.array([0.0, 0.0, self.spring_energy(ctx), self.spring_power(ctx)])
            tick = self._tick(ctx, (spring,), C, l, u)
        if tick is not None:
            tick.run(ctx)
            return
        state = ctx.state  # disabled: only the books
        V = self.spring_energy(ctx)
        delta, self._booked[0] = self._booked[0] - V, V
        quietly(self, "_last", (state.q, state.potential_energy))  # q: the tick's own copy
        self._book(delta)
        self.gate.new_tick()
