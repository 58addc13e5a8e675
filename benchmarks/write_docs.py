"""Write ``docs/benchmarks.md`` and the README's benchmark table from fresh runs.

Runs ``wbc bench --json`` and ``wbc compare SCENARIO --json`` (each in its own
process, with this interpreter), then

* writes ``docs/benchmarks.md``: the machine and versions, per-part medians,
  the cycle's p90/p99/max, solver statistics, real-time factors, the scaling
  table, the informational targets and the controller comparison;
* prints the README's small table (cycle median / p99 per scenario for the
  default solver and OSQP alone, and ``computeAllTerms``) as Markdown, and
  rewrites it in ``README.md`` between ``<!-- bench:start -->`` and
  ``<!-- bench:end -->``.

Every file is written to a temporary file beside it, then moved into place
(``os.replace``), so a reader never sees half a file. Numbers are whatever
this machine measures; nothing is judged.

    python benchmarks/write_docs.py                       # the full run, a few minutes
    python benchmarks/write_docs.py --duration 0.05 --real-time-duration 0 \\
        --compare-duration 0.05 --out-dir /tmp/docs --readme /tmp/README.md   # a smoke run
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import tempfile
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from markdown_page import cell, markers_ready, rewrite_between_markers, sig, table, write_atomic

ROOT = Path(__file__).resolve().parents[1]
SCRIPT = "python benchmarks/write_docs.py"
#: Solvers of the full tables, in this order; those not installed are left out.
SOLVERS = ("default", "proxsuite", "osqp", "daqp")
#: Scenarios of the bench and of the comparison.
SCENARIOS = ("lift", "push")
#: Timed parts of a cycle as ``wbc bench --json`` names them: (key, column title).
PARTS = (
    ("model", "terms"),
    ("after", "after_step"),
    ("assembly", "assembly"),
    ("solve", "solve"),
    ("rest", "rest of step"),
    ("step", "step"),
    ("cycle", "cycle"),
)
#: Parts of the whole loop's mean time as ``wbc bench --json`` names them (they add up).
LOOP_PARTS = ("cycle", "on_tick", "record", "log_row", "mj_step", "other")


# ------------------------------------------------------------------ running


def _wbc(args: Sequence[str]) -> None:
    """Run ``wbc ARGS`` with this interpreter; its progress goes to our stderr."""
    cmd = [sys.executable, "-m", "wbc", *args]
    print("$ wbc " + " ".join(args), file=sys.stderr, flush=True)
    subprocess.run(cmd, cwd=ROOT, check=True, stdout=subprocess.DEVNULL)


def installed_solvers(wanted: Sequence[str]) -> list[str]:
    """``wanted`` without the backends that are not installed (``default`` always stays)."""
    from wbc.solvers import available_solvers

    have = set(available_solvers())
    return [s for s in wanted if s == "default" or s in have]


def bench_args(args: argparse.Namespace, solvers: Sequence[str]) -> list[str]:
    """The ``wbc bench`` arguments of this run (without ``--json``)."""
    out = ["bench", "--scenario", *args.scenarios, "--solver", *solvers]
    if args.duration is not None:
        out += ["--duration", f"{args.duration:g}"]
    out += ["--real-time-duration", f"{args.real_time_duration:g}"]
    if args.peer:
        out += ["--peer", args.peer]
    return out


def compare_args(args: argparse.Namespace, scenario: str) -> list[str]:
    """The ``wbc compare`` arguments of this run (without ``--json``)."""
    out = ["compare", scenario]
    if args.compare_duration is not None:
        out += ["--duration", f"{args.compare_duration:g}"]
    return out


def measure(args: argparse.Namespace) -> tuple[dict[str, Any], list[dict[str, Any]], list[str]]:
    """Run the bench and the comparisons; their JSON reports and the commands run."""
    solvers = installed_solvers(args.solvers)
    commands = []
    with tempfile.TemporaryDirectory(prefix="wbc-docs-") as tmp:
        argv = bench_args(args, solvers)
        commands.append("wbc " + " ".join(argv))
        _wbc([*argv, "--json", f"{tmp}/bench.json"])
        bench = json.loads(Path(tmp, "bench.json").read_text())
        compares = []
        for scenario in [] if args.no_compare else args.scenarios:
            argv = compare_args(args, scenario)
            commands.append("wbc " + " ".join(argv))
            _wbc([*argv, "--json", f"{tmp}/compare-{scenario}.json"])
            compares.append(json.loads(Path(tmp, f"compare-{scenario}.json").read_text()))
    return bench, compares, commands


# ------------------------------------------------------------------ formatting


def machine_line(bench: dict[str, Any]) -> str:
    """Platform, CPUs, Python and the thread variables of the bench's machine."""
    m = bench["machine"]
    env = "".join(f", {k}={v}" for k, v in m.get("threads_env", {}).items())
    return f"{m['platform']}, {m['cpus']} CPUs, Python {m['python']}{env}"


