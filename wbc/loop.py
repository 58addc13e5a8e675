"""The closed loop: read what the world measures, estimate, step the controller,
write the torques, log the cycle (:func:`simulate`).

The loop a scenario runs (:meth:`wbc.scenario.Scenario.run`), and the one a
user's own script runs as ``wbc.simulate`` on a
:class:`~wbc.world.MujocoWorld`: one log row per control cycle, the per-part
timings the benchmarks read, the monitor fed each cycle, an invalid reading
held by the controller's fallback for up to :data:`INVALID_READINGS` cycles,
and Ctrl-C kept as a partial run (:class:`RunInterrupted`).
"""

from __future__ import annotations

import contextlib
import gc
import time
from collections.abc import Callable, Iterator, Sequence
from typing import Any

import numpy as np

from .controller import Controller
from .estimation import ObjectEstimator, ObjectState
from .exceptions import ConfigurationError, StateError
from .linalg import largest_ratio
from .log import Log
from .monitor import GraspMonitor
from .state import State
from .world import MujocoWorld


@contextlib.contextmanager
def frozen_garbage() -> Iterator[None]:
    """Collect garbage, then keep the collector off everything that exists, for a loop.

    A collection of the oldest generation walks every object built so far
    (models, world, controller, their arrays' owners) and can stall one
    control cycle for over a millisecond. Inside this block the objects that
    existed on entry are frozen (``gc.freeze``): the loop's few collections
    only look at what the loop itself made. They are unfrozen on exit, also
    on an exception. If objects are frozen already (the application manages
    ``gc.freeze`` itself), the block changes nothing.
    """
    if gc.get_freeze_count():
        yield
        return
    gc.collect()
    gc.freeze()
    try:
        yield
    finally:
        gc.unfreeze()


class RunInterrupted(KeyboardInterrupt):
    """Ctrl-C during :func:`simulate`, with what the run computed so far.

    A :class:`KeyboardInterrupt`: a caller that does not look for it stops
    as on any Ctrl-C. One that does can keep the partial run.

    Attributes:
        log: The cycles run so far, whole rows (``log.wall_time`` set).
        sim_time: Simulated time those cycles cover [s].
    """

    def __init__(self, log: Log, sim_time: float) -> None:
        super().__init__(f"interrupted after {log.n} cycles ({sim_time:.4g} s)")
        self.log = log
        self.sim_time = sim_time


def simulate(
    world: MujocoWorld,
    state: State,
    controller: Controller,
    *,
    duration: float,
    on_tick: Callable[[float, State, MujocoWorld], None] | None = None,
    record: Callable[[float, State, MujocoWorld, Controller], dict] | None = None,
    progress: Callable[[float], None] | None = None,
    observer: Callable[[float, MujocoWorld], None] | None = None,
    object_state: ObjectState | None = None,
    monitor: GraspMonitor | None = None,
) -> Log:
    """Closed loop: read, estimate, update the state, step the controller, write, advance.

    The state is built from what the world measures (``world.read()``) by
    ``object_state`` (default: an :class:`~wbc.estimation.ObjectEstimator`
    holding the object where ``state`` has it now, placed by the pads once
    grasped); the measurement's pad F/T readings go to ``state.pad_wrenches``.

    Ctrl-C stops the loop with :class:`RunInterrupted`, which holds the log of
    the cycles run so far.

    Logs per cycle: time, torques (``tau_ratio`` against the controller's
    :attr:`~wbc.controller.Controller.torque_limit`), fallback flag, its
    reason, the blend weight back to the law and the deadline overrun flag,
    solver status, iterations (and whether the active-set shortcut served the
    solve), KKT residuals, and the time spent in the model terms
    (``t_model``: read and estimation, :meth:`State.update`), the
    controller's ``after_step`` hooks (``t_after``: ``reset`` on the first
    cycle), QP assembly, solve and the whole controller step (``t_step``; its
    thread CPU time ``cpu_step``), ``on_tick`` (``t_tick``) and ``record``
    (``t_record``, when given), plus what ``record`` returns. The loop runs
    in :func:`frozen_garbage`. ``log.wall_time`` is the loop's wall time [s];
    ``log.loop_time`` ``(n,)`` is each tick's loop but MuJoCo's step [s]
    (read, terms, controller, ``on_tick``, ``record`` and the log row),
    ``log.row_time`` ``(n,)`` its log row's :meth:`Log.append` [s] and
    ``log.step_time`` ``(n,)`` MuJoCo's step after it [s].

    With a ``monitor`` (:class:`~wbc.monitor.GraspMonitor`), each cycle ends
    with its :meth:`~wbc.monitor.GraspMonitor.update` on the cycle's state and
    step info, and the pad wrenches of its ``sensor`` where it has one
    (``t_monitor`` [s] is logged); ``log.events`` is its list of events.
    """
    log = Log()
    ticks = _ticks(
        log, world, state, controller, duration, on_tick, record, progress, observer,
        object_state, monitor,
    )  # fmt: skip
    wall0 = time.perf_counter()  # set again below, once the garbage is frozen
    try:
        with frozen_garbage():
            wall0 = time.perf_counter()
            for _ in ticks:
                pass
    except KeyboardInterrupt:
        log.wall_time = time.perf_counter() - wall0  # type: ignore[attr-defined]
        for name in ("loop_time", "row_time", "step_time"):  # none before the first tick
            setattr(log, name, getattr(log, name, np.zeros(0))[: log.n])
        raise RunInterrupted(log, log.n * world.control_dt) from None
    log.wall_time = time.perf_counter() - wall0  # type: ignore[attr-defined]
    return log


