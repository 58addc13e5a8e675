"""Shared fixtures: the dual-arm model and the grasp scene of the scenarios.

``scenarios/`` is not a package; its folder goes on ``sys.path`` so that the
tests build exactly the scene the scenarios run (``_grasp.ASSET``,
``GraspScenario.setup``).

Every :class:`~wbc.controller.QPController` the tests build without a
``deadline`` gets none (``math.inf``) instead of its control period: the
solve's 1 ms CPU budget is the one input of a closed loop that depends on the
machine (a loaded host stretches a thread's CPU time: a CI run once failed on
two overruns by a solve that takes 0.2 ms here), and timing belongs to the
benchmarks. Tests of the deadline give budgets of their own, or are marked
``solve_deadline`` to keep the default.
"""

from __future__ import annotations

import functools
import math
import os
from pathlib import Path

# Compiled kernels index without bounds checks in production; the tests turn
# the checks on (before numba is imported), so an out-of-bounds write raises
# IndexError instead of corrupting the heap. Numba's on-disk cache does not
# key on that flag, so the checked builds get a cache of their own.
os.environ.setdefault("NUMBA_BOUNDSCHECK", "1")
os.environ.setdefault(
    "NUMBA_CACHE_DIR", str(Path(__file__).resolve().parents[1] / ".pytest_cache" / "numba")
)

# first: MUJOCO_GL and BLAS threads, as `import wbc` sets them
import wbc._env  # noqa: F401, E402  # isort: skip

# isort: split

import sys
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
import pytest

SCENARIOS = Path(__file__).resolve().parents[1] / "scenarios"
if str(SCENARIOS) not in sys.path:
    sys.path.insert(0, str(SCENARIOS))

import _grasp  # noqa: E402
from wbc.controller import QPController  # noqa: E402
from wbc.model import RobotModel  # noqa: E402
from wbc.scenario import load_scenario  # noqa: E402
from wbc.state import State  # noqa: E402
from wbc.world import MujocoWorld  # noqa: E402

_default_deadline_init = QPController.__init__


@functools.wraps(_default_deadline_init)
def _init_with_test_deadline(self, *args, deadline=None, **kwargs):  # noqa: ANN001, ANN002, ANN003
    _default_deadline_init(
        self, *args, deadline=math.inf if deadline is None else deadline, **kwargs
    )


QPController.__init__ = _init_with_test_deadline  # session-wide: module fixtures too


@pytest.fixture(autouse=True)
def _solve_deadline(request: pytest.FixtureRequest, monkeypatch: pytest.MonkeyPatch) -> None:
    """The library's default deadline (the control period) in tests marked ``solve_deadline``."""
    if request.node.get_closest_marker("solve_deadline") is not None:
        monkeypatch.setattr(QPController, "__init__", _default_deadline_init)


@pytest.fixture(scope="session")
def robot() -> RobotModel:
    """The dual-arm + box model of the scenarios, straight from the MJCF (no edits)."""
    return RobotModel.from_mjcf(_grasp.ASSET)


@dataclass
class GraspScene:
    """The lift scenario at its initial grasp: world, grasped state, QP controller.

    The squeeze setpoint is the scenario's holding value (30 N), not the 0 N
    at which its ramp starts: with 0 N the friction cones bind and the object
    impedance task is not satisfiable (the QP lets the box sag onto the table).
    """

    scenario: _grasp.GraspScenario
    world: MujocoWorld
    state: State
    controller: QPController

    @property
    def robot(self) -> RobotModel:
        return self.state.robot

    def run(self, steps: int, controller: QPController | None = None) -> None:
        """Closed loop for ``steps`` control cycles in MuJoCo (state measured after each)."""
        controller = self.controller if controller is None else controller
        for _ in range(steps):
            tau = controller.step(self.state)
            assert not controller.info.fallback, controller.info.reason
            self.world.write(tau)
            self.world.advance()
            q, v = self.scenario.object_state.estimate(self.world.read(), self.state.grasp)
            self.state.update(q, v, self.world.time)
            controller.after_step(self.state)


def make_grasp_scene() -> GraspScene:
    scenario = load_scenario("lift")()
    world, state, controller = scenario.setup(solver="proxsuite", seed=0)
    scenario.internal.set_squeeze(scenario.params["squeeze"])
    controller.reset(state)
    return GraspScene(scenario, world, state, controller)


@pytest.fixture(scope="session")
def new_grasp_scene() -> Callable[[], GraspScene]:
    """Factory of fresh scenes, for tests that step or otherwise mutate them."""
    return make_grasp_scene


@pytest.fixture(scope="module")
def grasp_scene() -> GraspScene:
    """One scene per module; tests must not step it or change its state."""
    return make_grasp_scene()


@pytest.fixture(scope="module")
def grasp_state(grasp_scene: GraspScene) -> State:
    """The State at the initial grasp (``v = 0``, both pads grasping); read only."""
    assert np.all(grasp_scene.state.v == 0.0)
    return grasp_scene.state
