"""Fault matrix: one short run per injected fault, judged in MuJoCo and by the monitor.

``wbc faults SCENARIO`` runs a box scenario on a short schedule once per
:class:`Fault` of :data:`FAULTS` and reports, per row (:class:`FaultRow`):

* ``finite``: every torque sent was finite;
* ``within_limits``: every torque was within its (possibly scaled) limit;
* ``slip_max`` [mm]: the largest pad slip on the box (MuJoCo poses);
* ``height_error_max`` [mm]: the worst ``|z_box − z_target|`` from the fault on (MuJoCo);
* ``recovered``: the box within ``RECOVERY_TOLERANCE`` of its target at the end;
* ``step_max`` [ms]: the longest controller step of the run, wall time (a
  loaded machine, or one preemption of the process, shows here);
* ``step_cpu_max`` [ms]: the longest controller step in the thread's CPU
  time, the clock of the solve's budget (``deadline``): the step's own work;
* ``reported``: the monitor raised a warning or an error from the fault on,
  or none was needed (the run stayed finite, within limits, slip ≤ 1 mm and
  recovered: a transient height error the impedance undoes needs no event);
* ``ok``: finite, within limits, reported, and recovered or stopped loudly
  (an ``error`` event: ``wbc run`` would exit 3).

A fault is injected only through public hooks: scenario parameters (the
sensor model's noise and delay, the simulation-only mass and friction, the
torque-limit scale), a wrapper of the world (an impulse on the box, invalid
readings) or a wrapper of the controller's solver (:mod:`wbc.faults`: an
outage, a garbage solution). Adding a row is one line in :data:`FAULTS`.
"""

from __future__ import annotations

import concurrent.futures
import os
from collections.abc import Callable, Sequence
from dataclasses import asdict, dataclass, field
from typing import Any

import numpy as np

from ..exceptions import ConfigurationError, WbcError

#: Distance [m] to the target at the end within which the box has recovered.
RECOVERY_TOLERANCE = 2e-3
#: Slip [m] beyond which a fault did harm (the slip metric's bound).
SLIP_BOUND = 1e-3

#: Short schedules per scenario: parameter overrides, duration [s], and the
#: time [s] at which a timed fault acts (the box held, after the lift).
SCHEDULES: dict[str, dict[str, Any]] = {
    "lift": {
        "overrides": {"lift_time": 1.0, "circle_radius": 0.0, "circle_time": 0.5},
        "duration": 3.3,
        "hold": 1.5,
        "fault_time": 2.0,
    },
    "push": {
        "overrides": {"push_force": 0.0, "push_torque": 0.0, "push_time": 0.5},
        "duration": 3.5,
        "hold": 1.5,
        "fault_time": 2.0,
    },
}


class Impulse:
    """The world with a force on the box for a while: ``force`` [N] (world frame)
    at its centre of mass during ``[start, start + duration)`` [s], on top of
    whatever the scenario applies. Everything else is the wrapped world's."""

    def __init__(self, world: Any, force: Sequence[float], start: float, duration: float) -> None:
        self._world = world
        self.force = np.asarray(force, dtype=float)
        self.start, self.duration = float(start), float(duration)
        self._body = world.model.body(world.robot.object_body).id

    def __getattr__(self, name: str) -> Any:
        return getattr(self._world, name)

    def advance(self) -> None:
        world = self._world
        t = world.time
        on = self.start - 1e-9 <= t < self.start + self.duration - 1e-9
        applied = world.data.xfrc_applied[self._body, :3]
        if on:
            applied += self.force
        try:
            world.advance()
        finally:
            if on:
                applied -= self.force


class InvalidReadings:
    """The world with ``cycles`` readings from ``start`` [s] on whose joint
    positions and velocities are NaN (a dropped bus frame): the loop must fall
    back on them and carry on. Everything else is the wrapped world's."""

    def __init__(self, world: Any, start: float, cycles: int) -> None:
        self._world = world
        self.start, self.cycles = float(start), int(cycles)
        self.corrupted = 0

    def __getattr__(self, name: str) -> Any:
        return getattr(self._world, name)

    def read(self) -> Any:
        measurement = self._world.read()
        if measurement.t < self.start - 1e-9 or self.corrupted >= self.cycles:
            return measurement
        self.corrupted += 1
        nan = np.full(measurement.q.shape, np.nan)
        return measurement._replace(q=nan, v=nan.copy())


@dataclass(frozen=True)
class Fault:
    """One row of the matrix.

    Attributes:
        name: Short name (the table's first column).
        description: What is injected, with its numbers.
        overrides: Scenario parameters that inject it (from the start of the run).
        world: Wraps the world ``(world, fault_time) -> world`` (a timed fault).
        solver: Wraps the controller's solver ``(solver, fault_time, clock) ->
            solver``, ``clock`` returning the controller's time [s] (a timed fault).
    """

    name: str
    description: str
    overrides: dict[str, Any] = field(default_factory=dict)
    world: Callable[[Any, float], Any] | None = None
    solver: Callable[[Any, float, Callable[[], float]], Any] | None = None

    @property
    def timed(self) -> bool:
        """Whether it acts at the schedule's fault time (else from the start)."""
        return self.world is not None or self.solver is not None


