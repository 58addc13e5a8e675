"""The command line: listing, running, errors and exit codes."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from importlib import metadata
from pathlib import Path

import numpy as np
import pytest
from fresh_process import output_of

from wbc.log import read_log
from wbc.tools.cli import main


def test_list_shows_scenarios_parameters_and_units(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["list"]) == 0
    out = capsys.readouterr().out
    assert "lift:" in out and "push:" in out
    assert "object_mass" in out and "kg" in out
    assert "squeeze" in out and "stiffness_translational" in out and "N/m" in out
    assert "proxsuite" in out and "osqp" in out


def _listed_solvers(out: str) -> list[str]:
    line = next(line for line in out.splitlines() if line.startswith("solvers: "))
    return line.removeprefix("solvers: ").split(" (")[0].split(", ")


def test_list_names_the_solvers_make_solver_accepts(capsys: pytest.CaptureFixture[str]) -> None:
    """qpsolvers' backends come from a second process (wbc.tools.cli): the same names,
    in the same order, as ``available_solvers`` finds in this one."""
    from wbc.solvers import available_solvers

    assert main(["list"]) == 0
    assert _listed_solvers(capsys.readouterr().out) == available_solvers()


def test_list_lists_the_solvers_itself_when_its_second_process_fails(
    capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    from wbc.solvers import available_solvers

    for executable in (sys.executable + "-no-such-python", "false"):  # not started; fails
        monkeypatch.setattr(sys, "executable", executable)
        assert main(["list"]) == 0
        assert _listed_solvers(capsys.readouterr().out) == available_solvers()


def _wbc(*argv: str) -> subprocess.CompletedProcess[str]:
    """``python -m wbc ARGV`` in a fresh interpreter."""
    return subprocess.run(
        [sys.executable, "-m", "wbc", *argv], capture_output=True, text=True, timeout=600
    )


def test_python_m_wbc_lists_the_scenarios() -> None:
    done = _wbc("list")
    assert done.returncode == 0, done.stderr
    assert "lift:" in done.stdout and "object_mass" in done.stdout
    assert done.stderr == ""


def test_version_is_the_installed_package_version() -> None:
    done = _wbc("--version")
    assert (done.returncode, done.stdout) == (0, f"wbc {metadata.version('wbc')}\n")


_STRICT = """
from dataclasses import replace

from lift import Lift


class Strict(Lift):
    name = "strict"

    def metrics(self, log):  # no slip at all: any measured slip fails
        return [replace(m, bound=0.0) if m.name == "slip_max" else m for m in super().metrics(log)]


