"""Command line: ``wbc list``, ``wbc run``, ``wbc faults``, ``wbc bench``, ``wbc compare``.

Exit status, of every command (an expected error prints one line on stderr,
``wbc: error: ...``, without a traceback):

====  ========================================================================
0     done; ``wbc run``: every metric met its bound and the monitor raised no
      error; ``wbc faults``: every fault row is ok
1     ``wbc run``: a metric missed its bound; ``wbc faults``: a row is not ok
2     bad input: unknown scenario, parameter or solver, a bad value, an output
      path that cannot be written (all checked before anything runs)
3     a fault while running: the simulation failed (invalid state, no QP
      solution, an unexpected exception), the grasp monitor raised an
      ``error`` event (also when a metric missed), or a file could not be written
130   interrupted (Ctrl-C); ``wbc run`` first saves what it computed
141   the output was closed early (``wbc list | head``), without a message
====  ========================================================================

``wbc bench`` and ``wbc compare`` report their tables but do not fail on the
numbers. Output files are written whole or not at all (:mod:`wbc.io`).

On Ctrl-C, ``wbc run`` stops the simulation after the cycle it is in and
writes its outputs for the cycles run: the log (whole rows, every column), the
picture if its time was reached, and the JSON summary with ``"interrupted":
true``, ``"ok": false`` and the metrics of the partial log (or, where the
scenario cannot compute them on it, ``"metrics_error"``). A second Ctrl-C
stops the writing; a file is then there whole or not at all.

Why one file of ~650 lines: the commands share these exit statuses, the
one-line error printer and the output paths checked before a run, and a
fifth of it is the parser and its help texts; each command's work is in its
own module of :mod:`wbc.tools` or the core.
"""

from __future__ import annotations

import argparse
import contextlib
import json
import os
import signal
import subprocess
import sys
import threading
import traceback
from collections.abc import Callable, Iterator, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

# Only light modules here: `wbc --help` must not load MuJoCo, Pinocchio or
# the compiled kernels. Each command imports what it needs.
from ..exceptions import ConfigurationError, WbcError

#: Exit statuses (see the module docstring).
EXIT_OK, EXIT_MISSED, EXIT_BAD_INPUT, EXIT_FAULT, EXIT_INTERRUPTED = 0, 1, 2, 3, 130
EXIT_BROKEN_PIPE = 141  # 128 + SIGPIPE, what a Unix command killed by it reports

EPILOG = """\
exit status:
  0    done; wbc run: every metric met its bound, no error event;
       wbc faults: every row ok
  1    wbc run: a metric missed its bound; wbc faults: a row is not ok
  2    bad input: unknown scenario, parameter or solver, a bad value, an output
       path that cannot be written (all checked before anything runs)
  3    a fault while running: the simulation failed, the grasp monitor raised an
       error event (even if a metric also missed), or a file could not be written
  130  interrupted (Ctrl-C); wbc run first saves what it computed
  141  the output was closed early (e.g. `wbc list | head`), without a message
"""

if TYPE_CHECKING:
    from ..loop import RunInterrupted
    from ..scenario import RunResult, Scenario
    from ..world import MujocoWorld


def _cmd_list(args: argparse.Namespace) -> int:
    solvers = _available_solvers_later()  # overlaps the scenarios' imports
    from ..scenario import available_scenarios, load_scenario

    names = available_scenarios()
    if not names:
        print("no scenarios found (set WBC_SCENARIOS to the scenarios/ folder)")
        return 2
    for name in names:
        cls = load_scenario(name)
        print(f"{name}: {cls.description}")
        for p in cls.parameters:
            accepted = p.range_text(unit=False)
            print(f"    {p.name:<24} {p.default!s:>11} {p.unit:<8} {accepted:<14} {p.description}")
        print()
    print(
        "solvers:",
        ", ".join(solvers()),
        "(wbc run puts each behind the active-set shortcut unless --no-shortcut)",
    )
    print()
    _list_robots()
    return 0


