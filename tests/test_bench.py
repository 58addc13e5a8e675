"""The benchmark: per-log summary, cliff rows, peers (``wbc.tools``)."""

from __future__ import annotations

import numpy as np
import pytest

from wbc.log import Log
from wbc.tools.timing import summarize_log


def synthetic_log(n: int, slow: np.ndarray) -> Log:
    """``n`` cycles of 10/2/20/30/5 µs parts, 1 iteration; 4× slower, 3 iterations if ``slow``."""
    log = Log()
    for k in range(n):
        f = 4.0 if slow[k] else 1.0
        model, after, assembly, solve, rest = 10e-6 * f, 2e-6 * f, 20e-6 * f, 30e-6 * f, 5e-6 * f
        log.append(
            t_model=model,
            t_after=after,
            t_assembly=assembly,
            t_solve=solve,
            t_step=assembly + solve + rest,
            iterations=3 if slow[k] else 1,
            primal_residual=1e-9,
            dual_residual=1e-9,
            duality_gap=1e-9,
            success=True,
            fallback=False,
        )
    log.wall_time = n * 1e-4  # type: ignore[attr-defined]
    return log


def test_tail_is_the_slowest_cycles_split_into_parts() -> None:
    n = 1001  # the first (cold) cycle is left out: 1000 warm cycles, 1 % of them slow
    slow = np.zeros(n, dtype=bool)
    slow[np.random.default_rng(0).choice(np.arange(1, n), 10, replace=False)] = True
    summary = summarize_log(synthetic_log(n, slow), duration=n * 1e-3)
    tail = summary["tail"]
    assert tail["cycles"] == 10
    assert tail["median"] == pytest.approx(
        {
            "model": 40.0,
            "after": 8.0,
            "assembly": 80.0,
            "solve": 120.0,
            "rest": 20.0,
            "iterations": 3.0,
        }
    )
    times = summary["time_us"]
    assert times["cycle"]["median"] == pytest.approx(67.0)
    assert times["cycle"]["max"] == pytest.approx(268.0)
    assert summary["real_time_factor"] == pytest.approx(10.0)
    # the mean time of a loop, 100 µs: the parts timed, and "other"
    parts = summary["loop_parts_us"]
    assert parts["cycle"] == pytest.approx((991 * 67.0 + 10 * 268.0) / n)  # all cycles
    assert parts["on_tick"] == parts["record"] == parts["log_row"] == parts["mj_step"] == 0.0
    assert sum(parts.values()) == pytest.approx(100.0)


def test_tail_of_a_log_without_warm_cycles_is_nan() -> None:
    summary = summarize_log(synthetic_log(1, np.zeros(1, dtype=bool)), duration=1e-3)
    assert summary["tail"]["cycles"] == 0
    assert all(np.isnan(v) for v in summary["tail"]["median"].values())


def test_default_row_is_the_shortcut_and_a_backend_row_the_backend_alone() -> None:
    from wbc.solvers import ActiveSetShortcut
    from wbc.tools.bench import bench_scenario
    from wbc.tools.timing import DEFAULT_SOLVER, make_bench_solver

    assert isinstance(make_bench_solver(DEFAULT_SOLVER), ActiveSetShortcut)
    assert not isinstance(make_bench_solver("proxsuite"), ActiveSetShortcut)
    default = bench_scenario("lift", DEFAULT_SOLVER, duration=0.05)
    alone = bench_scenario("lift", "proxsuite", duration=0.05)
    assert default["shortcut_share"] > 0.9  # every cycle but the first few
    assert alone["shortcut_share"] == 0.0
    assert alone["iterations"]["median"] >= 1 and default["iterations"]["median"] == 0


def test_settings_assigned_every_tick_change_nothing_but_the_time() -> None:
    """The ``settings_every_tick`` row assigns the stack's stiffness, damping ratio
    and squeeze their own values every tick: a plain attribute write, so the
    torques are those of the untouched loop up to round-off (1e-12 of their
    scale: the SIMD builds of ProxSuite sum in an order that follows where the
    heap put their work arrays, so two runs of one process can differ in a last
    bit, 1.7e-18 N·m seen, which the closed loop carries without amplifying;
    ``benchmarks/reproducibility.py`` shows it)."""
    from wbc.loop import simulate
    from wbc.scenario import load_scenario
    from wbc.tools.cliffs import _assign_settings

    logs = []
    for touch in (False, True):
        scenario = load_scenario("lift")()
        world, state, controller = scenario.setup(solver="proxsuite", seed=0)

        def on_tick(t, state, world, scenario=scenario, controller=controller, touch=touch):
            scenario.on_tick(t, state, world)
            if touch:
                _assign_settings(controller)

        logs.append(simulate(world, state, controller, duration=0.3, on_tick=on_tick))
    scale = np.abs(logs[0]["tau"]).max()
    np.testing.assert_allclose(logs[0]["tau"], logs[1]["tau"], rtol=0.0, atol=1e-12 * scale)


