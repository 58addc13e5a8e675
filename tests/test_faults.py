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


@pytest.mark.parametrize("name", ["NaN 10", "garbage"])
def test_no_kernel_is_compiled_or_loaded_inside_the_loop_when_a_fault_strikes(
    name: str, monkeypatch: pytest.MonkeyPatch
) -> None:
    """The fallback paths run only kernels the warm-ups already compiled for the
    argument types they get (a first NaN once loaded ``all_finite`` for a
    read-only and a writable vector from the cache inside the loop: a 5 ms
    cycle). Numba's dispatcher is asked to compile nothing after the setup."""
    import numba.core.dispatcher as dispatcher

    from wbc.loop import simulate
    from wbc.scenario import load_scenario
    from wbc.tools.faults import SCHEDULES

    fault = next(f for f in FAULTS if f.name == name)
    schedule = SCHEDULES["lift"]
    scenario = load_scenario("lift")(**{**schedule["overrides"], **fault.overrides})
    world, state, controller = scenario.setup(solver="proxsuite", seed=0)
    if fault.world is not None:
        world = fault.world(world, 0.05)
    if fault.solver is not None:
        controller.solver = fault.solver(controller.solver, 0.05, lambda: state.t)
    compiled: list[str] = []
    original = dispatcher.Dispatcher._compile_for_args

    def record(self, *args, **kwargs):  # noqa: ANN001, ANN002, ANN003, ANN202
        compiled.append(self.py_func.__qualname__)
        return original(self, *args, **kwargs)

    monkeypatch.setattr(dispatcher.Dispatcher, "_compile_for_args", record)
    log = simulate(world, state, controller, duration=0.15, on_tick=scenario.on_tick)
    assert log["fallback"].any()  # the fault struck
    assert compiled == []