SCENARIO = Strict
"""


def test_run_writes_json_and_fails_on_a_failed_metric(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    script = tmp_path / "strict.py"
    script.write_text(_STRICT)
    path = tmp_path / "m.json"
    code = main(["run", str(script), "--duration", "0.1", "--json", str(path)])
    assert code == 1
    summary = json.loads(path.read_text())
    assert summary["scenario"] == "strict" and summary["solver"] == "proxsuite"
    assert summary["shortcut"] is True
    slip = summary["metrics"]["slip_max"]
    assert set(slip) >= {"value", "bound", "ok", "unit"}
    assert slip["value"] > 0.0 and slip["ok"] is False
    assert summary["metrics"]["torque_ratio_max"]["ok"] is True
    assert "metrics within bounds" in capsys.readouterr().out


def test_a_run_that_ends_before_a_metric_window_marks_it_not_applicable(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    # 0.3 s ends before the hold (from 0.5 s) and the lift (to 2 s): those metrics
    # were not measured, so they neither pass nor fail the run
    path = tmp_path / "m.json"
    assert main(["run", "lift", "--duration", "0.3", "--json", str(path)]) == 0
    metrics = json.loads(path.read_text())["metrics"]
    unmeasured = {name for name, m in metrics.items() if not m["applicable"]}
    assert unmeasured == {
        "height_error_max",
        "tracking_error_max",
        "rotation_slip_max",
        "cone_margin_min",
        "squeeze_error_max",
    }
    assert metrics["cone_margin_min"]["reason"] == "the run has no cycle in the hold (t >= 0.5 s)"
    assert metrics["height_error_max"]["reason"].endswith("after the lift (t >= 2 s)")
    assert all(metrics[name]["value"] is None for name in unmeasured)
    assert metrics["slip_max"]["ok"] is True and metrics["slip_max"]["value"] > 0.0
    out = capsys.readouterr().out
    assert "n/a (the run has no cycle in the hold (t >= 0.5 s))" in out
    assert "8/8 metrics within bounds (5 not applicable" in out


def test_no_shortcut_lets_the_backend_solve_every_cycle(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    log = tmp_path / "log.npz"
    for flags, served in (([], True), (["--no-shortcut"], False)):
        main(["run", "lift", "--duration", "0.05", "--log", str(log), *flags])
        shortcut = np.load(log)["shortcut"][1:]  # the first cycle has no guess yet
        assert shortcut.all() if served else not shortcut.any()
        assert ("alone" in capsys.readouterr().out) == (not served)


def test_set_overrides_a_parameter(tmp_path: Path) -> None:
    path = tmp_path / "m.json"
    main(
        [
            "run",
            "push",
            "--duration",
            "0.2",
            "--set",
            "object_mass=0.5",
            "--set",
            "tank=off",
            "--json",
            str(path),
        ]
    )
    params = json.loads(path.read_text())["params"]
    assert params["object_mass"] == 0.5 and params["tank"] is False


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["run", "nope"], "unknown scenario 'nope'"),
        (["run", "lift", "--set", "mass=2"], "unknown parameter 'mass'"),
        (["run", "lift", "--set", "squeeze"], "NAME=VALUE"),
        (["run", "lift", "--set", "=3"], "NAME=VALUE"),
        (
            ["run", "lift", "--set", "squeeze=20", "--set", "tank=off", "--set", "squeeze=40"],
            "--set squeeze is given twice (squeeze=20 and squeeze=40)",
        ),
        (["compare", "lift", "--set", "tank=on", "--set", "tank=off"], "--set tank is given twice"),
        (["run", "lift", "--solver", "gurobo", "--duration", "0.01"], "gurobo"),
        (["run", "lift", "--duration", "-1"], "duration must be > 0, got -1.0"),
        (["bench", "--solver", "gurobo"], "Unknown QP solver 'gurobo'"),
        (["bench", "--duration", "0"], "duration must be > 0, got 0.0"),
        (["bench", "--real-time-duration", "-1"], "duration must be > 0, got -1.0"),
    ],
)
def test_errors_exit_2_with_a_message(
    argv: list[str], message: str, capsys: pytest.CaptureFixture[str]
) -> None:
    assert main(argv) == 2
    out, err = capsys.readouterr()
    assert message in err
    assert err.startswith("wbc: error: ") and err.count("\n") == 1  # one line, no traceback
    assert "running" not in out  # rejected before anything is built or announced


def test_snapshot_writes_a_png(tmp_path: Path) -> None:
    path = tmp_path / "lift.png"
    main(["run", "lift", "--duration", "0.05", "--snapshot", str(path)])
    data = path.read_bytes()
    assert data[:8] == b"\x89PNG\r\n\x1a\n"
    assert len(data) > 10_000  # a rendered scene, not an empty image


def test_bench_reports_timing_per_part(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    path = tmp_path / "bench.json"
    code = main(
        [
            "bench",
            "--scenario",
            "lift",
            "--solver",
            "proxsuite",
            "--duration",
            "0.05",
            "--no-scaling",
            "--real-time-duration",
            "0",
            "--json",
            str(path),
        ]
    )
    assert code == 0
    out = capsys.readouterr().out
    for part in ("rigid-body terms", "QP assembly", "QP solve", "Controller.step", "median", "p99"):
        assert part in out
    assert "computeAllTerms" in out
    report = json.loads(path.read_text())
    assert report  # machine-readable copy of the table


def test_bench_measures_the_real_time_factor_on_its_own_run(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    path = tmp_path / "bench.json"
    argv = ["bench", "--scenario", "lift", "--solver", "default", "--duration", "0.03"]
    argv += ["--no-scaling", "--real-time-duration", "0.08", "--json", str(path)]
    assert main(argv) == 0
    out = capsys.readouterr().out
    assert "real-time factor, default" in out
    assert "a 0.08 s run; the target is for a 10 s run" in out
    report = json.loads(path.read_text())
    run = report["real_time"]["lift"]
    assert run["duration"] == pytest.approx(0.08)
    assert run["real_time_factor"] == pytest.approx(run["duration"] / run["wall_time"])
    target = next(t for t in report["targets"] if "real-time" in t["name"])
    assert target["measured"] == run["real_time_factor"]
    # the p99 target is the table's run; its note adds the longer run's p99
    p99 = next(t for t in report["targets"] if "cycle p99" in t["name"])
    assert p99["measured"] == report["runs"][0]["time_us"]["cycle"]["p99"]
    assert f"{run['cycle_p99_us']:.0f} µs over the 0.08 s run" in p99["note"]


@pytest.mark.parametrize(
    ("option", "name", "message"),
    [
        ("--json", "missing/m.json", "missing/m.json: folder {tmp}/missing does not exist"),
        ("--json", "m.txt", "m.txt: the name must end in .json"),
        ("--log", "missing/log.npz", "folder {tmp}/missing does not exist"),
        ("--log", "a.csv", "a.csv: the name must end in .npz (the log is a NumPy .npz archive"),
        ("--snapshot", "x.jpg", "x.jpg: the name must end in .png (pictures are PNG only"),
        ("--snapshot", "file.txt/x.png", "{tmp}/file.txt is not a folder"),
        ("--snapshot", "folder.png", "folder.png: is a folder"),
    ],
)
def test_a_bad_output_path_is_refused_before_the_run(
    tmp_path: Path, option: str, name: str, message: str, capsys: pytest.CaptureFixture[str]
) -> None:
    (tmp_path / "file.txt").write_text("")
    (tmp_path / "folder.png").mkdir()
    before = sorted(tmp_path.iterdir())
    assert main(["run", "lift", "--duration", "0.05", option, str(tmp_path / name)]) == 2
    out, err = capsys.readouterr()
    assert err.startswith(f"wbc: error: {option} {tmp_path / name}: ")  # names the path
    assert message.format(tmp=tmp_path) in err and err.count("\n") == 1
    assert "running" not in out  # refused before the run
    assert sorted(tmp_path.iterdir()) == before


@pytest.mark.parametrize("command", [["bench", "--scenario", "lift"], ["compare", "lift"]])
def test_bench_and_compare_check_their_json_path_first(
    tmp_path: Path, command: list[str], capsys: pytest.CaptureFixture[str]
) -> None:
    assert main([*command, "--json", str(tmp_path / "no" / "r.json")]) == 2
    out, err = capsys.readouterr()
    assert "does not exist" in err and err.count("\n") == 1 and out == ""


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["--snapshot-at", "5", "--duration", "0.2"], "--snapshot-at 5: outside the run"),
        (["--snapshot-at", "-0.1", "--duration", "0.2"], "which lasts [0, 0.2] s"),
        (["--snapshot-at", "nan"], "--snapshot-at nan: outside the run"),
    ],
)
def test_a_picture_time_outside_the_run_is_refused(
    tmp_path: Path, argv: list[str], message: str, capsys: pytest.CaptureFixture[str]
) -> None:
    path = tmp_path / "p.png"
    assert main(["run", "lift", "--snapshot", str(path), *argv]) == 2
    out, err = capsys.readouterr()
    assert message in err and err.count("\n") == 1
    assert "running" not in out and "written" not in out
    assert not path.exists()


def test_snapshot_at_without_a_path_is_refused(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["run", "lift", "--snapshot-at", "0.1"]) == 2
    assert "--snapshot-at needs --snapshot" in capsys.readouterr().err


def test_every_output_is_written_where_it_is_said_to_be(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    paths = {"--json": tmp_path / "m.json", "--log": tmp_path / "l.npz"}
    paths["--snapshot"] = tmp_path / "p.png"
    argv = ["run", "lift", "--duration", "0.05", "--snapshot-at", "0"]
    main([*argv, *(str(x) for pair in paths.items() for x in pair)])
    out = capsys.readouterr().out
    assert f"metrics written to {paths['--json']}\n" in out
    assert f"log written to {paths['--log']}\n" in out
    assert f"written to {paths['--snapshot']}\n" in out and "picture at t = 0.001 s" in out
    assert sorted(tmp_path.iterdir()) == sorted(paths.values())
    assert json.loads(paths["--json"].read_text())["scenario"] == "lift"
    assert len(np.load(paths["--log"])["t"]) == 50
    assert paths["--snapshot"].read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_help_and_version_answer_in_process_and_list_the_exit_codes(
    capsys: pytest.CaptureFixture[str],
) -> None:
    assert main(["--help"]) == 0
    out = capsys.readouterr().out
    for line in ("0    done", "1    wbc run: a metric missed", "2    bad input", "3    a fault"):
        assert line in out
    assert "130  interrupted" in out
    assert main(["--version"]) == 0
    assert capsys.readouterr().out == f"wbc {metadata.version('wbc')}\n"
    assert main(["run"]) == 2  # argparse's usage error


_BROKEN = """
import numpy as np
from lift import SCENARIO as Lift


