"""Do a change's metrics equal its base's? Both sides run, several times each.

Issue 17 asks that a speed change leave the metrics of ``lift``, ``push``,
``reach`` and ``wbc compare`` unchanged to 1e-9 relative. A single run per
side cannot tell: with the default deadline the solves are time-sliced (a
slice's iteration cap comes from measured CPU time, :mod:`wbc.solvers.base`),
and even with ``deadline=1`` (a budget no solve comes near) lift's
``squeeze_error_max`` takes one of a few values from run to run (seen: three,
7.5e-9 relative apart, on the same code): ProxSuite's AVX2 and AVX-512 builds
sum in an order that follows where the heap put their work arrays, and the
closed loop carries a last-bit difference of one solve into every later tick
(``benchmarks/reproducibility.py`` shows it per build). So this script runs
each case ``--repeat`` times with both interpreters, ``deadline=1`` where the
scenario has one (not ``deadline=none``, which bases before ``ef210cd``
refuse), and calls a metric unchanged when every value the change gave is
within ``--tolerance`` of a value the base gave. A metric that the base's
runs gave one value and the change's another may still be that spread: the
line says how many distinct outcomes each side had, and more ``--repeat``
tells. With ``--generic-proxsuite`` both sides run ProxSuite's generic build,
whose runs are the same bit for bit, so one run per side gives the verdict.

A run that compiles its kernels is not one of those: its last digits differ
from those of later runs that load the kernels from Numba's cache (seen
here: lift's ``squeeze_error_max`` 5.8e-9 relative apart, the generic build
on both). Right after a kernel module changed, a side's first run of a case
compiles; so each side runs each case once more before the compared runs,
and that run is not compared (``--no-warm-up`` compares it too).

    python benchmarks/metric_digits.py --base /path/to/base-venv/bin/python
    python benchmarks/metric_digits.py --base ../base/.venv/bin/python --repeat 1 --case lift
    python benchmarks/metric_digits.py --base ../base/.venv/bin/python --generic-proxsuite

The base is any interpreter with the base's ``wbc`` installed (editable, in a
venv of its own: ``wbc.tasks`` and ``wbc.constraints`` come from the
installation, so ``PYTHONPATH`` cannot pick them). Exit status 0 when every
metric is unchanged, 1 otherwise.
"""

from __future__ import annotations

import argparse
import json
import math
import subprocess
import sys
import tempfile
from collections.abc import Sequence
from pathlib import Path

#: name -> the ``wbc`` arguments of one run (the JSON path is appended)
CASES = {
    "lift": ["run", "lift", "--set", "deadline=1"],
    "push": ["run", "push", "--set", "deadline=1"],
    "pick_place": ["run", "pick_place", "--set", "deadline=1"],
    "reach": ["run", "reach"],  # no deadline parameter: its budget is the control period
    "compare": ["compare", "lift", "--set", "deadline=1"],
}


def metric_values(report: dict) -> dict[str, float]:
    """``{name: value}`` of a ``wbc run`` or ``wbc compare`` JSON report."""
    if "runs" in report:  # wbc compare: one entry per controller
        return {
            f"{run.get('controller', i)}/{name}": float(metric["value"])
            for i, run in enumerate(report["runs"])
            for name, metric in run["metrics"].items()
        }
    return {name: float(metric["value"]) for name, metric in report["metrics"].items()}


def run_case(
    python: str, arguments: list[str], path: Path, env: dict[str, str] | None = None
) -> dict[str, float]:
    """One run of ``python -m wbc ARGUMENTS --json PATH`` (in ``env``), its metric values.

    Raises:
        RuntimeError: If the run wrote no report (its exit status is 1 when a
            metric is out of bounds, which is still a result to compare).
    """
    path.unlink(missing_ok=True)
    done = subprocess.run(
        [python, "-m", "wbc", *arguments, "--json", str(path)],
        capture_output=True,
        text=True,
        cwd=path.parent,
        env=env,
    )
    if not path.exists():
        tail = (done.stderr or done.stdout).strip().splitlines()[-1:] or ["no output"]
        raise RuntimeError(f"{python} -m wbc {' '.join(arguments)} failed: {tail[0]}")
    return metric_values(json.loads(path.read_text()))


