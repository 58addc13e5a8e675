"""``benchmarks/metric_digits.py``: a change's metrics against the values its base gave."""

from __future__ import annotations

import math
import subprocess
import sys
from pathlib import Path

import pytest
from benchmark_scripts import BENCHMARKS, load_script


def _module():
    return load_script("metric_digits")


def test_a_value_counts_as_unchanged_when_it_is_near_any_value_the_base_gave() -> None:
    md = _module()
    base = [{"a": 1.0, "b": math.nan}, {"a": 1.0 + 7.5e-9, "b": math.nan}]
    change = [{"a": 1.0 + 7.5e-9, "b": math.nan}]
    (a, distance_a, ok_a), (b, _, ok_b) = md.compare(base, change, 1e-9)
    assert (a, ok_a, b, ok_b) == ("a", True, "b", True)
    assert distance_a == 0.0
    [(_, distance, ok), _] = md.compare(base, [{"a": 1.0 + 3e-9, "b": math.nan}], 1e-9)
    assert not ok and distance == pytest.approx(3e-9, rel=1e-3)
    [_, (_, _, ok)] = md.compare(base, [{"a": 1.0, "b": 0.5}], 1e-9)  # NaN only equals NaN
    assert not ok


def test_metric_values_of_a_run_and_of_a_comparison() -> None:
    md = _module()
    run = {"metrics": {"slip_max": {"value": 0.1, "ok": True}}}
    assert md.metric_values(run) == {"slip_max": 0.1}
    compare = {"runs": [{"controller": "qp", "metrics": {"slip_max": {"value": 0.2}}}]}
    assert md.metric_values(compare) == {"qp/slip_max": 0.2}


def test_a_missing_interpreter_is_refused_before_any_run(
    capsys: pytest.CaptureFixture[str],
) -> None:
    md = _module()
    with pytest.raises(SystemExit) as info:
        md.main(["--base", "/no/such/python", "--python", sys.executable])
    assert info.value.code == 2
    assert "no Python interpreter at '/no/such/python'" in capsys.readouterr().err


def test_generic_proxsuite_env_makes_an_interpreter_load_the_generic_build(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    pytest.importorskip("proxsuite")
    monkeypatch.syspath_prepend(str(BENCHMARKS))  # the script's sibling, reproducibility.py
    env = _module().generic_proxsuite_env(sys.executable, tmp_path)
    code = "import proxsuite; print(proxsuite._submodule.__name__)"
    done = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True)
    assert done.stdout.strip() == "proxsuite.proxsuite_pywrap", done.stderr
