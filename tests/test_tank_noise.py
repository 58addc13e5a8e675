"""The energy tank under joint measurement noise (DESIGN.md §9, "The tank under joint noise").

The controller reads the actuated joints' ``q`` and ``v`` through the world's
seeded sensor model (``joint_noise_q``, ``joint_noise_v``) and estimates the
object from the pads, as on a robot. The tank's books
must not drain from the noise alone, and everything judged here is measured
from MuJoCo (box pose, kinetic energy, contact forces).
"""

from __future__ import annotations

from typing import Any

import numpy as np
import pytest

from wbc.constraints import EnergyTank
from wbc.controller import StepInfo
from wbc.formulation import Formulation
from wbc.log import Log
from wbc.loop import simulate
from wbc.metrics import Metric
from wbc.scenario import Scenario, load_scenario
from wbc.state import State

DT = 1e-3  # [s], the scenarios' control period and MuJoCo timestep


def run_noisy(
    name: str, sigma_q: float, sigma_v: float, *, duration: float | None = None, **params: Any
) -> tuple[Scenario, Log, list[Metric]]:
    """Run scenario ``name`` closed loop with the world's sensor model adding
    ``sigma_q`` [rad] and ``sigma_v`` [rad/s] to every joint reading from t = 0
    (seed 0); its log and metrics."""
    scenario = load_scenario(name)(joint_noise_q=sigma_q, joint_noise_v=sigma_v, **params)
    result = scenario.run(solver="proxsuite", duration=duration, seed=0)
    return scenario, result.log, result.metrics


def failing(metrics: list[Metric]) -> list[str]:
    return [
        f"{m.name}={m.value:.4g} (bound {m.comparison} {m.bound:.4g})" for m in metrics if not m.ok
    ]


def test_a_still_robot_read_with_noise_books_no_energy(grasp_state: State) -> None:
    """The booking of a robot that does not move is zero in the mean, whatever the
    noise of the readings the torque was computed from.

    The joints stay at ``q₀`` (``v = 0``); the controller reads them with noise
    and sends a joint PD law on its readings plus gravity, the correlation of
    §9: ``τ_k = g(q̃_k) − K (q̃_k − q₀) − D ṽ_k``. No work is done, so the
    tank's books may only hold the random walk of the velocity noise,
    ``−Δt (τ_k − ḡ)ᵀ n_{v,k+1}`` (zero mean, its variance known). Booking
    ``τ_kᵀ Δq̃`` instead would charge about ``tr(K) σ_q²`` per step.
    """
    robot = grasp_state.robot
    rng = np.random.default_rng(3)
    q0 = grasp_state.q.copy()
    qa, va = robot.actuated_q, robot.actuated_v
    sigma_q, sigma_v, K, D, steps = 1e-3, 2e-2, 500.0, 5.0, 1000
    tank = EnergyTank([], initial=10.0, minimum=0.1, maximum=20.0)
    formulation = Formulation()
    state = State(robot)
    v0 = np.zeros(robot.nv)

    def read() -> None:
        q, v = q0.copy(), v0.copy()
        q[qa] += sigma_q * rng.standard_normal(qa.size)
        v[va] += sigma_v * rng.standard_normal(va.size)
        state.update(q, v)

    read()
    tank.reset(formulation.context(state, DT))
    walk, position_work = 0.0, 0.0  # variance of the booking's random walk [J²]; Σ τᵀΔq̃ [J]
    for _ in range(steps):
        tank.compute(formulation.context(state, DT))
        tau = state.g[va] - K * (state.q[qa] - q0[qa]) - D * state.v[va]
        q_read, g_read = state.q[qa].copy(), state.g[va].copy()
        read()
        tank.after_step(formulation.context(state, DT), StepInfo(tau=tau))
        beyond_gravity = tau - 0.5 * (g_read + state.g[va])
        walk += (DT * sigma_v) ** 2 * float(beyond_gravity @ beyond_gravity)
        position_work += float(tau @ (state.q[qa] - q_read))
    booked = tank.energy - 10.0
    assert abs(booked) < 5.0 * np.sqrt(walk), (booked, np.sqrt(walk))
    # the position booking's bias is far outside that band: the test can tell them apart
    bias = steps * K * qa.size * sigma_q**2
    assert position_work == pytest.approx(bias, rel=0.2)
    assert bias > 1000.0 * np.sqrt(walk)


def test_push_held_still_under_joint_noise_keeps_the_tank_and_the_box() -> None:
    """§9's case, with twice its velocity noise: σ_q = 1e-3 rad, σ_v = 2e-2 rad/s
    from t = 0, the box lifted 0.1 m and held 4.5 s without a push."""
    scenario, log, metrics = run_noisy(
        "push", 1e-3, 2e-2, duration=6.0, push_force=0.0, push_torque=0.0
    )
    tank = log["tank"]
    assert tank.min() >= scenario.params["tank_minimum"], tank.min()
    # the box where the impedance asks for it, all along (MuJoCo pose): 5 mm
    error = np.linalg.norm(log["object_position"] - log["target_position"], axis=1)
    assert error.max() < 5e-3, error.max()
    lifted = log["object_position"][-1, 2] - log["object_position"][0, 2]
    assert lifted == pytest.approx(0.1, abs=5e-3)
    assert not log["fallback"].any()
    by_name = {m.name: m for m in metrics}
    assert by_name["energy_audit"].ok and by_name["qp_solved"].ok, failing(metrics)