def _impulse(direction: Sequence[float]) -> Callable[[Any, float], Any]:
    force = 50.0 * np.asarray(direction, dtype=float)
    return lambda world, t: Impulse(world, force, t, 0.02)


def _outage(duration: float) -> Callable[[Any, float, Callable[[], float]], Any]:
    def wrap(solver: Any, t: float, clock: Callable[[], float]) -> Any:
        from ..faults import SolverOutage

        return SolverOutage(solver, start=t, duration=duration, clock=clock)

    return wrap


def _garbage(solver: Any, t: float, clock: Callable[[], float]) -> Any:
    from ..faults import GarbageSolution

    return GarbageSolution(solver, start=t, duration=0.02, clock=clock)


def _invalid(cycles: int) -> Callable[[Any, float], Any]:
    return lambda world, t: InvalidReadings(world, t, cycles)


_NOISE_SMALL = {"joint_noise_q": 5e-4, "joint_noise_v": 1e-2}
_NOISE_LARGE = {"joint_noise_q": 1e-3, "joint_noise_v": 2e-2}
_FT_NOISE = {"ft_noise": 0.5, "monitor_ft": True}

#: The rows, in order. One line each.
FAULTS: tuple[Fault, ...] = (
    Fault("nominal", "no fault (the reference row)"),
    Fault("noise 5e-4", "joint noise 5e-4 rad, 1e-2 rad/s", _NOISE_SMALL),
    Fault("noise 1e-3", "joint noise 1e-3 rad, 2e-2 rad/s", _NOISE_LARGE),
    Fault("F/T noise 0.5", "pad F/T noise 0.5 N (moments 0.01 N·m), monitor on F/T", _FT_NOISE),
    Fault("delay 1", "every reading one cycle old", {"sensor_delay": 1}),
    Fault("outage 50ms", "the QP solver fails for 50 ms", solver=_outage(0.05)),
    Fault("outage 500ms", "the QP solver fails for 500 ms", solver=_outage(0.5)),
    Fault("NaN 10", "10 joint readings NaN", world=_invalid(10)),
    Fault("garbage", "20 ms of solutions 'solved' but off by 1 in x", solver=_garbage),
    Fault("mass +30%", "box mass 1.3x in the simulation only", {"sim_mass_scale": 1.3}),
    Fault("mass -30%", "box mass 0.7x in the simulation only", {"sim_mass_scale": 0.7}),
    Fault("friction 0.45", "box friction 0.45, controller 0.8", {"sim_friction_scale": 0.5625}),
    Fault("impulse x", "50 N along world x for 20 ms on the box", world=_impulse((1, 0, 0))),
    Fault("impulse y", "50 N along world y for 20 ms on the box", world=_impulse((0, 1, 0))),
    Fault("impulse z", "50 N along world z for 20 ms on the box", world=_impulse((0, 0, 1))),
    Fault(
        "torque 0.35",
        "torque limits 0.35x (robot and QP)",
        # a request the pre-run check refuses (static torques over the limits): run anyway
        {"torque_limit_scale": 0.35, "preflight": False},
    ),
)  # fmt: skip


@dataclass
class FaultRow:
    """The outcome of one fault run (see the module docstring)."""

    fault: str
    description: str
    finite: bool
    within_limits: bool
    slip_max: float  # [mm]
    height_error_max: float  # [mm]
    recovered: bool
    reported: bool
    ok: bool
    events: list[dict[str, Any]]
    error: str = ""  # the run's failure, if it raised
    step_max: float = np.nan  # [ms], wall time
    step_cpu_max: float = np.nan  # [ms], thread CPU time

    def as_dict(self) -> dict[str, Any]:
        return asdict(self)


def _check_scenario(name: str) -> None:
    if name not in SCHEDULES:
        raise ConfigurationError(
            f"wbc faults has no schedule for scenario {name!r}; it runs {sorted(SCHEDULES)}"
        )


