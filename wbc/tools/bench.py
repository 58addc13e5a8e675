"""``wbc bench``: where the time of a control cycle goes, per scenario and solver.

Each scenario runs closed loop in MuJoCo exactly as ``wbc run`` does (its
``setup``, ``on_tick`` and ``record`` every cycle), and the per-cycle timing
columns of the log are split into

* **rigid-body terms** ``t_model``: reading the world and :meth:`State.update`;
* **after-step hooks** ``t_after``: :meth:`Controller.after_step`, the
  bookkeeping of the step just taken (the energy tank's books) and the
  tick's torque map, which the step then reuses;
* **QP assembly** ``t_assembly`` and **solve** ``t_solve``;
* **rest of step** ``t_step − t_assembly − t_solve``: torque map, checks and
  bookkeeping of :meth:`Controller.step`;
* **step** ``t_step``, and **cycle** ``t_model + t_after + t_step``, the
  whole controller cycle (the scenario's ``on_tick`` and ``record``, the log
  and MuJoCo are not in it; they are in the real-time factor, whose line
  splits the loop's mean time into the cycle, ``on_tick``, ``record``, the
  log row, MuJoCo's step and ``other``: the loop itself).

**Solvers.** The label ``"default"`` is the controller's default solver,
ProxSuite behind :class:`~wbc.solvers.ActiveSetShortcut` (what the targets
refer to); any backend name is that backend **alone**
(``make_solver(name, shortcut=False)``), solving every cycle, so the rows
show each backend's own speed.

Statistics are over the warm cycles; the first cycle (solver set-up, cold
solve) is reported apart. In the same run ``pinocchio.computeAllTerms`` is
timed on the scenario's model, so ``cycle / computeAllTerms`` is a
machine-independent figure. A scaling table compares the single arm of
``reach`` (a pad pose task, no object, 7 DoF), the dual-arm grasp of ``lift``,
and the same grasp with a plain friction pyramid instead of the full contact
wrench cone (``lift`` with ``cone_model=friction_pyramid``).

The targets of the issue are printed beside the measurements with PASS/MISS:
they are information, not tests (timing belongs in benchmarks).

Every problem comes from a scenario script, so this module, like the rest of
the core, never imports a concrete task or constraint.
"""

from __future__ import annotations

import os
import platform
import sys
import time
from collections.abc import Sequence
from importlib import metadata
from typing import Any

import numpy as np

from ..controller import Controller
from ..exceptions import ConfigurationError
from ..log import Log
from ..loop import simulate
from ..scenario import check_duration, load_scenario
from ..solvers import check_solver
from ..state import State
from .cliffs import bench_cliffs, cliff_targets
from .peers import PEER_ROUNDS, bench_peer, check_peer, peer_targets
from .timing import (
    DEFAULT_SOLVER,
    PARTS,
    TAIL_PARTS,
    Progress,
    cone_rows,
    make_bench_solver,
    make_target,
    qp_dims,
    summarize_log,
    time_compute_all_terms,
)

#: Simulated time per run when none is given [s]: covers the squeeze (0.5 s),
#: the lift and, in ``push``, the first 0.5 s of the 10 N push (onset at 2 s).
DEFAULT_DURATION = 2.5
#: Simulated time of the run that measures the real-time factor [s] (the
#: target is for a 10 s scenario).
REAL_TIME_DURATION = 10.0
CONE_MODELS = ("wrench_cone", "friction_pyramid")
#: Targets of the issue: cycle of the dual-arm grasp with the default solver [µs],
#: OSQP vs. default solver, real-time factor.
TARGET_CYCLE_MEDIAN = 70.0
TARGET_CYCLE_P99 = 250.0
TARGET_OSQP_RATIO = 3.0
TARGET_REAL_TIME = 4.0
#: Targets of the core issue: the whole loop but MuJoCo's step [µs], the 10 s
#: real-time factor, the cliff rows' ratios, and wbc's cycle over a peer's.
TARGET_LOOP_MEDIAN = 60.0
TARGET_REAL_TIME_LOOP = 8.0
#: Parts shown in the scaling table.
SCALING_PARTS = ("cycle", "model", "assembly", "solve")

