"""``benchmarks/reproducibility.py``: its comparison of runs, the environment of one build."""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np
import pytest
from benchmark_scripts import load_script


def _module():
    return load_script("reproducibility")


def test_first_difference_names_the_first_tick_that_differs_in_any_bit() -> None:
    rp = _module()
    reference = np.zeros((5, 3))
    assert rp.first_difference(reference, reference.copy()) == (None, 0.0)
    other = reference.copy()
    other[3, 1] = 1e-300  # the smallest change still counts
    other[4, 0] = -2.0
    assert rp.first_difference(reference, other) == (3, 2.0)
    with pytest.raises(ValueError, match="different lengths"):
        rp.first_difference(reference, reference[:4])


def test_the_package_copy_holds_the_build_asked_for_and_no_wider_one(tmp_path: Path) -> None:
    rp = _module()
    source = tmp_path / "site" / "proxsuite"
    source.mkdir(parents=True)
    so = ".cpython-311-x86_64-linux-gnu.so"
    for name in ("__init__.py", "instructionset" + so, *(b + so for b in rp.BUILDS)):
        (source / name).write_text("")
    for build in rp.BUILDS:
        env = rp.environment_with_only(source, build, tmp_path / build)
        folder = Path(env["PYTHONPATH"].split(os.pathsep)[0])
        assert folder == tmp_path / build
        kept = {p.name.split(".")[0] for p in (folder / "proxsuite").iterdir()}
        wider = set(rp.BUILDS[: rp.BUILDS.index(build)])
        assert build in kept and "__init__" in kept and "instructionset" in kept
        assert not kept & wider
