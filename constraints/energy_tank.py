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

The tank is updated after every step from the measured motion, as the port
power of the torque held over the step at the velocity measured *after* it:

.. math::

    \Delta T = -\Delta t \left(\tau_k^T \tilde v_{a,k+1}
        - \bar g^T \tilde v_{k+1}\right) - \Delta V,
    \qquad \bar g = \tfrac12 \left(g(\tilde q_k) + g(\tilde q_{k+1})\right),

with ``ΔV`` the change of the springs' energy between the measured states.
The gravity term is the trapezoid rule for ``ΔU``, the gravitational
potential's change (exact to third order in the step).

Why the velocity after the step: ``τ_k`` was computed from the reading
``q̃_k``, so booking the work as ``τ_kᵀ (q̃_{k+1} − q̃_k)`` pairs the torque
with its own reading's noise ``n_k`` (a joint-space stiffness ``K`` puts
``−K n_k`` into ``τ_k``): it books ``E[−τ_kᵀ n_k] = tr(K) σ_q²`` of work
nobody did, every step; on the dual-arm push held still with ``σ_q = 1e-3``
rad, about 1 J/s. The reading ``ṽ_{k+1}`` is taken after ``τ_k`` was sent, so
its noise is independent of ``τ_k`` and of ``q̃_k``: the booking is unbiased.

Why gravity as a power, not as ``U(q̃_{k+1}) − U(q̃_k)``: both are unbiased,
but the difference of two readings of ``U`` carries each reading's noise
(``|g| σ_q``, 0.04 J per reading there) into the level, and the gate and the
row spend whatever the level shows above the floor but cannot take back what
a later reading removes, so an empty tank would pay out the largest excursion
of that noise. As a power the level's noise is a zero-mean random walk of
steps ``Δt |τ − g| σ_v`` (6e-4 J there; gravity compensation cancels in it).
At the floor that walk is reflected: a tank held empty for ``N`` ticks can
still overspend about ``σ_step √(2N/π)`` (0.014 J per 1000 ticks there).

Both need a velocity reading whose noise is independent of the previous
reading's; a velocity made by differencing or filtering ``q̃`` would bring
the correlation back (filtered: the damping ``−D ṽ_k`` in ``τ_k`` then fills
the tank).

The booking is exact for MuJoCo's semi-implicit Euler (``Euler``,
``implicit``, ``implicitfast``) at one substep per control period, where
``q_{k+1} = q_k ⊕ Δt v_{k+1}``, up to the trapezoid rule's third-order
error. With ``n`` substeps (a control rate below the simulation rate, or a
real robot) the step moves less than ``Δt v_{k+1}`` and the booking charges
``≈ ½ Δt² (n − 1)/n q̈ᵀ M q̈ ≥ 0`` more than the work done, the safe side,
vanishing with ``Δt``.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Protocol

import numpy as np

from wbc.constraint import InequalityConstraint
from wbc.exceptions import ConfigurationError
from wbc.jit import kernel, warms
from wbc.layout import Context
from wbc.tank import EnergyGate, new_books


class Spring(Protocol):
    """A task with a virtual spring whose energy the tank accounts for.

    The tank sets :attr:`energy_gate` (its :class:`wbc.tank.EnergyGate`, or
    ``None`` when disabled); the spring asks it before it injects energy by a
    change no decision variable controls. The tank's row of a tick reads the
    spring's energy and power after the tasks have added their costs.
    """

    energy_gate: object

    def potential_energy(self, ctx: Context) -> float:
        """``V`` [J], the spring's energy at this tick's state."""
        ...

    def power(self, ctx: Context) -> float:
        """``V̇`` [W], the rate of :meth:`potential_energy` at the current velocity."""
        ...


