"""``wbc compare``: every controller that applies to a scenario, side by side.

A scenario lists the controllers it can run in the choices of its
``controller`` parameter (the box scenarios: the QP, the constrained
operational-space law and the decentralized impedance of
:mod:`wbc.baselines`); a scenario without that parameter runs only its own.
Each controller runs the same schedule from the same initial state; the table
shows, per controller, computed from the run's log (MuJoCo measurements):

===================  =========================================================
column               meaning
===================  =========================================================
scenario metrics     the scenario's own metrics that are not listed below
                     (``lift``: height and tracking error [mm]; ``push``:
                     rendered stiffness errors [%])
``slip``             ``slip_max`` [mm]: largest tangential pad–object slip
``cone``             ``cone_margin_min`` [-]: smallest cone margin while holding
``squeeze``          ``squeeze_error_max`` [%]
``internal``         peak unwanted internal wrench [N, N·m mixed norm]: largest
                     ``‖E_rᵀ λ‖`` while holding, with ``λ`` the measured pad
                     wrenches (contact frames) and ``E_r`` the five non-squeeze
                     internal directions of the grasp (two shears, three
                     opposing moments, :func:`wbc.grasp.internal_wrench_basis`),
                     which every controller should keep at zero
``tau_viol``         cycles in which the law's torque exceeded a limit (before
                     clipping or the safe fallback) / largest excess [N·m]
``energy``           ``energy_audit`` [J]: energy put into the storage beyond
                     the tank's budget (≤ 0.01 passes)
``cycle``            median ``t_model + t_after + t_step`` [µs]: rigid-body
                     terms, the controller's after-step hooks and its step
``ok``               metrics within bounds / metrics
===================  =========================================================
"""

from __future__ import annotations

import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ..exceptions import ConfigurationError
from ..grasp import internal_wrench_basis
from ..log import Log
from ..loop import simulate
from ..metrics import Metric
from ..scenario import Scenario, check_duration, load_scenario

#: Metrics shown in their own columns (the rest of a scenario's metrics come first).
COMMON = (
    "slip_max",
    "cone_margin_min",
    "squeeze_error_max",
    "torque_ratio_max",
    "torque_limit_excess",
    "qp_solved",
    "fallback_cycles",
    "tank_min",
    "energy_audit",
    "nan_count",
)


@dataclass
class ControllerRun:
    """One controller's run of the scenario.

    Attributes:
        controller: Controller name (a choice of the ``controller`` parameter).
        metrics: The scenario's metrics of the run.
        columns: The table's values (see the module doc).
        wall_time: Wall-clock time of the run [s].
        error: Why the run could not be made (then ``metrics`` is empty).
    """

    controller: str
    metrics: list[Metric] = field(default_factory=list)
    columns: dict[str, float] = field(default_factory=dict)
    wall_time: float = 0.0
    error: str = ""

    @property
    def ok(self) -> bool:
        """Whether the run was made and every metric met its bound."""
        return not self.error and all(m.ok for m in self.metrics)

    def as_dict(self) -> dict[str, Any]:
        return {
            "controller": self.controller,
            "ok": self.ok,
            "passed": sum(m.passed for m in self.metrics),
            "total": sum(m.applicable for m in self.metrics),
            "failed": [m.name for m in self.metrics if m.failed],
            "not_applicable": [m.name for m in self.metrics if not m.applicable],
            "columns": self.columns,
            "metrics": {m.name: m.as_dict() for m in self.metrics},
            "wall_time": self.wall_time,
            "error": self.error,
        }


def applicable_controllers(cls: type[Scenario]) -> tuple[str, ...]:
    """Controllers a scenario can run: its ``controller`` choices, else ``("default",)``."""
    for p in cls.parameters:
        if p.name == "controller":
            return tuple(p.choices) if p.choices else (str(p.default),)
    return ("default",)


def internal_peak(log: Log, basis_rest: np.ndarray, hold: np.ndarray) -> float:
    """Largest ``‖E_rᵀ λ_measured‖`` over the ``hold`` cycles (NaN if none)."""
    if "wrench_measured" not in log or not np.any(hold):
        return float("nan")
    lam = log["wrench_measured"][hold].reshape(int(np.sum(hold)), -1)
    if lam.shape[1] != basis_rest.shape[0]:
        return float("nan")
    return float(np.max(np.linalg.norm(lam @ basis_rest, axis=1)))


def run_controller(
    cls: type[Scenario],
    controller: str,
    *,
    overrides: Mapping[str, Any] | None = None,
    duration: float | None = None,
    solver: str = "proxsuite",
    seed: int = 0,
) -> ControllerRun:
    """Run ``cls`` with ``controller`` and compute its table row.

    Raises:
        ConfigurationError: On a bad parameter, solver or duration.
    """
    params = dict(overrides or {})
    if controller != "default":
        params["controller"] = controller
    scenario = cls(**params)
    duration = check_duration(scenario.default_duration if duration is None else duration)
    world, state, law = scenario.setup(solver=solver, seed=seed)
    basis_rest = internal_wrench_basis(state.G).rest if len(state.grasp) >= 2 else None
    wall0 = time.perf_counter()
    log = simulate(
        world,
        state,
        law,
        duration=duration,
        on_tick=scenario.on_tick,
        record=scenario.record,
    )
    wall = time.perf_counter() - wall0
    metrics = scenario.metrics(log)
    values = {m.name: m.value for m in metrics}
    columns: dict[str, float] = {m.name: m.value for m in metrics if m.name not in COMMON}
    hold, _ = scenario.holding(log)
    clipped = log["clipped"]
    columns.update(
        slip=values.get("slip_max", np.nan),
        cone=values.get("cone_margin_min", np.nan),
        squeeze=values.get("squeeze_error_max", np.nan),
        internal=internal_peak(log, basis_rest, hold) if basis_rest is not None else np.nan,
        tau_viol=float(np.sum(clipped > 0)),
        tau_excess=float(np.max(clipped)),
        energy=values.get("energy_audit", np.nan),
        cycle_us=1e6 * float(np.median(log["t_model"] + log["t_after"] + log["t_step"])),
    )
    return ControllerRun(controller, metrics, columns, wall)