def _available_solvers_later() -> Callable[[], list[str]]:
    """:func:`wbc.solvers.available_solvers`, with qpsolvers' backends read by a
    second Python process started now; returns the function that waits for it.

    qpsolvers imports every backend it finds (about 0.3 s): ``wbc list`` imports
    its scenarios meanwhile. The second process searches this one's
    ``sys.path``; if it fails, the listing imports qpsolvers here instead (and
    so raises any error here).
    """
    import importlib.util

    child = None
    if importlib.util.find_spec("qpsolvers") is not None:
        code = (
            "import json, sys; sys.path[:] = json.loads(sys.argv[1]); import qpsolvers; "
            "print(json.dumps(sorted(qpsolvers.available_solvers)))"
        )
        with contextlib.suppress(OSError):  # no interpreter to start: list them here
            child = subprocess.Popen(
                [sys.executable, "-c", code, json.dumps(sys.path)],
                stdout=subprocess.PIPE,
                stderr=subprocess.DEVNULL,
                text=True,
            )

    def wait() -> list[str]:
        from ..solvers import available_solvers

        if child is None:
            return available_solvers()
        try:
            out, _ = child.communicate(timeout=60)
            names = json.loads(out) if child.returncode == 0 else None
        except subprocess.TimeoutExpired:
            child.kill()
            child.communicate()  # reaped, not left a zombie
            names = None
        except ValueError:  # not JSON
            names = None
        if not (isinstance(names, list) and all(isinstance(n, str) for n in names)):
            return available_solvers()
        return available_solvers(names)

    return wait


def _list_robots() -> None:
    """The robots ``--set robot=NAME`` picks (box scenarios), and whether their
    descriptions are installed."""
    from ..exceptions import ConfigurationError
    from ..robots import ROBOTS, example_robot_data

    try:
        example_robot_data()
        missing = ""
    except ConfigurationError:
        missing = "  [needs: pip install 'wbc[robots]']"
    print("robots (--set robot=NAME, or robot=PATH.urdf|.xml with flange=BODY):")
    capsule = "two capsule Pandas, scenarios/assets/dual_panda.xml (default)"
    print(f"    {'panda_capsule':<14} {capsule}")
    for robot in ROBOTS.values():
        print(f"    {robot.name:<14} {robot.summary}, flange {robot.flange}{missing}")


def _output(path: str | None, suffix: str, option: str) -> Path | None:
    """``path`` checked before anything runs (folder, writable, suffix), or None."""
    if path is None:
        return None
    from ..io import check_output_path

    return check_output_path(path, suffix, option)


def _error(message: object) -> None:
    """One line on stderr (a message that holds an array is joined onto it)."""
    line = " ".join(part.strip() for part in str(message).splitlines())
    print(f"wbc: error: {line}", file=sys.stderr, flush=True)


def _why(exc: OSError) -> str:
    """An OSError's reason without the file name (the message names the file)."""
    return exc.strerror or str(exc)


def _save(what: str, path: Path, write: Callable[[], object]) -> bool:
    """Write an output; print where it went, or one error line. Whether it was written."""
    try:
        write()
    except OSError as exc:
        _error(f"cannot write {what} to {path}: {_why(exc)}")
        return False
    print(f"{what} written to {path}")
    return True


@contextlib.contextmanager
def _interrupt_deferred() -> Iterator[None]:
    """Hold a Ctrl-C that comes inside the block until its end (main thread only).

    A KeyboardInterrupt inside MuJoCo's renderer leaves it half closed, and its
    finaliser later prints a traceback.
    """
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    caught: list[int] = []
    previous = signal.signal(signal.SIGINT, lambda number, frame: caught.append(number))
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, previous)
    if caught and callable(previous):
        previous(signal.SIGINT, None)  # Python's handler raises KeyboardInterrupt here


