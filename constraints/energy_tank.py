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

The tank is updated after every step from the measured motion, as the power
of the torque held over the step and of the conservative forces (gravity and
the springs) at the velocity measured *after* it:

.. math::

    \Delta T = -\Delta t \left(\tau_k^T \tilde v_{a,k+1}
        - \bar g^T \tilde v_{k+1} + \bar f^T \tilde v_{k+1}\right),
    \qquad \bar g = \tfrac12 \left(g(\tilde q_k) + g(\tilde q_{k+1})\right),
    \quad \bar f = \tfrac12 \left(\nabla V(\tilde q_k) + \nabla V(\tilde q_{k+1})\right),

with ``∇V = ∂V/∂q`` the springs' gradient (:meth:`Spring.energy_gradient`)
with their parameters (reference, stiffness) as they were over the step.
Both terms are the trapezoid rule for a potential's change, ``ΔU`` and the
motion's ``ΔV`` (exact to third order in the step). At each tick, after the
tasks moved their references or stiffnesses (as far as the gate allowed),
the tank books ``ΔT = −(V(q̃_k, p_k) − V(q̃_k, p_{k−1}))``: the energy the new
parameters ``p_k`` give the springs at the one reading ``q̃_k``. So the
motion and the parameters are booked apart, nothing twice: the gradient
holds the parameters fixed, and the reference's velocity, which the
parameter change books, is not in ``∇V``.

