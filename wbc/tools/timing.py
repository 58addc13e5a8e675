"""Per-cycle timing of a closed-loop run: the figures every benchmark row shares.

A run's log holds, per cycle, the time of the rigid-body terms (``t_model``),
the after-step hooks (``t_after``), the QP assembly and solve and the whole
controller step (``t_step``); :func:`summarize_log` turns it into medians,
percentiles, the slowest cycles' parts and the real-time factor.
``pinocchio.computeAllTerms`` timed in the same run
(:func:`time_compute_all_terms`) makes the numbers comparable across machines.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from typing import Any

import numpy as np
import pinocchio as pin

from ..controller import Controller
from ..log import Log
from ..solvers import Solver, make_solver

#: The label of the default solver of :class:`~wbc.controller.QPController` (ProxSuite
#: behind the active-set shortcut), which the targets refer to.
DEFAULT_SOLVER = "default"

#: The backend behind the default solver.
DEFAULT_BACKEND = "proxsuite"

#: Timed parts of a cycle: (key, label).
PARTS = (
    ("model", "rigid-body terms (t_model)"),
    ("after", "after_step hooks (t_after)"),
    ("assembly", "QP assembly"),
    ("solve", "QP solve"),
    ("rest", "rest of Controller.step"),
    ("step", "Controller.step (t_step)"),
    ("cycle", "cycle (+ t_after + t_step)"),
)

COMPUTE_ALL_TERMS_CALLS = 2000

#: The tail of the cycle times: cycles at or above this percentile ...
TAIL_PERCENTILE = 99.0

#: ... and the parts whose medians over those cycles the table shows.
TAIL_PARTS = (
    ("model", "terms"),
    ("after", "after_step"),
    ("assembly", "assembly"),
    ("solve", "solve"),
    ("rest", "rest"),
)

Progress = Callable[[str], None]


def time_stats(seconds: np.ndarray) -> dict[str, float]:
    """Median, p90, p99 and max of per-cycle times, in µs."""
    us = 1e6 * np.asarray(seconds, dtype=float)
    if us.size == 0:
        return {k: float("nan") for k in ("median", "p90", "p99", "max")}
    p50, p90, p99 = np.percentile(us, [50, 90, 99])
    return {"median": float(p50), "p90": float(p90), "p99": float(p99), "max": float(us.max())}


def time_compute_all_terms(
    model: pin.Model, q: np.ndarray, v: np.ndarray, *, calls: int = COMPUTE_ALL_TERMS_CALLS
) -> float:
    """Median wall time [µs] of one ``pinocchio.computeAllTerms(model, data, q, v)``."""
    data = model.createData()
    for _ in range(min(100, calls)):  # warm up caches
        pin.computeAllTerms(model, data, q, v)
    times = np.empty(calls)
    clock = time.perf_counter
    for i in range(calls):
        t0 = clock()
        pin.computeAllTerms(model, data, q, v)
        times[i] = clock() - t0
    return float(1e6 * np.median(times))


def column(log: Log, key: str, dtype: type = float) -> np.ndarray:
    """Column ``key`` of ``log``, zeros for a log without it (e.g. no ``record`` hook)."""
    return log[key] if key in log else np.zeros(log.n, dtype=dtype)


def summarize_log(log: Log, *, duration: float) -> dict[str, Any]:
    """Timing, solver and real-time figures of one closed-loop log."""
    cols = {
        "model": log["t_model"],
        "after": column(log, "t_after"),
        "assembly": log["t_assembly"],
        "solve": log["t_solve"],
        "step": log["t_step"],
    }
    cols["rest"] = cols["step"] - cols["assembly"] - cols["solve"]
    cols["cycle"] = cols["model"] + cols["after"] + cols["step"]
    times = {}
    for key, _ in PARTS:
        stats = time_stats(cols[key][1:])  # warm cycles
        stats["first"] = float(1e6 * cols[key][0])
        times[key] = stats
    iterations = log["iterations"]
    shortcut = column(log, "shortcut", dtype=bool)
    wall = float(getattr(log, "wall_time", np.nan))
    # the whole loop per cycle, in means (they add up): the controller cycle, the
    # scenario's hooks, the log row, MuJoCo's step, and the rest (the loop itself,
    # the monitor, writing the torques)
    loop = {
        "cycle": cols["cycle"],
        "on_tick": column(log, "t_tick"),
        "record": column(log, "t_record"),
        "log_row": getattr(log, "row_time", np.zeros(log.n)),
        "mj_step": getattr(log, "step_time", np.zeros(log.n)),
    }
    loop_us = {k: float(1e6 * np.mean(v)) if log.n else float("nan") for k, v in loop.items()}
    loop_us["other"] = (1e6 * wall / log.n if log.n else float("nan")) - sum(loop_us.values())
    # what the slowest cycles are made of: a few more solver iterations, or
    # every part slower at once (the machine, not the controller)
    warm = cols["cycle"][1:]
    tail = warm >= np.percentile(warm, TAIL_PERCENTILE) if warm.size else warm.astype(bool)
    tail_parts = {
        key: float(1e6 * np.median(cols[key][1:][tail])) if tail.any() else float("nan")
        for key, _ in TAIL_PARTS
    }
    tail_parts["iterations"] = (
        float(np.median(iterations[1:][tail])) if tail.any() else float("nan")
    )
    return {
        "cycles": int(log.n),
        "duration": float(duration),
        "wall_time": wall,
        "real_time_factor": float(duration / wall) if wall > 0 else float("nan"),
        "loop_us": float(1e6 * wall / log.n) if log.n else float("nan"),
        "loop_parts_us": loop_us,
        # per tick: the loop a user runs but MuJoCo's step (references, controller, log row)
        "loop_except_step_us": time_stats(getattr(log, "loop_time", np.zeros(0))[1:]),
        "time_us": times,
        "iterations": {"median": float(np.median(iterations)), "max": int(iterations.max())},
        "tail": {"cycles": int(tail.sum()), "median": tail_parts},
        "residuals": {
            "primal": float(np.nanmax(log["primal_residual"])),
            "dual": float(np.nanmax(log["dual_residual"])),
            "gap": float(np.nanmax(log["duality_gap"])),
        },
        "solved_share": float(np.mean(log["success"])),
        "shortcut_share": float(np.mean(shortcut)) if log.n else float("nan"),
        "fallback_cycles": int(np.sum(log["fallback"])),
    }


def qp_dims(controller: Controller) -> dict[str, int] | None:
    assembly = getattr(controller, "last_assembly", None)
    if assembly is None:
        return None
    qp = assembly.qp
    return {"n": qp.n, "n_eq": qp.n_eq, "n_in": qp.n_in}


def cone_rows(controller: Controller) -> int | None:
    """Rows of the contact wrench cone in the last QP (``None`` without one)."""
    assembly = getattr(controller, "last_assembly", None)
    if assembly is None:
        return None
    rows = [b.rows.stop - b.rows.start for b in assembly.blocks if b.name == "contact_wrench_cone"]
    return sum(rows) if rows else None


def make_bench_solver(label: str) -> Solver:
    """The solver of a bench label: :data:`DEFAULT_SOLVER` or a backend alone."""
    if label == DEFAULT_SOLVER:
        return make_solver(DEFAULT_BACKEND)
    return make_solver(label, shortcut=False)


def make_target(
    name: str, measured: float, bound: float, comparison: str, unit: str, note: str = ""
) -> dict[str, Any]:
    ok = bool(np.isfinite(measured)) and (
        measured <= bound if comparison == "<=" else measured >= bound
    )
    return {
        "name": name,
        "measured": float(measured),
        "bound": float(bound),
        "comparison": comparison,
        "unit": unit,
        "ok": ok,
        "note": note,
    }