class Broken(Lift):
    name = "broken"

    def on_tick(self, t, state, world):
        super().on_tick(t, state, world)
        if t > 0.005:
            {fault}


SCENARIO = Broken
"""


@pytest.mark.parametrize(
    ("fault", "message"),
    [
        (  # the sensors hand back NaN for good: held, then an expected fault, one line
            "m = world.read(); world.read = lambda: m._replace(q=m.q * np.nan)",
            "the measurement stayed invalid for 101 cycles from t = 0.00",
        ),
        ("raise RuntimeError('boom')", "unexpected RuntimeError while running: boom"),
    ],
)
def test_a_fault_in_the_simulation_exits_3(
    tmp_path: Path, fault: str, message: str, capsys: pytest.CaptureFixture[str]
) -> None:
    script = tmp_path / "broken.py"
    script.write_text(_BROKEN.replace("{fault}", fault))
    json_path = tmp_path / "m.json"
    assert main(["run", str(script), "--duration", "0.2", "--json", str(json_path)]) == 3
    out, err = capsys.readouterr()
    assert err.splitlines()[-1].startswith("wbc: error: ") and message in err
    if "RuntimeError" not in message:
        assert err.count("\n") == 1  # no traceback
    assert "written" not in out and not json_path.exists()


def test_a_write_that_fails_after_the_run_exits_3(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    from wbc.scenario import Scenario

    folder = tmp_path / "out"
    folder.mkdir()
    run = Scenario.run

    def run_then_lose_the_folder(self: Scenario, **kwargs: object):  # type: ignore[no-untyped-def]
        result = run(self, **kwargs)  # type: ignore[arg-type]
        folder.rmdir()  # e.g. a network share that went away
        return result

    monkeypatch.setattr(Scenario, "run", run_then_lose_the_folder)
    argv = ["run", "lift", "--duration", "0.02", "--log", str(folder / "l.npz")]
    assert main([*argv, "--json", str(tmp_path / "m.json")]) == 3
    out, err = capsys.readouterr()
    assert err == f"wbc: error: cannot write log to {folder / 'l.npz'}: No such file or directory\n"
    assert f"metrics written to {tmp_path / 'm.json'}" in out and "log written" not in out
    assert json.loads((tmp_path / "m.json").read_text())["not_written"] == [
        f"log {folder / 'l.npz'}"
    ]


def test_ctrl_c_saves_the_partial_run_and_exits_130(tmp_path: Path) -> None:
    import signal
    import time

    full = tmp_path / "full.npz"  # the columns of a whole run
    main(["run", "lift", "--duration", "0.01", "--log", str(full)])
    paths = {name: tmp_path / name for name in ("m.json", "l.npz", "p.png")}
    command = [sys.executable, "-m", "wbc", "run", "lift", "--duration", "600"]
    command += ["--json", str(paths["m.json"]), "--log", str(paths["l.npz"])]
    command += ["--snapshot", str(paths["p.png"]), "--snapshot-at", "0.2"]
    process = subprocess.Popen(
        command,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        # Python turns SIGINT into KeyboardInterrupt unless it starts with it ignored
        # (as in a background job of a non-interactive shell)
        preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL),
    )
    try:
        # the picture at 0.2 s is written once 200 cycles have run
        deadline = time.monotonic() + 300
        while not paths["p.png"].exists() and process.poll() is None:
            assert time.monotonic() < deadline, "the simulation did not start"
            time.sleep(0.05)
        process.send_signal(signal.SIGINT)
        out, err = process.communicate(timeout=300)
    finally:
        process.kill()
    assert process.returncode == 130, err
    assert err.splitlines()[-1] == "wbc: interrupted" and "Traceback" not in err
    assert "a partial run" in out and f"log written to {paths['l.npz']}" in out
    summary = json.loads(paths["m.json"].read_text())
    assert summary["interrupted"] is True and summary["ok"] is False
    assert 0 < summary["sim_time"] < 600
    assert "slip_max" in summary["metrics"]  # computed on the partial log
    whole, partial = read_log(full), read_log(paths["l.npz"])
    assert sorted(partial.columns) == sorted(whole.columns)
    rows = {len(column) for column in partial.columns.values()}
    assert rows == {round(summary["sim_time"] / 0.001)}  # whole rows, every column
    assert paths["p.png"].read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert sorted(tmp_path.iterdir()) == sorted([full, *paths.values()])  # no temporary file


@pytest.mark.parametrize("at", ["0.0005", "0.03"])
def test_an_interrupt_in_the_loop_keeps_whole_rows(
    tmp_path: Path, at: str, capsys: pytest.CaptureFixture[str]
) -> None:
    # Ctrl-C inside a cycle: after the first one (one row) or after 30
    script = tmp_path / "stopped.py"
    script.write_text(_BROKEN.replace("{fault}", "raise KeyboardInterrupt").replace("0.005", at))
    json_path, log_path = tmp_path / "m.json", tmp_path / "l.npz"
    argv = ["run", str(script), "--duration", "1", "--json", str(json_path), "--log", str(log_path)]
    assert main(argv) == 130
    out, err = capsys.readouterr()
    summary = json.loads(json_path.read_text())
    assert summary["interrupted"] is True and summary["ok"] is False
    # the metrics of the partial log, or why there are none
    metrics = bool(summary["metrics"])
    assert metrics or at == "0.0005"
    assert ("metrics_error" in summary) != metrics
    assert ("no metrics on the partial log" in err) != metrics
    assert err.splitlines()[-1] == "wbc: interrupted"
    columns = read_log(log_path).columns
    assert {len(column) for column in columns.values()} == {round(summary["sim_time"] / 0.001)}
    assert len(columns) > 20


def test_an_output_closed_early_ends_quietly() -> None:
    # `wbc list | head -1`: the reader is gone before wbc writes
    read, write = os.pipe()
    os.close(read)
    try:
        done = subprocess.run(
            [sys.executable, "-m", "wbc", "list"], stdout=write, stderr=subprocess.PIPE, text=True
        )
    finally:
        os.close(write)
    assert (done.returncode, done.stderr) == (141, "")


def test_help_loads_no_heavy_module() -> None:
    """``wbc --help`` imports neither NumPy nor MuJoCo, Pinocchio, Numba or SciPy
    (a quarter second or more each): it answers at once."""
    probe = (
        "import sys, contextlib, io\n"
        "from wbc.tools.cli import main\n"
        "with contextlib.redirect_stdout(io.StringIO()):\n"
        "    try:\n"
        "        main(['--help'])\n"
        "    except SystemExit:\n"
        "        pass\n"
        "print(sorted(m for m in ('numpy', 'mujoco', 'pinocchio', 'numba', 'scipy') "
        "if m in sys.modules))\n"
    )
    out = output_of(probe)
    assert out == "[]", out