def versions_line(bench: dict[str, Any]) -> str:
    v = bench["machine"]["versions"]
    return ", ".join(f"{k} {v[k]}" for k in v if v[k])


def _run(bench: dict[str, Any], scenario: str, solver: str) -> dict[str, Any] | None:
    for r in bench["runs"]:
        if r["scenario"] == scenario and r["solver"] == solver:
            return r
    return None


def readme_table(bench: dict[str, Any]) -> str:
    """The README's table and the line that says where it comes from (Markdown).

    With a peer in the report (``--peer``), its ``lift`` row sits beside wbc's,
    measured in the same run, rounds alternating.
    """
    head = ["controller", "problem", "cycle median", "cycle p99", "computeAllTerms"]
    rows = []
    for scenario in bench["config"]["scenarios"]:
        for label, solver in (("wbc (default)", "default"), ("wbc, OSQP alone", "osqp")):
            r = _run(bench, scenario, solver)
            if r is None:
                continue
            cycle = r["time_us"]["cycle"]
            qp = r.get("qp") or {}
            rows.append([
                label,
                f"{scenario}, QP {qp.get('n')}/{qp.get('n_eq')}/{qp.get('n_in')}",
                f"{cell(cycle['median'])} µs",
                f"{cell(cycle['p99'])} µs",
                f"{cell(r['compute_all_terms_us'], 2)} µs",
            ])  # fmt: skip
    peer = bench.get("peer")
    if peer:
        for side, label in (("wbc", "wbc (default)"), ("peer", peer["name"].upper())):
            qp = peer["qp"][side] or {}
            c = peer["cycle_us"][side]
            rows.append([
                f"{label}, same run",
                f"lift, QP {qp.get('n')}/{qp.get('n_eq')}/{qp.get('n_in')}",
                f"{cell(c['median'])} µs",
                f"{cell(c['p99'])} µs",
                f"{cell(peer['compute_all_terms_us'][side], 2)} µs",
            ])  # fmt: skip
    loop = (bench.get("loop") or {}).get("median_us")
    cfg = bench["config"]
    lines = [
        f"Per-cycle time of the controller (state update, QP assembly and solve, torques) "
        f"over {cfg['duration']:g} s closed-loop runs; QP sizes are variables / equalities / "
        "inequalities.",
        "",
        *table(head, rows),
        "",
    ]
    if peer:
        lines.append(
            f"wbc / {peer['name'].upper()} in the same run ({peer['rounds']} rounds "
            f"alternating): median {peer['ratio_median']:.2f}, p99 {peer['ratio_p99']:.2f}."
        )
    if loop is not None:
        lines.append(
            f"The whole loop a user runs, but MuJoCo's step (references, controller, log "
            f"row): median {cell(loop)} µs per tick; a 10 s lift ran at "
            f"{cell(bench.get('real_time_factor'), 2)}× real time."
        )
    peer_arg = f" --peer {peer['name']}" if peer else ""
    lines += [
        "",
        f"Produced by `{SCRIPT}` (`wbc bench --solver {' '.join(cfg['solvers'])}{peer_arg}`) on "
        f"{machine_line(bench)}; full tables in [docs/benchmarks.md](docs/benchmarks.md).",
    ]
    return "\n".join(lines)


