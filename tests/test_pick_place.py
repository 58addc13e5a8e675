"""The pick_place scenario end to end (issue 20, item 2), judged from MuJoCo.

The default request is the issue's: carry the box 0.2 m while it turns 90°
about the vertical and tilts by 20°. One full run per solver (about 22 s of
simulation each). Every metric of the
scenario must meet its bound: the box ends within 5 mm and 2° of the
placement target, the pads slip at most 1 mm and 5 mrad while they hold it,
the touch stays within 1.5x the squeeze, the table is not hit, the torque
does not jump at the contact switches, the box is released and the pads end
2 cm or more away, no fallback cycle, and the energy audit stays within
0.01 J. The monitor's events name every phase, in order, and no error.
"""

from __future__ import annotations

import math
import sys

import numpy as np
import pytest

from wbc.exceptions import ConfigurationError
from wbc.scenario import RunResult, load_scenario
from wbc.solvers import available_solvers

PHASES = ["approach", "guarded", "contact", "squeeze", "lift", "carry", "place", "release"]


def _run(solver: str) -> RunResult:
    if solver not in available_solvers():
        pytest.skip(f"{solver} is not installed")
    return load_scenario("pick_place")().run(solver=solver)


@pytest.fixture(scope="module")
def proxsuite_run() -> RunResult:
    return _run("proxsuite")


def _check(result: RunResult) -> None:
    failed = {m.name: (m.value, m.comparison, m.bound) for m in result.metrics if not m.ok}
    assert not failed, failed
    names = {m.name for m in result.metrics}
    for name in (
        "place_position_error",
        "place_orientation_error",
        "slip_max",
        "rotation_slip_max",
        "contact_force_peak",
        "switch_torque_jump",
        "released",
        "pad_distance_end",
        "fallback_cycles",
        "energy_audit",
    ):
        assert name in names
    assert not result.faulted, [e.line() for e in result.events if e.severity == "error"]
    kinds = [e.kind for e in result.events if e.severity == "info" and e.kind in PHASES]
    firsts = [kinds.index(k) for k in PHASES]  # every phase is announced ...
    assert firsts == sorted(firsts)  # ... in order


def test_pick_place_with_proxsuite(proxsuite_run: RunResult) -> None:
    _check(proxsuite_run)


def _yaw(R: np.ndarray) -> float:
    """Rotation [deg] of ``R``'s x axis about the vertical."""
    return math.degrees(math.atan2(R[1, 0], R[0, 0]))


def test_the_box_turns_90_degrees_and_tilts_20_on_its_way_0_2_m(
    proxsuite_run: RunResult,
) -> None:
    """MuJoCo's box: it starts on the table turned +45° (the pads on its turned
    faces), ends 0.2 m away turned −45° (the 90° of issue 20), and tilts by
    20° at the middle of the carry."""
    log = proxsuite_run.log
    R, p = log["object_rotation"], log["object_position"]
    assert _yaw(R[0]) == pytest.approx(45.0, abs=0.1)
    assert _yaw(R[-1]) == pytest.approx(-45.0, abs=2.0)
    assert np.linalg.norm(p[-1, :2] - p[0, :2]) == pytest.approx(0.2, abs=5e-3)
    assert p[-1, 2] == pytest.approx(p[0, 2], abs=5e-3)  # back on the table
    tilt = np.degrees([np.arccos(np.clip(Rk[2, 2], -1.0, 1.0)) for Rk in R])
    assert tilt.max() == pytest.approx(20.0, abs=1.0)


def test_a_turn_out_of_the_wrists_reach_is_refused_before_the_run() -> None:
    """The reach check follows the plan with the posture plan's IK: 95° from the
    turned start is refused, naming the request; so is the 90° from the arms'
    natural grasp (box not turned at the start)."""
    PickPlace = load_scenario("pick_place")
    with pytest.raises(ConfigurationError, match=r"carry_yaw = -95 deg .* out of reach"):
        PickPlace(carry_yaw=-95.0)
    with pytest.raises(ConfigurationError, match=r"start_yaw = 0 deg .* out of reach"):
        PickPlace(start_yaw=0.0)


def test_the_qp_grows_and_shrinks_with_the_contacts(proxsuite_run: RunResult) -> None:
    """Held exactly between the grasp and the release; the log's QP wrenches are zero
    before and after (no contact in the QP), non-zero while held."""
    log = proxsuite_run.log
    held = log["held"].astype(bool)
    first, last = int(np.argmax(held)), len(held) - int(np.argmax(held[::-1]))
    assert held[first:last].all() and not held[:first].any() and not held[last:].any()
    assert np.all(log["wrench_qp"][~held] == 0.0)
    assert np.all(log["wrench_qp"][held][:, :, 2] >= -1e-6)  # unilateral


def test_pick_place_with_osqp() -> None:
    _check(_run("osqp"))


def test_the_posture_plan_is_the_reach_checks_ik_solved_once(monkeypatch) -> None:
    """setup takes the arms' postures along the plan from the reach check's IK
    (one IK along the plan per run, not two); with ``preflight=false`` (no
    check) setup solves the same IK itself, to the same postures."""
    cls = load_scenario("pick_place")
    requests = sys.modules["_requests"]
    original = requests.follow_plan
    calls = []

    def counted(*args):
        calls.append(args[-1])
        yield from original(*args)

    monkeypatch.setattr(requests, "follow_plan", counted)
    monkeypatch.setattr(sys.modules[cls.__module__], "follow_plan", counted)
    checked = cls()
    checked.setup(solver="proxsuite", seed=0)
    assert len(calls) == 1
    assert calls[0] is checked.request.plan
    unchecked = cls(preflight=False)
    assert unchecked.request.postures == ()
    unchecked.setup(solver="proxsuite", seed=0)
    assert len(calls) == 2
    np.testing.assert_array_equal(checked._posture_times, unchecked._posture_times)
    np.testing.assert_array_equal(checked._postures, unchecked._postures)
