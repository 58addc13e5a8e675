"""Is a run bitwise reproducible? The same scenario, run again in one process, per ProxSuite build.

ProxSuite's wheel holds three builds of its bindings: AVX-512, AVX2 and a
generic one, and it loads the widest the CPU has. Eigen, inside it, sums a
vector in SIMD packets after a scalar head that runs up to the first address
aligned to a packet (64 bytes for AVX-512, 32 for AVX2). ProxSuite's own
work arrays are not allocated on that boundary, so where the heap hands it
memory decides where the packets start, and so the order of the sums: two
runs of the same code from the same state can give solutions that differ in
their last digits (about 1e-13 N·m on lift's torques), which the closed loop
then carries into every later tick. Aligning the QP's arrays before they are
handed to ProxSuite does not change this (tried: 64-byte aligned copies still
differ), since the sums run on ProxSuite's copies.

This script shows it. For each build this machine can run, it starts a
process that loads only that build (a copy of the ``proxsuite`` package
without the wider ones, first on ``PYTHONPATH``), runs the scenario
``--runs + 1`` times there with ``deadline="none"`` (no solve budget: the
iteration caps of time-sliced solves come from measured CPU time), moving
the heap between runs, and compares each run's torques with the first run's,
bit for bit::

    python benchmarks/reproducibility.py [--scenario lift] [--runs 6] [--duration 1.0]

It prints, per build, how many runs differed, the first tick that did and
the largest torque difference. Exit status 0 when it ran; it judges nothing.
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np

#: ProxSuite's binding modules, widest first (the order its ``__init__`` tries them).
BUILDS = ("proxsuite_pywrap_avx512", "proxsuite_pywrap_avx2", "proxsuite_pywrap")


def first_difference(reference: np.ndarray, other: np.ndarray) -> tuple[int | None, float]:
    """First row (tick) at which ``other`` differs from ``reference`` in any bit, and
    the largest absolute difference; ``(None, 0.0)`` when they are identical."""
    if reference.shape != other.shape:
        raise ValueError(f"runs of different lengths: {reference.shape} and {other.shape}")
    differs = np.any(reference != other, axis=tuple(range(1, reference.ndim)))
    ticks = np.flatnonzero(differs)
    if not ticks.size:
        return None, 0.0
    return int(ticks[0]), float(np.max(np.abs(reference - other)))


def environment_with_only(source: Path, build: str, destination: Path) -> dict[str, str]:
    """This process's environment, in which Python loads ProxSuite's ``build``: a copy of
    the ``proxsuite`` package folder ``source`` in ``destination``, without the builds
    wider than ``build``, first on ``PYTHONPATH``."""
    wider = BUILDS[: BUILDS.index(build)]
    shutil.copytree(
        source,
        destination / "proxsuite",
        ignore=lambda _, names: [n for n in names if n.split(".")[0] in wider],
    )
    paths = [str(destination), *filter(None, [os.environ.get("PYTHONPATH")])]
    return dict(os.environ, PYTHONPATH=os.pathsep.join(paths))


def run_in_this_process(scenario: str, runs: int, duration: float) -> dict:
    """The child's part: ``runs + 1`` runs here, each compared with the first."""
    import proxsuite

    from wbc.loop import simulate
    from wbc.scenario import load_scenario

    sizes = np.random.default_rng()  # unseeded: each run meets the heap in another state

    def torques() -> np.ndarray:
        sc = load_scenario(scenario)(deadline="none")
        world, state, controller = sc.setup(solver="proxsuite", seed=0)
        heap = [np.empty(n) for n in sizes.integers(1, 64, sizes.integers(1, 32))]  # noqa: F841
        log = simulate(
            world, state, controller, duration=duration, on_tick=sc.on_tick, record=sc.record
        )
        return log["tau"].copy()

    reference = torques()
    differences = [first_difference(reference, torques()) for _ in range(runs)]
    return {"build": proxsuite._submodule.__name__.split(".")[-1], "runs": differences}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--scenario", default="lift")
    parser.add_argument("--runs", type=int, default=6, help="runs compared with the first")
    parser.add_argument("--duration", type=float, default=1.0, help="simulated time [s]")
    parser.add_argument("--child", action="store_true", help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.runs < 1 or not args.duration > 0:
        parser.error(f"--runs must be >= 1 and --duration > 0, got {args.runs}, {args.duration}")
    if args.child:
        print(json.dumps(run_in_this_process(args.scenario, args.runs, args.duration)))
        return
    from wbc.exceptions import ConfigurationError
    from wbc.scenario import load_scenario

    try:
        load_scenario(args.scenario)
    except ConfigurationError as exc:
        parser.error(str(exc))

    import proxsuite

    source = Path(proxsuite.__file__).resolve().parent
    try:  # x86 wheels only; elsewhere ProxSuite has the generic build alone
        from proxsuite import instructionset

        wide = (instructionset.has_AVX512F(), instructionset.has_AVX2())
    except ImportError:
        wide = (False, False)
    runnable = dict(zip(BUILDS, (*wide, True), strict=True))
    present = {path.name.split(".")[0] for path in source.iterdir()}
    print(
        f"{args.scenario}, {args.runs} runs after a first one, {args.duration:g} s each, "
        "deadline=none; torques compared bit for bit with the first run's"
    )
    print(f"{'ProxSuite build':<26}{'runs that differ':>18}{'first tick':>12}{'max |dtau|':>14}")
    for build in BUILDS:
        if build not in present or not runnable[build]:
            print(f"{build:<26}{'(not in this wheel or not on this CPU)':>44}")
            continue
        with tempfile.TemporaryDirectory() as folder:
            env = environment_with_only(source, build, Path(folder))
            child = subprocess.run(
                [sys.executable, __file__, "--child", "--scenario", args.scenario,
                 "--runs", str(args.runs), "--duration", str(args.duration)],
                env=env, capture_output=True, text=True, check=True,
            )  # fmt: skip
        report = json.loads(child.stdout.splitlines()[-1])
        if report["build"] != build:
            raise RuntimeError(f"the child loaded {report['build']}, not {build}")
        differ = [(tick, size) for tick, size in report["runs"] if tick is not None]
        first = min((tick for tick, _ in differ), default=None)
        largest = max((size for _, size in differ), default=0.0)
        print(
            f"{build:<26}{f'{len(differ)} of {args.runs}':>18}"
            f"{'-' if first is None else str(first):>12}{largest:>14.2g}"
        )


if __name__ == "__main__":
    main()
