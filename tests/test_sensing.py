"""What the world measures (wbc.sensing, MujocoWorld.read) and the pad F/T sensors."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest
from conftest import GraspScene

from wbc.exceptions import ConfigurationError
from wbc.log import Log
from wbc.scenario import load_scenario
from wbc.sensing import MOMENT_NOISE_ARM, Measurement, SensorModel

#: Log columns that are wall-clock times (they differ between any two runs).
TIMINGS = (
    "t_model",
    "t_after",
    "t_assembly",
    "t_solve",
    "t_step",
    "cpu_step",
    "t_tick",
    "t_record",
    "t_monitor",
)


def _exact(k: int, n: int = 3) -> Measurement:
    """A distinct reading per cycle ``k``: q = k + 0.1 i, v = −q, wrenches = k."""
    q = k + 0.1 * np.arange(n)
    return Measurement(1e-3 * k, q, -q, np.full((2, 6), float(k)))


# ------------------------------------------------------------- the sensor model


def test_a_model_with_every_parameter_zero_hands_the_reading_through() -> None:
    model = SensorModel()
    assert model.ideal
    exact = _exact(3)
    assert model(exact) is exact


def test_a_delay_of_one_cycle_hands_the_previous_reading() -> None:
    model = SensorModel(delay=1)
    seen = [model(_exact(k)).t for k in range(5)]
    assert seen == [0.0, 0.0, 1e-3, 2e-3, 3e-3]  # the first until one was taken, then k − 1
    model = SensorModel(delay=3)
    seen_q = [model(_exact(k)).q[0] for k in range(6)]
    assert seen_q == [0.0, 0.0, 0.0, 0.0, 1.0, 2.0]
    model.reset()  # a new run forgets the old readings
    assert model(_exact(9)).t == pytest.approx(9e-3)


def test_the_encoder_reports_multiples_of_its_resolution() -> None:
    r = 1e-3  # [rad]
    model = SensorModel(encoder_resolution=r)
    q = np.array([0.0014, 0.0016, -0.0026, 0.5, 2.34567])
    out = model(Measurement(0.0, q, q.copy(), np.zeros((0, 6)))).q
    assert np.allclose(out, [0.001, 0.002, -0.003, 0.5, 2.346], rtol=0, atol=1e-15)
    steps = out / r
    assert np.all(np.abs(steps - np.round(steps)) < 1e-9)
    assert np.all(np.abs(out - q) <= r / 2 + 1e-15)


def test_the_noise_has_the_asked_standard_deviations_and_no_bias() -> None:
    """Sample statistics of N readings: the standard deviation's relative standard error
    is 1/√(2N) (0.7 % for N = 10⁴), the mean's σ/√N; the bounds are 5 of those."""
    n = 10_000
    model = SensorModel(joint_noise_q=5e-4, joint_noise_v=1e-2, ft_noise=0.5, seed=3)
    zero = Measurement(0.0, np.zeros(14), np.zeros(14), np.zeros((2, 6)))
    readings = [model(zero) for _ in range(n)]
    for values, sigma in [
        (np.array([m.q for m in readings]), 5e-4),
        (np.array([m.v for m in readings]), 1e-2),
        (np.array([m.wrenches[:, :3] for m in readings]), 0.5),
        (np.array([m.wrenches[:, 3:] for m in readings]), 0.5 * MOMENT_NOISE_ARM),
    ]:
        per_channel = values.reshape(n, -1)
        assert np.all(np.abs(per_channel.std(axis=0) / sigma - 1) < 5 / np.sqrt(2 * n))
        assert np.all(np.abs(per_channel.mean(axis=0)) < 5 * sigma / np.sqrt(n))
    # channels are independent: the largest correlation of two q channels is noise
    corr = np.corrcoef(np.array([m.q for m in readings]).T)
    assert np.abs(corr - np.eye(14)).max() < 5 / np.sqrt(n)


