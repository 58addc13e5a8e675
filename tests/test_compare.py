"""``wbc compare``: every controller of a scenario on one table, on short runs."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from conftest import GraspScene

from wbc.exceptions import ConfigurationError
from wbc.grasp import internal_wrench_basis
from wbc.log import Log
from wbc.scenario import load_scenario
from wbc.tools.cli import main
from wbc.tools.compare import applicable_controllers, compare, format_compare, internal_peak


@pytest.fixture(scope="module")
def lift_report() -> dict:
    # 0.6 s: the squeeze ramp (0.5 s) and the start of the lift
    return compare("lift", duration=0.6)


def test_every_box_controller_runs_the_same_schedule(lift_report: dict) -> None:
    runs = {r["controller"]: r for r in lift_report["runs"]}
    assert list(runs) == ["qp", "constrained_osc", "decentralized_impedance"]
    for run in runs.values():
        c = run["columns"]
        assert c["slip"] == pytest.approx(run["metrics"]["slip_max"]["value"])
        assert c["energy"] == pytest.approx(run["metrics"]["energy_audit"]["value"])
        assert c["tau_viol"] == 0 and c["tau_excess"] == 0.0
        assert 0 < c["cycle_us"] < 1e5
        assert not run["error"]
        # 0.6 s ends before the hold after the lift (from 2 s): those two are not measured
        assert run["not_applicable"] == ["height_error_max", "tracking_error_max"]
        assert run["total"] == len(run["metrics"]) - 2
    # the QP's cones hold the pads during the squeeze ramp; the analytic laws ask
    # for 4.9 N of friction per pad before the squeeze can carry it and slip
    assert runs["qp"]["columns"]["slip"] < 0.1
    assert runs["constrained_osc"]["columns"]["slip"] > 1.0
    assert runs["decentralized_impedance"]["columns"]["slip"] > 1.0
    # the QP keeps the unwanted internal wrenches smallest
    internal = {k: r["columns"]["internal"] for k, r in runs.items()}
    assert internal["qp"] < min(internal["constrained_osc"], internal["decentralized_impedance"])


def test_table_lists_every_controller_and_the_failures(lift_report: dict) -> None:
    text = format_compare(lift_report)
    lines = text.splitlines()
    assert lines[0].startswith("lift (0.6 s")
    for name in ("qp", "constrained_osc", "decentralized_impedance"):
        assert any(line.startswith(name + " ") for line in lines)
    assert "failed metrics:" in text and "slip_max" in text
    assert "tracking_err [mm]" in lines[1]


def test_internal_peak_is_the_non_squeeze_internal_wrench(grasp_scene: GraspScene) -> None:
    G = grasp_scene.state.G
    basis = internal_wrench_basis(G)
    weight = np.linalg.pinv(G) @ np.array([0.0, 0.0, 9.81, 0.0, 0.0, 0.0])  # carries the box
    shear = 2.0 * basis.rest[:, 0]
    log = Log()
    for k in range(3):
        lam = weight + basis.squeeze * 30.0 * np.sqrt(2.0) + (shear if k == 1 else 0.0)
        log.append(t=0.1 * k, wrench_measured=lam.reshape(2, 6))
    hold = np.ones(3, dtype=bool)
    # squeeze and the object's weight are not counted; the shear is
    assert internal_peak(log, basis.rest, hold) == pytest.approx(2.0, rel=1e-9)
    hold[1] = False
    assert internal_peak(log, basis.rest, hold) == pytest.approx(0.0, abs=1e-9)


def test_applicable_controllers() -> None:
    assert applicable_controllers(load_scenario("lift")) == (
        "qp",
        "constrained_osc",
        "decentralized_impedance",
    )
    assert applicable_controllers(load_scenario("reach")) == ("default",)
    with pytest.raises(ConfigurationError, match="do not apply to 'reach'"):
        compare("reach", controllers=["constrained_osc"])


def test_cli_compare_prints_the_table_and_writes_json(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    path = tmp_path / "compare.json"
    assert main(["compare", "push", "--duration", "0.2", "--json", str(path)]) == 0
    out = capsys.readouterr().out
    assert "k_translational [%]" in out and "constrained_osc" in out
    report = json.loads(path.read_text())
    assert report["scenario"] == "push" and report["duration"] == 0.2
    assert [r["controller"] for r in report["runs"]] == [
        "qp",
        "constrained_osc",
        "decentralized_impedance",
    ]
    assert main(["compare", "reach", "--duration", "0.1"]) == 0
    assert "default" in capsys.readouterr().out
    assert main(["compare", "lift", "--set", "controller=lqr", "--duration", "0.1"]) == 2
