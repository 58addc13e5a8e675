"""The single-arm baselines of wbc.baselines against the numbers their theory predicts.

Scenes: ``scenarios/assets/panda.xml`` (free arm) and
``scenarios/assets/panda_table.xml`` (the same arm above a table whose contact
stiffness is measured here). Each system test runs the closed loop in MuJoCo
(:func:`wbc.loop.simulate`) and checks the law's defining behaviour:

* joint PD: the steady error is ``K_P⁻¹ Δg`` (zero with exact gravity);
* damping design: each mode of ``M(q_d)`` and ``K_P`` overshoots by
  ``exp(−π ζ / √(1 − ζ²))``;
* Hogan impedance: force / displacement under a static push is ``K``;
* stiffness control: the contact force is ``k_p k_e / (k_p + k_e) Δx``;
* operational space: the same second-order step response in every
  configuration, and null-space torques that do not accelerate the pad.
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

import mujoco
import numpy as np
import pinocchio as pin
import pytest

from wbc.baselines import (
    CartesianImpedance,
    JointImpedance,
    JointPD,
    OperationalSpace,
    StiffnessControl,
    operational_space_terms,
    pad_terms,
    scaled_mass_model,
)
from wbc.controller import Controller
from wbc.damping import modal_frequencies
from wbc.exceptions import ConfigurationError
from wbc.log import Log
from wbc.loop import simulate
from wbc.model import RobotModel
from wbc.state import State
from wbc.world import MujocoWorld

ASSETS = Path(__file__).resolve().parents[1] / "scenarios" / "assets"
K_JOINT = np.array([200.0, 200.0, 200.0, 200.0, 20.0, 20.0, 20.0])  # [N·m/rad]


# ------------------------------------------------------------------ fixtures


@pytest.fixture(scope="module")
def arm() -> RobotModel:
    return RobotModel.from_mjcf(ASSETS / "panda.xml", pads=("hand",), object_body=None)


@pytest.fixture(scope="module")
def table_arm() -> RobotModel:
    return RobotModel.from_mjcf(ASSETS / "panda_table.xml", pads=("hand",), object_body=None)


@pytest.fixture(scope="module")
def q_home(arm: RobotModel) -> np.ndarray:
    world = MujocoWorld(arm)
    world.reset_keyframe("home")
    return world.true_state()[0]


def state_at(robot: RobotModel, q: np.ndarray, v: np.ndarray | None = None) -> State:
    state = State(robot)
    state.update(q, np.zeros(robot.nv) if v is None else v)
    return state


def run(
    world: MujocoWorld,
    controller: Controller,
    duration: float,
    *,
    on_tick: Callable[[float, State, MujocoWorld], None] | None = None,
) -> Log:
    """Closed loop from the world's current state; logs q and the pad pose."""

    def record(t: float, state: State, world: MujocoWorld, controller: Controller) -> dict:
        T = state.T_world_pad[0]
        return {"q": state.q.copy(), "p": T.translation.copy(), "R": T.rotation.copy()}

    log = simulate(
        world, State(world.robot), controller, duration=duration, on_tick=on_tick, record=record
    )
    assert not log["fallback"].any(), controller.info.reason
    return log


def push_at_pad(world: MujocoWorld, force: np.ndarray, torque: np.ndarray) -> Callable:
    """``on_tick`` that applies a wrench at the pad site (``mj_applyFT``, not at the COM)."""
    m, d = world.model, world.data
    body = m.body("hand").id
    site = m.site(world.robot.pads[0].site).id

    def on_tick(t: float, state: State, world: MujocoWorld) -> None:
        d.qfrc_applied[:] = 0.0
        point = d.site_xpos[site].copy()
        mujoco.mj_applyFT(m, d, force, torque, point, body, d.qfrc_applied)

    return on_tick


def pad_table_force(world: MujocoWorld) -> np.ndarray:
    """Force of the table on the pad ``(3,)``, world frame [N], from MuJoCo's contacts.

    ``mj_contactForce`` gives the force in the contact frame (rows of
    ``contact.frame``: normal from geom1 to geom2, then the tangents) that
    geom1 exerts on geom2, the normal component positive in compression.
    """
    m, d = world.model, world.data
    pad, table = m.geom("hand_pad").id, m.geom("table_top").id
    f6 = np.zeros(6)
    total = np.zeros(3)
    for i in range(d.ncon):
        c = d.contact[i]
        if {int(c.geom1), int(c.geom2)} != {pad, table}:
            continue
        mujoco.mj_contactForce(m, d, i, f6)
        on_geom2 = c.frame.reshape(3, 3).T @ f6[:3]
        total += -on_geom2 if c.geom1 == pad else on_geom2
    return total