def test_the_same_seed_gives_the_same_bits_another_seed_others() -> None:
    def draws(seed: int) -> np.ndarray:
        model = SensorModel(joint_noise_q=1e-3, joint_noise_v=1e-2, ft_noise=1.0, seed=seed)
        return np.concatenate([np.concatenate([m.q, m.v, m.wrenches.ravel()]) for m in (
            model(_exact(k)) for k in range(10))])  # fmt: skip

    assert np.array_equal(draws(4), draws(4))
    assert not np.any(draws(4) == draws(5))


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"joint_noise_q": -1e-3}, "joint_noise_q = -0.001 must be finite and >= 0"),
        ({"ft_noise": float("nan")}, "ft_noise = nan must be finite and >= 0"),
        ({"delay": 1.5}, r"delay = 1.5 must be an integer >= 0 \(cycles\)"),
        ({"delay": -1}, r"delay = -1 must be an integer >= 0"),
    ],
)
def test_bad_sensor_parameters_are_refused_by_name(kwargs: dict, message: str) -> None:
    with pytest.raises(ConfigurationError, match=message):
        SensorModel(**kwargs)


def test_the_scenario_parameters_have_physical_ranges() -> None:
    lift = load_scenario("lift")
    with pytest.raises(ConfigurationError, match=r"sensor_delay = -1 cycles is outside \[0, 50\]"):
        lift(sensor_delay=-1)
    with pytest.raises(ConfigurationError, match=r"joint_noise_q = 1 rad is outside \[0, 0.05\]"):
        lift(joint_noise_q=1.0)
    with pytest.raises(ConfigurationError, match="object_state"):
        lift(object_state="guess")


# ------------------------------------------------------------- runs


def _physics(log: Log) -> dict[str, np.ndarray]:
    """Every column of a run's log but the wall-clock timings."""
    names = log.keys()
    return {k: log[k] for k in names if k not in TIMINGS}


def _run(duration: float = 0.3, *, seed: int = 0, ideal_world: bool = False, **params) -> Log:
    cls = load_scenario("lift")

    class Lift(cls):  # type: ignore[valid-type, misc]
        def setup(self, **kwargs):  # noqa: ANN003, ANN202
            world, state, controller = super().setup(**kwargs)
            if ideal_world:
                world.sensors = None  # no sensor model at all
            return world, state, controller

    return Lift(**params).run(duration=duration, seed=seed).log


def _same_run(a: dict[str, np.ndarray], b: dict[str, np.ndarray]) -> bool:
    """The same columns, equal up to round-off: 1e-9 of each float column's scale.

    Not bit for bit: the SIMD builds of ProxSuite sum in an order that follows
    where the heap put their work arrays, so two runs of one process can differ
    in the last bit of a solve (5.6e-17 N·m seen), which the closed loop then
    carries (it does not amplify it over these 0.3 s;
    ``benchmarks/reproducibility.py`` shows it)."""

    def same(x: np.ndarray, y: np.ndarray) -> bool:
        if x.shape != y.shape:
            return False
        if x.dtype.kind not in "fc":
            return bool(np.array_equal(x, y))
        scale = max(float(np.nanmax(np.abs(x), initial=0.0)), 1.0)
        return bool(np.allclose(x, y, rtol=0.0, atol=1e-9 * scale, equal_nan=True))

    return a.keys() == b.keys() and all(same(np.asarray(a[k]), np.asarray(b[k])) for k in a)


def test_noise_is_reproducible_by_seed_and_absent_at_zero() -> None:
    """The same seed gives the same run (the noise itself is the same bits:
    :func:`test_the_same_seed_gives_the_same_bits_another_seed_others`), another
    seed another run; zero noise is a world without a sensor model."""
    noisy = dict(joint_noise_q=5e-4, joint_noise_v=1e-2, ft_noise=0.5)
    first = _physics(_run(seed=1, **noisy))
    assert _same_run(first, _physics(_run(seed=1, **noisy)))
    other = _physics(_run(seed=2, **noisy))
    assert np.abs(first["tau"] - other["tau"]).max() > 1e-3  # N·m, far above round-off
    # zero noise: the run of a world without any sensor model, whatever the seed
    assert _same_run(_physics(_run(seed=5)), _physics(_run(seed=0, ideal_world=True)))


def test_noise_reaches_the_controller_but_not_the_simulation_s_judges(
    new_grasp_scene,  # noqa: ANN001
) -> None:
    scene: GraspScene = new_grasp_scene()
    world = scene.world
    world.sensors = SensorModel(joint_noise_q=1e-3, encoder_resolution=1e-4, seed=0)
    exact_q = world.true_state()[0][scene.robot.actuated_q]
    measured = world.read()
    assert 0 < np.abs(measured.q - exact_q).max() < 6e-3  # 6 σ
    q_true, _ = world.true_state()
    assert np.array_equal(q_true[scene.robot.actuated_q], exact_q)  # the truth is untouched


