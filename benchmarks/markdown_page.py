"""Markdown for the scripts that write pages of ``docs/`` and the README's tables.

Table cells and tables, the block between two markers of a page, and the
atomic write (:func:`wbc.io.write_bytes`): what ``write_docs.py`` and
``write_faults.py`` share. The scripts import it from their own folder, as
``python benchmarks/NAME.py`` puts it on ``sys.path``.
"""

from __future__ import annotations

import math
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from wbc.io import write_bytes

#: The README's benchmark table lies between these markers (``write_docs.py``).
START = "<!-- bench:start -->"
END = "<!-- bench:end -->"


def cell(value: Any, digits: int = 1) -> str:
    """A number for a table cell: fixed digits, ``-`` for missing or non-finite."""
    if value is None or (isinstance(value, float) and not math.isfinite(value)):
        return "-"
    return f"{value:.{digits}f}"


def sig(value: Any) -> str:
    """A number with three significant digits, ``-`` for missing or non-finite."""
    if value is None or (isinstance(value, float) and not math.isfinite(value)):
        return "-"
    return f"{value:.3g}"


def table(
    head: Sequence[str], rows: Sequence[Sequence[str]], *, left: int = 1, text_last: bool = False
) -> list[str]:
    """A Markdown table; the first ``left`` columns (and the last, if ``text_last``) are
    left-aligned, the numbers between them right-aligned."""
    align = ["---"] * left + ["---:"] * (len(head) - left)
    if text_last:
        align[-1] = "---"
    lines = ["| " + " | ".join(head) + " |", "| " + " | ".join(align) + " |"]
    lines += ["| " + " | ".join(row) + " |" for row in rows]
    return lines


def write_atomic(path: Path, text: str) -> None:
    """Write ``text`` (UTF-8) to ``path`` atomically (:func:`wbc.io.write_bytes`),
    making its folder first."""
    path.parent.mkdir(parents=True, exist_ok=True)
    write_bytes(path, text.encode("utf-8"))


def replace_between_markers(text: str, block: str, start: str = START, end: str = END) -> str:
    """``text`` with what lies between ``start`` and ``end`` (default: the
    benchmark table's markers) replaced by ``block``.

    Raises:
        ValueError: When the markers are missing, repeated or out of order.
    """
    if text.count(start) != 1 or text.count(end) != 1:
        raise ValueError(f"expected one {start} and one {end}")
    head, rest = text.split(start)
    if end not in rest:
        raise ValueError(f"{end} comes before {start}")
    _, tail = rest.split(end)
    return f"{head}{start}\n{block}\n{end}{tail}"


def markers_ready(path: Path, script: str, start: str = START, end: str = END) -> bool:
    """Whether ``path`` can be read and has the block's markers, checked before a
    script's minutes of runs; if not, one line on stderr names the script, the
    file and why (missing, unreadable, or markers missing or out of order)."""
    try:
        replace_between_markers(path.read_text(encoding="utf-8"), "", start, end)
    except (OSError, ValueError) as exc:
        print(f"{script}: {path}: {exc}", file=sys.stderr)
        return False
    return True


def rewrite_between_markers(path: Path, block: str, start: str = START, end: str = END) -> None:
    """Replace the block between the markers of ``path`` by ``block``, atomically.

    The file is read again here, not when the runs began: an edit made during
    them (another page writer's table, say) is kept.
    """
    text = path.read_text(encoding="utf-8")
    write_atomic(path, replace_between_markers(text, block, start, end))