#: Environment variables that size the BLAS / OpenMP thread pools.
THREAD_VARIABLES = ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS")


def bench_scenario(
    name: str,
    solver: str,
    *,
    duration: float,
    overrides: dict[str, Any] | None = None,
    seed: int = 0,
) -> dict[str, Any]:
    """One closed-loop run of scenario ``name`` with ``solver``, summarised.

    ``solver`` is a label: :data:`DEFAULT_SOLVER` or a backend name (alone).

    Same loop as :meth:`wbc.scenario.Scenario.run` (``setup``, then
    :func:`~wbc.loop.simulate` with the scenario's ``on_tick`` and
    ``record``); the metrics are not computed. ``overrides`` are scenario
    parameters (e.g. ``{"cone_model": "friction_pyramid"}``).
    """
    overrides = dict(overrides or {})
    scenario = load_scenario(name)(**overrides)
    world, state, controller = scenario.setup(solver=make_bench_solver(solver), seed=seed)
    log = simulate(
        world,
        state,
        controller,
        duration=duration,
        on_tick=scenario.on_tick,
        record=scenario.record,
    )
    cone = scenario.params.get("cone_model")
    return _report(scenario.name, solver, cone, log, duration, state, controller)


def _report(
    name: str,
    solver: str,
    cone: str | None,
    log: Log,
    duration: float,
    state: State,
    controller: Controller,
) -> dict[str, Any]:
    """Summary of a run, with ``computeAllTerms`` timed at the run's last ``(q, v)``."""
    out: dict[str, Any] = {"scenario": name, "solver": solver, "cone": cone}
    out.update(summarize_log(log, duration=duration))
    out["nv"] = int(state.robot.nv)
    out["qp"] = qp_dims(controller)
    out["cone_rows"] = cone_rows(controller)
    cat = time_compute_all_terms(state.robot.model, state.q, state.v)
    out["compute_all_terms_us"] = cat
    out["cycle_over_compute_all_terms"] = out["time_us"]["cycle"]["median"] / cat
    return out


# ---------------------------------------------------------------- cliffs


def _check_inputs(
    scenarios: Sequence[str], solvers: Sequence[str], duration: float, cone: str
) -> None:
    if not scenarios:
        raise ConfigurationError("no scenario to benchmark")
    if not solvers:
        raise ConfigurationError("no solver to benchmark")
    for s in solvers:
        if s != DEFAULT_SOLVER:
            check_solver(s)
    for name in scenarios:
        load_scenario(name)  # raises ConfigurationError naming it
    check_duration(duration)
    if cone not in CONE_MODELS:
        raise ConfigurationError(f"cone model must be one of {list(CONE_MODELS)}, got {cone!r}")


def machine_info() -> dict[str, Any]:
    """Platform and library versions, to read the numbers against."""
    versions: dict[str, str | None] = {}
    for dist in ("numpy", "numba", "pin", "proxsuite", "osqp", "daqp", "qpsolvers", "mujoco"):
        try:
            versions[dist] = metadata.version(dist)
        except metadata.PackageNotFoundError:
            versions[dist] = None
    return {
        "platform": platform.platform(),
        "machine": platform.machine(),
        "cpus": os.cpu_count(),
        "python": sys.version.split()[0],
        "versions": versions,
        # BLAS thread pools spin on a second core for these small matrices
        "threads_env": {k: os.environ.get(k) for k in THREAD_VARIABLES if k in os.environ},
    }