Why the velocity after the step: ``τ_k`` was computed from the reading
``q̃_k``, so booking the work as ``τ_kᵀ (q̃_{k+1} − q̃_k)`` pairs the torque
with its own reading's noise ``n_k`` (a joint-space stiffness ``K`` puts
``−K n_k`` into ``τ_k``): it books ``E[−τ_kᵀ n_k] = tr(K) σ_q²`` of work
nobody did, every step; on the dual-arm push held still with ``σ_q = 1e-3``
rad, about 1 J/s. The reading ``ṽ_{k+1}`` is taken after ``τ_k`` was sent, so
its noise is independent of ``τ_k`` and of ``q̃_k``, and of ``q̃_{k+1}`` (the
joints' position and velocity noises are independent): the booking is
unbiased.

Why gravity and the springs as powers, not as ``U(q̃_{k+1}) − U(q̃_k)`` and
``V(q̃_{k+1}) − V(q̃_k)``: both are unbiased, but the difference of two
readings of a potential carries each reading's noise into the level
(``|∇U| σ_q``, 0.04 J per reading on the push held still with
``σ_q = 1e-3`` rad; ``|∇V| σ_x`` for the springs, which grows with the
stiffness and the stretch), and the gate and the row spend whatever the
level shows above the floor but cannot take back what a later reading
removes, so an empty tank pays out the largest excursion of that noise. On
``push`` with ``stiffen_to=1e4``, a 20 N push, ``σ_q = 5e-4`` rad and
``σ_v = 1e-2`` rad/s (the object pose estimated from the pads, so ``V``
reads that noise: 0.03 J rms) the V difference let the tank fall to
0.007 J against a 0.1 J floor; booked as a power its lowest is 0.1004 J
(seed 0; 0.1008 J over seeds 0–30 with the no-slip rows' ``K_p = 100``).
As a power the level's noise is a zero-mean random walk, of steps
``Δt (τ_k − ḡ + f̄)ᵀ n_{v,k+1}`` with ``n_v`` the velocity reading's noise
(6e-4 J on the push held still, where gravity compensation cancels in it
and the spring is near its rest). At the floor that walk is reflected: a
tank held empty for ``N`` ticks can still overspend about
``σ_step √(2N/π)`` (0.014 J per 1000 ticks there).

Both need a velocity reading whose noise is independent of the previous
reading's; a velocity made by differencing or filtering ``q̃`` would bring
the correlation back (filtered: the damping ``−D ṽ_k`` in ``τ_k`` then fills
the tank).

What keeps the books above the floor under noise is the margin ``δ``. On
that stiffening run the gate empties the tank to ``T_min + 2δ`` in one tick
(the stiffness jumps as far as the tank pays), the row then lets the QP
spend down to ``T_min + δ`` on its plan at ``ṽ_k``, and each booking at
``ṽ_{k+1}`` departs from that plan by ``σ_dev`` = 3.5e-4 J rms; for the ~10 ticks until
the spring's release lifts the level, that walk took it at most 1.2 mJ
below ``T_min + 2δ`` (seeds 0–30, ``K_p = 100``; 1.6 mJ with ``K_p = 0``,
seed 0), inside the default ``2δ = 2`` mJ. At
``σ_q = 1e-3`` rad, ``σ_v = 2e-2`` rad/s the departure is 6.7e-4 J rms and
the dip 2.1 mJ (seeds 0–11): 0.0999 J with ``δ = 1`` mJ, 0.1019 J with
``δ = 2`` mJ. So with noisy readings size ``δ`` to a few ticks of that walk,
``δ ≳ 3 σ_dev``, and more for a tank held at its floor longer (``√N``).

The booking is exact for MuJoCo's semi-implicit Euler (``Euler``,
``implicit``, ``implicitfast``) at one substep per control period, where
``q_{k+1} = q_k ⊕ Δt v_{k+1}``, up to the trapezoid rule's third-order
error. With ``n`` substeps (a control rate below the simulation rate, or a
real robot) the step moves less than ``Δt v_{k+1}`` and the booking charges
``≈ ½ Δt² (n − 1)/n (Sᵀτ − ḡ + f̄)ᵀ q̈`` more than the energy change. The
torque's part, ``q̈ᵀ M q̈ ≥ 0`` (the contact forces do no work), is on the
safe side; the springs' part ``f̄ᵀ q̈`` has either sign. Where the object
impedance renders ``Λ ν̇ = −K e − D ν`` the object's share of the two adds
up to ``−ν̇ᵀ D ν``, whose sum over a run is the boundary term
``−¼ Δt (n − 1)/n [νᵀ D ν]``; the rest stays ``≥ 0``. Both vanish with ``Δt``.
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
    spring's energy, power and gradient after the tasks have added their
    costs; after each step it reads the energy and the gradient at the new
    state, before the next tick changes the spring's parameters.
    """

    energy_gate: object

    def potential_energy(self, ctx: Context) -> float:
        """``V`` [J], the spring's energy at this tick's state."""
        ...

    def power(self, ctx: Context) -> float:
        """``V̇`` [W], the rate of :meth:`potential_energy` at the current velocity,
        the motion of the spring's reference included (the tank's row)."""
        ...

    def energy_gradient(self, ctx: Context) -> np.ndarray:
        """``∂V/∂q`` ``(nv,)`` [N, N·m], the gradient of :meth:`potential_energy`
        in the model's velocity coordinates at this tick's state, the spring's
        parameters (reference, stiffness) held fixed: ``V̇ = (∂V/∂q)ᵀ v`` for
        any velocity ``v`` ``(nv,)``. The tank copies it at once (the spring
        may overwrite the array at its next call)."""
        ...


class EnergyTank(InequalityConstraint):
    """Energy tank constraint and its state.

    Args:
        springs: Tasks with a virtual spring (:class:`Spring`: ``energy_gate``,
            ``potential_energy``, ``power``, ``energy_gradient``), e.g.
            :class:`wbc.tasks.ObjectImpedance`.

    Keyword Args:
        initial: ``T(0)`` [J].
        minimum: ``T_min`` [J].
        maximum: ``T_max`` [J].
        margin: ``δ`` [J], the zero-order-hold allowance of the row; with
            noisy readings it also covers the bookings' departure from the
            row's plan (a few ticks of it; see the module docstring).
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
        self._gradient = np.zeros(0)  # Σ ∂V/∂q [N·m, N] at the last compute, ``(nv,)``
        self._gradient_after = np.zeros(0)  # ... at the state after the step, ``(nv,)``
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

    def spring_gradient(self, ctx: Context, out: np.ndarray) -> np.ndarray:
        """``Σ ∂V/∂q`` ``(nv,)`` [N·m, N] of the springs into ``out``, returned."""
        out[:] = 0.0
        for spring in self.springs:
            out += spring.energy_gradient(ctx)
        return out

    def _book(self, delta: float) -> None:
        """Add ``delta`` [J] to the level, spill what exceeds the cap."""
        self.dissipated += book_energy(self.gate.books, delta, self.maximum)

    def reset(self, ctx: Context) -> None:
        self.energy = self.initial
        self.dissipated = 0.0
        self._computed = False
        self.gate.books[0]["spring_energy"] = self.spring_energy(ctx)

    def after_step(self, ctx: Context, info: object) -> None:
        """Book the energy of the step just taken, the torque held over it and
        the conservative forces' power at the velocity measured after it:
        ``ΔT = −Δt (τᵀ v_a − ḡᵀ v + f̄ᵀ v)``, ``f̄`` the mean of the springs'
        gradients at the tick's state and at this one
        (:func:`wbc.constraints.energy_tank.tank_step`). The springs' energy
        here becomes the one the next tick's parameter changes are booked
        against.
        """
        if not self._computed:
            return
        tau = np.ascontiguousarray(info.tau, dtype=np.float64)  # type: ignore[attr-defined]
        state = ctx.state
        v_index = state.robot.actuated_v
        if tau.shape != v_index.shape:
            raise ConfigurationError(
                f"the step's torques have shape {tau.shape}, expected {v_index.shape}"
            )
        gradient = self.spring_gradient(ctx, self._gradient_after)
        self.gate.books[0]["spring_energy"] = self.spring_energy(ctx)
        self.dissipated += tank_step(
            tau,
            state.v,
            v_index,
            self._gravity,
            state.g,
            self._gradient,
            gradient,
            ctx.dt,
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
        added their costs: the change booked is that of the springs'
        parameters (a stiffness or reference update gated by the tank) at
        this tick's state, against the energy read at the same state after the
        step. The springs' gradient and ``g`` are kept for the step's booking.
        The budget is never below "inject nothing": if the zero-order-hold
        error left the tank a hair under its floor, the row stays feasible.
        Disabled, the tank only keeps its books.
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
            self._gradient = np.empty(state.g.shape)
            self._gradient_after = np.empty(state.g.shape)
        self._gravity[:] = state.g
        self.spring_gradient(ctx, self._gradient)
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
def spring_work(
    gradient_before: np.ndarray, gradient: np.ndarray, v: np.ndarray, dt: float
) -> float:
    """``½ Δt (∂V/∂q|_k + ∂V/∂q|_{k+1})ᵀ v``: the springs' energy change [J] over a
    step of ``dt`` [s] at the velocity ``v`` ``(nv,)`` measured after it, the
    trapezoid rule with the springs' gradients ``(nv,)`` [N·m, N] at the states
    before and after the step (their parameters held fixed)."""
    power = 0.0
    for i in range(v.shape[0]):
        power += 0.5 * (gradient_before[i] + gradient[i]) * v[i]
    return dt * power


@kernel
def tank_step(
    tau: np.ndarray,
    v: np.ndarray,
    v_index: np.ndarray,
    g_before: np.ndarray,
    g: np.ndarray,
    gradient_before: np.ndarray,
    gradient: np.ndarray,
    dt: float,
    books: np.ndarray,
    maximum: float,
) -> float:
    """Book the step just taken into the tank level ``books[0].level``
    (:meth:`wbc.constraints.EnergyTank.after_step`): ``ΔT = −(W + ΔV)`` with
    ``W`` = :func:`tank_work` and ``ΔV`` = :func:`spring_work`, capped at
    ``maximum`` (:func:`book_energy`); returns the energy spilled at the cap.
    """
    work = tank_work(tau, v, v_index, g_before, g, dt)
    dV = spring_work(gradient_before, gradient, v, dt)
    return book_energy(books, -(work + dV), maximum)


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
    tank_step(z1, frozen, index, z1, z1, z1, z1, 1e-3, new_books(1.0), 1.0)
    book_energy(new_books(1.0), 0.0, 1.0)
    row = np.zeros((1, 12))
    tank_tick(new_books(1.0), 0.0, 0.0, 1.0, 1.0, frozen, z1, index[:3],
              np.zeros((3, 12)), z1[:3], row, z1[:1].copy(), z1[:1].copy())  # fmt: skip