def table_top(world: MujocoWorld) -> float:
    g = world.model.geom("table_top").id
    return float(world.data.geom_xpos[g][2] + world.model.geom_size[g][2])


def step_metrics(t: np.ndarray, y: np.ndarray) -> tuple[float, float, float]:
    """Rise time 10–90 % [s], overshoot [-] and 2 % settling time [s] of a unit step."""
    rise = t[np.argmax(y >= 0.9)] - t[np.argmax(y >= 0.1)]
    outside = np.flatnonzero(np.abs(y - 1.0) > 0.02)
    settling = t[outside[-1] + 1] if outside.size else t[0]
    return float(rise), float(y.max() - 1.0), float(settling)


def second_order_step(t: np.ndarray, omega: float, zeta: float) -> np.ndarray:
    """Unit step response of ``ÿ + 2 ζ ω ẏ + ω² (y − 1) = 0`` from rest (``ζ < 1``)."""
    wd = omega * np.sqrt(1.0 - zeta**2)
    return 1.0 - np.exp(-zeta * omega * t) * (
        np.cos(wd * t) + zeta / np.sqrt(1.0 - zeta**2) * np.sin(wd * t)
    )


# ------------------------------------------------------------ 1. joint PD


def test_joint_pd_with_exact_gravity_settles_on_target(arm: RobotModel, q_home: np.ndarray) -> None:
    world = MujocoWorld(arm)
    world.reset(q_home + np.array([0.05, -0.05, 0.05, 0.05, -0.05, 0.05, -0.05]))
    controller = JointPD(arm, stiffness=K_JOINT, damping_ratio=1.0, target=q_home)
    log = run(world, controller, 2.0)
    assert np.abs(log["q"][-1] - q_home).max() <= 1e-3  # measured ~1e-9 rad


def test_joint_pd_steady_error_is_inverse_stiffness_times_gravity_error(
    arm: RobotModel, q_home: np.ndarray
) -> None:
    # the controller believes every link 10 % lighter than it is: ĝ = 0.9 g
    model = scaled_mass_model(arm, 0.9)
    world = MujocoWorld(arm)
    world.reset(q_home)
    controller = JointPD(
        arm, stiffness=K_JOINT, damping_ratio=1.0, target=q_home, gravity_model=model
    )
    log = run(world, controller, 2.0)
    q_ss = log["q"][-1]
    assert np.abs(q_ss - log["q"][-100]).max() < 1e-6  # at rest
    g_true = state_at(arm, q_ss).g
    g_model = pin.computeGeneralizedGravity(model, model.createData(), q_ss)
    predicted = (g_true - g_model) / K_JOINT  # K_P⁻¹ Δg at the steady configuration
    error = q_home - q_ss
    assert np.linalg.norm(predicted) > 1e-2  # a visible error (joint 4: 11 mrad)
    # measured: agreement to 3e-7 relative
    assert np.linalg.norm(error - predicted) <= 0.05 * np.linalg.norm(predicted)
    # the same controller with exact gravity has no error: the error is the model's
    assert np.allclose(g_model, 0.9 * g_true, rtol=0, atol=1e-12)


# ---------------------------------------------------- 2. damping design


@pytest.mark.parametrize("zeta", [0.3, 1.0])
def test_damping_design_gives_the_modal_overshoot(
    arm: RobotModel, q_home: np.ndarray, zeta: float
) -> None:
    """Start at rest displaced along each mode of ``(K_P, M(q_d))``; watch its coordinate.

    The modes decouple the linearised error dynamics; per joint they do not
    (``M`` is far from diagonal at the home pose), so the overshoot is read in
    the modal coordinates ``η = V⁻¹ e = Vᵀ M e``.
    """
    M = state_at(arm, q_home).M
    omega, V = modal_frequencies(np.diag(K_JOINT), M)
    predicted = np.exp(-np.pi * zeta / np.sqrt(1 - zeta**2)) if zeta < 1 else 0.0
    world = MujocoWorld(arm)
    for i in range(arm.na):
        shape = V[:, i] * (0.02 / np.abs(V[:, i]).max())  # 0.02 rad on the largest joint
        world.reset(q_home + shape)
        controller = JointPD(arm, stiffness=K_JOINT, damping_ratio=zeta, target=q_home)
        log = run(world, controller, 0.5)  # the slowest mode's first undershoot is at 0.35 s
        eta = (log["q"] - q_home) @ (M @ V)
        overshoot = -eta[:, i].min() / eta[0, i]
        others = np.delete(eta, i, axis=1)
        assert np.abs(others).max() <= 0.02 * abs(eta[0, i]), f"mode {i} couples"
        if zeta < 1:
            # measured: 0.3708 to 0.3722 against 0.3723
            assert overshoot == pytest.approx(predicted, rel=0.02), f"mode {i} (ω={omega[i]:.1f})"
        else:
            assert overshoot <= 0.01, f"mode {i} overshoots by {overshoot:.3g}"


