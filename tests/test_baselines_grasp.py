"""The analytic dual-arm baselines: constrained OSC and decentralized impedance.

Unit level: the constrained operational-space law against the projected
dynamics of seed 000 (its ``Λ_c``, its ``(q̈, λ)`` recovered from its own
torques, its internal wrenches), and the QP's wrenches recovered from the QP's
torques the same way. System level, from MuJoCo: the ``lift`` and ``push``
scenarios run unchanged with ``controller=...``; where a law cannot meet a
metric, the test pins down why (and the number theory predicts).
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
import pinocchio as pin
import pytest
from conftest import GraspScene

from wbc.baselines import ConstrainedOSC, DecentralizedImpedance, constrained_dynamics
from wbc.exceptions import ConfigurationError
from wbc.grasp import internal_wrench_basis
from wbc.loop import simulate
from wbc.metrics import Metric
from wbc.scenario import load_scenario
from wbc.state import State
from wbc.wrench_cone import inner_friction_coefficient


def moving_state(scene: GraspScene, seed: int = 0) -> State:
    """The grasp configuration with a random velocity (drift terms non-zero)."""
    base = scene.state
    state = State(base.robot)
    state.update(base.q, np.random.default_rng(seed).normal(scale=0.3, size=base.model.nv))
    state.set_grasp()
    return state


def by_name(metrics: list[Metric]) -> dict[str, Metric]:
    return {m.name: m for m in metrics}


def failing(metrics: list[Metric]) -> list[str]:
    return [f"{m.name}={m.value:.4g}" for m in metrics if not m.ok]


# ------------------------------------------------------------------ unit


def test_constrained_inertia_from_the_projector_is_the_states(grasp_scene: GraspScene) -> None:
    state = moving_state(grasp_scene)
    osc = ConstrainedOSC(state.robot, squeeze=30.0)
    osc.compute(state)
    # Λ_c = (J_x M_c⁻¹ P J_xᵀ)⁻¹ (seed 000) equals (J_o P_mob J_oᵀ)⁻¹ of the state
    np.testing.assert_allclose(osc.object_inertia, state.object_inertia, rtol=1e-8, atol=1e-10)


def test_constrained_osc_torques_realise_its_accelerations_and_wrenches(
    grasp_scene: GraspScene,
) -> None:
    state = moving_state(grasp_scene, seed=1)
    osc = ConstrainedOSC(state.robot, squeeze=30.0)
    osc.reset(state)
    assert state.T_world_object is not None
    target = state.T_world_object * pin.SE3(np.eye(3), np.array([0.01, -0.02, 0.03]))
    osc.set_target(target)
    tau = osc.compute(state)
    # forward through the projected dynamics: the plant does what the law planned
    qdd, wrenches = constrained_dynamics(state, tau, state.J_contacts @ osc.qdd)
    np.testing.assert_allclose(qdd, osc.qdd, atol=1e-9)
    np.testing.assert_allclose(wrenches, osc.wrenches, atol=1e-8)
    # the object obeys the impedance without inertia shaping
    a_object = state.J_object @ qdd + state.a_object_drift
    np.testing.assert_allclose(a_object, osc.object_acceleration, atol=1e-9)
    imp = osc.impedance
    e = np.r_[
        state.T_world_object.translation - target.translation,
        pin.log3(state.T_world_object.rotation @ target.rotation.T),
    ]
    wrench = imp.K @ e + imp.D @ state.v_object
    np.testing.assert_allclose(state.object_inertia @ a_object, -wrench, rtol=1e-7, atol=1e-7)
    # internal wrenches: squeeze at its setpoint, the other five zero
    basis = internal_wrench_basis(state.G)
    lam = wrenches.reshape(-1)
    assert basis.squeeze @ lam == pytest.approx(30.0 * np.sqrt(2.0), rel=1e-9)  # ŝᵀλ = s_d ŝᵀn
    np.testing.assert_allclose(basis.rest.T @ lam, 0.0, atol=1e-8)


def test_qp_wrenches_are_those_its_torques_produce(
    new_grasp_scene: Callable[[], GraspScene],
) -> None:
    """DESIGN §4 cross-check: λ recomputed from the QP's τ by the projected dynamics."""
    scene = new_grasp_scene()
    tau = scene.controller.step(scene.state)
    info = scene.controller.info
    assert not info.fallback
    qdd, wrenches = constrained_dynamics(scene.state, tau, scene.state.J_contacts @ info.qdd)
    np.testing.assert_allclose(qdd, info.qdd, atol=1e-9)
    np.testing.assert_allclose(wrenches, info.wrenches, atol=1e-9)  # measured ~1e-13 N


def test_friction_floor_puts_the_least_norm_wrench_inside_the_friction_cones(
    grasp_scene: GraspScene,
) -> None:
    state = grasp_scene.state  # at rest: each pad must carry m g / 2 = 4.9 N tangentially
    mu = 0.5
    osc = ConstrainedOSC(state.robot, squeeze=0.0, friction_coefficient=mu)
    osc.compute(state)
    W = osc.wrenches
    tangential = np.hypot(W[:, 0], W[:, 1])
    assert osc.squeeze == pytest.approx(state.robot.object_mass * 9.81 / 2 / mu, rel=1e-3)
    assert np.all(tangential <= mu * W[:, 2] * (1 + 1e-9))
    assert np.min(mu * W[:, 2] - tangential) == pytest.approx(0.0, abs=1e-6)  # the least