def test_interleaved_loops_each_run_as_it_would_alone() -> None:
    """``simulate_interleaved`` (the cliff rows' runner) only changes when each tick
    runs: two ``lift`` loops advanced in turn each log the torques ``simulate``
    gives one alone, up to the round-off of the settings test above."""
    from wbc.loop import simulate, simulate_interleaved
    from wbc.scenario import load_scenario

    def loop() -> dict:
        scenario = load_scenario("lift")()
        world, state, controller = scenario.setup(solver="proxsuite", seed=0)
        return dict(world=world, state=state, controller=controller, on_tick=scenario.on_tick)

    alone = simulate(**loop(), duration=0.2)
    logs = simulate_interleaved([loop(), loop()], duration=0.2)
    scale = np.abs(alone["tau"]).max()
    for log in logs:
        assert log.n == alone.n
        np.testing.assert_allclose(log["tau"], alone["tau"], rtol=0.0, atol=1e-12 * scale)
        assert log.wall_time > 0.0


def test_interleaved_loops_must_exist_and_share_a_control_period() -> None:
    from types import SimpleNamespace

    from wbc.exceptions import ConfigurationError
    from wbc.loop import simulate_interleaved

    with pytest.raises(ConfigurationError, match="at least one loop"):
        simulate_interleaved([], duration=0.1)
    with pytest.raises(
        ConfigurationError,
        match=r"loop 0 has the keys \['controller', 'on_tik', 'state', 'world'\]",
    ):
        simulate_interleaved([dict(world=0, state=0, controller=0, on_tik=0)], duration=0.1)
    with pytest.raises(ConfigurationError, match=r"it needs \['controller', 'state', 'world'\]"):
        simulate_interleaved([dict(world=0, state=0)], duration=0.1)
    worlds = [
        dict(world=SimpleNamespace(control_dt=dt), state=None, controller=None)
        for dt in (0.001, 0.002)
    ]
    with pytest.raises(ConfigurationError, match=r"control periods differ: \[0.001, 0.002\]"):
        simulate_interleaved(worlds, duration=0.1)


def test_cliff_rows_report_both_changes_against_the_plain_cycle() -> None:
    from wbc.tools.cliffs import bench_cliffs

    rows = bench_cliffs(duration=0.06)
    for key in ("plain", "python_task", "settings_every_tick"):
        assert rows[key]["cycle_median_us"] > 0.0
    assert rows["python_task"]["own_cost_us"] > 0.0
    for key in ("python_task", "settings_every_tick"):
        assert np.isfinite(rows[key]["ratio"]) and rows[key]["ratio"] > 0.0


def test_the_loop_time_is_every_tick_but_mujocos_step() -> None:
    """``simulate`` times each tick's loop but MuJoCo's step: it holds the controller's
    cycle, ``on_tick``, ``record`` and the log row, and the bench reports its
    median; the log row and MuJoCo's step are timed on their own too."""
    from wbc.loop import simulate
    from wbc.scenario import load_scenario

    scenario = load_scenario("lift")()
    world, state, controller = scenario.setup(solver="proxsuite", seed=0)
    log = simulate(
        world, state, controller, duration=0.05, on_tick=scenario.on_tick, record=scenario.record
    )
    parts = log["t_model"] + log["t_after"] + log["t_step"] + log["t_tick"] + log["t_record"]
    assert log.loop_time.shape == log.row_time.shape == log.step_time.shape == (log.n,)
    assert np.all(log.loop_time >= parts + log.row_time)
    assert np.all(log.step_time > 0.0) and np.all(log.row_time > 0.0)
    summary = summarize_log(log, duration=0.05)
    loop = summary["loop_parts_us"]  # disjoint parts of the wall time per tick
    assert loop["log_row"] == pytest.approx(1e6 * log.row_time.mean())
    assert loop["mj_step"] == pytest.approx(1e6 * log.step_time.mean())
    assert loop["other"] >= 0.0
    assert summary["loop_except_step_us"]["median"] == pytest.approx(
        1e6 * np.median(log.loop_time[1:])
    )


def test_an_unbuilt_or_unknown_peer_is_refused_before_anything_runs(tmp_path, monkeypatch) -> None:
    from wbc.exceptions import ConfigurationError
    from wbc.tools.bench import run_bench

    with pytest.raises(ConfigurationError, match="unknown peer 'nope'"):
        run_bench(["lift"], ["default"], peer="nope")
    monkeypatch.setenv("WBC_PEER_VENVS", str(tmp_path))  # no venv built there
    with pytest.raises(ConfigurationError, match="not built"):
        run_bench(["lift"], ["default"], peer="tsid")
