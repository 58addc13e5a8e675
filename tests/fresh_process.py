"""Code run in a new interpreter: what a command imports, seen from outside the
test process (which has imported everything already)."""

from __future__ import annotations

import subprocess
import sys


def output_of(code: str) -> str:
    """Standard output of ``python -c code`` in a new process, stripped.

    Raises:
        subprocess.CalledProcessError: If the code fails.
    """
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    return done.stdout.strip()
