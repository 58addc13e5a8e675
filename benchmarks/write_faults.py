"""Write ``docs/faults.md`` and the README's fault table from fresh ``wbc faults`` runs.

Runs the fault matrix (:func:`wbc.tools.faults.fault_matrix`) of ``lift`` and
``push``, then writes the full report (every row and its first events) to
``docs/faults.md`` and a compact table into ``README.md`` between
``<!-- faults:start -->`` and ``<!-- faults:end -->``, each file whole or not
at all. Numbers are what this machine measures; nothing is edited by hand.

    python benchmarks/write_faults.py             # both scenarios, ~3 min on 2 cores
    python benchmarks/write_faults.py --readme /tmp/README.md --out /tmp/faults.md
"""

from __future__ import annotations

import argparse
import platform
import sys
from collections.abc import Sequence
from pathlib import Path

from markdown_page import markers_ready, rewrite_between_markers, write_atomic

from wbc.tools.faults import FAULTS, FaultRow, fault_matrix, format_faults

ROOT = Path(__file__).resolve().parents[1]
START, END = "<!-- faults:start -->", "<!-- faults:end -->"
SCENARIOS = ("lift", "push")


def _yes(flag: bool) -> str:
    return "yes" if flag else "**no**"


def readme_table(results: dict[str, list[FaultRow]]) -> str:
    """One Markdown row per fault: per scenario slip, height error, and ok."""
    names = list(results)
    head = "| fault | " + " | ".join(f"{n}: slip / dz [mm] | {n}: ok" for n in names) + " |"
    rule = "| --- |" + " ---: | :---: |" * len(names)
    lines = [head, rule]
    for i, fault in enumerate(FAULTS):
        cells = []
        for name in names:
            row = results[name][i]
            cells += [f"{row.slip_max:.2f} / {row.height_error_max:.2f}", _yes(row.ok)]
        lines.append(f"| {fault.name} | " + " | ".join(cells) + " |")
    ok = {n: sum(r.ok for r in rows) for n, rows in results.items()}
    summary = ", ".join(f"{n} {ok[n]}/{len(results[n])}" for n in names)
    lines += [
        "",
        f"Rows ok: {summary}. Produced by `python benchmarks/write_faults.py` "
        f"(`wbc faults SCENARIO`) on {platform.platform()}, Python {platform.python_version()}; "
        "every row with its events in [docs/faults.md](docs/faults.md).",
    ]
    return "\n".join(lines)


def page(results: dict[str, list[FaultRow]]) -> str:
    """``docs/faults.md``: what each column means, then each scenario's matrix."""
    import wbc.tools.faults as faults

    parts = [
        "# Fault matrix",
        "",
        "Written by `python benchmarks/write_faults.py`; do not edit by hand.",
        "",
        (faults.__doc__ or "").strip(),
        "",
        "Longest controller step over "
        + " and ".join(f"`{n}`" for n in results)
        + f": {max(r.step_cpu_max for rows in results.values() for r in rows):.2f} ms of CPU "
        f"time, {max(r.step_max for rows in results.values() for r in rows):.2f} ms of wall time.",
    ]
    for name, rows in results.items():
        parts += ["", f"## {name}", "", "```", format_faults(rows), "```"]
    return "\n".join(parts) + "\n"


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--readme", type=Path, default=ROOT / "README.md")
    parser.add_argument("--out", type=Path, default=ROOT / "docs" / "faults.md")
    parser.add_argument("--jobs", type=int, default=2)
    args = parser.parse_args(argv)
    if not markers_ready(args.readme, "write_faults", START, END):
        return 2
    results = {}
    for name in SCENARIOS:
        print(f"wbc faults {name} ...", file=sys.stderr)
        results[name] = fault_matrix(name, jobs=args.jobs)
    write_atomic(args.out, page(results))
    block = readme_table(results)
    rewrite_between_markers(args.readme, block, START, END)
    print(block)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