def test_lift_meets_every_metric_under_small_joint_noise() -> None:
    """σ_q = 5e-4 rad, σ_v = 1e-2 rad/s from t = 0: every metric of the run passes."""
    _, _, metrics = run_noisy("lift", 5e-4, 1e-2)
    assert all(m.ok for m in metrics), failing(metrics)


def test_push_meets_every_metric_under_small_joint_noise() -> None:
    """σ_q = 5e-4 rad, σ_v = 1e-2 rad/s from t = 0: every metric of the run passes,
    the squeeze error included (its largest value is the dip at the push's onset,
    8.8 % without noise)."""
    _, _, metrics = run_noisy("push", 5e-4, 1e-2)
    assert all(m.ok for m in metrics), failing(metrics)


@pytest.mark.parametrize("name", ["lift", "push"])
def test_every_metric_is_met_with_noisy_pad_force_torque_sensors(name: str) -> None:
    """σ_f = 0.5 N on every pad F/T force (0.01 N·m on the moments) from t = 0,
    the box estimated from the pads: the monitor, the grip reflex and the pad-load
    compensation read the noisy sensors, and every metric of the run passes."""
    _, _, metrics = run_noisy(name, 0.0, 0.0, ft_noise=0.5)
    assert all(m.ok for m in metrics), failing(metrics)


def test_the_damping_of_the_no_slip_rows_keeps_velocity_noise_off_the_squeeze(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    """Velocity noise alone on a still hold (σ_v = 1e-2 rad/s, no push): the squeeze
    error comes from the no-slip rows' damping of the pads' relative twist, read
    from noisy joints (wbc.formulation.Formulation). Its 20 ms low-pass keeps the
    squeeze within 3 % of the setpoint; damping the raw twist moves it by more
    than 4 % (1.1 % against 6.0 % measured over the whole 8 s run)."""
    quiet = dict(duration=4.0, push_force=0.0, push_torque=0.0)
    _, _, filtered = run_noisy("push", 0.0, 1e-2, **quiet)
    squeeze = {m.name: m.value for m in filtered}["squeeze_error_max"]
    assert squeeze < 3.0, squeeze
    default = Formulation.__init__

    def unfiltered(self: Formulation, **kwargs: Any) -> None:
        default(self, **kwargs, contact_damping_filter=0.0)

    monkeypatch.setattr(Formulation, "__init__", unfiltered)
    _, _, raw = run_noisy("push", 0.0, 1e-2, **quiet)
    assert {m.name: m.value for m in raw}["squeeze_error_max"] > 4.0


@pytest.mark.parametrize("tank", [True, False])
def test_the_tank_still_gates_a_non_passive_stiffening_under_joint_noise(tank: bool) -> None:
    """The stiffening of tests/test_scenarios.py (10x the stiffness while a 20 N push
    holds the box 20 mm off target: several times what a 0.5 J tank holds),
    read with noise. With the tank the controller still pays only what the tank
    holds (MuJoCo energy audit) and the tank stays above its floor (lowest
    about 0.1004 J against 0.1 J: the gate leaves ``T_min + 2δ``, the walk of
    the bookings takes about 1.6 mJ of it); without it the same run injects more than
    the budget and the books show the overdraft."""
    scenario, log, metrics = run_noisy(
        "push",
        5e-4,
        1e-2,
        duration=5.0,
        stiffen_to=1e4,
        push_force=20.0,
        tank_initial=0.5,
        tank=tank,
    )
    by_name = {m.name: m for m in metrics}
    audit, floor = by_name["energy_audit"], scenario.params["tank_minimum"]
    assert by_name["qp_solved"].ok
    if tank:
        assert audit.ok, audit
        assert log["tank"].min() >= floor
    else:
        assert audit.value > 0.2  # J injected beyond the budget
        assert log["tank"].min() < floor


def test_the_booked_work_is_exact_for_one_substep_and_on_the_safe_side_for_several() -> None:
    """Without noise the booking ``Δt τᵀ v_a⁺`` equals the work ``τᵀ Δq_a`` of the
    held torque (MuJoCo positions) at one substep per control period; at 100 Hz
    (10 substeps) it over-charges by about ``½ Δt τᵀ Δv``, net positive over a
    lift (the tank is charged more than it paid)."""
    errors = {}
    for rate in (1000.0, 100.0):
        scenario = load_scenario("lift")(control_rate=rate)
        world, state, controller = scenario.setup(solver="proxsuite", seed=0)
        readings = [world.true_state()]  # MuJoCo's (q, v) before each step and after the last
        log = simulate(
            world,
            state,
            controller,
            duration=3.0,
            on_tick=scenario.on_tick,
            observer=lambda t, w, readings=readings: readings.append(w.true_state()),
        )
        qa, va = world.robot.actuated_q, world.robot.actuated_v
        q = np.array([r[0][qa] for r in readings])
        v = np.array([r[1][va] for r in readings])
        tau = log["tau"]  # held over step k, from reading k to k + 1
        true_work = np.einsum("ij,ij->i", tau, np.diff(q, axis=0))
        booked = world.control_dt * np.einsum("ij,ij->i", tau, v[1:])
        errors[rate] = (booked - true_work, np.abs(true_work).sum())
    error, scale = errors[1000.0]
    assert np.abs(error).max() < 1e-12 * scale
    error, scale = errors[100.0]
    assert error.sum() > 0.0  # the tank is charged more than the work done
    assert np.abs(error).sum() < 0.1 * scale
