"""How much of a closed-loop control cycle is compiled code, and how much the Python around it.

    python benchmarks/compiled_share.py [--scenario lift] [--seconds 3] [--solver proxsuite]

Runs the scenario closed loop (``simulate``, as ``wbc run``) with every
compiled kernel that the cycle calls from Python (those imported by a
``wbc`` module) and Pinocchio's ``computeAllTerms`` and
``updateFramePlacements`` wrapped in a timer. It
prints, per callee, the calls per cycle and the median time of one call
(dispatch included), then the sum of those medians against the median
cycle (``t_model + t_after + t_step``): what is left is the Python between
the compiled calls. The timers themselves add about 0.1 µs a call, which the
sum includes; ``on_tick`` and ``record`` are outside the cycle and their
calls are not counted.
"""

from __future__ import annotations

import argparse
import collections
import sys
import time

import numpy as np
import pinocchio as pin
from numba.core.registry import CPUDispatcher

from wbc.loop import simulate
from wbc.scenario import load_scenario

Timings = collections.defaultdict[str, list[float]]


def _timed(func, key: str, times: Timings, inside: list[bool]):  # noqa: ANN001, ANN202
    def call(*args, **kwargs):  # noqa: ANN002, ANN003, ANN202
        if not inside[0]:
            return func(*args, **kwargs)
        t0 = time.perf_counter()
        out = func(*args, **kwargs)
        times[key].append(time.perf_counter() - t0)
        return out

    return call


def measure(name: str, seconds: float, solver: str) -> tuple[dict[str, tuple[float, float]], float]:
    """Per callee ``(calls per cycle, median µs)`` and the median cycle [µs]."""
    times: Timings = collections.defaultdict(list)
    inside = [False]  # only calls made inside the cycle are timed
    scenario = load_scenario(name)()  # imports the tasks and constraints it uses
    world, state, controller = scenario.setup(solver=solver, seed=0)
    modules = [
        module
        for key, module in list(sys.modules.items())
        if key.startswith("wbc") and key != "wbc.jit" and module is not None
    ]
    for module in modules:
        for attr, value in list(vars(module).items()):
            if isinstance(value, CPUDispatcher):
                setattr(module, attr, _timed(value, attr, times, inside))
    import wbc.state

    for attr in ("computeAllTerms", "updateFramePlacements"):
        setattr(wbc.state.pin, attr, _timed(getattr(pin, attr), attr, times, inside))

    def switch(func, before: bool, after: bool):  # noqa: ANN001, ANN202
        def call(*args):  # noqa: ANN002, ANN202
            inside[0] = before
            out = func(*args)
            inside[0] = after
            return out

        return call

    # a loop: read, State.update, after_step, on_tick, step | write, record, advance
    world.write = switch(world.write, False, False)  # type: ignore[method-assign]
    world.advance = switch(world.advance, False, True)  # type: ignore[method-assign]
    on_tick = switch(scenario.on_tick, False, True)
    # the first cycle's reset primes the controller (a solve of its own): not a cycle's
    controller.reset = switch(controller.reset, False, True)  # type: ignore[method-assign]
    inside[0] = True
    log = simulate(
        world, state, controller, duration=seconds, on_tick=on_tick, record=scenario.record
    )
    inside[0] = False
    cycles = log.n
    parts = {
        key: (len(values) / cycles, 1e6 * float(np.median(values)))
        for key, values in times.items()
        if values
    }
    cycle = (log["t_model"] + log["t_after"] + log["t_step"])[1:]
    return parts, 1e6 * float(np.median(cycle))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--scenario", default="lift")
    parser.add_argument("--seconds", type=float, default=3.0)
    parser.add_argument("--solver", default="proxsuite")
    args = parser.parse_args()
    parts, cycle = measure(args.scenario, args.seconds, args.solver)
    print(f"{args.scenario} with {args.solver}, closed loop; medians [µs]")
    print(f"{'compiled call':28s} {'per cycle':>9s} {'median':>8s}")
    total = 0.0
    for key, (per_cycle, median) in sorted(parts.items(), key=lambda kv: -kv[1][0] * kv[1][1]):
        total += per_cycle * median
        print(f"{key:28s} {per_cycle:9.3f} {median:8.2f}")
    calls = sum(per_cycle for per_cycle, _ in parts.values())
    print(
        f"{calls:.0f} compiled calls a cycle, {total:.1f} µs in all; cycle median {cycle:.1f} µs, "
        f"so {cycle - total:.1f} µs ({100 * (1 - total / cycle):.0f} %) is the Python between them"
    )


if __name__ == "__main__":
    main()