# ------------------------------------------------------------- pad F/T sensors


def _body_velocity(world, name: str) -> np.ndarray:  # noqa: ANN001
    """World-aligned (angular, linear) velocity of a body's origin, from MuJoCo."""
    out = np.zeros(6)
    mujoco.mj_objectVelocity(
        world.model, world.data, mujoco.mjtObj.mjOBJ_BODY, world.model.body(name).id, out, 0
    )
    return out


def test_the_pad_sensors_measure_the_pad_wrench_on_the_box_plus_the_pad_s_load(
    new_grasp_scene,  # noqa: ANN001
) -> None:
    """Holding the squeezed box (0.3 s of the QP's closed loop), the MuJoCo F/T sensor
    at each pad equals the contact wrench of ``contact_wrenches`` moved to the pad site
    plus the load of the 0.1 kg pad beyond the sensor: its weight ``−m g`` at its centre
    of mass 5 mm behind the site, and its inertia ``m a`` (bounded with the pad's
    largest acceleration, from finite differences of its MuJoCo velocity)."""
    scene: GraspScene = new_grasp_scene()
    world, state = scene.world, scene.state
    model = world.model
    mass = float(model.body("left_pad_body").mass[0])
    assert mass == pytest.approx(0.1)
    gravity = model.opt.gravity.copy()
    steps, worst, unloaded, accel, alpha = 300, np.zeros(6), np.zeros(6), 0.0, 0.0
    previous = None
    for _ in range(steps):
        scene.run(1)
        measured = world.read().wrenches
        wrench_c = world.contact_wrenches(state)
        R_c, p_c = world.contact_frames(state)
        R_s, p_s = world.pad_frames(state)
        velocity = np.array([_body_velocity(world, f"{c.pad.name}_pad_body") for c in state.grasp])
        if previous is not None:
            change = np.abs(velocity - previous) / world.control_dt
            alpha = max(alpha, float(change[:, :3].max()))
            accel = max(accel, float(change[:, 3:].max()) * np.sqrt(3))
        previous = velocity
        for k, c in enumerate(state.grasp):
            f_w, m_w = R_c[k] @ wrench_c[k, :3], R_c[k] @ wrench_c[k, 3:]
            m_site = m_w + np.cross(p_c[k] - p_s[k], f_w)  # about the site
            load = -mass * gravity
            com = p_s[k] - 0.005 * R_s[k][:, 2]  # the pad body's centre, behind the site
            expected_f = R_s[k].T @ (f_w + load)
            expected_m = R_s[k].T @ (m_site + np.cross(com - p_s[k], load))
            index = state.robot.pads.index(c.pad)
            worst = np.maximum(
                worst, np.abs(measured[index] - np.concatenate([expected_f, expected_m]))
            )
            contact_only = np.concatenate([R_s[k].T @ f_w, R_s[k].T @ m_site])
            unloaded = np.maximum(unloaded, np.abs(measured[index] - contact_only))
    force_bound = mass * (accel + 1e-9)
    print(
        f"\nF/T - (contact + pad weight): force {worst[:3].max():.3g} N, moment "
        f"{worst[3:].max():.3g} N·m; without the weight {unloaded[:3].max():.3g} N; "
        f"m·a_max {force_bound:.3g} N"
    )
    assert worst[:3].max() <= force_bound + 1e-6
    # m a at 5 mm, plus the pad's rotational inertia I ω̇ (I ≤ 1.7e-4 kg·m²)
    assert worst[3:].max() <= 0.005 * force_bound + 1.7e-4 * alpha + 1e-6
    # without the pad's weight the sensor would not match: the check is not idle
    assert unloaded[:3].max() > 3 * force_bound


def test_the_measurement_carries_the_sensors_with_their_noise(
    new_grasp_scene,  # noqa: ANN001
) -> None:
    scene: GraspScene = new_grasp_scene()
    world = scene.world
    exact = world.read().wrenches
    assert exact.shape == (2, 6) and exact[:, 2].min() > 1.0  # pads press the box (+z)
    world.sensors = SensorModel(ft_noise=0.5, seed=0)
    noisy = world.read().wrenches
    assert 0 < np.abs(noisy - exact)[:, :3].max() < 3.0  # 6 σ
    assert 0 < np.abs(noisy - exact)[:, 3:].max() < 6 * 0.5 * MOMENT_NOISE_ARM