def _git_describe() -> str | None:
    try:
        out = subprocess.run(
            ["git", "describe", "--always", "--dirty"],
            cwd=ROOT,
            capture_output=True,
            text=True,
            check=True,
        )
    except (OSError, subprocess.CalledProcessError):
        return None
    return out.stdout.strip() or None


def _compare_section(report: dict[str, Any]) -> list[str]:
    units = report["units"]
    runs = report["runs"]
    extra: list[str] = []
    for run in runs:
        for key in run["columns"]:
            if key not in units and key not in extra:
                extra.append(key)
    unit = {}
    for run in runs:
        for name in extra:
            if name in run["metrics"]:
                unit[name] = run["metrics"][name]["unit"]
    head = ["controller", *(f"{n} [{unit.get(n, '')}]" for n in extra)]
    head += [
        "slip [mm]",
        "cone margin",
        "squeeze [%]",
        "internal [N]",
        "τ over limit [cycles / N·m]",
        "energy audit [J]",
        "cycle [µs]",
        "metrics ok",
    ]
    rows = []
    for run in runs:
        if run["error"]:
            rows.append([run["controller"], f"error: {run['error']}"] + [""] * (len(head) - 2))
            continue
        c = run["columns"]
        rows.append(
            [
                run["controller"],
                *(sig(c.get(n)) for n in extra),
                sig(c["slip"]),
                sig(c["cone"]),
                sig(c["squeeze"]),
                sig(c["internal"]),
                f"{int(c['tau_viol'])} / {sig(c['tau_excess'])}",
                sig(c["energy"]),
                cell(c["cycle_us"], 0),
                f"{run['passed']}/{run['total']}",
            ]
        )
    lines = [
        f"### {report['scenario']} ({report['duration']:g} s; the QP controller with "
        f"{report['solver']} behind the active-set shortcut)",
        "",
        *table(head, rows),
    ]
    failed = [f"{r['controller']}: {', '.join(r['failed'])}" for r in runs if r["failed"]]
    if failed:
        lines += ["", "Failed metrics: " + "; ".join(failed) + "."]
    return lines


def _cliffs_section(cliffs: dict[str, Any]) -> list[str]:
    """The cliff rows of ``wbc bench`` (none if the bench skipped them)."""
    if not cliffs:
        return []
    stacks = (
        ("plain", "lift"),
        ("python_task", "lift + one task in NumPy"),
        ("settings_every_tick", "lift, stiffness, damping ratio and squeeze assigned every tick"),
    )
    rows = [
        [
            label,
            cell(cliffs[key]["cycle_median_us"]),
            cell(cliffs[key]["cycle_p99_us"]),
            cell(cliffs[key].get("ratio"), 2) if key != "plain" else "",
        ]
        for key, label in stacks
        if key in cliffs
    ]
    own = cliffs.get("python_task", {}).get("own_cost_us")
    return [
        "",
        "## Cliffs (default solver)",
        "",
        "What a user's change costs the cycle. The three loops advance one tick each in "
        "turn (`wbc.loop.simulate_interleaved`), so a drifting machine slows each alike. "
        "The ratio is the changed cycle's median over the plain one's; for the NumPy "
        f"row the task's own cost ({cell(own)} µs, its `add_to` timed alone) is first "
        "added to the plain cycle. 1.00 means a change costs only its own arithmetic.",
        "",
        *table(["stack", "cycle median [µs]", "cycle p99 [µs]", "ratio"], rows),
    ]