class EnergyTank(InequalityConstraint):
    """Energy tank constraint and its state.

    Args:
        springs: Tasks with a virtual spring (:class:`Spring`: ``energy_gate``,
            ``potential_energy``, ``power``), e.g. :class:`wbc.tasks.ObjectImpedance`.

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
        self._gravity = np.zeros(0)  # g(q) [N·m, N] at the last compute, ``(nv,)``
        self._computed = False  # whether a tick ran since the reset
        for spring in self.springs:
            spring.energy_gate = self.gate if self.enabled else None

    # ------------------------------------------------------------ books

    @property
    def energy(self) -> float:
        """Tank level ``T`` [J] (kept in the books of :attr:`gate`)."""
        return self.gate.level

    @energy.setter
    def energy(self, value: float) -> None:
        self.gate.level = value

    @property
    def minimum(self) -> float:
        """Floor ``T_min`` [J]."""
        return self.gate.floor

    @property
    def margin(self) -> float:
        """``δ`` [J], the zero-order-hold allowance of the row."""
        return self.gate.margin

    @property
    def booked_spring_energy(self) -> float:
        """``V`` [J] of the springs at the last booking (the tick's row or ``after_step``)."""
        return float(self.gate.books[0]["spring_energy"])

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
        self.dissipated += book_energy(self.gate.books, delta, self.maximum)

    def reset(self, ctx: Context) -> None:
        self.energy = self.initial
        self.dissipated = 0.0
        self._computed = False
        self.gate.books[0]["spring_energy"] = self.spring_energy(ctx)

    def after_step(self, ctx: Context, info: object) -> None:
        """Book the energy of the step just taken, the torque held over it at the
        velocity measured after it: ``ΔT = −Δt (τᵀ v_a − ḡᵀ v) − ΔV``
        (:func:`wbc.constraints.energy_tank.tank_step`)."""
        if not self._computed:
            return
        tau = np.ascontiguousarray(info.tau, dtype=np.float64)  # type: ignore[attr-defined]
        state = ctx.state
        v_index = state.robot.actuated_v
        if tau.shape != v_index.shape:
            raise ConfigurationError(
                f"the step's torques have shape {tau.shape}, expected {v_index.shape}"
            )
        V = self.spring_energy(ctx)
        books = self.gate.books[0]
        booked, books["spring_energy"] = float(books["spring_energy"]), V
        self.dissipated += tank_step(
            tau,
            state.v,
            v_index,
            self._gravity,
            state.g,
            ctx.dt,
            V,
            booked,
            self.gate.books,
            self.maximum,
        )

    # ------------------------------------------------------------ row

    def row_count(self, ctx: Context) -> int:
        return 1 if self.enabled else 0

    def compute_into(self, ctx: Context, C: np.ndarray, l: np.ndarray, u: np.ndarray) -> None:
        """Book the springs' energy change since the last booking, start the
        gate's tick and write the row (one call, :func:`wbc.constraints.energy_tank.tank_tick`).

        The springs' energy and power are those of this tick, after the tasks
        added their costs (a stiffness or reference update gated by the tank
        is then booked here). The budget is never below "inject nothing": if
        the zero-order-hold error left the tank a hair under its floor, the
        row stays feasible. Disabled, the tank only keeps its books.
        """
        state = ctx.state
        V = self.spring_energy(ctx)
        if self.enabled:
            self.dissipated += tank_tick(
                self.gate.books,
                V,
                self.spring_power(ctx),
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
        else:
            books = self.gate.books[0]
            delta, books["spring_energy"] = float(books["spring_energy"]) - V, V
            self._book(delta)
            self.gate.new_tick()
        if self._gravity.shape != state.g.shape:
            self._gravity = np.empty(state.g.shape)
        self._gravity[:] = state.g
        self._computed = True


# ---------------------------------------------------------------- kernels


@kernel
def book_energy(books: np.ndarray, delta: float, maximum: float) -> float:
    """Add ``delta`` [J] to the tank level ``books[0].level``, capped at ``maximum``;
    returns the energy spilled at the cap (:class:`wbc.constraints.EnergyTank`)."""
    b = books[0]
    level = b.level + delta
    spilled = 0.0
    if level > maximum:
        spilled = level - maximum
        level = maximum
    b.level = level
    return spilled


@kernel
def tank_tick(
    books: np.ndarray,
    V: float,
    P: float,
    maximum: float,
    dt: float,
    v: np.ndarray,
    g: np.ndarray,
    v_index: np.ndarray,
    tau_matrix: np.ndarray,
    tau_offset: np.ndarray,
    C: np.ndarray,
    lower: np.ndarray,
    upper: np.ndarray,
) -> float:
    """One tick of :class:`wbc.constraints.EnergyTank`.

    ``V`` [J] and ``P`` [W] are the springs' energy and power at this tick.
    Books ``delta``, the springs' energy ``books[0].spring_energy`` at the last
    booking less ``V`` (which then becomes the booked one), capped at
    ``maximum`` (:func:`book_energy`), starts the gate's tick (nothing
    granted) and writes the tank row
    (:func:`tank_row`) for the budget ``max(T − T_min − δ, 0) / dt`` less
    ``P`` into ``C`` ``(1, n)``, ``lower`` and ``upper`` ``(1,)``
    (``lower = −inf``). Returns the energy spilled at the cap.
    """
    b = books[0]
    delta = b.spring_energy - V
    b.spring_energy = V
    spilled = book_energy(books, delta, maximum)
    b.granted = 0.0
    budget = max(b.level - b.floor - b.margin, 0.0) / dt
    lower[0] = -np.inf
    upper[0] = tank_row(v, g, v_index, tau_matrix, tau_offset, budget - P, C[0])
    return spilled


@kernel
def tank_work(
    tau: np.ndarray,
    v: np.ndarray,
    v_index: np.ndarray,
    g_before: np.ndarray,
    g: np.ndarray,
    dt: float,
) -> float:
    """``Δt (τᵀ v_a − ḡᵀ v)``, ``ḡ = ½ (g_before + g)``: the work [J] of the torques
    ``tau`` ``(na,)`` [N·m] held over a step of ``dt`` [s] beyond gravity,
    at the velocity ``v`` ``(nv,)`` measured after the step.

    ``v_a = v[v_index]``, the actuated velocities in actuator order, as ``tau``;
    ``g_before``, ``g`` ``(nv,)``: the generalized gravity at the states before
    and after the step (why this booking: :mod:`wbc.constraints.energy_tank`).
    """
    power = 0.0
    for k in range(v_index.shape[0]):
        power += tau[k] * v[v_index[k]]
    for i in range(v.shape[0]):
        power -= 0.5 * (g_before[i] + g[i]) * v[i]
    return dt * power


@kernel
def tank_step(
    tau: np.ndarray,
    v: np.ndarray,
    v_index: np.ndarray,
    g_before: np.ndarray,
    g: np.ndarray,
    dt: float,
    spring_energy: float,
    spring_energy_before: float,
    books: np.ndarray,
    maximum: float,
) -> float:
    """Book the step just taken into the tank level ``books[0].level``
    (:meth:`wbc.constraints.EnergyTank.after_step`): ``ΔT = −(W + ΔV)`` with
    ``W`` = :func:`tank_work` and ``ΔV = spring_energy − spring_energy_before``,
    capped at ``maximum`` (:func:`book_energy`); returns the energy spilled at
    the cap.
    """
    work = tank_work(tau, v, v_index, g_before, g, dt)
    return book_energy(books, -(work + spring_energy - spring_energy_before), maximum)


@kernel
def tank_row(
    v: np.ndarray,
    g: np.ndarray,
    v_index: np.ndarray,
    tau_matrix: np.ndarray,
    tau_offset: np.ndarray,
    free: float,
    row: np.ndarray,
) -> float:
    r"""The row ``v_aᵀ T_x x ≤ vᵀ g + free − v_aᵀ t₀`` of :class:`wbc.constraints.EnergyTank`.

    ``τ = T_x x + t₀`` is the torque map and ``free`` the power the tank may
    spend this tick beyond gravity compensation, ``budget − V̇``. Writes
    ``v_aᵀ T_x`` into ``row`` ``(n,)`` and returns the right-hand side.
    """
    rhs = free
    for i in range(v.shape[0]):
        rhs += v[i] * g[i]
    for j in range(row.shape[0]):
        row[j] = 0.0
    for k in range(v_index.shape[0]):
        vk = v[v_index[k]]
        rhs -= vk * tau_offset[k]
        for j in range(row.shape[0]):
            row[j] += vk * tau_matrix[k, j]
    return rhs


@warms
def _warm_up() -> None:
    z1 = np.zeros(6)
    frozen = np.zeros(6)
    frozen.flags.writeable = False
    index = np.arange(6, dtype=np.int64)
    tank_step(z1, frozen, index, z1, z1, 1e-3, 0.0, 0.0, new_books(1.0), 1.0)
    book_energy(new_books(1.0), 0.0, 1.0)
    row = np.zeros((1, 12))
    tank_tick(new_books(1.0), 0.0, 0.0, 1.0, 1.0, frozen, z1, index[:3],
              np.zeros((3, 12)), z1[:3], row, z1[:1].copy(), z1[:1].copy())  # fmt: skip