def _cmd_run(args: argparse.Namespace) -> int:
    json_path = _output(args.json, ".json", "--json")
    log_path = _output(args.log, ".npz", "--log")
    picture_path = _output(args.snapshot, ".png", "--snapshot")
    video_path = _output(args.video, ".mp4", "--video")
    if args.snapshot_at is not None and picture_path is None:
        raise ConfigurationError("--snapshot-at needs --snapshot PATH.png (where to write it)")

    from ..log import write_json
    from ..loop import RunInterrupted
    from ..metrics import format_table
    from ..scenario import check_duration, load_scenario, parse_overrides
    from ..solvers import make_solver

    cls = load_scenario(args.scenario)
    scenario = cls(**parse_overrides(args.set or []))
    solver = make_solver(args.solver, shortcut=not args.no_shortcut)  # checks the name
    duration = None if args.duration is None else check_duration(args.duration)
    shown = duration if duration is not None else scenario.default_duration
    observer = None
    picture: dict[str, Any] = {}  # "t": when it was taken; "error": why it was not written
    if picture_path is not None:
        from .render import snapshot

        at = shown if args.snapshot_at is None else args.snapshot_at
        if not 0.0 <= at <= shown * (1.0 + 1e-9):  # also refuses NaN
            raise ConfigurationError(
                f"--snapshot-at {at:g}: outside the run, which lasts [0, {shown:g}] s"
            )

        def observer(t: float, world: MujocoWorld) -> None:
            # the first cycle at or past the time (a run ends on the cycle nearest its end)
            if not picture and t >= at - 0.5 * world.control_dt:
                picture["t"] = t
                try:
                    with _interrupt_deferred():  # the renderer is released whole
                        snapshot(world.model, world.data, picture_path)
                except OSError as exc:  # the run goes on; reported with the outputs
                    picture["error"] = exc

    watchers: list[Any] = []  # observers that hold a window or an encoder: closed at the end
    if args.view or video_path is not None:
        from .render import VideoRecorder, Viewer, check_display, check_video_encoder

        if args.view:
            check_display()
        if video_path is not None:
            check_video_encoder()

        picture_observer = observer

        def observer(t: float, world: MujocoWorld) -> None:
            if not watchers:  # the world exists from the first cycle on
                if video_path is not None:
                    watchers.append(VideoRecorder(world.model, video_path, fps=args.video_fps))
                if args.view:
                    watchers.append(Viewer(world.model, world.data))
            if picture_observer is not None:
                picture_observer(t, world)
            for watch in watchers:
                watch(t, world)

    how = "alone" if args.no_shortcut else "behind the active-set shortcut"
    print(
        f"running {cls.name} with solver {args.solver} ({how}) for {shown:.3g} s "
        f"(seed {args.seed})",
        flush=True,
    )
    for note in scenario.notes():
        print(f"  {note}", flush=True)
    progress = _progress(shown) if sys.stderr.isatty() and shown > 3.0 else None
    try:
        try:
            result = scenario.run(
                solver=solver,
                duration=duration,
                seed=args.seed,
                observer=observer,
                progress=progress,
                on_event=lambda event: print(event.line(), flush=True),  # as it happens
            )
            interrupted = False
        except RunInterrupted as stop:  # keep what was computed; a second Ctrl-C stops the saving
            result, interrupted = _partial_result(scenario, stop), True
    except BaseException:
        for watch in watchers:
            getattr(watch, "abort", watch.close)()
        raise
    finally:
        if progress is not None:
            print(file=sys.stderr)
    video = None
    for watch in watchers:
        watch.close()
        if getattr(watch, "frames", None) is not None:
            video = watch
    print(format_table(result.metrics))
    if interrupted:
        print(f"interrupted at t = {result.sim_time:.4g} s of {shown:.3g} s: a partial run")
    summary = result.summary()
    summary["interrupted"] = interrupted
    # a partial run has not met the bounds; an error event fails the run
    summary["ok"] = result.ok and not result.faulted and not interrupted
    summary["solver"] = args.solver
    summary["shortcut"] = not args.no_shortcut
    summary["seed"] = args.seed
    errors = sum(e.severity == "error" for e in result.events)
    warnings = sum(e.severity == "warning" for e in result.events)
    print(f"monitor: {errors} error and {warnings} warning events")
    print(
        f"simulated {result.sim_time:.3g} s in {result.wall_time:.3g} s "
        f"({summary['real_time_factor']:.2f}x real time)"
    )
    # the summary last, so that it can say which other output failed
    failed: list[str] = []
    if log_path is not None and not _save("log", log_path, lambda: result.log.save(log_path)):
        failed.append(f"log {log_path}")
    if picture_path is not None:
        if not picture:  # interrupted before its time
            print(f"no picture: the run stopped before t = {at:.4g} s", file=sys.stderr)
        elif "error" in picture:
            _error(f"cannot write the picture to {picture_path}: {_why(picture['error'])}")
            failed.append(f"picture {picture_path}")
        else:
            print(f"picture at t = {picture['t']:.4g} s written to {picture_path}")
    if video is not None:
        print(f"video of {video.frames} frames ({video.fps:g} fps) written to {video.path}")
    elif video_path is not None:
        print("no video: the run stopped before its first frame", file=sys.stderr)
    if failed:
        summary["not_written"] = failed
    if json_path is not None and not _save(
        "metrics", json_path, lambda: write_json(json_path, summary)
    ):
        failed.append(f"metrics {json_path}")
    if interrupted:
        print("wbc: interrupted", file=sys.stderr)
        return EXIT_INTERRUPTED
    if failed or result.faulted:
        return EXIT_FAULT
    return EXIT_OK if result.ok else EXIT_MISSED


