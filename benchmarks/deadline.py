"""Cycle time of the QP controller on adversarial problems, against its deadline.

Usage: ``python benchmarks/deadline.py [--cycles 200] [--deadline 1e-3]``

For each backend (proxsuite, osqp) and each problem, the lift scene's grasp
is stepped in MuJoCo for ``--cycles`` control cycles and every cycle's
:meth:`Controller.step` is timed, as wall time (``t_step``) and as the
thread's CPU time (the deadline's clock, :data:`wbc.solvers.base.cpu_clock`):

- ``normal``: the scenario's stack;
- ``infeasible``: plus a 10 kN minimum normal force per pad (no solution);
- ``nan``: the assembled ``g`` gets a NaN each cycle (refused before the solver);
- ``stiff``: object stiffness 1e12 N/m and N·m/rad with the target 1 cm off
  (through the Python API; the CLI refuses such values);
- ``nan_backend``: the NaN problem handed to the backend itself (the
  controller's data check bypassed), to bound the backend alone.

It prints the maxima and checks ``CPU time ≤ 2 × deadline + margin`` with a
margin of 1 ms for the assembly and the fallback (about 0.1 ms each when the
machine is idle; the first cycle of a backend, which sets up its workspace,
is reported apart). The wall time is reported, not checked: on a shared
machine it includes preemption by other processes.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "scenarios"))

from wbc.constraints import NormalForceLimits  # noqa: E402
from wbc.controller import QPController  # noqa: E402
from wbc.scenario import load_scenario  # noqa: E402
from wbc.solvers import make_solver  # noqa: E402
from wbc.solvers.base import cpu_clock  # noqa: E402

PROBLEMS = ("normal", "infeasible", "nan", "stiff", "nan_backend")


def run(backend: str, problem: str, cycles: int, deadline: float) -> tuple[np.ndarray, ...]:
    """Wall and CPU time of each step [s], and its fallback flags."""
    params = {}
    if problem == "stiff":
        params = {"stiffness_translational": 1e12, "stiffness_rotational": 1e12}
    scenario = load_scenario("lift")()
    scenario.params.update(params)  # past the parameters' ranges, as the Python API allows
    world, state, base = scenario.setup(solver=backend, seed=0)
    scenario.internal.set_squeeze(scenario.params["squeeze"])
    constraints = list(base.constraints)
    if problem == "infeasible":
        constraints.append(NormalForceLimits(1e4))
    controller = QPController(
        base.robot, base.tasks, constraints, solver=make_solver(backend), deadline=deadline
    )
    if problem == "stiff":
        scenario.set_reference(scenario.initial_object.translation + np.array([0, 0, 0.01]))
    if problem in ("nan", "nan_backend"):
        assemble = controller.formulation.assemble

        def poisoned(*args, **kwargs):  # noqa: ANN002, ANN003, ANN202
            assembly = assemble(*args, **kwargs)
            assembly.qp.g[2] = np.nan
            return assembly

        controller.formulation.assemble = poisoned
        if problem == "nan_backend":  # the backend alone: no data check
            import wbc.controller as module

            module.data_fault = lambda *a: 0
    controller.reset(state)
    wall, cpu, fallback = np.zeros(cycles), np.zeros(cycles), np.zeros(cycles, dtype=bool)
    for k in range(cycles):
        t0, c0 = time.perf_counter(), cpu_clock()
        tau = controller.step(state)
        cpu[k], wall[k] = cpu_clock() - c0, time.perf_counter() - t0
        fallback[k] = controller.info.fallback
        world.write(tau)
        world.advance()
        state.update(*world.read(), world.time)
        controller.after_step(state)
    if problem == "nan_backend":
        import wbc.controller as module
        from wbc.solvers.base import data_fault

        module.data_fault = data_fault
    return wall, cpu, fallback


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--cycles", type=int, default=200)
    parser.add_argument("--deadline", type=float, default=1e-3)
    args = parser.parse_args()
    bound = 2 * args.deadline + 1e-3
    ok = True
    print(f"deadline {1e3 * args.deadline:g} ms; bound on CPU time {1e3 * bound:g} ms")
    print(f"{'backend':<10} {'problem':<12} {'fallback':>8} {'cpu max':>9} {'cpu 1st':>9} "
          f"{'wall max':>9} {'wall p50':>9}  [ms]")  # fmt: skip
    for backend in ("proxsuite", "osqp"):
        for problem in PROBLEMS:
            wall, cpu, fallback = run(backend, problem, args.cycles, args.deadline)
            worst = cpu[1:].max()
            ok &= bool(worst <= bound)
            print(
                f"{backend:<10} {problem:<12} {int(fallback.sum()):>8} {1e3 * worst:>9.3f} "
                f"{1e3 * cpu[0]:>9.3f} {1e3 * wall[1:].max():>9.3f} "
                f"{1e3 * np.median(wall):>9.3f}  {'ok' if worst <= bound else 'OVER'}",
                flush=True,
            )
    return 0 if ok else 1


if __name__ == "__main__":
    raise SystemExit(main())