# --------------------------------------------------- 3. Hogan impedance


def test_cartesian_impedance_force_over_displacement_is_the_stiffness(arm: RobotModel) -> None:
    world = MujocoWorld(arm)
    world.reset_keyframe("home")
    T_d = world.pad_pose(0)
    K = np.array([800.0, 1200.0, 1500.0, 40.0, 50.0, 60.0])  # [N/m, N·m/rad]
    force, torque = np.array([8.0, -6.0, -10.0]), np.array([0.3, -0.4, 0.5])
    controller = CartesianImpedance(arm, "hand", stiffness=K, damping_ratio=1.0)
    log = run(world, controller, 2.0, on_tick=push_at_pad(world, force, torque))
    assert np.abs(log["p"][-1] - log["p"][-200]).max() < 1e-6  # at rest
    displacement = np.concatenate(
        [log["p"][-1] - T_d.translation, pin.log3(log["R"][-1] @ T_d.rotation.T)]
    )
    # the push on the robot moves the pad by K⁻¹ (F, τ): measured ratios within 1e-4
    np.testing.assert_allclose(np.r_[force, torque] / displacement, K, rtol=0.05)


# --------------------------------------------------- 4. stiffness control


@pytest.fixture(scope="module")
def table_stiffness(table_arm: RobotModel) -> float:
    """``k_e`` [N/m] of the table, pressing the pad on it with a known force.

    The pad is held by a Cartesian impedance without stiffness along ``z``
    (damped only) while ``mj_applyFT`` pushes it down with 15 N at the site;
    at rest the table carries the 15 N and ``k_e = F / r``.
    """
    world = MujocoWorld(table_arm)
    world.reset_keyframe("home")
    top = table_top(world)
    T = world.pad_pose(0)
    contact = pin.SE3(T.rotation, np.array([*T.translation[:2], top]))
    force = 15.0
    controller = CartesianImpedance(
        table_arm,
        "hand",
        stiffness=[1000.0, 1000.0, 0.0, 50.0, 50.0, 50.0],
        damping=[60.0, 60.0, 60.0, 3.0, 3.0, 3.0],
        target=contact,
    )
    run(world, controller, 1.5, on_tick=push_at_pad(world, np.array([0, 0, -force]), np.zeros(3)))
    f = pad_table_force(world)
    assert f[2] == pytest.approx(force, rel=0.01)  # the table carries the known force
    penetration = top - world.pad_pose(0).translation[2]
    return force / penetration


def test_table_stiffness_matches_the_solref(table_arm: RobotModel, table_stiffness: float) -> None:
    """What MuJoCo's direct solref ``-k -b`` means in N/m (see panda_table.xml)."""
    m = table_arm.mj_model
    pair = m.pair("pad_table")
    k = -pair.solref[0]
    d = pair.solimp[0]
    assert pair.solimp[1] == d  # constant impedance
    inv_weight = m.body_invweight0[m.body("hand").id, 0]
    n_contacts = 4  # the corners of the flat pad
    k_solref = n_contacts * k / ((1.0 - d) * inv_weight)  # [N/m]
    # measured: 4.96e3 N/m against 5.01e3 N/m
    assert table_stiffness == pytest.approx(k_solref, rel=0.05)
    assert table_stiffness == pytest.approx(5000.0, rel=0.05)


