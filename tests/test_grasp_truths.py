"""What the grasp metrics and the no-slip rows claim, checked in MuJoCo.

* the no-slip rows put no Baumgarte bias on sticking pads (the box holds its
  target; with the bias, measured, it does not);
* a metric a run cannot measure is not applicable, not failed (push without
  a push force);
* the rotational slip of the pads is measured from MuJoCo's poses.
"""

from __future__ import annotations

import json

import numpy as np
import pytest

from wbc.metrics import at_most, format_table, masked_max, not_applicable, windowed
from wbc.scenario import load_scenario
from wbc.se3 import rotation_angles
from wbc.solvers import available_solvers, make_solver

#: lift without the circle (3.8 s), with MuJoCo's pad friction as soft as its
#: normal contact (5 ms): the slip it accumulates (0.12 mm, MuJoCo) is what a
#: Baumgarte bias would ask the pads to undo.
SHORT_LIFT = {
    "circle_radius": 0.0,
    "circle_time": 0.5,
    "object_state": "true",
    "sim_friction_timeconst": 0.005,
}


def tracking(stiffness: float, solver: str) -> float:
    if solver not in available_solvers():
        pytest.skip(f"QP backend {solver!r} is not installed")
    scenario = load_scenario("lift")(contact_stiffness=stiffness, **SHORT_LIFT)
    result = scenario.run(solver=make_solver(solver))
    assert result.ok, [m.name for m in result.metrics if m.failed]
    slip = next(m for m in result.metrics if m.name == "slip_max").value
    assert slip > 0.05  # [mm] there is slip for a bias to act on
    return next(m for m in result.metrics if m.name == "tracking_error_max").value


@pytest.mark.parametrize("solver", ["proxsuite", "osqp"])
def test_sticking_pads_hold_the_box_on_target(solver: str) -> None:
    """No bias (the default): the box tracks its target to 0.2 mm (MuJoCo) with
    the slip the pads took (the object pose from the simulator, which sees it)."""
    assert tracking(0.0, solver) <= 0.2


def test_a_baumgarte_bias_on_sticking_pads_moves_the_box_off_target() -> None:
    """K_p = 100 /s² on the same slip: the QP plans for a motion the pads never
    make, and the box holds several times farther off (MuJoCo)."""
    assert tracking(100.0, "proxsuite") > 2 * tracking(0.0, "proxsuite")


def test_push_without_load_marks_its_stiffnesses_not_applicable(tmp_path) -> None:
    """push_force = push_torque = 0: no displacement to divide by. The rendered
    stiffnesses are not applicable (not 100 % errors); the grasp is still judged."""
    result = load_scenario("push")(push_force=0.0, push_torque=0.0, push_time=0.5).run()
    table = format_table(result.metrics)
    for name, reason in (
        ("stiffness_translational", "push_force = 0 N: no push"),
        ("stiffness_rotational", "push_torque = 0 N·m: no twist"),
    ):
        k = next(m for m in result.metrics if m.name == name)
        assert not k.applicable and not k.failed and k.reason == reason
        assert np.isnan(k.value) and k.as_dict()["value"] is None and k.as_dict()["ok"] is None
        assert f"n/a ({reason})" in table
    judged = [m for m in result.metrics if m.applicable]
    assert len(judged) == len(result.metrics) - 2 and all(m.passed for m in judged)
    assert result.ok
    assert "2 not applicable: stiffness_translational, stiffness_rotational" in table
    path = tmp_path / "push.json"
    path.write_text(json.dumps(result.summary()))
    assert json.loads(path.read_text())["metrics"]["stiffness_translational"]["applicable"] is False


def test_a_failed_metric_still_fails_beside_a_not_applicable_one() -> None:
    failed = at_most("x", 2.0, 1.0, "mm", "x")
    skipped = not_applicable(at_most("y", 0.0, 1.0, "mm", "y"), "no load")
    assert failed.failed and not failed.ok and not skipped.failed and not skipped.passed
    assert "0/1 metrics within bounds (1 not applicable: y)" in format_table([failed, skipped])
    with pytest.raises(ValueError, match="'y': a not applicable metric needs a reason"):
        not_applicable(skipped, "")


def test_a_windowed_metric_is_judged_only_by_a_run_that_reaches_its_window() -> None:
    t = np.arange(0.0, 1.0, 0.1)
    error = np.where(t >= 0.5, 3.0, 0.0)  # misses its bound of 1, in the window only
    for end, verdict in ((1.0, "failed"), (0.5, "n/a")):
        window = t[t < end] >= 0.5
        metric = windowed(
            at_most("e", masked_max(error[t < end], window), 1.0, "mm", "e"),
            window,
            "the hold (t >= 0.5 s)",
        )
        if verdict == "failed":  # a failure in the window still fails the run
            assert metric.failed and metric.value == 3.0
        else:
            assert not metric.applicable and not metric.failed
            assert metric.reason == "the run has no cycle in the hold (t >= 0.5 s)"
    skipped = not_applicable(at_most("k", np.nan, 1.0, "-", "k"), "no load")
    assert windowed(skipped, np.zeros(3, bool), "the push") is skipped  # keeps its reason


def test_rotation_angles_match_the_log_map() -> None:
    rng = np.random.default_rng(3)
    import pinocchio as pin

    for angle in (1e-7, 1e-3, 0.5, 3.0):
        axis = rng.normal(size=3)
        R = pin.exp3(angle * axis / np.linalg.norm(axis))
        assert rotation_angles(R) == pytest.approx(angle, rel=1e-9)
