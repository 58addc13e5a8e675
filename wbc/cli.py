"""Command line: ``wbc list``, ``wbc run``, ``wbc bench``, ``wbc compare``.

Exit status of ``wbc run``: 0 when every metric met its bound, 1 when one did
not; of every command: 2 on a configuration error (unknown scenario,
parameter or solver, bad value). ``wbc bench`` and ``wbc compare`` report
their tables but do not fail on the numbers.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING

# Only light modules here: `wbc --help` must not load MuJoCo, Pinocchio or
# the compiled kernels. Each command imports what it needs.
from .exceptions import ConfigurationError, WbcError

if TYPE_CHECKING:
    from .world import MujocoWorld


def _cmd_list(args: argparse.Namespace) -> int:
    from .scenario import available_scenarios, load_scenario
    from .solvers import available_solvers

    names = available_scenarios()
    if not names:
        print("no scenarios found (set WBC_SCENARIOS to the scenarios/ folder)")
        return 2
    for name in names:
        cls = load_scenario(name)
        print(f"{name}: {cls.description}")
        for p in cls.parameters:
            default = p.default
            print(f"    {p.name:<26} {default!s:>10} {p.unit:<8} {p.description}")
        print()
    print(
        "solvers:",
        ", ".join(available_solvers()),
        "(wbc run puts each behind the active-set shortcut unless --no-shortcut)",
    )
    return 0


def _output(path: str | None, suffix: str, option: str) -> Path | None:
    """``path`` checked before anything runs (folder, writable, suffix), or None."""
    if path is None:
        return None
    from .io import check_output_path

    return check_output_path(path, suffix, option)


def _cmd_run(args: argparse.Namespace) -> int:
    json_path = _output(args.json, ".json", "--json")
    log_path = _output(args.log, ".npz", "--log")
    picture_path = _output(args.snapshot, ".png", "--snapshot")
    if args.snapshot_at is not None and picture_path is None:
        raise ConfigurationError("--snapshot-at needs --snapshot PATH.png (where to write it)")

    from .log import write_json
    from .metrics import format_table
    from .scenario import check_duration, load_scenario, parse_overrides
    from .solvers import make_solver

    cls = load_scenario(args.scenario)
    scenario = cls(**parse_overrides(args.set or []))
    solver = make_solver(args.solver, shortcut=not args.no_shortcut)  # checks the name
    duration = None if args.duration is None else check_duration(args.duration)
    shown = duration if duration is not None else scenario.default_duration
    observer = None
    picture: dict[str, float] = {}  # the time of the picture, once it is written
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
                snapshot(world.model, world.data, picture_path)
                picture["t"] = t

    how = "alone" if args.no_shortcut else "behind the active-set shortcut"
    print(
        f"running {cls.name} with solver {args.solver} ({how}) for {shown:.3g} s "
        f"(seed {args.seed})",
        flush=True,
    )
    result = scenario.run(solver=solver, duration=duration, seed=args.seed, observer=observer)
    print(format_table(result.metrics))
    summary = result.summary()
    summary["solver"] = args.solver
    summary["shortcut"] = not args.no_shortcut
    summary["seed"] = args.seed
    print(
        f"simulated {result.sim_time:.3g} s in {result.wall_time:.3g} s "
        f"({summary['real_time_factor']:.2f}x real time)"
    )
    if log_path is not None:
        result.log.save(log_path)
        print(f"log written to {log_path}")
    if json_path is not None:
        write_json(json_path, summary)
        print(f"metrics written to {json_path}")
    if picture:
        print(f"picture at t = {picture['t']:.4g} s written to {picture_path}")
    return 0 if result.ok else 1


def _cmd_bench(args: argparse.Namespace) -> int:
    json_path = _output(args.json, ".json", "--json")
    from .bench import format_bench, run_bench
    from .log import write_json

    report = run_bench(
        scenarios=args.scenario or ("lift", "push"),
        solvers=args.solver or ("default", "proxsuite", "osqp"),
        duration=args.duration,
        scaling=not args.no_scaling,
        real_time_duration=args.real_time_duration,
        progress=lambda line: print(line, file=sys.stderr, flush=True),
    )
    print(format_bench(report))
    if json_path is not None:
        write_json(json_path, report)
        print(f"bench report written to {json_path}")
    return 0


def _cmd_compare(args: argparse.Namespace) -> int:
    json_path = _output(args.json, ".json", "--json")
    from .compare import compare, format_compare
    from .log import write_json
    from .scenario import parse_overrides

    report = compare(
        args.scenario,
        overrides=parse_overrides(args.set or []),
        duration=args.duration,
        solver=args.solver,
        seed=args.seed,
        progress=lambda line: print(line, file=sys.stderr, flush=True),
    )
    print(format_compare(report))
    if json_path is not None:
        write_json(json_path, report)
        print(f"comparison written to {json_path}")
    return 0


class _Version(argparse.Action):
    """``--version``: print the installed package's version and exit 0."""

    def __init__(self, option_strings: Sequence[str], dest: str, **kwargs: object) -> None:
        super().__init__(
            option_strings, dest, nargs=0, default=argparse.SUPPRESS, help="print the version"
        )

    def __call__(self, parser: argparse.ArgumentParser, *args: object) -> None:
        from . import __version__

        print(f"wbc {__version__}")
        parser.exit(0)


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="wbc", description="QP whole-body controller for dual-arm grasping"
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
        "--snapshot-at",
        type=float,
        metavar="S",
        help="time of the picture [s], within the run (default: its end)",
    )
    p.set_defaults(func=_cmd_run)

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
    p.set_defaults(func=_cmd_bench)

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
    """Entry point of the ``wbc`` console script."""
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return int(args.func(args))
    except WbcError as exc:
        print(f"wbc: error: {exc}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    raise SystemExit(main())