def evaluate_targets(
    runs: Sequence[dict[str, Any]], real_time: dict[str, dict[str, float]] | None = None
) -> list[dict[str, Any]]:
    """The issue's targets for each benchmarked scenario that has a default-solver run.

    ``real_time`` maps a scenario to the ``real_time_factor`` and ``duration``
    of a dedicated real-time run; without one, the timing run's are used. The
    p99 target is judged on the timing run (the table's), and its note also
    gives the real-time run's ``cycle_p99_us`` when there is one.
    """
    real_time = real_time or {}
    targets = []
    by_key = {(r["scenario"], r["solver"]): r for r in runs}
    for scenario in dict.fromkeys(r["scenario"] for r in runs):
        ref = by_key.get((scenario, DEFAULT_SOLVER))
        if ref is None:
            continue
        cycle = ref["time_us"]["cycle"]
        cat = ref["compute_all_terms_us"]
        rt = real_time.get(scenario, ref)
        p99_note = f"= {cycle['p99'] / cat:.1f} x computeAllTerms"
        if "cycle_p99_us" in rt:
            p99_note += f"; {rt['cycle_p99_us']:.0f} µs over the {rt['duration']:.3g} s run"
        targets.append(
            make_target(
                f"{scenario}: cycle median, {DEFAULT_SOLVER}",
                cycle["median"],
                TARGET_CYCLE_MEDIAN,
                "<=",
                "µs",
                f"= {cycle['median'] / cat:.1f} x computeAllTerms, {cat:.2f} µs",
            )
        )
        targets.append(
            make_target(
                f"{scenario}: cycle p99, {DEFAULT_SOLVER}",
                cycle["p99"],
                TARGET_CYCLE_P99,
                "<=",
                "µs",
                p99_note,
            )
        )
        osqp = by_key.get((scenario, "osqp"))
        if osqp is not None:
            targets.append(
                make_target(
                    f"{scenario}: osqp alone / {DEFAULT_SOLVER} cycle median",
                    osqp["time_us"]["cycle"]["median"] / cycle["median"],
                    TARGET_OSQP_RATIO,
                    "<=",
                    "x",
                )
            )
        note = f"a {rt['duration']:.3g} s run"
        if rt["duration"] < REAL_TIME_DURATION:
            note += f"; the target is for a {REAL_TIME_DURATION:.3g} s run"
        targets.append(
            make_target(
                f"{scenario}: real-time factor, {DEFAULT_SOLVER}",
                rt["real_time_factor"],
                TARGET_REAL_TIME_LOOP,
                ">=",
                "x",
                note,
            )
        )
        targets.append(
            make_target(
                f"{scenario}: loop median but mj_step",
                ref["loop_except_step_us"]["median"],
                TARGET_LOOP_MEDIAN,
                "<=",
                "µs",
                "references, controller, log row",
            )
        )
    return targets