def compare(
    scenario: str,
    *,
    controllers: Sequence[str] | None = None,
    overrides: Mapping[str, Any] | None = None,
    duration: float | None = None,
    solver: str = "proxsuite",
    seed: int = 0,
    progress: Callable[[str], None] | None = None,
) -> dict[str, Any]:
    """Run every applicable controller (or ``controllers``) on ``scenario``.

    Args:
        scenario: Scenario name or script path.
        controllers: Subset to run (default: all that apply).
        overrides: Scenario parameters (the same for every controller); a
            ``controller`` entry restricts the comparison to that controller.
        duration: Simulated time per run [s] (default: the scenario's).
        solver: QP backend of the QP controller.
        seed: Random seed.
        progress: Called with a line before each run.

    Returns:
        JSON-friendly report: scenario, settings, column units and one entry
        per controller (:meth:`ControllerRun.as_dict`).

    Raises:
        ConfigurationError: On an unknown scenario, controller or parameter.
    """
    cls = load_scenario(scenario)
    available = applicable_controllers(cls)
    overrides = dict(overrides or {})
    if "controller" in overrides:  # --set controller=NAME: compare just that one
        controllers = [*(controllers or ()), str(overrides.pop("controller"))]
    chosen = tuple(controllers) if controllers else available
    unknown = [c for c in chosen if c not in available]
    if unknown:
        raise ConfigurationError(
            f"controller(s) {unknown} do not apply to {cls.name!r}; it runs {list(available)}"
        )
    runs = []
    for name in chosen:
        if progress is not None:
            progress(f"running {cls.name} with {name} ...")
        runs.append(
            run_controller(
                cls, name, overrides=overrides, duration=duration, solver=solver, seed=seed
            )
        )
    return {
        "scenario": cls.name,
        "duration": duration if duration is not None else cls(**(overrides or {})).default_duration,
        "solver": solver,
        "seed": seed,
        "overrides": dict(overrides or {}),
        "units": {
            "slip": "mm",
            "cone": "-",
            "squeeze": "%",
            "internal": "N (N·m)",
            "tau_viol": "cycles",
            "tau_excess": "N·m",
            "energy": "J",
            "cycle_us": "µs",
        },
        "runs": [r.as_dict() for r in runs],
    }


def format_compare(report: Mapping[str, Any]) -> str:
    """The comparison table of a :func:`compare` report."""
    runs = report["runs"]
    extra: list[str] = []
    for run in runs:
        for key in run["columns"]:
            if key not in report["units"] and key not in extra:
                extra.append(key)
    width = max([len("controller")] + [len(r["controller"]) for r in runs])
    short = {
        name: name.replace("_max", "").replace("_error", "_err").replace("stiffness_", "k_")
        for name in extra
    }
    unit = {}
    for run in runs:
        for name in extra:
            if name in run["metrics"]:
                unit[name] = run["metrics"][name]["unit"]
    titles = {n: f"{short[n]} [{unit.get(n, '')}]" for n in extra}
    widths = {n: max(len(titles[n]), 10) for n in extra}
    head = [f"{'controller':<{width}}"]
    head += [f"{titles[n]:>{widths[n]}}" for n in extra]
    head += [
        f"{'slip [mm]':>10}",
        f"{'cone':>6}",
        f"{'squeeze [%]':>11}",
        f"{'internal [N]':>12}",
        f"{'tau viol':>12}",
        f"{'energy [J]':>10}",
        f"{'cycle [µs]':>10}",
        f"{'ok':>6}",
    ]
    lines = [f"{report['scenario']} ({report['duration']:.3g} s, solver {report['solver']})"]
    lines.append("  ".join(head))
    for run in runs:
        c = run["columns"]
        if run["error"]:
            lines.append(f"{run['controller']:<{width}}  error: {run['error']}")
            continue
        row = [f"{run['controller']:<{width}}"]
        row += [f"{c.get(n, float('nan')):>{widths[n]}.4g}" for n in extra]
        row += [
            f"{c['slip']:>10.3g}",
            f"{c['cone']:>6.3g}",
            f"{c['squeeze']:>11.3g}",
            f"{c['internal']:>12.3g}",
            f"{int(c['tau_viol']):>5d}/{c['tau_excess']:<6.3g}",
            f"{c['energy']:>10.3g}",
            f"{c['cycle_us']:>10.0f}",
            f"{run['passed']:>3d}/{run['total']:<2d}",
        ]
        lines.append("  ".join(row))
    failed = [f"{r['controller']}: {', '.join(r['failed'])}" for r in runs if r["failed"]]
    if failed:
        lines.append("failed metrics: " + "; ".join(failed))
    lines.append(
        "internal: peak |non-squeeze internal wrench| while holding; tau viol: cycles over a "
        "torque limit / largest excess [N·m]; energy: energy_audit; "
        "cycle: median t_model + t_after + t_step"
    )
    return "\n".join(lines)
