"""The grip reflex: the squeeze rises at once to what the pads' measured load needs.

Unit level: the normal force a wrench needs (friction, torsion) and the
squeeze that gives it every pad; the peak hold, the cap and the decay back
to the setpoint; no raise out of contact; bad settings refused by name.
System level (MuJoCo): the lift fault row ``impulse x`` (50 N for 20 ms along
world x on the 1 kg box, beyond the 2·0.8·30 = 48 N the pads hold at the
nominal squeeze) keeps the slip below the row's bound and recovers with the
reflex, and slips past it without.
"""

from __future__ import annotations

import dataclasses
import math
from types import SimpleNamespace

import numpy as np
import pytest

from wbc.exceptions import ConfigurationError
from wbc.grip_reflex import GripReflex, reflex_squeeze
from wbc.scenario import load_scenario
from wbc.tools.faults import FAULTS, SCHEDULES, SLIP_BOUND, run_fault

MU, SAFETY, MARGIN = 0.8, 0.9, 0.2
MU_S = SAFETY * MU  # 0.72
PAD = (0.05, 0.05)  # half-sizes [m] of the pads of dual_panda.xml


def _wrench(fx: float = 0.0, fy: float = 0.0, fz: float = 30.0, mz: float = 0.0) -> np.ndarray:
    return np.array([fx, fy, fz, 0.0, 0.0, mz])


# ---------------------------------------------------------------- the law


def _needed(wrench: np.ndarray, half_size: tuple[float, float] = PAD) -> float:
    """``F`` [N] of one pad: with one pad, ``s* = F`` (``f̄_z − f_z`` cancels)."""
    return reflex_squeeze(wrench[None], np.array([half_size]), MU_S, MARGIN, 0.0)


def test_needed_normal_force_keeps_the_tangential_load_inside_the_margin() -> None:
    need = _needed(_wrench(fx=20.0, fy=-15.0))
    # ‖f_t‖ = 25 N: at F the ratio is exactly (1 − m) μ_s
    assert need == pytest.approx(25.0 / (MU_S * (1 - MARGIN)))
    assert 25.0 / need == pytest.approx((1 - MARGIN) * MU_S)
    # a light load needs less than the wrench has: the pad is fine as it is
    light = _wrench(fy=4.9)
    assert _needed(light) < light[2]


def test_torsion_shares_the_pads_friction() -> None:
    X, Y = PAD
    twist_only = _needed(_wrench(mz=0.5))
    assert twist_only == pytest.approx(0.5 / (MU_S * (X + Y) * (1 - MARGIN)))
    # with a tangential force as well, the torsion row needs more than either alone
    F_both = _needed(_wrench(fx=5.0, mz=0.5))
    friction_only = 5.0 / (MU_S * (1 - MARGIN))
    assert F_both == pytest.approx((0.5 + Y * 5.0) / (MU_S * (X + Y) * (1 - MARGIN)))
    assert F_both > max(twist_only, friction_only)


def test_squeeze_gives_the_most_loaded_pad_its_normal_force() -> None:
    sizes = np.array([PAD, PAD])
    # pad 0 carries 24 N tangential at 30 N (ratio 0.8: sliding), pad 1 its weight share
    w = np.array([_wrench(fx=24.0, fz=30.0), _wrench(fy=4.9, fz=28.0)])
    s = reflex_squeeze(w, sizes, MU_S, MARGIN, 0.0)
    F0 = 24.0 / (MU_S * (1 - MARGIN))
    assert s == pytest.approx(29.0 + (F0 - 30.0))  # mean f_z + the largest deficit
    # each pad raised by s − mean f_z meets its need
    raised = w[:, 2] + (s - w[:, 2].mean())
    assert all(raised[i] >= _needed(w[i]) - 1e-9 for i in range(2))


def _squeeze_in_numpy(wrenches: np.ndarray, half_sizes: np.ndarray) -> float:
    """The module doc's ``s*``, written with NumPy's array operations."""
    X, Y = half_sizes[:, 0], half_sizes[:, 1]
    fx, fy, fz = np.abs(wrenches[:, 0]), np.abs(wrenches[:, 1]), wrenches[:, 2]
    friction = np.hypot(fx, fy) / MU_S
    torsion = (np.abs(wrenches[:, 5]) + Y * fx + X * fy) / (MU_S * (X + Y))
    need = np.maximum(friction, torsion) / (1.0 - MARGIN)
    return float(fz.mean() + np.max(need - fz))