def run_bench(
    scenarios: Sequence[str] = ("lift", "push"),
    solvers: Sequence[str] = (DEFAULT_SOLVER, "proxsuite", "osqp"),
    duration: float | None = None,
    cone: str = "wrench_cone",
    *,
    scaling: bool = True,
    cliffs: bool = True,
    peer: str | None = None,
    real_time_duration: float = REAL_TIME_DURATION,
    seed: int = 0,
    progress: Progress | None = None,
) -> dict[str, Any]:
    """Benchmark every scenario × solver, then the scaling table.

    Args:
        scenarios: Scenario names or script paths.
        solvers: :data:`DEFAULT_SOLVER` (``"default"``, ProxSuite behind the
            active-set shortcut) and backend names
            (:func:`wbc.solvers.available_solvers`), each run alone.
        duration: Simulated time per run [s] (default :data:`DEFAULT_DURATION`).
        cone: Contact wrench cone model of the scenario runs
            (``"wrench_cone"`` or ``"friction_pyramid"``).

    Keyword Args:
        scaling: Also build the scaling table (single arm, grasp, grasp with
            friction pyramid; first solver of ``solvers``).
        cliffs: Also time the two ways a user changes the stack
            (:func:`bench_cliffs`).
        peer: Also compare wbc's ``lift`` cycle with a peer's, ``"tsid"`` or
            ``"placo"`` (:func:`bench_peer`; needs ``benchmarks/peers/setup.sh``).
        real_time_duration: Simulated time [s] of one more run per scenario
            with the default solver that measures the real-time factor target
            (:data:`REAL_TIME_DURATION`); ``0`` reads it off the timing run
            instead, as does a timing run at least this long.
        seed: Scenario seed.
        progress: Called with one line before each run.

    Returns:
        JSON-friendly report: ``config``, ``machine``, ``runs``, ``scaling``,
        ``targets`` (see :func:`format_bench`).

    Raises:
        ConfigurationError: On an unknown scenario, solver or cone model, or a
            bad duration (before anything runs).
    """
    scenarios, solvers = list(scenarios), list(solvers)
    duration = DEFAULT_DURATION if duration is None else float(duration)
    _check_inputs(scenarios, solvers, duration, cone)
    if peer is not None:
        check_peer(peer)
    real_time_duration = float(real_time_duration)
    if real_time_duration != 0.0:
        check_duration(real_time_duration)
    say = progress or (lambda line: None)
    overrides = {"cone_model": cone} if cone != "wrench_cone" else {}
    t0 = time.perf_counter()
    runs = []
    for name in scenarios:
        for solver in solvers:
            say(f"bench: {name} with {solver} for {duration:.3g} s")
            runs.append(
                bench_scenario(name, solver, duration=duration, overrides=overrides, seed=seed)
            )
    real_time = {}
    if real_time_duration > duration and DEFAULT_SOLVER in solvers:
        for name in scenarios:
            say(
                f"bench: real-time factor, {name} with {DEFAULT_SOLVER} for "
                f"{real_time_duration:.3g} s"
            )
            r = bench_scenario(
                name, DEFAULT_SOLVER, duration=real_time_duration, overrides=overrides, seed=seed
            )
            real_time[r["scenario"]] = {
                "duration": r["duration"],
                "wall_time": r["wall_time"],
                "real_time_factor": r["real_time_factor"],
                # the longer run samples the steady-state tail better
                "cycle_p99_us": r["time_us"]["cycle"]["p99"],
            }
    rows = []
    if scaling:
        solver = solvers[0]
        say(f"bench: scaling, reach (single arm) with {solver} for {duration:.3g} s")
        single = bench_scenario("reach", solver, duration=duration, seed=seed)
        rows.append(("single arm (reach), pad pose, no object", single))
        # run back to back (not reused from above) so the rows share machine conditions
        for model, label in (
            ("wrench_cone", "dual-arm grasp (lift), wrench cone"),
            ("friction_pyramid", "dual-arm grasp (lift), friction pyramid"),
        ):
            say(f"bench: scaling, lift ({model}) with {solver} for {duration:.3g} s")
            rows.append(
                (
                    label,
                    bench_scenario(
                        "lift",
                        solver,
                        duration=duration,
                        overrides={"cone_model": model},
                        seed=seed,
                    ),
                )
            )
    cliff_rows: dict[str, Any] = {}
    if cliffs:
        say(f"bench: cliffs, lift with {DEFAULT_SOLVER} (+ a NumPy task, settings every tick)")
        cliff_rows = bench_cliffs(duration=duration, seed=seed)
    peer_report: dict[str, Any] | None = None
    if peer is not None:
        say(f"bench: lift against {peer}, {PEER_ROUNDS} rounds alternating")
        peer_report = bench_peer(peer, duration=duration, seed=seed, progress=say)
    targets = evaluate_targets(runs, real_time)
    targets += cliff_targets(cliff_rows)
    if peer_report is not None:
        targets += peer_targets(peer_report)
    lift = next((r for r in runs if (r["scenario"], r["solver"]) == ("lift", DEFAULT_SOLVER)), None)
    table = [
        {
            "label": label,
            "solver": r["solver"],
            "nv": r["nv"],
            **(r["qp"] or {"n": None, "n_eq": None, "n_in": None}),
            **{f"{k}_us": r["time_us"][k]["median"] for k in SCALING_PARTS},
            "compute_all_terms_us": r["compute_all_terms_us"],
        }
        for label, r in rows
    ]
    return {
        "config": {
            "scenarios": scenarios,
            "solvers": solvers,
            "duration": duration,
            "cone": cone,
            "seed": seed,
            "real_time_duration": real_time_duration,
        },
        "machine": machine_info(),
        "runs": runs,
        "real_time": real_time,
        "scaling": table,
        "cliffs": cliff_rows,
        "peer": peer_report,
        "loop": {"median_us": lift["loop_except_step_us"]["median"]} if lift else None,
        "real_time_factor": (real_time.get("lift", lift)["real_time_factor"] if lift else None),
        "targets": targets,
        "bench_wall_time": time.perf_counter() - t0,
    }