#: The keys of a loop of :func:`simulate_interleaved`: those it needs, those it may have.
_REQUIRED = frozenset({"world", "state", "controller"})
_OPTIONAL = frozenset({"on_tick", "record", "object_state", "monitor"})


def simulate_interleaved(loops: Sequence[dict[str, Any]], *, duration: float) -> list[Log]:
    """Several closed loops advanced one tick each in turn, for timings compared on
    a drifting machine.

    Each entry of ``loops`` holds :func:`simulate`'s arguments but ``duration``
    (``world``, ``state``, ``controller`` and optionally ``on_tick``,
    ``record``, ``object_state``, ``monitor``); each loop gets its own log, as
    :func:`simulate` would give it. Tick ``k`` of every loop runs before tick
    ``k + 1`` of any, and the loops take turns going first (a rotation per
    tick), so a machine that slows down, or a loop that leaves the cache to the
    next one, weighs on each loop's timings alike. The worlds must share the
    control period. ``log.wall_time`` is the wall time of the whole run.

    Raises:
        ConfigurationError: If ``loops`` is empty, a loop lacks a key or has
            one :func:`simulate` does not take here, or the control periods differ.
    """
    if not loops:
        raise ConfigurationError("simulate_interleaved needs at least one loop")
    for i, spec in enumerate(loops):
        keys = set(spec)
        if not keys >= _REQUIRED or keys - _REQUIRED - _OPTIONAL:
            raise ConfigurationError(
                f"loop {i} has the keys {sorted(keys)}; it needs {sorted(_REQUIRED)} "
                f"and may have {sorted(_OPTIONAL)}"
            )
    periods = sorted({float(spec["world"].control_dt) for spec in loops})
    if len(periods) > 1:
        raise ConfigurationError(f"the loops' control periods differ: {periods} s")
    logs = [Log() for _ in loops]
    runs = [
        _ticks(
            log,
            spec["world"],
            spec["state"],
            spec["controller"],
            duration,
            spec.get("on_tick"),
            spec.get("record"),
            None,
            None,
            spec.get("object_state"),
            spec.get("monitor"),
        )
        for log, spec in zip(logs, loops, strict=True)
    ]
    with frozen_garbage():
        wall0 = time.perf_counter()
        for k in range(int(round(duration / periods[0]))):
            first = k % len(runs)
            for run in runs[first:] + runs[:first]:
                next(run)
        for run in runs:  # each past its last tick
            next(run, None)
        wall = time.perf_counter() - wall0
    for log in logs:
        log.wall_time = wall  # type: ignore[attr-defined]
    return logs