def _progress(duration: float) -> Callable[[float], None]:
    """A progress line on the terminal, rewritten in place: ``t = 4.5 / 10 s``."""

    def show(t: float) -> None:
        print(f"\r  t = {t:5.1f} / {duration:g} s", end="", file=sys.stderr, flush=True)

    return show


def _partial_result(scenario: Scenario, stop: RunInterrupted) -> RunResult:
    """The result of an interrupted run: its log, and the metrics of that log where
    the scenario can compute them (none, with the reason, where it cannot)."""
    import warnings

    import numpy as np

    from ..scenario import RunResult

    extra: dict[str, Any] = {}
    try:
        # a partial log leaves some phases empty: NaN, as in a short run, silently
        with warnings.catch_warnings(), np.errstate(all="ignore"):
            warnings.simplefilter("ignore", RuntimeWarning)
            if stop.log.n:
                scenario.describe(stop.log)
            metrics = scenario.metrics(stop.log)
    except Exception as exc:
        metrics = []
        extra["metrics_error"] = f"{type(exc).__name__}: {exc}"
        print(f"wbc: no metrics on the partial log ({extra['metrics_error']})", file=sys.stderr)
    wall = stop.log.wall_time  # type: ignore[attr-defined]
    params = dict(scenario.params)
    return RunResult(scenario.name, params, stop.log, metrics, wall, stop.sim_time, extra)


def _cmd_plot(args: argparse.Namespace) -> int:
    from ..log import read_log
    from .plot import plot_log

    source = Path(args.log)
    target = _output(args.output or str(source.with_suffix(".png")), ".png", "-o")
    assert target is not None
    columns = read_log(source).columns
    missing = plot_log(columns, target, title=source.name)
    for panel in missing:
        print(f"not drawn: {panel}", file=sys.stderr)
    print(f"plot written to {target}")
    return EXIT_OK


def _cmd_faults(args: argparse.Namespace) -> int:
    json_path = _output(args.json, ".json", "--json")
    import time

    from ..log import write_json
    from ..solvers import make_solver
    from .faults import fault_matrix, format_faults

    make_solver(args.solver)  # checks the name before any run
    start = time.perf_counter()
    rows = fault_matrix(
        args.scenario,
        solver=args.solver,
        jobs=args.jobs,
        progress=lambda line: print(line, file=sys.stderr, flush=True),
    )
    wall = time.perf_counter() - start
    print(format_faults(rows))
    print(f"{len(rows)} fault runs in {wall:.1f} s ({args.jobs} at a time)")
    report = {
        "scenario": args.scenario,
        "solver": args.solver,
        "ok": all(r.ok for r in rows),
        "wall_time": wall,
        "rows": [r.as_dict() for r in rows],
    }
    if json_path is not None and not _save(
        "fault matrix", json_path, lambda: write_json(json_path, report)
    ):
        return EXIT_FAULT
    return EXIT_OK if report["ok"] else EXIT_MISSED


