"""The cliff rows of the benchmark: what a user's change costs the cycle.

Two ways a user changes the ``lift`` stack: one more task written in NumPy
(``python_task``) and the settings assigned every tick
(``settings_every_tick``). Each is timed against the plain stack, the three
loops advancing one tick each in turn (:func:`wbc.loop.simulate_interleaved`)
so that a drifting machine slows each alike; a ratio of 1 means the change
costs only its own arithmetic.
"""

from __future__ import annotations

import time
from typing import Any

import numpy as np

from ..controller import Controller
from ..loop import simulate_interleaved
from ..scenario import load_scenario
from ..state import State
from ..task import Objective, Task
from .timing import DEFAULT_SOLVER, column, make_bench_solver, make_target, time_stats

TARGET_CLIFF_RATIO = 1.2


class _NumPyTask(Task):
    """A user's task in NumPy: damping of the object's spin, ``ω̇ = −d ω`` (the
    task of ``examples/custom_task.py``), for the ``python_task`` cliff row."""

    name = "numpy_spin_damping"

    def __init__(self, damping: float = 5.0) -> None:
        super().__init__(weight=0.1)
        self.damping = damping  # [1/s]

    def compute(self, ctx: Any) -> Objective:
        state, layout = ctx.state, ctx.layout
        A = np.zeros((3, layout.n))
        A[:, layout.qdd] = state.J_object[3:]
        return Objective(A, -self.damping * state.v_object[3:] - state.a_object_drift[3:], 0.1)


def _assign_settings(controller: Controller) -> None:
    """Assign the stack's stiffness, damping ratio and squeeze their own values
    (what a user's schedule does every tick)."""
    for task in getattr(controller, "tasks", ()):
        if hasattr(task, "K_target") and hasattr(task, "set_stiffness"):
            K = task.K_target
            task.set_stiffness(K[:3, :3].copy(), K[3:, 3:].copy())
        if hasattr(task, "damping_ratio"):
            task.damping_ratio = float(task.damping_ratio)
        if hasattr(task, "squeeze"):
            task.squeeze = float(task.squeeze)


def _setup(kind: str, seed: int) -> dict[str, Any]:
    """The ``lift`` loop of one cliff row: :func:`~wbc.loop.simulate_interleaved`'s entry."""
    scenario = load_scenario("lift")()
    world, state, controller = scenario.setup(solver=make_bench_solver(DEFAULT_SOLVER), seed=seed)
    on_tick = scenario.on_tick
    if kind == "python_task":
        controller.tasks.append(_NumPyTask())  # type: ignore[attr-defined]
    elif kind == "settings_every_tick":

        def on_tick(t: float, state: State, world: Any) -> None:
            scenario.on_tick(t, state, world)
            _assign_settings(controller)

    return dict(
        world=world, state=state, controller=controller, on_tick=on_tick, record=scenario.record
    )


def bench_cliffs(*, duration: float, seed: int = 0) -> dict[str, Any]:
    """The cycle of ``lift`` with the default solver, plain and in the two ways a
    user changes it: one more task written in NumPy (``python_task``) and the
    settings assigned every tick (``settings_every_tick``).

    Each ratio is the changed cycle's median over the plain one's, the NumPy
    task's own cost (its ``add_to`` timed alone on the run's last tick) added
    to the plain cycle: ``1.0`` means a change costs only its own arithmetic.
    """
    kinds = ("plain", "python_task", "settings_every_tick")
    loops = [_setup(kind, seed) for kind in kinds]
    # the three advance tick by tick in turn: a drifting machine slows each alike
    logs = simulate_interleaved(loops, duration=duration)
    cycles = {
        kind: (log["t_model"] + column(log, "t_after") + log["t_step"])[1:]
        for kind, log in zip(kinds, logs, strict=True)
    }
    with_task = loops[kinds.index("python_task")]
    controller, state = with_task["controller"], with_task["state"]
    ctx = controller.formulation.context(state, controller.dt)  # type: ignore[attr-defined]
    task = controller.tasks[-1]  # type: ignore[attr-defined]
    H, g = np.zeros((ctx.layout.n, ctx.layout.n)), np.zeros(ctx.layout.n)
    own = np.empty(2000)
    for i in range(own.size):
        t0 = time.perf_counter()
        task.add_to(ctx, H, g)
        own[i] = time.perf_counter() - t0
    own_us = float(1e6 * np.median(own))
    out: dict[str, Any] = {}
    for kind in kinds:
        stats = time_stats(cycles[kind])
        out[kind] = {"cycle_median_us": stats["median"], "cycle_p99_us": stats["p99"]}
    base = out["plain"]["cycle_median_us"]
    out["python_task"]["own_cost_us"] = own_us
    out["python_task"]["ratio"] = out["python_task"]["cycle_median_us"] / (base + own_us)
    out["settings_every_tick"]["ratio"] = out["settings_every_tick"]["cycle_median_us"] / base
    return out


def cliff_targets(cliffs: dict[str, Any]) -> list[dict[str, Any]]:
    """The cliff rows' ratios against :data:`TARGET_CLIFF_RATIO`."""
    return [
        make_target(f"cliff: {key}", cliffs[key]["ratio"], TARGET_CLIFF_RATIO, "<=", "x")
        for key in ("python_task", "settings_every_tick")
        if key in cliffs
    ]
