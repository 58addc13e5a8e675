"""The README's quickstart is examples/quickstart.py, and it does what it says."""

from __future__ import annotations

import re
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


def test_quickstart_lifts_the_box_5cm() -> None:
    out = subprocess.run(
        [sys.executable, "examples/quickstart.py"],
        cwd=ROOT,
        capture_output=True,
        text=True,
        check=True,
    ).stdout
    rise = float(re.search(r"box rose (-?[\d.]+) m", out).group(1))  # type: ignore[union-attr]
    assert abs(rise - 0.05) < 2e-3