#: Consecutive cycles a measurement may be invalid (NaN, inf) before the run ends:
#: each such cycle falls back and holds the grasp (0.1 s at 1 kHz).
INVALID_READINGS = 100


def _ticks(
    log: Log,
    world: MujocoWorld,
    state: State,
    controller: Controller,
    duration: float,
    on_tick: Callable[[float, State, MujocoWorld], None] | None,
    record: Callable[[float, State, MujocoWorld, Controller], dict] | None,
    progress: Callable[[float], None] | None,
    observer: Callable[[float, MujocoWorld], None] | None,
    object_state: ObjectState | None,
    monitor: GraspMonitor | None,
) -> Iterator[None]:
    """The ticks of :func:`simulate` (its defaults), one row of ``log`` each: a
    generator that yields after each tick's row, before the next one's reading."""
    if object_state is None:
        object_state = ObjectEstimator(state.robot, state.T_world_object)
    if monitor is not None:
        log.events = monitor.events
    n = int(round(duration / world.control_dt))
    limit = controller.torque_limit
    # every tick's loop but MuJoCo's step [s]: read, terms, controller, hooks, log row
    loop_time = log.loop_time = np.zeros(n)  # type: ignore[attr-defined]
    row_time = log.row_time = np.zeros(n)  # type: ignore[attr-defined]  # the log row [s]
    step_time = log.step_time = np.zeros(n)  # type: ignore[attr-defined]  # MuJoCo's step [s]
    invalid = 0  # consecutive cycles whose measurement was not a valid state
    for k in range(n):
        t = world.time
        t0 = time.perf_counter()
        try:
            measurement = world.read()
            q, v = object_state.estimate(measurement, state.grasp)
            state.update(q, v, t, pad_wrenches=measurement.wrenches)
            invalid = 0
        except StateError as exc:
            # a reading that cannot be a state: this cycle falls back; one that
            # stays so for INVALID_READINGS cycles ends the run
            invalid += 1
            if k == 0 or invalid > INVALID_READINGS:
                since = t - (invalid - 1) * world.control_dt
                raise StateError(
                    f"the measurement stayed invalid for {invalid} cycles from "
                    f"t = {since:.4f} s: {exc}"
                ) from exc
            state.invalidate(t)
        t_model = time.perf_counter() - t0
        if k == 0:
            controller.reset(state)
        elif not invalid:  # the hooks book what the step did: from a measured state
            controller.after_step(state)
        t1 = time.perf_counter()
        t_after = t1 - t0 - t_model
        if on_tick is not None:
            on_tick(t, state, world)
        t_tick = time.perf_counter() - t1
        tau = controller.step(state)
        world.write(tau)
        info = controller.info
        row = dict(
            t=t,
            q=state.q,  # what the controller worked from (the log copies arrays)
            v=state.v,
            tau=tau,
            tau_ratio=largest_ratio(tau, limit),
            fallback=info.fallback,
            reason=info.reason,
            blend=info.blend,
            overrun=info.overrun,
            success=info.success,
            iterations=info.iterations,
            shortcut=info.shortcut,
            primal_residual=info.primal_residual,
            dual_residual=info.dual_residual,
            duality_gap=info.duality_gap,
            clipped=info.clipped,
            t_model=t_model,
            t_after=t_after,
            t_assembly=info.t_assembly,
            t_solve=info.t_solve,
            t_step=info.t_step,
            cpu_step=info.cpu_step,
            t_tick=t_tick,
        )
        if record is not None:
            t2 = time.perf_counter()
            row.update(record(t, state, world, controller))
            row["t_record"] = time.perf_counter() - t2
        if monitor is not None:
            t3 = time.perf_counter()
            sensor = monitor.sensor
            monitor.update(t, state, info, None if sensor is None else sensor(state))
            row["t_monitor"] = time.perf_counter() - t3
        t4 = time.perf_counter()
        log.append(**row)
        t5 = time.perf_counter()
        row_time[k], loop_time[k] = t5 - t4, t5 - t0
        world.advance()
        step_time[k] = time.perf_counter() - t5
        if observer is not None:
            observer(world.time, world)
        if progress is not None and k % 500 == 0:
            progress(t)
        yield