def _cmd_bench(args: argparse.Namespace) -> int:
    json_path = _output(args.json, ".json", "--json")
    from ..log import write_json
    from .bench import format_bench, run_bench

    report = run_bench(
        scenarios=args.scenario or ("lift", "push"),
        solvers=args.solver or ("default", "proxsuite", "osqp"),
        duration=args.duration,
        scaling=not args.no_scaling,
        cliffs=not args.no_cliffs,
        peer=args.peer,
        real_time_duration=args.real_time_duration,
        progress=lambda line: print(line, file=sys.stderr, flush=True),
    )
    print(format_bench(report))
    saved = json_path is None or _save(
        "bench report", json_path, lambda: write_json(json_path, report)
    )
    if not saved:
        return EXIT_FAULT
    return EXIT_OK


def _cmd_compare(args: argparse.Namespace) -> int:
    json_path = _output(args.json, ".json", "--json")
    from ..log import write_json
    from ..scenario import parse_overrides
    from .compare import compare, format_compare

    report = compare(
        args.scenario,
        overrides=parse_overrides(args.set or []),
        duration=args.duration,
        solver=args.solver,
        seed=args.seed,
        progress=lambda line: print(line, file=sys.stderr, flush=True),
    )
    print(format_compare(report))
    saved = json_path is None or _save(
        "comparison", json_path, lambda: write_json(json_path, report)
    )
    if not saved:
        return EXIT_FAULT
    return EXIT_OK