@pytest.mark.parametrize(("k_p", "penetration"), [(2000.0, 0.01), (8000.0, 0.004)])
def test_stiffness_control_force_is_the_series_stiffness_times_penetration(
    table_arm: RobotModel, table_stiffness: float, k_p: float, penetration: float
) -> None:
    world = MujocoWorld(table_arm)
    world.reset_keyframe("home")
    T = world.pad_pose(0)
    contact = pin.SE3(T.rotation, np.array([*T.translation[:2], table_top(world)]))
    controller = StiffnessControl(
        table_arm,
        "hand",
        stiffness=[k_p, k_p, k_p, 50.0, 50.0, 50.0],
        contact=contact,
        penetration=penetration,
    )
    run(world, controller, 1.5)
    f_normal = pad_table_force(world)[2]
    k_e = table_stiffness
    predicted = k_p * k_e / (k_p + k_e) * penetration
    assert controller.expected_force(k_e) == pytest.approx(predicted, rel=1e-12)
    # measured: 14.17 N vs 14.25 N (k_p = 2000), 12.02 N vs 12.24 N (k_p = 8000)
    assert f_normal == pytest.approx(predicted, rel=0.05)
    # ... and not the rigid-surface force k_p Δx (20 N and 32 N)
    assert abs(f_normal - k_p * penetration) > 0.2 * k_p * penetration


# ------------------------------------------------- 5. operational space


def test_operational_space_step_response_is_the_same_in_every_configuration(
    arm: RobotModel, q_home: np.ndarray
) -> None:
    omega, zeta = 10.0, 0.5
    step = np.array([0.02, -0.01, 0.015])  # [m]
    configurations = [
        q_home,
        q_home + np.array([0.6, 0.2, -0.3, 0.4, 0.2, -0.3, 0.5]),
        q_home + np.array([-0.5, 0.4, 0.2, -0.3, -0.4, 0.3, -0.6]),
    ]
    world = MujocoWorld(arm)
    metrics, traces = [], []
    for q0 in configurations:
        world.reset(q0)
        T0 = state_at(arm, q0).T_world_pad[0]
        target = pin.SE3(T0.rotation, T0.translation + step)
        controller = OperationalSpace(
            arm, "hand", stiffness=omega**2, damping_ratio=zeta, target=target
        )
        log = run(world, controller, 1.0)
        y = (log["p"] - T0.translation) @ step / (step @ step)
        off_axis = (log["p"] - T0.translation) - np.outer(y, step)
        assert np.abs(off_axis).max() < 1e-4  # straight line (measured 3e-6 m)
        metrics.append(step_metrics(log["t"], y))
        traces.append((log["p"], log["q"]))
    t = np.arange(0.0, 1.0, 1e-4)
    rise, overshoot, settling = step_metrics(t, second_order_step(t, omega, zeta))
    for r, o, s in metrics:  # measured: overshoot 0.162 vs 0.163, rise/settling within 1 ms
        assert r == pytest.approx(rise, rel=0.03)
        assert o == pytest.approx(overshoot, rel=0.03)
        assert s == pytest.approx(settling, rel=0.03)
    spread = np.ptp(np.array(metrics), axis=0)
    assert np.all(spread <= 0.01 * np.abs(np.array([rise, overshoot, settling])))

    # a strong null-space torque moves the joints, not the pad
    q0 = configurations[0]
    world.reset(q0)
    T0 = state_at(arm, q0).T_world_pad[0]
    controller = OperationalSpace(
        arm,
        "hand",
        stiffness=omega**2,
        damping_ratio=zeta,
        target=pin.SE3(T0.rotation, T0.translation + step),
        posture=q0 + 0.4,
        posture_stiffness=20.0,
        null_space_torque=np.full(arm.na, 1.0),
    )
    log = run(world, controller, 1.0)
    p_free, q_free = traces[0]
    assert np.abs(log["q"] - q_free).max() > 0.05  # measured 0.10 rad
    assert np.abs(log["p"] - p_free).max() < 2e-5  # measured 2e-6 m


def test_operational_space_null_space_torque_does_not_accelerate_the_pad(
    arm: RobotModel, q_home: np.ndarray
) -> None:
    rng = np.random.default_rng(3)
    for _ in range(5):
        state = state_at(arm, q_home + 0.3 * rng.standard_normal(7), rng.standard_normal(7))
        pad = pad_terms(state, 0, arm.actuated_v)
        terms = operational_space_terms(pad.J, state.M_inv)
        tau_0 = 20.0 * rng.standard_normal(7)
        assert np.abs(pad.J @ state.M_inv @ terms.N.T @ tau_0).max() <= 1e-9
        # and the law's pad acceleration is a_des exactly: J M⁻¹ (τ − h) + J̇q̇
        controller = OperationalSpace(
            arm,
            "hand",
            stiffness=[100.0, 120.0, 140.0, 60.0, 70.0, 80.0],
            damping_ratio=0.7,
            target=pin.SE3(pin.exp3(0.1 * rng.standard_normal(3)), rng.standard_normal(3)),
            null_space_torque=tau_0,
        )
        controller.reset(state)
        tau = controller.compute(state)
        a_pad = pad.J @ state.M_inv @ (tau - state.h) + pad.drift
        np.testing.assert_allclose(a_pad, controller.desired_acceleration(pad), atol=1e-8)