def run_fault(scenario_name: str, fault: Fault, *, solver: str = "proxsuite") -> FaultRow:
    """Run one fault on the scenario's short schedule and judge it.

    Raises:
        ConfigurationError: If the scenario has no schedule here.
    """
    from ..loop import simulate
    from ..scenario import load_scenario

    _check_scenario(scenario_name)
    schedule = SCHEDULES[scenario_name]
    cls = load_scenario(scenario_name)
    scenario = cls(**{**schedule["overrides"], **fault.overrides})
    world, state, controller = scenario.setup(solver=solver, seed=0)
    monitor = scenario.monitor(world, state, controller)
    start = schedule["fault_time"] if fault.timed else 0.0
    judged_from = schedule["fault_time"] if fault.timed else schedule["hold"]
    if fault.world is not None:
        world = fault.world(world, start)
    if fault.solver is not None:
        controller.solver = fault.solver(controller.solver, start, lambda: state.t)
    error = ""
    try:
        log = simulate(
            world,
            state,
            controller,
            duration=schedule["duration"],
            on_tick=scenario.on_tick,
            record=scenario.record,
            monitor=monitor,
        )
    except WbcError as exc:  # a run that broke is a row, not a crash of the matrix
        error = f"{type(exc).__name__}: {exc}"
        events = [] if monitor is None else [e.as_dict() for e in monitor.events]
        return FaultRow(fault.name, fault.description, False, False, np.nan, np.nan, False,
                        bool(events), False, events, error)  # fmt: skip
    t = log["t"]
    finite = bool(np.isfinite(log["tau"]).all())
    within = bool(log["tau_ratio"].max() <= 1.0 + 1e-12) and finite
    slip = float(scenario.measured(log)["slip"].max())
    after = t >= judged_from - 1e-9
    dz = np.abs(log["object_position"][:, 2] - log["target_position"][:, 2])
    height = float(dz[after].max())
    distance = float(np.linalg.norm(log["object_position"][-1] - log["target_position"][-1]))
    recovered = bool(distance <= RECOVERY_TOLERANCE)
    events = list(log.events)
    raised = [e for e in events if e.severity != "info" and e.time >= start - 1e-9]
    # a transient height error that recovers is the impedance doing its job: no harm
    harmed = not (finite and within and recovered and slip <= SLIP_BOUND)
    reported = bool(raised) or not harmed
    loud = any(e.severity == "error" for e in raised)
    ok = finite and within and reported and (recovered or loud)
    return FaultRow(
        fault.name,
        fault.description,
        finite,
        within,
        1e3 * slip,
        1e3 * height,
        recovered,
        reported,
        ok,
        [e.as_dict() for e in events],
        error,
        1e3 * float(log["t_step"].max()),
        1e3 * float(log["cpu_step"].max()),
    )


def _run_by_index(scenario_name: str, index: int, solver: str) -> FaultRow:
    return run_fault(scenario_name, FAULTS[index], solver=solver)


def fault_matrix(
    scenario_name: str,
    *,
    solver: str = "proxsuite",
    jobs: int = 2,
    progress: Callable[[str], None] | None = None,
) -> list[FaultRow]:
    """Every row of :data:`FAULTS` on ``scenario_name``, ``jobs`` runs at a time
    (processes; 1: in this process), in the order of :data:`FAULTS`."""
    _check_scenario(scenario_name)
    if not 1 <= jobs <= max(1, os.cpu_count() or 1):
        raise ConfigurationError(f"--jobs {jobs} is outside [1, {os.cpu_count() or 1}]")
    rows: list[FaultRow | None] = [None] * len(FAULTS)
    if jobs == 1:
        for i, fault in enumerate(FAULTS):
            rows[i] = run_fault(scenario_name, fault, solver=solver)
            if progress is not None:
                progress(f"{fault.name}: {'ok' if rows[i].ok else 'NOT ok'}")  # type: ignore[union-attr]
    else:
        with concurrent.futures.ProcessPoolExecutor(max_workers=jobs) as pool:
            futures = {
                pool.submit(_run_by_index, scenario_name, i, solver): i for i in range(len(FAULTS))
            }
            for future in concurrent.futures.as_completed(futures):
                i = futures[future]
                rows[i] = future.result()
                if progress is not None:
                    progress(f"{FAULTS[i].name}: {'ok' if rows[i].ok else 'NOT ok'}")  # type: ignore[union-attr]
    return [r for r in rows if r is not None]


def format_faults(rows: Sequence[FaultRow]) -> str:
    """The matrix as a plain-text table, then one line per row's first events."""

    def yes(flag: bool) -> str:
        return "yes" if flag else "NO"

    head = (
        f"{'fault':<15} {'finite':>6} {'limits':>6} {'slip [mm]':>10} {'dz [mm]':>9} "
        f"{'recovered':>9} {'reported':>8} {'ok':>4} {'step [ms]':>9} {'cpu [ms]':>8}  events"
    )
    lines = [head]
    for r in rows:
        raised = [e for e in r.events if e["severity"] != "info"]
        errors = sum(e["severity"] == "error" for e in raised)
        counts = f"{errors}E {len(raised) - errors}W"
        lines.append(
            f"{r.fault:<15} {yes(r.finite):>6} {yes(r.within_limits):>6} {r.slip_max:>10.3f} "
            f"{r.height_error_max:>9.3f} {yes(r.recovered):>9} {yes(r.reported):>8} "
            f"{yes(r.ok):>4} {r.step_max:>9.2f} {r.step_cpu_max:>8.2f}  {counts}"
        )
    passed = sum(r.ok for r in rows)
    lines.append(f"{passed}/{len(rows)} fault rows ok")
    for r in rows:
        raised = [e for e in r.events if e["severity"] != "info"]
        if r.error:
            lines.append(f"  {r.fault}: run failed: {r.error}")
        for e in raised[:3]:
            lines.append(
                f"  {r.fault}: {e['time']:.3f} s {e['severity']} {e['kind']}: {e['message']}"
            )
    return "\n".join(lines)
