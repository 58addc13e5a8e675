"""The pick_place scenario end to end (issue 20, item 2), judged from MuJoCo.

One full run per solver (about 15 s of simulation; OSQP's, slower, is marked
``slow``). Every metric of the scenario must meet its bound: the box ends
within 5 mm and 2° of the placement target, the pads slip at most 1 mm and
5 mrad while they hold it, the touch stays within 1.5x the squeeze, the
table is not hit, the torque does not jump at the contact switches, the box
is released and the pads end 2 cm or more away, no fallback cycle, and the
energy audit stays within 0.01 J. The monitor's events name every phase, in
order, and no error.
"""

from __future__ import annotations

import os

import numpy as np
import pytest

from wbc.scenario import RunResult, load_scenario
from wbc.solvers import available_solvers

PHASES = ["approach", "guarded", "contact", "squeeze", "lift", "carry", "place", "release"]


def _run(solver: str) -> RunResult:
    if solver not in available_solvers():
        pytest.skip(f"{solver} is not installed")
    return load_scenario("pick_place")().run(solver=solver)


@pytest.fixture(scope="module")
def proxsuite_run() -> RunResult:
    return _run("proxsuite")


def _check(result: RunResult) -> None:
    failed = {m.name: (m.value, m.comparison, m.bound) for m in result.metrics if not m.ok}
    assert not failed, failed
    names = {m.name for m in result.metrics}
    for name in (
        "place_position_error",
        "place_orientation_error",
        "slip_max",
        "rotation_slip_max",
        "contact_force_peak",
        "switch_torque_jump",
        "released",
        "pad_distance_end",
        "fallback_cycles",
        "energy_audit",
    ):
        assert name in names
    assert not result.faulted, [e.line() for e in result.events if e.severity == "error"]
    kinds = [e.kind for e in result.events if e.severity == "info" and e.kind in PHASES]
    firsts = [kinds.index(k) for k in PHASES]  # every phase is announced ...
    assert firsts == sorted(firsts)  # ... in order


def test_pick_place_with_proxsuite(proxsuite_run: RunResult) -> None:
    _check(proxsuite_run)


def test_the_qp_grows_and_shrinks_with_the_contacts(proxsuite_run: RunResult) -> None:
    """Held exactly between the grasp and the release; the log's QP wrenches are zero
    before and after (no contact in the QP), non-zero while held."""
    log = proxsuite_run.log
    held = log["held"].astype(bool)
    first, last = int(np.argmax(held)), len(held) - int(np.argmax(held[::-1]))
    assert held[first:last].all() and not held[:first].any() and not held[last:].any()
    assert np.all(log["wrench_qp"][~held] == 0.0)
    assert np.all(log["wrench_qp"][held][:, :, 2] >= -1e-6)  # unilateral


@pytest.mark.slow
@pytest.mark.skipif(not os.environ.get("WBC_SLOW_TESTS"), reason="slow: set WBC_SLOW_TESTS=1")
def test_pick_place_with_osqp() -> None:
    _check(_run("osqp"))