def test_the_compiled_tick_is_the_law() -> None:
    rng = np.random.default_rng(0)
    sizes = np.array([PAD, (0.03, 0.06)])
    for _ in range(100):
        w = rng.normal(scale=(10, 10, 5, 0.3, 0.3, 0.3), size=(2, 6))
        w[:, 2] += 30.0
        expected = _squeeze_in_numpy(w, sizes)
        assert reflex_squeeze(w, sizes, MU_S, MARGIN, 2.0) == pytest.approx(expected, rel=1e-12)
    w[1, 2] = 1.0  # a pad below the contact force: no value
    assert math.isnan(reflex_squeeze(w, sizes, MU_S, MARGIN, 2.0))
    w[1, 2] = np.nan
    assert math.isnan(reflex_squeeze(w, sizes, MU_S, MARGIN, 0.0))


class _Sensor:
    """A stand-in for PadLoadCompensation: returns the wrenches it is given."""

    def __init__(self) -> None:
        self.wrenches = np.array([_wrench(fy=4.9), _wrench(fy=4.9)])

    def update(self, state: object) -> np.ndarray:
        return self.wrenches.copy()


def _reflex(**settings: float) -> tuple[GripReflex, _Sensor, SimpleNamespace]:
    sensor = _Sensor()
    pad = SimpleNamespace(half_length=PAD[0], half_width=PAD[1])
    state = SimpleNamespace(
        t=0.0,
        grasp=(SimpleNamespace(pad=pad), SimpleNamespace(pad=pad)),
        pad_wrenches=np.zeros((2, 6)),  # the raw readings (the stand-in returns its own)
    )
    reflex = GripReflex(sensor, MU, friction_safety=SAFETY, **settings)  # type: ignore[arg-type]
    return reflex, sensor, state


def _tick(reflex: GripReflex, state: SimpleNamespace, setpoint: float, dt: float = 1e-3) -> float:
    state.t += dt
    reflex.update(state)  # type: ignore[arg-type]
    return reflex.target(setpoint)


def test_the_target_rises_at_once_and_decays_back_with_its_time_constant() -> None:
    reflex, sensor, state = _reflex(decay_time=0.5)
    s_d = 30.0
    assert _tick(reflex, state, s_d) == s_d  # the weight alone: the setpoint holds it
    sensor.wrenches = np.array([_wrench(fx=25.0, fz=27.0), _wrench(fx=25.0, fz=27.0)])
    raised = _tick(reflex, state, s_d)  # one tick: the whole raise
    need = 25.0 / (MU_S * (1 - MARGIN))
    assert raised == pytest.approx(need)
    sensor.wrenches = np.array([_wrench(fy=4.9), _wrench(fy=4.9)])  # the load is gone
    excess = raised - s_d
    targets = [_tick(reflex, state, s_d) for _ in range(500)]  # 0.5 s
    assert targets[0] == pytest.approx(s_d + excess * math.exp(-1e-3 / 0.5))
    assert targets[-1] - s_d == pytest.approx(excess * math.exp(-1.0), rel=1e-9)
    assert all(b <= a for a, b in zip(targets, targets[1:], strict=False))  # monotone


def test_the_target_is_capped_by_the_maximum_squeeze() -> None:
    reflex, sensor, state = _reflex(maximum_squeeze=50.0)
    sensor.wrenches = np.array([_wrench(fx=60.0, fz=30.0), _wrench(fx=60.0, fz=30.0)])
    assert _tick(reflex, state, 30.0) == 50.0
    assert _tick(reflex, state, 60.0) == 60.0  # never below the setpoint


def test_out_of_contact_the_reflex_takes_no_new_raise() -> None:
    reflex, sensor, state = _reflex(contact_force=2.0)
    # a pad that barely touches reads a large ratio: meaningless, not a load
    sensor.wrenches = np.array([_wrench(fx=1.0, fz=1.0), _wrench(fz=30.0)])
    assert _tick(reflex, state, 10.0) == 10.0
    assert math.isnan(reflex.required)


def test_a_tick_without_readings_takes_no_new_raise() -> None:
    reflex, sensor, state = _reflex()
    sensor.wrenches = np.array([_wrench(fx=25.0, fz=27.0), _wrench(fx=25.0, fz=27.0)])
    state.pad_wrenches = np.zeros((0, 6))  # a loop that passes no F/T readings
    assert _tick(reflex, state, 30.0) == 30.0
    assert reflex.measured.shape == (0, 6)