def test_baselines_reject_bad_configuration(grasp_scene: GraspScene) -> None:
    robot = grasp_scene.robot
    with pytest.raises(ConfigurationError, match="friction_coefficient must be None or > 0"):
        ConstrainedOSC(robot, friction_coefficient=0.0)
    with pytest.raises(ConfigurationError, match="squeeze must be finite and >= 0"):
        DecentralizedImpedance(robot).set_squeeze(-1.0)
    law = DecentralizedImpedance(robot, squeeze=5.0)
    with pytest.raises(ConfigurationError, match="squeeze must be finite and >= 0, got nan"):
        law.internal.squeeze = float("nan")  # the attribute: the same check
    assert law.internal.squeeze == 5.0

    class Tank:
        enabled = True

    with pytest.raises(ConfigurationError, match="enabled=False"):
        ConstrainedOSC(robot, tank=Tank())  # type: ignore[arg-type]
    with pytest.raises(ConfigurationError, match="'controller' = 'lqr' is not one of"):
        load_scenario("lift")(controller="lqr")


# ---------------------------------------------------------------- system


def run(name: str, controller: str, **attributes: float) -> tuple[list[Metric], object]:
    """Run scenario ``name`` with a baseline, optionally setting controller attributes."""
    scenario = load_scenario(name)(controller=controller)
    world, state, law = scenario.setup(solver="proxsuite", seed=0)
    for key, value in attributes.items():
        setattr(law, key, value)
    log = simulate(
        world,
        state,
        law,
        duration=scenario.default_duration,
        on_tick=scenario.on_tick,
        record=scenario.record,
    )
    return scenario.metrics(log), log


@pytest.fixture(scope="module")
def osc_lift() -> tuple[list[Metric], object]:
    return run("lift", "constrained_osc")


def test_constrained_osc_lift_fails_only_where_it_has_no_cone(osc_lift: tuple) -> None:
    """Without cone rows the least-norm wrenches ask for 4.9 N of friction per pad
    while the squeeze ramps from 0: the pads slip until the squeeze reaches
    ``m g / (2 μ)`` ≈ 6 N (t ≈ 0.15 s), and the slipped grasp offsets the box."""
    metrics, log = osc_lift
    m = by_name(metrics)
    assert not m["slip_max"].ok
    offset = log["pad_offset"]  # tangential slip in x, y
    slip = np.hypot(offset[:, :, 0], offset[:, :, 1]).max(axis=1)
    t = log["t"]
    early = slip[t <= 0.25].max()
    assert early >= 0.97 * slip.max()  # all of it during the squeeze ramp
    assert t[np.argmax(slip > 1e-3)] < 0.2
    for name in (
        "tracking_error_max",
        "cone_margin_min",
        "squeeze_error_max",
        "energy_audit",
        "torque_limit_excess",
        "fallback_cycles",
        "nan_count",
    ):
        assert m[name].ok, m[name]


def test_constrained_osc_with_a_friction_floor_meets_every_lift_metric() -> None:
    mu = inner_friction_coefficient(0.8, n_facets=4, safety=0.9)  # the QP's μ̃
    metrics, _ = run("lift", "constrained_osc", friction_coefficient=mu)
    assert all(m.ok for m in metrics), failing(metrics)
    m = by_name(metrics)
    # as close to the reference as the QP (`wbc run lift`: 0.07 mm, 0.62 mm, 0.24 mm)
    assert m["height_error_max"].value < 0.5
    assert m["tracking_error_max"].value < 1.5
    assert m["slip_max"].value < 0.5


def test_constrained_osc_push_renders_the_commanded_stiffness() -> None:
    mu = inner_friction_coefficient(0.8, n_facets=4, safety=0.9)
    metrics, log = run("push", "constrained_osc", friction_coefficient=mu)
    assert all(m.ok for m in metrics), failing(metrics)
    assert by_name(metrics)["stiffness_translational"].value < 3.0  # %


@pytest.fixture(scope="module")
def decentralized_push() -> tuple[list[Metric], object]:
    return run("push", "decentralized_impedance")


def test_decentralized_push_renders_the_pad_springs_in_parallel(
    decentralized_push: tuple,
) -> None:
    """``K_t`` in translation; ``K_r + K_t r²`` about z (lever arms ±r = 0.1 m): 40 N·m/rad."""
    metrics, log = decentralized_push
    t, pos, rot = log["t"], log["object_position"], log["object_rotation"]
    push_on, torque_on, push_time = 2.0, 5.0, 2.0  # the push scenario's phases [s]

    def mean_over(values: np.ndarray, start: float, stop: float) -> float:
        return float(np.mean(values[(t >= start) & (t < stop)]))

    # settled windows: the last 0.5 s of each push against the 0.5 s just before the next one
    dx = mean_over(pos[:, 0], push_on + push_time - 0.5, push_on + push_time) - mean_over(
        pos[:, 0], torque_on - 0.5, torque_on
    )
    assert 10.0 / dx == pytest.approx(1000.0, rel=0.03)
    R0 = rot[np.searchsorted(t, torque_on) - 1]
    angle = np.array([pin.log3(R0.T @ R)[2] for R in rot])
    k_rot = 0.3 / mean_over(angle, torque_on + push_time - 0.5, torque_on + push_time)
    r = 0.1  # m, pad centres on the object's y axis
    assert k_rot == pytest.approx(30.0 + 1000.0 * r**2, rel=0.05)
    assert not by_name(metrics)["stiffness_rotational"].ok  # 33 % above the commanded 30


def test_decentralized_push_squeeze_and_energy(decentralized_push: tuple) -> None:
    metrics, log = decentralized_push
    m = by_name(metrics)
    for name in ("squeeze_error_max", "cone_margin_min", "energy_audit", "fallback_cycles"):
        assert m[name].ok, m[name]
    # its tank only keeps books: it is never the bound
    assert m["tank_min"].bound == -np.inf
    assert np.all(np.isfinite(log["tank"]))
