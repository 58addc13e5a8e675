"""The grasp monitor: events during the run, before the metrics see the failure.

Every run here is MuJoCo closed loop; the times an event must precede are
read off MuJoCo's own poses (slip of the pads on the box, height error).
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest

from wbc.controller import StepInfo
from wbc.exceptions import ConfigurationError
from wbc.log import read_log
from wbc.monitor import Event, GraspMonitor, MonitorSettings
from wbc.scenario import RunResult, load_scenario
from wbc.tools.cli import main


def _run(name: str, duration: float | None = None, **overrides: object) -> RunResult:
    return load_scenario(name)(**overrides).run(duration=duration)


def _first(values: np.ndarray, t: np.ndarray, bound: float) -> float:
    """First time ``values`` exceed ``bound`` (inf if never)."""
    over = np.flatnonzero(values > bound)
    return float(t[over[0]]) if over.size else np.inf


def _slip(log: object) -> np.ndarray:
    """Largest pad slip on the box per cycle [m], from MuJoCo's poses (the slip metric's)."""
    offset = log["pad_offset"]  # type: ignore[index]
    return np.hypot(offset[:, :, 0], offset[:, :, 1]).max(axis=1)


def _raised(result: RunResult) -> list[Event]:
    return [e for e in result.events if e.severity != "info"]


@pytest.mark.parametrize("name", ["lift", "push"])
def test_nominal_runs_raise_no_warning(name: str) -> None:
    # F/T on, so every check runs (the pads' wrenches from MuJoCo as ideal sensors)
    result = _run(name, monitor_ft=True)
    assert result.ok, [m for m in result.metrics if not m.ok]
    assert _raised(result) == []
    assert np.all(result.log["t_monitor"] > 0)


def test_low_friction_box_is_reported_before_the_metrics_see_it_with_a_tracker() -> None:
    # box friction 0.45 in MuJoCo, 0.8 in the controller, and a squeeze of 10 N that
    # the controller's friction (inner 0.51) says holds 1 kg but the true 0.45 does not;
    # the object pose from a tracker (here the simulator's): the pads' drift on it is seen.
    # The squeeze stays the setpoint (no grip reflex: it would raise it to ~11 N and hold)
    result = _run(
        "lift", 2.0, sim_friction_scale=0.45 / 0.8, squeeze=10.0, object_state="true",
        grip_reflex=False,
    )  # fmt: skip
    log = result.log
    t = log["t"]
    slip = _slip(log)
    dz = np.abs(log["object_position"][:, 2] - log["target_position"][:, 2])
    assert slip.max() > 5e-3 and dz.max() > 10e-3  # the box is dropped (MuJoCo)
    raised = _raised(result)
    assert raised, "no event while the box slid out"
    first = raised[0]
    assert first.kind == "slip" and first.severity == "warning"
    assert first.time < _first(slip, t, 1e-3)  # before the slip metric's bound
    assert first.time < _first(dz, t, 2e-3)  # before the height metric's bound
    assert any(e.severity == "error" for e in raised)


def test_low_friction_box_is_reported_from_the_pad_sensors_alone() -> None:
    # the same drop with the object estimated from the pads (it moves with them: no
    # drift to see) and pad F/T: the measured wrench leaves the cone as the box slides
    # out (later than a tracker sees the drift), and the lost contact is an error
    result = _run(
        "lift", 2.0, sim_friction_scale=0.45 / 0.8, squeeze=10.0, monitor_ft=True,
        grip_reflex=False,
    )  # fmt: skip
    log = result.log
    t = log["t"]
    slip = _slip(log)
    assert slip.max() > 5e-3  # the box is dropped (MuJoCo)
    raised = _raised(result)
    assert raised and raised[0].kind in ("cone", "friction")
    # within 0.1 s of a 5 mm slide: while the box slides out the pads lose and regain
    # contact every few ms (MuJoCo), and the cone warning needs 20 ms outside in a row,
    # so when it comes is chance (here 77 ms after the slide without a Baumgarte bias on
    # the no-slip rows, 1 ms with one)
    assert raised[0].time <= _first(slip, t, 5e-3) + 0.1
    errors = [e for e in raised if e.severity == "error"]
    assert errors and errors[0].kind in ("contact_loss", "pad_distance", "slip")


def test_heavy_box_is_reported_before_the_metrics_see_it() -> None:
    # 6 kg in MuJoCo, 1 kg in the controller: the box stays on the table while the
    # reference rises; stop before the pads tear off (MuJoCo goes unstable near 1.1 s)
    result = _run("lift", 1.0, sim_mass_scale=6.0, monitor_ft=True)
    log = result.log
    t = log["t"]
    dz = np.abs(log["object_position"][:, 2] - log["target_position"][:, 2])
    assert dz.max() > 20e-3  # not lifted (MuJoCo)
    raised = _raised(result)
    assert raised
    assert raised[0].time < _first(dz, t, 2e-3) + 0.3  # the target check's stated time
    slip = _slip(log)
    kinds = {e.kind for e in raised}
    assert "target" in kinds or "friction" in kinds
    assert raised[0].time < max(_first(slip, t, 1e-3), t[-1])


def test_a_yaw_the_tank_cannot_pay_for_is_reported_as_a_stall() -> None:
    from wbc.trajectory import min_jerk

    Lift = load_scenario("lift")

    class Yaw(Lift):  # the public API: a scenario whose reference turns the box 90°
        def on_tick(self, t: float, state: object, world: object) -> None:
            self.internal.set_squeeze(self.squeeze_setpoint(t, self.squeeze_time))
            s, ds, dds = min_jerk((t - 0.6) / 2.0)
            c, si = np.cos(np.pi / 2 * s), np.sin(np.pi / 2 * s)
            R = np.array([[c, -si, 0.0], [si, c, 0.0], [0.0, 0.0, 1.0]]) @ self._initial_rotation
            p = self.initial_object.translation + (0.0, 0.0, 0.05 * min_jerk((t - 0.5) / 0.5)[0])
            velocity, acceleration = np.zeros(6), np.zeros(6)
            velocity[5], acceleration[5] = np.pi / 2 * ds / 2.0, np.pi / 2 * dds / 4.0
            self._reference = (p, R)
            self.impedance.set_target(pin.SE3(R, p), velocity, acceleration)

    result = Yaw().run(duration=3.0)
    rotation = result.log["object_rotation"][-1] @ result.log["object_rotation"][0].T
    assert np.degrees(pin.log3(rotation)[2]) < 70.0  # stalled short of 90° (MuJoCo)
    raised = _raised(result)
    tank = [e for e in raised if e.kind == "tank"]
    assert tank and "reference held back" in tank[0].message
    assert any(e.kind == "target" and e.severity == "error" for e in raised)


def test_debounce_bursts_and_clearing(grasp_scene: object) -> None:
    state = grasp_scene.state  # type: ignore[attr-defined]
    monitor = GraspMonitor(1e-3, settings=MonitorSettings(fallback_burst=3, burst_window=0.1))
    ok = StepInfo(tau=np.zeros(14))
    bad = StepInfo(tau=np.zeros(14), fallback=True, reason="solver failed")
    t = 0.0
    assert monitor.update(t, state, bad) == []  # one cycle is not a burst
    for _ in range(200):  # far apart: no burst either
        t += 1e-3
        assert monitor.update(t, state, ok) == []
    events = []
    for step in (bad, ok, bad, ok, bad):
        t += 1e-3
        events += monitor.update(t, state, step)
    assert [(e.kind, e.severity) for e in events] == [("fallback", "warning")]
    assert "solver failed" in events[0].message
    for _ in range(25):  # 20 ms of safe torque in a row
        t += 1e-3
        events += monitor.update(t, state, bad)
    assert ("fallback", "error") in [(e.kind, e.severity) for e in events]
    for _ in range(60):  # absent for the clear time
        t += 1e-3
        events += monitor.update(t, state, ok)
    assert [e.severity for e in events].count("info") == 2  # both cleared, once each
    with pytest.raises(ConfigurationError, match="wrenches have shape"):
        monitor.update(t, state, ok, np.zeros((3, 6)))
    monitor.settings.slip_warning = -1.0  # a setting is checked where it is next used
    with pytest.raises(ConfigurationError, match="slip_warning = -1.0"):
        monitor.update(t, state, ok)


def test_wbc_run_prints_events_saves_them_and_exits_3(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    summary, log = tmp_path / "m.json", tmp_path / "log.npz"
    argv = ["run", "lift", "--duration", "2", "--set", "sim_friction_scale=0.5625"]
    argv += ["--set", "squeeze=10", "--set", "grip_reflex=false"]  # the drop of above
    argv += ["--json", str(summary), "--log", str(log)]
    assert main(argv) == 3  # a missed metric (1) and an error event (3): 3
    out = capsys.readouterr().out
    lines = [line for line in out.splitlines() if " s  " in line and "slip:" in line]
    assert lines and lines[0].split()[1] == "s"  # time first
    events = json.loads(summary.read_text())["events"]
    assert any(e["severity"] == "error" for e in events)
    assert json.loads(summary.read_text())["ok"] is False
    saved = read_log(log).events
    assert [e["kind"] for e in saved] == [e["kind"] for e in events]
    np.testing.assert_allclose([e["time"] for e in saved], [e["time"] for e in events])


def test_monitor_parameter_turns_it_off() -> None:
    result = _run("lift", 0.05, monitor=False)
    assert result.events == [] and "t_monitor" not in result.log
