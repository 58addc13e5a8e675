"""The README's quickstart and the benchmark scripts run and do what they say."""

from __future__ import annotations

import contextlib
import io
import re
import runpy
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def test_readme_quickstart_is_the_example_file() -> None:
    readme = (ROOT / "README.md").read_text()
    block = re.search(r"## Quickstart.*?```python\n(.*?)```", readme, re.S)
    assert block is not None
    example = (ROOT / "examples" / "quickstart.py").read_text()
    body = example.split('"""', 2)[2].lstrip("\n")
    assert block.group(1) == body


def _box_rise(example: str) -> tuple[float, str]:
    """The rise [m] that ``examples/<example>`` prints, and all it prints. Run in this
    process, as a script: its controllers get the tests' solve deadline (conftest)."""
    printed = io.StringIO()
    with contextlib.redirect_stdout(printed):
        runpy.run_path(str(ROOT / "examples" / example), run_name="__main__")
    out = printed.getvalue()
    rise = float(re.search(r"box rose (-?[\d.]+) m", out).group(1))  # type: ignore[union-attr]
    return rise, out


def test_quickstart_lifts_the_box_5cm() -> None:
    rise, _ = _box_rise("quickstart.py")
    assert abs(rise - 0.05) < 2e-3


def test_custom_task_runs_in_the_quickstart_stack() -> None:
    """The newcomer's NumPy task (``examples/custom_task.py``) joins the quickstart
    stack, and the box still rises 5 cm with no fallback."""
    rise, out = _box_rise("custom_task.py")
    assert abs(rise - 0.05) < 2e-3
    assert "fallback cycles 0" in out


def test_external_loop_lifts_the_box_through_the_driver_interface_alone() -> None:
    """``examples/external_loop.py``: a plain loop over a :class:`wbc.World` driver
    (a bare MuJoCo model behind read/write/advance, encoders only); the box,
    judged from MuJoCo's own pose, rises 5 cm and no cycle falls back."""
    rise, out = _box_rise("external_loop.py")
    assert abs(rise - 0.05) < 2e-3
    assert "fallback" not in out


def _benchmark(script: str) -> str:
    """The output of a short run of ``benchmarks/<script>``."""
    return subprocess.run(
        [sys.executable, f"benchmarks/{script}", "--seconds", "0.05"],
        cwd=ROOT,
        capture_output=True,
        text=True,
        check=True,
    ).stdout


def test_cycle_anatomy_benchmark_runs() -> None:
    """``benchmarks/cycle_anatomy.py`` still runs; its timings are not judged."""
    out = _benchmark("cycle_anatomy.py")
    for line in ("State.update", "QP solve", "repeated", "behind the shortcut", "alone: proxsuite"):
        assert line in out


def test_compiled_share_benchmark_runs() -> None:
    """``benchmarks/compiled_share.py`` still runs and accounts for the
    cycle's compiled calls; its timings are not judged."""
    out = _benchmark("compiled_share.py")
    for call in ("working_set_solve", "computeAllTerms", "state_terms", "object_impedance"):
        assert re.search(rf"^{call}\s+1\.000\s", out, re.MULTILINE), out
    assert "is the Python between them" in out
