"""Where a control cycle's time goes: the same cycles measured in four settings.

    python benchmarks/cycle_anatomy.py [--scenario lift] [--seconds 1.5] [--solver proxsuite]

1. **closed loop**: the per-part times that ``simulate`` logs (what ``wbc bench``
   reports), with MuJoCo stepping and the scenario recording between cycles;
2. **replay**: the states of that run fed again through ``State.update``,
   ``after_step``, ``on_tick`` and ``Controller.step`` of a fresh setup, with
   no MuJoCo step in between;
3. **replay with a sweep**: the same, with a 32 MB memory sweep before each
   cycle (nothing of the previous cycle is left in the caches);
4. **one state, repeated**: ``State.update`` called again and again on one
   unchanged state (the usual microbenchmark);

and, on the QPs the run assembled, the default solver (the active-set
shortcut in front of ProxSuite) and each persistent QP backend alone
(``Solver.solve``: ``update``, solve, result and KKT residuals), the backends
also without their inequality rows (a floor for their solve).

It prints medians over the cycles in µs. Numbers move with the machine by
10 to 20 % from run to run; the ratios between the settings are the point.
"""

from __future__ import annotations

import argparse
import time
from dataclasses import replace

import numpy as np

from wbc.loop import simulate
from wbc.scenario import load_scenario
from wbc.solvers import available_solvers, make_solver

SWEEP = np.zeros(4_000_000)  # 32 MB


def record(name: str, seconds: float, solver: str) -> tuple[dict, list, list]:
    """Closed loop: per-part medians [µs], the states ``(t, q, v)`` and QP copies."""
    scenario = load_scenario(name)()
    world, state, controller = scenario.setup(solver=solver, seed=0)
    states, qps = [], []

    def keep(t, state, world, controller) -> dict:  # noqa: ANN001 - simulate's callback
        states.append((t, state.q.copy(), state.v.copy()))
        qps.append(controller.last_assembly.qp.copy())
        return {}

    log = simulate(
        world, state, controller, duration=seconds, on_tick=scenario.on_tick, record=keep
    )
    parts = {
        "State.update": log["t_model"],
        "after_step": log["t_after"],
        "Controller.step": log["t_step"],
        "  QP assembly": log["t_assembly"],
        "  QP solve": log["t_solve"],
    }
    return {k: 1e6 * float(np.median(v[1:])) for k, v in parts.items()}, states, qps


def replay(name: str, states: list, solver: str, *, sweep: bool) -> dict[str, float]:
    """The recorded states through a fresh setup, no MuJoCo step in between."""
    scenario = load_scenario(name)()
    world, state, controller = scenario.setup(solver=solver, seed=0)
    times: dict[str, list[float]] = {
        k: [] for k in ("State.update", "after_step", "Controller.step")
    }
    sub: dict[str, list[float]] = {"  QP assembly": [], "  QP solve": []}
    clock = time.perf_counter
    for k, (t, q, v) in enumerate(states):
        if sweep:
            np.add(SWEEP, 1.0, out=SWEEP)
        t0 = clock()
        state.update(q, v, t)
        t1 = clock()
        if k == 0:
            controller.reset(state)
        else:
            controller.after_step(state)
        t2 = clock()
        scenario.on_tick(t, state, world)
        t3 = clock()
        controller.step(state)
        t4 = clock()
        times["State.update"].append(t1 - t0)
        times["after_step"].append(t2 - t1)
        times["Controller.step"].append(t4 - t3)
        sub["  QP assembly"].append(controller.info.t_assembly)
        sub["  QP solve"].append(controller.info.t_solve)
    return {k: 1e6 * float(np.median(v[1:])) for k, v in {**times, **sub}.items()}


def repeated_update(name: str, states: list, solver: str, calls: int = 2000) -> float:
    """Median of ``State.update`` on one unchanged state [µs]."""
    scenario = load_scenario(name)()
    _, state, _ = scenario.setup(solver=solver, seed=0)
    t, q, v = states[len(states) // 2]
    clock = time.perf_counter
    times = np.empty(calls)
    for i in range(calls):
        t0 = clock()
        state.update(q, v, t)
        times[i] = clock() - t0
    return 1e6 * float(np.median(times))


def solver_alone(qps: list, solver: str, *, shortcut: bool = False) -> float:
    """Median of ``Solver.solve`` on the recorded QPs, in order (warm-started) [µs]."""
    backend = make_solver(solver, shortcut=shortcut)
    clock = time.perf_counter
    times = []
    for qp in qps:
        t0 = clock()
        backend.solve(qp)
        times.append(clock() - t0)
    return 1e6 * float(np.median(times[1:]))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--scenario", default="lift")
    parser.add_argument("--seconds", type=float, default=1.5, help="simulated time [s]")
    parser.add_argument(
        "--solver", default="proxsuite", help="the controller's backend (behind the shortcut)"
    )
    args = parser.parse_args()

    loop, states, qps = record(args.scenario, args.seconds, args.solver)
    settings = {
        "closed loop": loop,
        "replay": replay(args.scenario, states, args.solver, sweep=False),
        "replay + sweep": replay(args.scenario, states, args.solver, sweep=True),
    }
    print(f"{args.scenario} with {args.solver}, {len(states)} cycles; medians [µs]")
    print(f"{'part':<18}" + "".join(f"{name:>16}" for name in settings))
    for part in loop:
        print(f"{part:<18}" + "".join(f"{s[part]:16.1f}" for s in settings.values()))
    print(
        f"State.update on one unchanged state, repeated: "
        f"{repeated_update(args.scenario, states, args.solver):.1f}"
    )
    persistent = [s for s in ("proxsuite", "osqp", "daqp") if s in available_solvers()]
    print(
        f"Solver.solve on the recorded QPs: {args.solver} behind the shortcut "
        f"{solver_alone(qps, args.solver, shortcut=True):.1f}; alone: "
        + ", ".join(f"{s} {solver_alone(qps, s):.1f}" for s in persistent)
    )
    # a floor: the same problems with no inequality row at all
    bare = [replace(qp, C=qp.C[:0], l=qp.l[:0], u=qp.u[:0]) for qp in qps]
    print(
        "... and without their inequality rows: "
        + ", ".join(f"{s} {solver_alone(bare, s):.1f}" for s in persistent)
    )


if __name__ == "__main__":
    main()