def test_a_lowered_setpoint_is_not_held_up_by_an_old_load() -> None:
    reflex, sensor, state = _reflex()
    sensor.wrenches = np.array([_wrench(fy=4.9, fz=9.0), _wrench(fy=4.9, fz=9.0)])
    assert _tick(reflex, state, 0.0) > 8.0  # the weight on the pads at a zero setpoint
    sensor.wrenches = np.array([_wrench(fz=30.0), _wrench(fz=30.0)])  # weight gone
    _tick(reflex, state, 30.0)  # the setpoint covers it: nothing held
    assert _tick(reflex, state, 1.0) == 1.0  # a release is not held up


@pytest.mark.parametrize(
    ("keyword", "value", "match"),
    [
        ("margin", 1.0, r"grip reflex margin = 1.0 - is outside \[0, 1\) -"),
        ("margin", -0.1, r"grip reflex margin = -0.1 - is outside \[0, 1\) -"),
        ("decay_time", 0.0, r"grip reflex decay_time = 0.0 s is outside \(0, 60\] s"),
        ("friction_safety", 1.5, r"grip reflex friction_safety = 1.5 - is outside \(0, 1\] -"),
        ("maximum_squeeze", -5.0, r"grip reflex maximum_squeeze = -5.0 N is outside \(0, inf\) N"),
        ("contact_force", math.nan, r"grip reflex contact_force = nan N is outside \[0, inf\) N"),
        ("friction", 0.0, r"grip reflex friction = 0.0 - is outside \(0, inf\) -"),
    ],
)
def test_bad_settings_are_refused_by_name(keyword: str, value: float, match: str) -> None:
    settings = {"friction_safety": SAFETY, keyword: value}
    friction = settings.pop("friction", MU)
    with pytest.raises(ConfigurationError, match=match) as error:
        GripReflex(_Sensor(), friction, **settings)  # type: ignore[arg-type]
    assert "\n" not in str(error.value)


def test_a_setting_changed_later_is_checked() -> None:
    reflex, _, _ = _reflex()
    reflex.decay_time = -1.0
    with pytest.raises(ConfigurationError, match="decay_time = -1.0 s"):
        reflex.check()


def test_scenario_parameter_builds_the_reflex_into_the_squeeze_task() -> None:
    Lift = load_scenario("lift")
    on, off = Lift(), Lift(grip_reflex=False)
    for scenario in (on, off):
        scenario.setup(solver="proxsuite", seed=0)
    assert isinstance(on.reflex, GripReflex) and on.internal.reflex is on.reflex
    assert on.reflex.friction == on.params["object_friction"]
    assert on.reflex.maximum_squeeze == on.params["reflex_max_squeeze"]
    assert off.reflex is None and off.internal.reflex is None
    with pytest.raises(ConfigurationError, match=r"reflex_max_squeeze = 500 N is outside"):
        Lift(reflex_max_squeeze=500.0)


# ---------------------------------------------------------------- MuJoCo


def _impulse_x(**overrides: object) -> object:
    fault = next(f for f in FAULTS if f.name == "impulse x")
    return dataclasses.replace(fault, overrides={**fault.overrides, **overrides})


def test_impulse_x_row_is_ok_with_the_reflex_and_slips_without() -> None:
    with_reflex = run_fault("lift", _impulse_x())  # the default: on
    assert with_reflex.finite and with_reflex.within_limits
    assert with_reflex.slip_max < 1e3 * SLIP_BOUND, with_reflex.slip_max  # mm (MuJoCo poses)
    assert with_reflex.recovered and with_reflex.ok
    without = run_fault("lift", _impulse_x(grip_reflex=False))
    # 50 N against 48 N of friction: the box slides on the pads and is held off target
    assert without.slip_max > 2e3 * SLIP_BOUND, without.slip_max
    assert not without.recovered


def test_nominal_lift_squeezes_the_setpoint_while_holding() -> None:
    """The reflex stays out of a nominal run once the squeeze is up: its target is the
    setpoint while the box is lifted and held (it only speeds up the ramp while the
    pads already carry the resting box's weight)."""
    Lift = load_scenario("lift")
    scenario = Lift(**SCHEDULES["lift"]["overrides"])
    result = scenario.run(duration=SCHEDULES["lift"]["duration"])
    log = result.log
    holding = log["t"] >= scenario.squeeze_time
    assert np.array_equal(log["squeeze_target"][holding], log["squeeze_setpoint"][holding])
    assert result.ok, [m for m in result.metrics if not m.ok]