def benchmarks_page(
    bench: dict[str, Any], compares: Sequence[dict[str, Any]], commands: Sequence[str]
) -> str:
    """The whole of ``docs/benchmarks.md``."""
    cfg = bench["config"]
    revision = _git_describe()
    out = [
        "# Benchmarks",
        "",
        f"Generated by `{SCRIPT}` on {time.strftime('%Y-%m-%d')}"
        + (f" at `{revision}`" if revision else "")
        + "; do not edit by hand, run the script again. Times are per control cycle "
        "in µs over the warm cycles of closed-loop MuJoCo runs (the first, cold cycle "
        "is the column `first`); they are one run each and noisy.",
        "",
        f"* Machine: {machine_line(bench)}",
        f"* Versions: {versions_line(bench)}",
        f"* Runs: {cfg['duration']:g} s simulated per scenario and solver, seed {cfg['seed']}, "
        f"cone model {cfg['cone']}",
        "* Commands:",
        *(f"  * `{c}`" for c in commands),
        "",
        "Solver `default` is the controller's default: ProxSuite behind the certified "
        "active-set shortcut. Every other name is that backend alone, solving every cycle.",
        "",
        "## Where the cycle goes (medians)",
        "",
        "`terms`: state update and rigid-body terms (`t_model`); `after_step`: the "
        "controller's hooks after the step (the tank's books, the tick's torque map); "
        "`rest of step`: `Controller.step` minus assembly and solve; "
        "`cycle` = terms + after_step + step.",
        "",
    ]
    rows = [
        [r["scenario"], r["solver"], *(cell(r["time_us"][k]["median"]) for k, _ in PARTS)]
        for r in bench["runs"]
    ]
    out += table(["scenario", "solver", *(t for _, t in PARTS)], rows, left=2)
    out += ["", "## Cycle time distribution", ""]
    rows = []
    for r in bench["runs"]:
        c = r["time_us"]["cycle"]
        rows.append(
            [
                r["scenario"],
                r["solver"],
                *(cell(c[k]) for k in ("median", "p90", "p99", "max", "first")),
                cell(r["compute_all_terms_us"], 2),
                cell(r["cycle_over_compute_all_terms"]),
            ]
        )
    out += table(
        [
            "scenario",
            "solver",
            "median",
            "p90",
            "p99",
            "max",
            "first",
            "computeAllTerms",
            "cycle / cAT",
        ],
        rows,
        left=2,
    )
    out += [
        "",
        "`cycle / cAT`: the cycle median over `pinocchio.computeAllTerms` timed in the "
        "same run, the steadier figure across machines.",
        "",
        "## Solver statistics and the slowest cycles",
        "",
    ]
    rows = []
    for r in bench["runs"]:
        tail = r["tail"]["median"]
        res = r["residuals"]
        rows.append(
            [
                r["scenario"],
                r["solver"],
                f"{r['iterations']['median']:.0f} / {r['iterations']['max']}",
                cell(100 * r["solved_share"]),
                str(r["fallback_cycles"]),
                cell(100 * r["shortcut_share"]),
                f"{res['primal']:.1e} / {res['dual']:.1e}",
                " / ".join(
                    cell(tail[k], 0) for k in ("model", "after", "assembly", "solve", "rest")
                ),
            ]
        )
    out += table(
        [
            "scenario",
            "solver",
            "iterations median / max",
            "solved [%]",
            "fallbacks",
            "shortcut served [%]",
            "worst residual primal / dual",
            "slowest 1 %: terms / after / assembly / solve / rest [µs]",
        ],
        rows,
        left=2,
        text_last=True,
    )
    out += ["", "## Real-time factor", ""]
    rows = []
    for r in bench["runs"]:
        parts = r["loop_parts_us"]
        rows.append(
            [
                r["scenario"],
                r["solver"],
                f"{r['duration']:g}",
                cell(r["real_time_factor"], 2),
                cell(r["loop_us"], 0),
                " / ".join(cell(parts[k], 0) for k in LOOP_PARTS),
            ]
        )
    for scenario, rt in bench.get("real_time", {}).items():
        rows.append(
            [
                scenario,
                "default",
                f"{rt['duration']:g}",
                cell(rt["real_time_factor"], 2),
                "",
                f"cycle p99 {cell(rt['cycle_p99_us'])} µs",
            ]
        )
    out += table(
        [
            "scenario",
            "solver",
            "simulated [s]",
            "real time [x]",
            "loop [µs]",
            " / ".join(LOOP_PARTS) + " [µs, means]",
        ],
        rows,
        left=2,
        text_last=True,
    )
    out += [
        "",
        "`log_row` is the log's append, `mj_step` MuJoCo's step, and `other` the loop "
        "itself (writing the torques, the monitor).",
    ]
    if bench["scaling"]:
        out += ["", f"## Scaling ({bench['scaling'][0]['solver']}, medians [µs])", ""]
        rows = [
            [
                row["label"],
                *(str("-" if row[k] is None else row[k]) for k in ("nv", "n", "n_eq", "n_in")),
                *(cell(row[f"{k}_us"]) for k in ("cycle", "assembly", "solve", "model")),
                cell(row["compute_all_terms_us"], 2),
            ]
            for row in bench["scaling"]
        ]
        out += table(
            [
                "problem",
                "nv",
                "n",
                "n_eq",
                "n_in",
                "cycle",
                "assembly",
                "solve",
                "terms",
                "computeAllTerms",
            ],
            rows,
        )
    out += _cliffs_section(bench.get("cliffs") or {})
    if bench["targets"]:
        out += ["", "## Targets (informational)", ""]
        rows = []
        for t in bench["targets"]:
            sign = "≤" if t["comparison"] == "<=" else "≥"
            rows.append(
                [
                    t["name"],
                    f"{sig(t['measured'])} {t['unit']}",
                    f"{sign} {sig(t['bound'])} {t['unit']}",
                    "pass" if t["ok"] else "miss",
                    t["note"],
                ]
            )
        out += table(["target", "measured", "target", "result", "note"], rows, text_last=True)
    if compares:
        out += [
            "",
            "## Controllers side by side (`wbc compare`)",
            "",
            "Metrics measured in MuJoCo. `internal`: peak non-squeeze internal wrench "
            "while holding; `τ over limit`: cycles in which the law's torque exceeded "
            "a limit before clipping, and the largest excess; `energy audit`: energy put "
            "into the storage beyond the tank's budget (≤ 0.01 J passes); `cycle`: "
            "median `t_model + t_after + t_step`.",
        ]
        for report in compares:
            out += ["", *_compare_section(report)]
    return "\n".join(out) + "\n"


