"""Force-controlled baselines on one arm and the 1-DoF interaction example of seed 000.

Every number is measured in MuJoCo and compared with what the theory of the
law predicts: contact force against a stiff surface, free-space terminal
velocity, admittance offset and time constants, the PI stability limits.

The surface is ``scenarios/assets/panda_table.xml`` (the arm, a table top
5 mm under the pad in "home") with the pad–table contact set here: direct
``solref = (-540, -25)`` with constant impedance ``d = 0.05`` (its stiffness in
N/m is measured below, about 2·10⁴), and friction 0.1: with the pad's
friction of 0.8 the tangential loop of the hybrid test stick-slips (the pad
tilts and loses contact), so the sliding test runs on a low-friction surface.
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

import mujoco
import numpy as np
import pinocchio as pin
import pytest

from wbc.baselines import (
    Admittance,
    ContactForceSensor,
    ExplicitForce,
    HybridForcePosition,
    PDPosition,
    PIPosition,
    envelope_growth_rate,
    pi_closed_loop_poles,
    pi_stability_limit,
    second_order_response,
    terminal_velocity,
)
from wbc.controller import Controller
from wbc.estimation import ObjectEstimator
from wbc.exceptions import ConfigurationError
from wbc.model import RobotModel
from wbc.state import State
from wbc.world import MujocoWorld

ASSETS = Path(__file__).resolve().parents[1] / "scenarios" / "assets"
SOLREF = (-540.0, -25.0)  # direct stiffness and damping of the pad–table contact
IMPEDANCE = 0.05  # constant solimp d
FRICTION = 0.1


def table_arm(*, lower: float = 0.0, friction: float = FRICTION) -> RobotModel:
    """The arm over the table, the contact set as in the module doc (table ``lower`` m down)."""

    def edit(spec: mujoco.MjSpec) -> None:
        pair = spec.pair("pad_table")
        pair.solref = list(SOLREF)
        pair.solimp = [IMPEDANCE, IMPEDANCE, 0.001, 0.5, 2.0]
        pair.friction = [friction, friction, 0.005, 1e-4, 1e-4]
        if lower:
            geom = spec.geom("table_top")
            pos = np.array(geom.pos)
            pos[2] -= lower
            geom.pos = pos

    return RobotModel.from_mjcf(
        ASSETS / "panda_table.xml", pads=("hand",), object_body=None, edit=edit
    )


def free_arm() -> RobotModel:
    return RobotModel.from_mjcf(ASSETS / "panda.xml", pads=("hand",), object_body=None)


class Scene:
    """World, state and pad/table handles at "home"."""

    def __init__(self, robot: RobotModel) -> None:
        self.robot = robot
        self.world = MujocoWorld(robot)
        self.world.reset_keyframe("home")
        self.state = State(robot)
        self.estimator = ObjectEstimator(robot)  # no object: the measured joints
        self.state.update(*self.estimator.estimate(self.world.read()))
        m = self.world.model
        self.site = m.site("hand_pad_site").id
        self.has_table = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_GEOM, "table_top") >= 0
        self.sensor = (
            ContactForceSensor(self.world, "hand_pad", "table_top") if self.has_table else None
        )

    @property
    def pad_position(self) -> np.ndarray:
        return self.world.data.site_xpos[self.site].copy()

    @property
    def surface_height(self) -> float:
        m, d = self.world.model, self.world.data
        g = m.geom("table_top").id
        return float(d.geom_xpos[g][2] + m.geom_size[g][2])

    def run(
        self,
        controller: Controller,
        duration: float,
        *,
        before: Callable[[float], None] | None = None,
        after: Callable[[float], None] | None = None,
    ) -> None:
        """Closed loop for ``duration`` s; ``before(t)``/``after(t)`` around each step."""
        for _ in range(int(round(duration / self.world.control_dt))):
            t = self.world.time
            q, v = self.estimator.estimate(self.world.read())
            self.state.update(q, v, t)
            controller.after_step(self.state)
            if before is not None:
                before(t)
            tau = controller.step(self.state)
            assert not controller.info.fallback, controller.info.reason
            self.world.write(tau)
            self.world.advance()
            if after is not None:
                after(t)


# ------------------------------------------------------------------ surface


@pytest.fixture(scope="module")
def surface_stiffness() -> float:
    """``k_e`` [N/m]: press with 5 N and 15 N (explicit force control), ``k_e = ΔF / Δr``.

    The penetration ``r`` is the surface height minus the pad surface (site)
    height at rest; the measured force is the sensor's. Linearity is checked
    with the two forces.
    """
    forces, depths = [], []
    for target in (5.0, 15.0):
        scene = Scene(table_arm())
        assert scene.sensor is not None
        controller = ExplicitForce(
            scene.robot, "hand", scene.sensor, force=[0.0, 0.0, -target], integral_gain=20.0
        )
        scene.run(controller, 1.5)
        forces.append(scene.sensor()[2])
        depths.append(scene.surface_height - scene.pad_position[2])
    k_low, k_high = forces[0] / depths[0], forces[1] / depths[1]
    assert k_high == pytest.approx(k_low, rel=0.02)  # linear contact
    assert forces[1] == pytest.approx(15.0, abs=1e-3)  # the sensor reads what the law applies
    return (forces[1] - forces[0]) / (depths[1] - depths[0])


def test_surface_is_stiff_and_linear(surface_stiffness: float) -> None:
    # direct solref: k is a reference acceleration per metre; measured ~37 k in N/m here
    assert 1.5e4 < surface_stiffness < 3e4


def test_sensor_reads_nothing_without_contact_and_names_bad_geoms() -> None:
    scene = Scene(table_arm())
    assert scene.sensor is not None
    np.testing.assert_array_equal(scene.sensor(), np.zeros(6))  # 5 mm above the table
    with pytest.raises(ConfigurationError, match="geom 'nope' not found"):
        ContactForceSensor(scene.world, "hand_pad", "nope")


# ------------------------------------------------------------ explicit force


def test_explicit_force_error_vanishes_on_a_stiff_surface(surface_stiffness: float) -> None:
    scene = Scene(table_arm())
    assert scene.sensor is not None
    controller = ExplicitForce(
        scene.robot, "hand", scene.sensor, force=[0.0, 0.0, -10.0], force_gain=0.5
    )
    errors: list[float] = []
    scene.run(controller, 2.0, after=lambda t: errors.append(controller.measured[2] + 10.0))
    tail = np.abs(errors[-300:])
    assert tail.max() < 0.01  # N: the integral action removes the steady error
    # the rest depth is the one the measured stiffness predicts
    depth = scene.surface_height - scene.pad_position[2]
    assert depth == pytest.approx(10.0 / surface_stiffness, rel=0.05)


@pytest.mark.parametrize(("anti_windup", "K_fp"), [(True, 0.0), (True, 0.5), (False, 0.5)])
def test_explicit_force_in_free_space_damping_bounds_the_velocity(
    anti_windup: bool, K_fp: float
) -> None:
    """``v_∞ = (1 + K_fp) F_d / K_v`` with the integrator frozen.

    Without anti-windup ``I = F_d t`` grows, and with it the velocity.
    """
    F_d, K_v, K_fi = 10.0, 200.0, 10.0
    scene = Scene(free_arm())
    controller = ExplicitForce(
        scene.robot,
        "hand",
        lambda: np.zeros(6),  # no contact
        force=[0.0, 0.0, -F_d],
        force_gain=K_fp,
        integral_gain=K_fi,
        damping=K_v,
        anti_windup=anti_windup,
    )
    speed: list[float] = []
    scene.run(
        controller,
        0.6,
        after=lambda t: speed.append(-controller.pad_terms(scene.state).velocity[2]),
    )
    v_inf = terminal_velocity(F_d, K_v, force_gain=K_fp)
    assert v_inf == pytest.approx((1 + K_fp) * F_d / K_v)  # F_d / K_v = 0.05 m/s for K_fp = 0
    if anti_windup:
        # apparent mass / K_v ≈ 20 ms: settled long before 0.6 s
        assert speed[-1] == pytest.approx(v_inf, rel=0.02)
        assert max(speed) <= v_inf * 1.02
        assert np.all(controller.integrator.value == 0.0)  # frozen out of contact: bounded
    else:
        assert controller.integrator.value[2] == pytest.approx(-F_d * 0.6, rel=1e-3)  # winds up
        assert speed[-1] > 3 * v_inf  # and drags the pad faster and faster


@pytest.fixture(scope="module")
def recontact() -> dict[bool, dict[str, float]]:
    """Free flight onto a table 30 mm below the pad, with and without anti-windup."""
    out = {}
    for anti_windup in (True, False):
        scene = Scene(table_arm(lower=0.025))
        assert scene.sensor is not None
        controller = ExplicitForce(
            scene.robot,
            "hand",
            scene.sensor,
            force=[0.0, 0.0, -10.0],
            force_gain=0.5,
            integral_gain=10.0,
            damping=200.0,
            anti_windup=anti_windup,
        )
        rows: list[tuple[float, float, float]] = []

        def record(t: float, c: ExplicitForce = controller, rows: list = rows) -> None:
            rows.append((-c.measured[2], c.integrator.gain[2] * c.integrator.value[2], t))

        scene.run(controller, 1.5, after=record)
        force, integral, _ = np.array(rows).T
        first = int(np.argmax(force > 0.5))
        out[anti_windup] = {
            "integral_at_contact": float(-integral[first - 1]),
            # quasi-static overshoot: after the 20 ms impact transient
            "overshoot": float(force[first + 20 : first + 500].max() - 10.0),
            "final": float(force[-1]),
        }
    return out


def test_anti_windup_limits_the_overshoot_on_recontact(
    recontact: dict[bool, dict[str, float]],
) -> None:
    """In contact the quasi-static force is ``F_d + K_fi I / (1 + K_fp)``.

    With anti-windup ``I = 0`` at contact, so no overshoot beyond the impact;
    without, the wound-up integral adds ``K_fi I / (1 + K_fp)``.
    """
    with_aw, without = recontact[True], recontact[False]
    assert with_aw["integral_at_contact"] == 0.0
    assert with_aw["overshoot"] < 0.5  # N
    predicted = without["integral_at_contact"] / 1.5
    assert predicted > 10.0
    assert without["overshoot"] == pytest.approx(predicted, rel=0.15)
    assert with_aw["final"] == pytest.approx(10.0, abs=0.05)
    assert without["final"] == pytest.approx(10.0, abs=1.0)


# ------------------------------------------------------------------- hybrid


def test_hybrid_presses_10_newton_while_sliding_along_a_line() -> None:
    """Normal force within ±0.5 N and the line within 1 mm after settling (μ = 0.1).

    Gains: ``K_fp = 0.5``, ``K_fi = 20``, ``K_v = 200``; Routh bound
    ``K_v (1 + K_fp) / Λ_n ≈ 67 > K_fi`` with ``Λ_n ≈ 4.5`` kg. The largest force
    deviation (≈ 0.36 N) is at break-away, when the pad starts to slide.
    """
    scene = Scene(table_arm())
    assert scene.sensor is not None
    controller = HybridForcePosition(
        scene.robot, "hand", scene.sensor, force=10.0, force_gain=0.5, integral_gain=20.0
    )
    controller.reset(scene.state)
    assert controller.target is not None
    start = controller.target.copy()
    length, move_time, t0 = 0.1, 2.0, 0.5  # 10 cm along world x, minimum jerk

    def reference(t: float) -> None:
        s = min(max((t - t0) / move_time, 0.0), 1.0)
        p = start.translation.copy()
        p[0] += length * (10 * s**3 - 15 * s**4 + 6 * s**5)
        v = length * (30 * s**2 - 60 * s**3 + 30 * s**4) / move_time
        a = length * (60 * s - 180 * s**2 + 120 * s**3) / move_time**2
        controller.set_target(
            pin.SE3(start.rotation, p), np.r_[v, 0, 0, 0, 0, 0], np.r_[a, 0, 0, 0, 0, 0]
        )

    rows: list[tuple[float, float, float]] = []

    def record(t: float) -> None:
        assert controller.target is not None
        offset = scene.pad_position - controller.target.translation
        rows.append((t, controller.measured, float(np.hypot(offset[0], offset[1]))))

    scene.run(controller, 3.0, before=reference, after=record)
    t, force, line = np.array(rows).T
    settled = t >= 0.5
    assert np.abs(force[settled] - 10.0).max() < 0.5
    assert line[settled].max() < 1e-3
    assert scene.pad_position[0] - start.translation[0] == pytest.approx(length, abs=1e-3)


# --------------------------------------------------------------- admittance


def _admittance_free_space(mass: float, damping: float, stiffness: float) -> np.ndarray:
    """Pad displacement along x under a constant 5 N push (free space, ideal sensor)."""
    scene = Scene(free_arm())
    force = np.array([5.0, 0.0, 0.0])
    wrench = np.r_[force, 0.0, 0.0, 0.0]
    m, d = scene.world.model, scene.world.data
    hand = m.body("hand").id
    controller = Admittance(
        scene.robot,
        "hand",
        lambda: wrench,  # a perfect F/T sensor at the pad site
        mass=mass,
        damping=damping,
        stiffness=stiffness,
        force_feedforward=True,
    )
    start = scene.pad_position
    path: list[float] = []

    def push(t: float) -> None:  # the same force on the body, at the pad site
        d.xfrc_applied[hand, :3] = force
        d.xfrc_applied[hand, 3:] = np.cross(d.site_xpos[scene.site] - d.xipos[hand], force)

    scene.run(controller, 1.5, before=push, after=lambda t: path.append(scene.pad_position[0]))
    return np.array(path) - start[0]


def test_admittance_first_order_offset_and_time_constant() -> None:
    K_a, D_a = 500.0, 100.0
    x = _admittance_free_space(0.0, D_a, K_a)
    offset = 5.0 / K_a
    tau = D_a / K_a  # 0.2 s
    assert x[-1] == pytest.approx(offset * (1 - np.exp(-1.5 / tau)), rel=2e-3)
    assert x[int(round(tau / 1e-3)) - 1] / offset == pytest.approx(1 - np.exp(-1.0), abs=0.01)


def test_admittance_second_order_overshoot_and_peak_time() -> None:
    M_a, K_a, zeta = 2.0, 500.0, 0.3
    D_a = 2 * zeta * np.sqrt(K_a * M_a)
    x = _admittance_free_space(M_a, D_a, K_a)
    omega, z, overshoot = second_order_response(M_a, D_a, K_a)
    assert z == pytest.approx(zeta)
    offset = 5.0 / K_a
    peak = int(np.argmax(x))
    assert x[peak] / offset - 1 == pytest.approx(overshoot, abs=0.01)  # 37.2 %
    assert (peak + 1) * 1e-3 == pytest.approx(np.pi / (omega * np.sqrt(1 - z**2)), abs=3e-3)
    assert x[-1] == pytest.approx(offset, rel=0.01)


@pytest.mark.parametrize("low_mass", [0.3, 10.0])
def test_admittance_on_a_stiff_surface_is_unstable_at_low_virtual_mass(
    low_mass: float, surface_stiffness: float
) -> None:
    """Settle at 10 N with M_a = 10 kg, then switch the normal axis to ``low_mass``.

    The filter asks for the contact frequency ``√(k_e / M_a)``: 45 rad/s at
    10 kg, 260 rad/s at 0.3 kg. With the reference acceleration fed forward
    the force loop closes at the sampling rate, and below M_a ≈ 1 kg here
    (measured boundary between 0.9 and 1.0 kg) it oscillates with period 2 Δt
    and growing amplitude until the pad bounces off the surface.
    """
    k_e = surface_stiffness
    scene = Scene(table_arm())
    assert scene.sensor is not None

    def damping(mass: float) -> list[float]:
        return [400.0, 400.0, 2 * 0.7 * np.sqrt(k_e * mass)]

    controller = Admittance(
        scene.robot,
        "hand",
        scene.sensor,
        mass=[20.0, 20.0, 10.0],
        damping=damping(10.0),
        stiffness=[1000.0, 1000.0, 0.0],
        force=[0.0, 0.0, -10.0],
        inner_stiffness=1e4,
    )
    forces: list[float] = []
    scene.run(controller, 1.0, after=lambda t: forces.append(controller.measured[2]))
    assert forces[-1] == pytest.approx(10.0, abs=0.01)  # settled contact
    controller.set_admittance(mass=[20.0, 20.0, low_mass], damping=damping(low_mass))
    forces = []
    world, state = scene.world, scene.state
    for _ in range(300):
        q, v = scene.estimator.estimate(world.read())
        state.update(q, v, world.time)
        tau = controller.step(state)
        world.write(tau)
        world.advance()
        forces.append(controller.measured[2])
        if controller.info.fallback:
            break  # the law asked for more than the torque limits
    F = np.array(forces)
    if low_mass >= 1.0:
        assert len(F) == 300 and np.abs(F - 10.0).max() < 0.01
    else:
        deviation = np.abs(F - 10.0)
        steps = np.diff(F)
        assert len(F) < 100  # the loop breaks down within 0.1 s
        assert np.all(steps[-6:-1] * steps[-5:] < 0)  # alternates: period 2 Δt
        assert np.all(deviation[-6:] > 1.5 * deviation[-8:-2])  # growing envelope
        assert deviation[-2:].max() > 1e3 * deviation[:2].max()
        assert controller.info.fallback or np.any(F < 1e-9)  # contact lost or torque limit


# ---------------------------------------------------------- 1-DoF (seed 000)

SLIDER_MASS, SLIDER_FRICTION, K_P = 1.0, 4.0, 100.0  # kg, N·s/m (slider_1dof.xml), N/m


def _slider_error(asset: str, controller_factory: Callable[[RobotModel], Controller]) -> tuple:
    robot = RobotModel.from_mjcf(ASSETS / asset, pads=(), object_body=None)
    world = MujocoWorld(robot)
    world.reset(robot.neutral())
    state = State(robot)
    estimator = ObjectEstimator(robot)
    state.update(*estimator.estimate(world.read()))
    controller = controller_factory(robot)
    R = 0.01  # m, step reference
    controller.set_reference(R)  # type: ignore[attr-defined]
    t, e = [], []
    for _ in range(8000):
        q, v = estimator.estimate(world.read())
        state.update(q, v, world.time)
        tau = controller.step(state)
        assert not controller.info.fallback
        world.write(tau)
        world.advance()
        t.append(world.time)
        e.append(R - world.true_state()[0][0])
    return np.array(t), np.array(e)


@pytest.mark.parametrize(
    ("asset", "mass", "factor"),
    [
        ("slider_1dof.xml", SLIDER_MASS, 0.8),
        ("slider_1dof.xml", SLIDER_MASS, 1.2),
        ("slider_2mass.xml", 2 * SLIDER_MASS, 0.8),
        ("slider_2mass.xml", 2 * SLIDER_MASS, 1.2),
    ],
)
def test_pi_position_is_stable_iff_ki_below_b_kp_over_mass(
    asset: str, mass: float, factor: float
) -> None:
    """``K_I`` 20 % below / above ``b K_P / (m [+ m₂])``: decaying / growing envelope.

    The measured envelope rate matches the real part of the dominant closed-loop
    pole of ``(m [+ m₂]) s³ + b s² + K_P s + K_I``.
    """
    limit = pi_stability_limit(mass, SLIDER_FRICTION, K_P)
    K_I = factor * limit
    t, e = _slider_error(asset, lambda r: PIPosition(r, kp=K_P, ki=K_I))
    sigma = envelope_growth_rate(t, e, start=2.0)
    predicted = pi_closed_loop_poles(mass, SLIDER_FRICTION, K_P, K_I)[0].real
    assert (sigma > 0) == (factor > 1) == (predicted > 0)
    assert sigma == pytest.approx(predicted, rel=0.05)


def test_a_gain_stable_alone_is_unstable_with_the_second_mass() -> None:
    K_I = 0.8 * pi_stability_limit(SLIDER_MASS, SLIDER_FRICTION, K_P)  # stable alone
    t, e = _slider_error("slider_2mass.xml", lambda r: PIPosition(r, kp=K_P, ki=K_I))
    assert envelope_growth_rate(t, e, start=2.0) > 0.4  # predicted +0.51 1/s


@pytest.mark.parametrize(("asset", "mass"), [("slider_1dof.xml", 1.0), ("slider_2mass.xml", 2.0)])
def test_passive_pd_is_stable_alone_and_coupled(asset: str, mass: float) -> None:
    K_D = 2.0
    t, e = _slider_error(asset, lambda r: PDPosition(r, kp=K_P, kd=K_D))
    predicted = np.roots([mass, SLIDER_FRICTION + K_D, K_P])[0].real  # -(b + K_D) / 2 m
    assert envelope_growth_rate(t, e, start=1.0) == pytest.approx(predicted, rel=0.02)
    assert abs(e[-1]) < 1e-6


def test_bad_gains_are_rejected_by_name() -> None:
    robot = RobotModel.from_mjcf(ASSETS / "slider_1dof.xml", pads=(), object_body=None)
    with pytest.raises(ConfigurationError, match="ki must be"):
        PIPosition(robot, kp=1.0, ki=-1.0)
    with pytest.raises(ConfigurationError, match="every axis needs mass > 0 or damping > 0"):
        Admittance(free_arm(), "hand", lambda: np.zeros(6), mass=0.0, damping=0.0)
    with pytest.raises(ConfigurationError, match="sensor must be callable"):
        ExplicitForce(free_arm(), "hand", None, force=[0, 0, 1])  # type: ignore[arg-type]