class _Version(argparse.Action):
    """``--version``: print the installed package's version and exit 0."""

    def __init__(self, option_strings: Sequence[str], dest: str, **kwargs: object) -> None:
        super().__init__(
            option_strings, dest, nargs=0, default=argparse.SUPPRESS, help="print the version"
        )

    def __call__(self, parser: argparse.ArgumentParser, *args: object) -> None:
        from .. import __version__

        print(f"wbc {__version__}")
        parser.exit(0)


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="wbc",
        description="QP whole-body controller for dual-arm grasping",
        epilog=EPILOG,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    parser.add_argument("--version", action=_Version)
    sub = parser.add_subparsers(dest="command", required=True)

    p = sub.add_parser("list", help="list scenarios, their parameters and the solvers")
    p.set_defaults(func=_cmd_list)

    p = sub.add_parser("run", help="run a scenario and print its metrics")
    p.add_argument("scenario", help="scenario name (see `wbc list`) or path to a script")
    p.add_argument("--solver", default="proxsuite", help="QP backend (default: proxsuite)")
    p.add_argument(
        "--no-shortcut",
        action="store_true",
        help="let the backend solve every cycle (no certified active-set guess)",
    )
    p.add_argument("--duration", type=float, default=None, help="simulated time [s]")
    p.add_argument("--seed", type=int, default=0, help="random seed")
    p.add_argument(
        "--set", action="append", metavar="NAME=VALUE", help="override a scenario parameter"
    )
    p.add_argument("--json", metavar="PATH.json", help="write the metrics summary as JSON")
    p.add_argument("--log", metavar="PATH.npz", help="write the per-cycle log (NumPy .npz)")
    p.add_argument("--snapshot", metavar="PATH.png", help="write a PNG picture of the scene")
    p.add_argument(
        "--video", metavar="PATH.mp4", help="render the run offscreen into an MP4 (H.264)"
    )
    p.add_argument(
        "--video-fps", type=float, default=30.0, metavar="FPS", help="video frame rate (30)"
    )
    p.add_argument(
        "--view", action="store_true", help="watch the run in MuJoCo's viewer at real time"
    )
    p.add_argument(
        "--snapshot-at",
        type=float,
        metavar="S",
        help="time of the picture [s], within the run (default: its end)",
    )
    p.set_defaults(func=_cmd_run)

    p = sub.add_parser(
        "faults",
        help="inject one fault per short run and print the matrix: finite, within limits, "
        "slip, height error, recovered, reported by the monitor (exit 1 if a row is not ok)",
    )
    p.add_argument("scenario", help="box scenario: lift or push")
    p.add_argument("--solver", default="proxsuite", help="QP backend (default: proxsuite)")
    p.add_argument("--json", metavar="PATH.json", help="write the rows as JSON")
    p.add_argument("--jobs", type=int, default=2, help="runs at a time, in processes (default: 2)")
    p.set_defaults(func=_cmd_faults)

    p = sub.add_parser(
        "bench", help="time the control cycle per scenario and solver (informational targets)"
    )
    p.add_argument(
        "--scenario",
        action="extend",
        nargs="+",
        metavar="NAME",
        help="scenario(s) to run (default: lift push)",
    )
    p.add_argument(
        "--solver",
        action="extend",
        nargs="+",
        metavar="NAME",
        help="'default' (ProxSuite behind the active-set shortcut, the controller's "
        "default) and QP backend(s), each alone (default: default proxsuite osqp)",
    )
    p.add_argument(
        "--duration", type=float, default=None, help="simulated time per run [s] (default: 2.5)"
    )
    p.add_argument(
        "--real-time-duration",
        type=float,
        default=10.0,
        metavar="S",
        help="simulated time of the run per scenario that measures the real-time factor "
        "(default: 10; 0: read it off the timing run)",
    )
    p.add_argument("--json", metavar="PATH.json", help="write the full report as JSON")
    p.add_argument("--no-scaling", action="store_true", help="skip the scaling table")
    p.add_argument(
        "--peer",
        choices=("tsid", "placo"),
        help="also time a peer controller on the same lift, rounds alternating "
        "(build it first: benchmarks/peers/setup.sh)",
    )
    p.add_argument(
        "--no-cliffs",
        action="store_true",
        help="skip the cliff rows (lift plus a NumPy task; settings assigned every tick)",
    )
    p.set_defaults(func=_cmd_bench)

    p = sub.add_parser(
        "plot", help="draw a run's log (squeeze, pad wrenches, cone margin, slip, tank, error)"
    )
    p.add_argument("log", metavar="LOG.npz", help="log written by `wbc run ... --log`")
    p.add_argument("-o", "--output", metavar="PATH.png", help="picture (default: LOG.png)")
    p.set_defaults(func=_cmd_plot)

    p = sub.add_parser(
        "compare",
        help="run every controller that applies to a scenario and print one table "
        "(informational, exit 0)",
    )
    p.add_argument("scenario", help="scenario name (see `wbc list`) or path to a script")
    p.add_argument("--duration", type=float, default=None, help="simulated time per run [s]")
    p.add_argument("--json", metavar="PATH.json", help="write the full comparison as JSON")
    p.add_argument("--solver", default="proxsuite", help="QP backend of the QP controller")
    p.add_argument("--seed", type=int, default=0, help="random seed")
    p.add_argument(
        "--set", action="append", metavar="NAME=VALUE", help="override a scenario parameter"
    )
    p.set_defaults(func=_cmd_compare)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``wbc`` console script: the exit status (module docstring)."""
    parser = build_parser()
    try:
        args = parser.parse_args(argv)
    except SystemExit as exc:  # --help, --version (0) or a usage error (2, one line)
        return exc.code if isinstance(exc.code, int) else EXIT_BAD_INPUT
    try:
        return int(args.func(args))
    except KeyboardInterrupt:
        print("wbc: interrupted", file=sys.stderr)
        return EXIT_INTERRUPTED
    except ConfigurationError as exc:
        _error(exc)
        return EXIT_BAD_INPUT
    except BrokenPipeError:  # stdout closed early (`wbc list | head`): quiet, as Unix tools
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())  # no second error when Python flushes at exit
        return EXIT_BROKEN_PIPE
    except WbcError as exc:  # the simulation failed: invalid state, no QP solution, ...
        _error(exc)
        return EXIT_FAULT
    except OSError as exc:
        where = f" ({exc.filename})" if exc.filename else ""
        _error(f"{_why(exc)}{where}")
        return EXIT_FAULT
    except Exception as exc:  # a bug: its traceback is what it takes to fix it
        traceback.print_exc()
        _error(f"unexpected {type(exc).__name__} while running: {exc}")
        return EXIT_FAULT


if __name__ == "__main__":
    raise SystemExit(main())