# ------------------------------------------------------------ unit tests


def test_joint_impedance_is_the_joint_pd_law(arm: RobotModel, q_home: np.ndarray) -> None:
    rng = np.random.default_rng(0)
    state = state_at(arm, q_home + 0.1 * rng.standard_normal(7), rng.standard_normal(7))
    pd = JointPD(arm, stiffness=K_JOINT, damping_ratio=0.7, target=q_home)
    impedance = JointImpedance(arm, stiffness=K_JOINT, damping_ratio=0.7, target=q_home)
    np.testing.assert_array_equal(pd.compute(state), impedance.compute(state))
    assert isinstance(impedance, JointPD) and impedance.name != pd.name


def test_laws_at_their_target_at_rest_only_compensate_gravity(
    arm: RobotModel, q_home: np.ndarray
) -> None:
    state = state_at(arm, q_home)
    for controller in (
        JointPD(arm, stiffness=K_JOINT),
        CartesianImpedance(arm, "hand", stiffness=1000.0),
        OperationalSpace(arm, "hand", stiffness=100.0),
    ):
        controller.reset(state)  # latches target and posture at the current state
        np.testing.assert_allclose(controller.compute(state), state.g, rtol=0, atol=1e-9)


def test_damping_from_ratio_uses_the_inertia_at_the_target(
    arm: RobotModel, q_home: np.ndarray
) -> None:
    from wbc.damping import damping_from_ratio

    given = JointPD(arm, stiffness=K_JOINT, damping_ratio=0.5, target=q_home)
    latched = JointPD(arm, stiffness=K_JOINT, damping_ratio=0.5)
    latched.reset(state_at(arm, q_home))
    expected = damping_from_ratio(np.diag(K_JOINT), state_at(arm, q_home).M, 0.5)
    np.testing.assert_allclose(given.damping, expected, rtol=1e-10, atol=1e-10)
    np.testing.assert_allclose(latched.damping, expected, rtol=1e-10, atol=1e-10)


def _indefinite(n: int) -> np.ndarray:
    K = np.eye(n)
    K[0, 0] = -1.0
    return K