# ---------------------------------------------------------------- formatting


def _fmt_us(value: float) -> str:
    return f"{value:9.1f}" if np.isfinite(value) else f"{'-':>9}"


def _fmt_number(value: float) -> str:
    if not np.isfinite(value):
        return str(value)
    if abs(value) >= 100:
        return f"{value:.0f}"
    return f"{value:.3g}"


def format_bench(report: dict[str, Any]) -> str:
    """The report of :func:`run_bench` as plain-text tables."""
    cfg, mach = report["config"], report["machine"]
    v = mach["versions"]
    lines = [
        f"wbc bench: {cfg['duration']:.3g} s per run, cone model {cfg['cone']}, seed {cfg['seed']}",
        f"machine: {mach['platform']}, {mach['cpus']} CPUs, Python {mach['python']}; "
        + ", ".join(f"{k} {v[k]}" for k in v if v[k])
        + "".join(f"; {k}={val}" for k, val in mach["threads_env"].items()),
        "",
        "per-cycle time [µs] over the warm cycles; 'first' is the first (cold) cycle",
        f"{'scenario':<10} {'solver':<10} {'part':<28} {'median':>9} {'p90':>9} "
        f"{'p99':>9} {'max':>9} {'first':>9}",
    ]
    for r in report["runs"]:
        for i, (key, label) in enumerate(PARTS):
            s = r["time_us"][key]
            head = f"{r['scenario']:<10} {r['solver']:<10}" if i == 0 else " " * 21
            lines.append(
                f"{head} {label:<28} {_fmt_us(s['median'])} {_fmt_us(s['p90'])} "
                f"{_fmt_us(s['p99'])} {_fmt_us(s['max'])} {_fmt_us(s['first'])}"
            )
        it, res = r["iterations"], r["residuals"]
        pad = " " * 22
        lines += [
            f"{pad}iterations median {it['median']:.0f}, max {it['max']}; "
            f"solved {100 * r['solved_share']:.1f} %, fallbacks {r['fallback_cycles']}; "
            f"shortcut served {100 * r['shortcut_share']:.1f} %",
            f"{pad}worst residuals: primal {res['primal']:.1e}, dual {res['dual']:.1e}, "
            f"gap {res['gap']:.1e}",
            f"{pad}slowest 1 % ({r['tail']['cycles']} cycles), medians [µs]: "
            + ", ".join(
                f"{name} {r['tail']['median'][key]:.0f} (all {r['time_us'][key]['median']:.0f})"
                for key, name in TAIL_PARTS
            )
            + f"; iterations {r['tail']['median']['iterations']:.0f}",
            f"{pad}real time {r['real_time_factor']:.2f}x ({r['duration']:.3g} s simulated in "
            f"{r['wall_time']:.3g} s, {r['loop_us']:.0f} µs per loop: "
            + ", ".join(f"{k} {v:.0f}" for k, v in r["loop_parts_us"].items())
            + " [means])",
            f"{pad}computeAllTerms {r['compute_all_terms_us']:.2f} µs; "
            f"cycle median / computeAllTerms = {r['cycle_over_compute_all_terms']:.1f}",
        ]
    if report["scaling"]:
        solver = report["scaling"][0]["solver"]
        lines += [
            "",
            f"scaling ({solver}; medians [µs] over the warm cycles)",
            f"{'problem':<40} {'nv':>3} {'n':>4} {'n_eq':>5} {'n_in':>5} {'cycle':>9} "
            f"{'assembly':>9} {'solve':>9} {'terms':>9} {'cAT':>6}",
        ]
        for row in report["scaling"]:
            dims = " ".join(
                f"{'-' if row[k] is None else row[k]:>{w}}"
                for k, w in (("nv", 3), ("n", 4), ("n_eq", 5), ("n_in", 5))
            )
            lines.append(
                f"{row['label']:<40} {dims} {_fmt_us(row['cycle_us'])} "
                f"{_fmt_us(row['assembly_us'])} {_fmt_us(row['solve_us'])} "
                f"{_fmt_us(row['model_us'])} {row['compute_all_terms_us']:6.2f}"
            )
        lines.append("(terms: rigid-body terms t_model; cAT: pinocchio.computeAllTerms)")
    if report.get("cliffs"):
        c = report["cliffs"]
        lines += [
            "",
            "cliffs: lift with the default solver, changed as a user does (medians [µs])",
            f"{'stack':<44} {'cycle':>9} {'p99':>9}  ratio",
        ]
        for key, label in (
            ("plain", "plain"),
            ("python_task", "+ one task in NumPy"),
            ("settings_every_tick", "stiffness, damping ratio, squeeze every tick"),
        ):
            row = c[key]
            ratio = f"{row['ratio']:.2f}" if "ratio" in row else ""
            lines.append(
                f"{label:<44} {_fmt_us(row['cycle_median_us'])} {_fmt_us(row['cycle_p99_us'])}"
                f"  {ratio}"
            )
        lines.append(
            f"(ratio: cycle over the plain cycle plus the NumPy task's own "
            f"{c['python_task']['own_cost_us']:.1f} µs; 1.00 = a change costs only itself)"
        )
    if report.get("peer"):
        pr = report["peer"]
        c, cat = pr["cycle_us"], pr["compute_all_terms_us"]
        qp_w, qp_p = pr["qp"]["wbc"] or {}, pr["qp"]["peer"] or {}
        lines += [
            "",
            f"peer: lift against {pr['name']} [{pr['contact']}], {pr['rounds']} rounds "
            f"alternating, {pr['duration']:.3g} s each (cycle [µs] over the pooled warm cycles)",
            f"{'controller':<12} {'median':>9} {'p99':>9} {'cAT':>7}  QP (n, n_eq, n_in)",
        ]
        for side, qp in (("wbc", qp_w), ("peer", qp_p)):
            label = "wbc" if side == "wbc" else pr["name"]
            dims = f"({qp.get('n')}, {qp.get('n_eq')}, {qp.get('n_in')})"
            lines.append(
                f"{label:<12} {_fmt_us(c[side]['median'])} {_fmt_us(c[side]['p99'])} "
                f"{cat[side]:7.2f}  {dims}"
            )
        lines.append(
            f"wbc / {pr['name']}: median {pr['ratio_median']:.2f}, p99 {pr['ratio_p99']:.2f}"
        )
    if report["targets"]:
        lines += [
            "",
            "targets (informational; the exit status does not depend on them)",
            f"{'target':<42} {'measured':>12} {'target':>12}  result",
        ]
        for t in report["targets"]:
            unit = t["unit"]
            measured = f"{_fmt_number(t['measured'])} {unit}"
            bound = f"{'≤' if t['comparison'] == '<=' else '≥'} {_fmt_number(t['bound'])} {unit}"
            note = f"  ({t['note']})" if t["note"] else ""
            lines.append(
                f"{t['name']:<42} {measured:>12} {bound:>12}  {'PASS' if t['ok'] else 'MISS'}{note}"
            )
    lines.append("")
    lines.append(f"bench took {report['bench_wall_time']:.1f} s")
    return "\n".join(lines)


__all__ = [
    "DEFAULT_DURATION",
    "REAL_TIME_DURATION",
    "bench_scenario",
    "evaluate_targets",
    "format_bench",
    "run_bench",
]
