"""The fault matrix: rows judged in MuJoCo, reported by the monitor."""

from __future__ import annotations

import numpy as np
import pytest

from wbc.exceptions import ConfigurationError
from wbc.tools.faults import FAULTS, Fault, format_faults, run_fault


def _fault(name: str) -> Fault:
    return next(f for f in FAULTS if f.name == name)


def test_nominal_row_is_ok_and_quiet() -> None:
    row = run_fault("lift", _fault("nominal"))
    assert row.finite and row.within_limits and row.recovered and row.ok
    assert row.slip_max < 1.0 and row.height_error_max < 2.0
    assert [e for e in row.events if e["severity"] != "info"] == []


def test_a_heavier_box_than_the_controller_knows_is_reported() -> None:
    row = run_fault("lift", _fault("mass +30%"))
    # 0.3 kg more on a 1000 N/m impedance sags ~2.9 mm: not recovered, but loud
    assert not row.recovered and row.height_error_max > 2.0
    assert row.reported and row.ok
    assert any(e["kind"] == "target" and e["severity"] == "error" for e in row.events)


def test_impulse_is_applied_and_table_prints() -> None:
    row = run_fault("lift", _fault("impulse z"))
    assert row.finite and row.within_limits
    assert row.height_error_max > 1.0  # the 1 N·s kick moved the box (MuJoCo)
    table = format_faults([row])
    assert table.splitlines()[0].split()[:3] == ["fault", "finite", "limits"]
    assert "impulse z" in table and "fault rows ok" in table
    assert np.isfinite(row.slip_max)


def test_unknown_scenario_is_refused() -> None:
    with pytest.raises(ConfigurationError, match="no schedule for scenario 'reach'"):
        run_fault("reach", _fault("nominal"))


def test_a_50_ms_solver_outage_keeps_the_grasp_and_is_reported() -> None:
    row = run_fault("lift", _fault("outage 50ms"))
    assert row.finite and row.within_limits
    assert row.slip_max <= 1.0 and row.recovered and row.ok  # slip in mm (MuJoCo)
    assert any(e["kind"] == "fallback" for e in row.events)


def test_invalid_readings_give_finite_torques_within_limits_and_an_event() -> None:
    row = run_fault("lift", _fault("NaN 10"))
    assert row.finite and row.within_limits and row.recovered and row.ok
    assert any(e["kind"] == "fallback" and e["severity"] != "info" for e in row.events)