def generic_proxsuite_env(python: str, folder: Path) -> dict[str, str]:
    """The environment in which ``python`` loads ProxSuite's generic build: a copy of
    its own ``proxsuite`` package without the AVX builds, first on ``PYTHONPATH``
    (``benchmarks/reproducibility.py``)."""
    from reproducibility import environment_with_only  # the script beside this one

    where = "import importlib.util; print(importlib.util.find_spec('proxsuite').origin)"
    found = subprocess.run(
        [python, "-c", where],
        capture_output=True,
        text=True,
    )
    if found.returncode:
        raise RuntimeError(f"{python} cannot find proxsuite: {found.stderr.strip()[-200:]}")
    return environment_with_only(Path(found.stdout.strip()).parent, "proxsuite_pywrap", folder)


def close(a: float, b: float, tolerance: float) -> bool:
    """Equal to ``tolerance`` relative (NaN equals NaN: a metric not reached)."""
    if math.isnan(a) or math.isnan(b):
        return math.isnan(a) and math.isnan(b)
    return abs(a - b) <= tolerance * max(abs(a), abs(b))


def compare(
    base: list[dict[str, float]], change: list[dict[str, float]], tolerance: float
) -> list[tuple[str, float, bool]]:
    """Per metric: its largest relative distance from the nearest base value, and
    whether every value of the change is within ``tolerance`` of a base value."""
    rows = []
    for name in base[0]:
        seen = [run[name] for run in base]
        finite = [b for b in seen if not math.isnan(b)]
        worst, ok = 0.0, True
        for run in change:
            value = run.get(name, math.nan)
            if not any(close(value, b, tolerance) for b in seen):
                ok = False
            if finite and not math.isnan(value):
                distances = [abs(value - b) / (max(abs(value), abs(b)) or 1.0) for b in finite]
                worst = max(worst, min(distances))
        rows.append((name, worst, ok))
    return rows


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--base", required=True, help="Python interpreter of the base's wbc")
    parser.add_argument(
        "--python", default=sys.executable, help="Python of the change (default: this one)"
    )
    parser.add_argument("--repeat", type=int, default=3, help="runs per side and case (1-20)")
    parser.add_argument(
        "--case", nargs="+", choices=sorted(CASES), default=list(CASES), help="cases to run"
    )
    parser.add_argument(
        "--tolerance", type=float, default=1e-9, help="relative tolerance (default 1e-9)"
    )
    parser.add_argument(
        "--no-warm-up",
        action="store_true",
        help="compare every run, also each side's first of a case (it may compile kernels)",
    )
    parser.add_argument(
        "--generic-proxsuite",
        action="store_true",
        help="run both sides with ProxSuite's generic build (runs reproducible bit for bit)",
    )
    args = parser.parse_args(argv)
    for side in (args.base, args.python):
        if not Path(side).is_file():
            parser.error(f"no Python interpreter at {side!r}")
    if not 1 <= args.repeat <= 20:
        parser.error(f"--repeat must be in [1, 20], got {args.repeat}")
    if not 0.0 <= args.tolerance < 1.0:
        parser.error(f"--tolerance must be in [0, 1), got {args.tolerance}")
    failed = 0
    with tempfile.TemporaryDirectory(prefix="metric-digits-") as folder:
        path = Path(folder) / "report.json"
        env: dict[str, dict[str, str] | None] = {"base": None, "change": None}
        if args.generic_proxsuite:
            for side, python in (("base", args.base), ("change", args.python)):
                env[side] = generic_proxsuite_env(python, Path(folder) / side)
        for case in args.case:
            if not args.no_warm_up:  # a first run that may compile: not compared
                run_case(args.base, CASES[case], path, env["base"])
                run_case(args.python, CASES[case], path, env["change"])
            runs: dict[str, list[dict[str, float]]] = {"base": [], "change": []}
            for _ in range(args.repeat):  # alternating, so a drifting machine hits both
                runs["base"].append(run_case(args.base, CASES[case], path, env["base"]))
                runs["change"].append(run_case(args.python, CASES[case], path, env["change"]))
            rows = compare(runs["base"], runs["change"], args.tolerance)
            bad = [row for row in rows if not row[2]]
            failed += len(bad)
            worst = max((row[1] for row in rows), default=0.0)
            outcomes = {
                side: len({tuple(map(repr, run.values())) for run in runs[side]}) for side in runs
            }
            print(
                f"{case}: {len(rows)} metrics, {len(bad)} changed; largest distance {worst:.2e}; "
                f"distinct outcomes in {args.repeat} runs: base {outcomes['base']}, "
                f"change {outcomes['change']}"
            )
            for name, distance, _ in bad:
                print(f"    {name}: {distance:.2e} from the nearest base value")
    print("unchanged" if not failed else f"{failed} metric(s) changed beyond {args.tolerance:g}")
    return 1 if failed else 0


if __name__ == "__main__":
    raise SystemExit(main())