@pytest.mark.parametrize(
    ("make", "match"),
    [
        (lambda a: JointPD(a, stiffness=-1.0), "stiffness must be positive definite"),
        (lambda a: JointPD(a, stiffness=np.ones(6)), r"stiffness must be a scalar, shape \(7,\)"),
        (lambda a: JointPD(a, stiffness=np.zeros(7)), "stiffness must be positive definite"),
        (lambda a: JointPD(a, stiffness=np.triu(np.ones((7, 7)))), "stiffness must be symmetric"),
        (lambda a: JointPD(a, stiffness=[np.nan] * 7), "stiffness must be finite"),
        (
            lambda a: JointPD(a, stiffness=1.0, damping=_indefinite(7)),
            "damping must be positive semi-definite",
        ),
        (lambda a: JointPD(a, stiffness=1.0, damping_ratio=-0.1), "damping_ratio must be"),
        (lambda a: JointPD(a, stiffness=1.0, damping=1.0, damping_ratio=1.0), "not both"),
        (lambda a: JointPD(a, stiffness=1.0, target=np.zeros(6)), r"target must be finite"),
        (lambda a: JointPD(a, stiffness=1.0, gravity_model="heavy"), "gravity_model must be"),
        (
            lambda a: JointPD(a, stiffness=1.0, gravity_model=pin.buildSampleModelManipulator()),
            "gravity_model has nq=",
        ),
        (
            lambda a: CartesianImpedance(a, "hand", stiffness=_indefinite(6)),
            "stiffness must be positive semi-definite",
        ),
        (
            lambda a: CartesianImpedance(a, "hand", stiffness=np.ones((3, 3))),
            r"stiffness must be a scalar, shape \(6,\)",
        ),
        (
            lambda a: CartesianImpedance(a, "hand", stiffness=1.0, damping=-np.ones(6)),
            "damping must be positive semi-definite",
        ),
        (
            lambda a: CartesianImpedance(a, "hand", stiffness=1.0, posture_stiffness=-1.0),
            "posture_stiffness must be positive semi-definite",
        ),
        (
            lambda a: CartesianImpedance(a, "hand", stiffness=1.0, target=np.eye(4)),
            "target must be a pinocchio.SE3",
        ),
        (
            lambda a: OperationalSpace(a, "hand", stiffness=[1.0] * 5 + [-1.0]),
            "stiffness must be positive semi-definite",
        ),
        (
            lambda a: OperationalSpace(a, "hand", stiffness=1.0, damping_ratio=float("nan")),
            "damping_ratio must be",
        ),
        (
            lambda a: OperationalSpace(a, "hand", stiffness=1.0, null_space_torque=np.ones(3)),
            r"null_space_torque must be finite with shape \(7,\)",
        ),
        (
            lambda a: StiffnessControl(a, "hand", stiffness=1.0, contact=np.eye(4)),
            "contact must be a pinocchio.SE3",
        ),
        (
            lambda a: StiffnessControl(
                a, "hand", stiffness=1.0, contact=pin.SE3.Identity(), normal=np.zeros(3)
            ),
            "normal must be a non-zero vector",
        ),
        (
            lambda a: StiffnessControl(
                a, "hand", stiffness=1.0, contact=pin.SE3.Identity(), penetration=float("inf")
            ),
            "penetration must be a finite number",
        ),
        (lambda a: scaled_mass_model(a, -0.9), "scale must be finite and > 0"),
        (lambda a: scaled_mass_model(a, 0.9, joints=["elbow"]), "unknown robot joints"),
    ],
)
def test_bad_configuration_raises_naming_the_value(
    arm: RobotModel, make: Callable[[RobotModel], object], match: str
) -> None:
    with pytest.raises(ConfigurationError, match=match):
        make(arm)


@pytest.mark.parametrize("cls", [CartesianImpedance, OperationalSpace])
def test_unknown_pad_raises(arm: RobotModel, cls: type) -> None:
    with pytest.raises(ConfigurationError, match="unknown pad 'left'"):
        cls(arm, "left", stiffness=1.0)


def test_saturating_law_gives_finite_torques_within_limits(
    arm: RobotModel, q_home: np.ndarray
) -> None:
    state = state_at(arm, q_home + 0.5)
    limit = arm.torque_limit
    # default contract: a law above the limits falls back to the safe torque
    controller = JointPD(arm, stiffness=1e4, damping=10.0, target=q_home)
    tau = controller.step(state)
    assert controller.info.fallback and "exceeded a torque limit" in controller.info.reason
    assert np.all(np.isfinite(tau)) and np.all(np.abs(tau) <= limit)
    np.testing.assert_allclose(tau, controller.safe_torque(state))
    # with an infinite clip tolerance the law saturates at the limits instead
    controller = JointPD(arm, stiffness=1e4, damping=10.0, target=q_home, clip_tolerance=np.inf)
    tau = controller.step(state)
    assert not controller.info.fallback and controller.info.clipped > 1e3
    np.testing.assert_allclose(np.abs(tau), limit)


def test_outputs_are_finite_and_within_limits(arm: RobotModel, q_home: np.ndarray) -> None:
    rng = np.random.default_rng(7)
    T = state_at(arm, q_home).T_world_pad[0]
    target = pin.SE3(T.rotation, T.translation + 0.05)
    controllers: list[Controller] = [
        JointPD(arm, stiffness=K_JOINT, damping_ratio=0.7, target=q_home),
        CartesianImpedance(arm, "hand", stiffness=500.0, damping_ratio=0.7, target=target),
        StiffnessControl(arm, "hand", stiffness=500.0, contact=target, penetration=0.01),
        OperationalSpace(arm, "hand", stiffness=50.0, damping_ratio=0.7, target=target),
    ]
    for _ in range(10):
        state = state_at(arm, q_home + 0.5 * rng.standard_normal(7), 2 * rng.standard_normal(7))
        for controller in controllers:
            tau = controller.step(state)
            assert tau.shape == (arm.na,)
            assert np.all(np.isfinite(tau)) and np.all(np.abs(tau) <= arm.torque_limit)