# ------------------------------------------------------------------ main


def parse_args(argv: Sequence[str] | None = None) -> argparse.Namespace:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument(
        "--duration",
        type=float,
        default=None,
        help="simulated time per bench run [s] (default: wbc bench's, 2.5)",
    )
    p.add_argument(
        "--real-time-duration",
        type=float,
        default=10.0,
        metavar="S",
        help="simulated time of the real-time-factor run per scenario (0: none; default 10)",
    )
    p.add_argument(
        "--compare-duration",
        type=float,
        default=None,
        metavar="S",
        help="simulated time per wbc compare run [s] (default: the scenario's)",
    )
    p.add_argument("--no-compare", action="store_true", help="skip wbc compare")
    p.add_argument(
        "--peer",
        choices=("tsid", "placo"),
        help="also time a peer on the same lift (built by benchmarks/peers/setup.sh)",
    )
    p.add_argument("--scenarios", nargs="+", default=list(SCENARIOS), metavar="NAME")
    p.add_argument(
        "--solvers",
        nargs="+",
        default=list(SOLVERS),
        metavar="NAME",
        help="bench solvers; uninstalled backends are skipped (default: %(default)s)",
    )
    p.add_argument(
        "--out-dir",
        type=Path,
        default=ROOT / "docs",
        help="folder of benchmarks.md (default: docs/)",
    )
    p.add_argument(
        "--readme",
        type=Path,
        default=ROOT / "README.md",
        help="README whose table between the bench markers is rewritten (default: README.md)",
    )
    p.add_argument("--no-readme", action="store_true", help="only print the README's table")
    return p.parse_args(argv)


def main(argv: Sequence[str] | None = None) -> int:
    args = parse_args(argv)
    if not args.no_readme and not markers_ready(args.readme, "write_docs"):
        return 2
    bench, compares, commands = measure(args)
    page = args.out_dir / "benchmarks.md"
    write_atomic(page, benchmarks_page(bench, compares, commands))
    print(f"wrote {page}", file=sys.stderr)
    block = readme_table(bench)
    print(block)
    if not args.no_readme:
        rewrite_between_markers(args.readme, block)
        print(f"rewrote the table in {args.readme}", file=sys.stderr)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
