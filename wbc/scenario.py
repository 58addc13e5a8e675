"""Scenarios: a setup, a controller, a schedule and the metrics that judge a run.

A scenario script (``scenarios/NAME.py``) defines a :class:`Scenario`
subclass and exposes it as ``SCENARIO``. ``wbc run NAME`` finds it in the
``scenarios/`` folder beside the package (or takes a path to a script).
"""

from __future__ import annotations

import abc
import importlib.util
import os
import sys
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, ClassVar

import numpy as np

from .controller import Controller
from .estimation import ObjectState
from .exceptions import ConfigurationError
from .log import LOOP_UNITS, Log
from .loop import simulate
from .metrics import Metric
from .monitor import Event, GraspMonitor
from .solvers import Solver
from .state import State
from .world import MujocoWorld


def _number(value: float) -> str:
    """``value`` short (``1e+12``, ``0.5``) unless that would round it (``120.0000001``)."""
    short = f"{value:g}"
    return short if float(short) == value or not np.isfinite(value) else repr(float(value))


@dataclass(frozen=True)
class Parameter:
    """A scenario parameter settable with ``--set NAME=VALUE``.

    A number is accepted when it is finite and in ``[minimum, maximum]``,
    or when it is one of the parameter's ``keywords`` (``squeeze=auto``: the
    scenario computes the value); anything else is refused with one line
    that names the parameter, the value and the range, e.g.
    ``squeeze = 1e+12 N is outside [1, 120] N``.

    Attributes:
        name: Identifier.
        default: Default value (its type is the parameter's type).
        unit: Unit (``"-"`` for none), also of ``minimum`` and ``maximum``.
        description: One line.
        minimum: Smallest allowed value (numbers), inclusive, in ``unit``.
        maximum: Largest allowed value (numbers), inclusive, in ``unit``.
        choices: Allowed values (strings).
        keywords: Words a number parameter also accepts in place of a
            number (lower case), which the scenario resolves (``("auto",)``).

    Raises:
        ConfigurationError: If the bounds are reversed or the default is outside
            them (a mistake in the scenario script).
    """

    name: str
    default: float | int | bool | str
    unit: str
    description: str
    minimum: float | None = None
    maximum: float | None = None
    choices: tuple[str, ...] = ()
    keywords: tuple[str, ...] = ()

    def __post_init__(self) -> None:
        low = -np.inf if self.minimum is None else self.minimum
        high = np.inf if self.maximum is None else self.maximum
        if not low <= high:
            raise ConfigurationError(
                f"parameter {self.name!r}: minimum {low!r} is above maximum {high!r}"
            )
        if self.numeric and not low <= self.default <= high:
            raise ConfigurationError(
                f"parameter {self.name!r}: default {self.default!r} is outside its range "
                f"{self.range_text()}"
            )

    @property
    def numeric(self) -> bool:
        """Whether the parameter is a number (``int`` or ``float``, not ``bool``)."""
        return type(self.default) in (int, float)

    def range_text(self, *, unit: bool = True) -> str:
        """The accepted range, e.g. ``[1, 120] N`` (without the unit if ``unit=False``).

        A number's interval, a string's choices (``a|b``), ``true|false`` for a flag.
        """
        if not self.numeric:
            if self.choices:
                return "|".join(self.choices)
            return "true|false" if isinstance(self.default, bool) else ""
        low = "-inf" if self.minimum is None else _number(self.minimum)
        high = "inf" if self.maximum is None else _number(self.maximum)
        suffix = "" if self.unit == "-" or not unit else f" {self.unit}"
        words = "".join(f" or {word}" for word in self.keywords)
        return f"[{low}, {high}]{suffix}{words}"

    def parse(self, value: Any) -> Any:
        """Convert and check a value (a string from the command line, or a Python value)."""
        kind = type(self.default)
        if isinstance(value, str) and value.strip().lower() in self.keywords:
            return value.strip().lower()
        try:
            if kind is bool:
                if isinstance(value, str):
                    low = value.strip().lower()
                    if low not in ("1", "0", "true", "false", "on", "off", "yes", "no"):
                        raise ValueError(value)
                    parsed: Any = low in ("1", "true", "on", "yes")
                else:
                    parsed = bool(value)
            elif kind is int:
                parsed = int(value)
            elif kind is float:
                parsed = float(value)
            else:
                parsed = str(value)
        except (TypeError, ValueError):
            words = "".join(f" or {word!r}" for word in self.keywords)
            raise ConfigurationError(
                f"parameter {self.name!r}: cannot read {value!r} as {kind.__name__}{words}"
            ) from None
        if self.numeric:
            low = -np.inf if self.minimum is None else self.minimum
            high = np.inf if self.maximum is None else self.maximum
            if not (np.isfinite(parsed) and low <= parsed <= high):  # NaN fails both
                unit = "" if self.unit == "-" else f" {self.unit}"
                raise ConfigurationError(
                    f"{self.name} = {_number(parsed)}{unit} is outside {self.range_text()}"
                )
        if self.choices and parsed not in self.choices:
            raise ConfigurationError(
                f"parameter {self.name!r} = {parsed!r} is not one of {list(self.choices)}"
            )
        return parsed


@dataclass
class RunResult:
    """What a scenario run produced."""

    scenario: str
    params: dict[str, Any]
    log: Log
    metrics: list[Metric]
    wall_time: float
    sim_time: float
    extra: dict[str, Any] = field(default_factory=dict)

    @property
    def ok(self) -> bool:
        """Whether every metric met its bound."""
        return all(m.ok for m in self.metrics)

    @property
    def events(self) -> list[Event]:
        """The monitor's events during the run, in time order (empty without a monitor)."""
        return list(getattr(self.log, "events", ()))

    @property
    def faulted(self) -> bool:
        """Whether the monitor raised an ``error`` event."""
        return any(e.severity == "error" for e in self.events)

    def summary(self) -> dict[str, Any]:
        """JSON-friendly summary: parameters, metrics (value, bound, ok), the monitor's
        events and timing (``ok``: every metric met and no error event)."""
        return {
            "scenario": self.scenario,
            "params": self.params,
            "ok": self.ok and not self.faulted,
            "sim_time": self.sim_time,
            "wall_time": self.wall_time,
            "real_time_factor": self.sim_time / self.wall_time if self.wall_time else None,
            "metrics": {m.name: m.as_dict() for m in self.metrics},
            "events": [e.as_dict() for e in self.events],
            **self.extra,
        }


class Scenario(abc.ABC):
    """Base class of scenarios.

    Subclasses set :attr:`name`, :attr:`description`, :attr:`parameters`,
    :attr:`default_duration` and implement :meth:`setup`, :meth:`on_tick`,
    :meth:`record` and :meth:`metrics`.

    Args:
        **overrides: Parameter values (names from :attr:`parameters`).
    """

    name: str = "scenario"
    description: str = ""
    parameters: tuple[Parameter, ...] = ()
    default_duration: float = 1.0
    #: Units of the columns :meth:`record` writes.
    units: ClassVar[dict[str, str]] = {}
    #: How the loop gets the object's state from the measurement; set by
    #: :meth:`setup` (``None``: the pads' estimate, :func:`wbc.loop.simulate`'s default).
    object_state: ObjectState | None = None

    def __init__(self, **overrides: Any) -> None:
        known = {p.name: p for p in self.parameters}
        for key in overrides:
            if key not in known:
                raise ConfigurationError(
                    f"unknown parameter {key!r} for scenario {self.name!r}; "
                    f"parameters are {sorted(known)}"
                )
        self.params: dict[str, Any] = {
            p.name: p.parse(overrides[p.name]) if p.name in overrides else p.default
            for p in self.parameters
        }
        self.check()

    def check(self) -> None:  # noqa: B027 - optional hook
        """Cross-parameter checks; raise :class:`ConfigurationError`."""

    def notes(self) -> list[str]:
        """Lines for the run header (``wbc run`` prints them): values the
        scenario derived from its parameters, e.g. a computed squeeze."""
        return []

    @abc.abstractmethod
    def setup(self, *, solver: str | Solver, seed: int) -> tuple[MujocoWorld, State, Controller]:
        """Build the world (at its initial state), the state and the controller
        (``solver``: a name for :func:`~wbc.solvers.make_solver`, or a solver)."""

    def on_tick(self, t: float, state: State, world: MujocoWorld) -> None:  # noqa: B027
        """Update references and external wrenches before the controller step at ``t``."""

    def record(self, t: float, state: State, world: MujocoWorld, controller: Controller) -> dict:
        """Scenario-specific values to log at this tick (merged with the runner's),
        their units in :attr:`units`."""
        return {}

    def derived(self, log: Log) -> dict[str, tuple[np.ndarray, str]]:
        """Columns computed from the finished log, added to it: ``{name: (values, unit)}``."""
        return {}

    def holding(self, log: Log) -> tuple[np.ndarray, str]:
        """The cycles of ``log`` in which the scenario holds its object, a mask
        ``(T,)``, and the words that name them in a metric's window (its grasp
        metrics and ``wbc compare``'s columns); by default the whole run."""
        return np.ones(log.n, dtype=bool), "the run"

    def monitor(
        self, world: MujocoWorld, state: State, controller: Controller
    ) -> GraspMonitor | None:
        """The monitor that watches the run (built after :meth:`setup`), or None."""
        return None

    @abc.abstractmethod
    def metrics(self, log: Log) -> list[Metric]:
        """Metrics of a finished run."""

    def run(
        self,
        *,
        solver: str | Solver = "proxsuite",
        duration: float | None = None,
        seed: int = 0,
        progress: Callable[[float], None] | None = None,
        observer: Callable[[float, MujocoWorld], None] | None = None,
        on_event: Callable[[Event], None] | None = None,
    ) -> RunResult:
        """Simulate the scenario and compute its metrics.

        Args:
            solver: QP backend: a name for :func:`~wbc.solvers.make_solver` (the
                backend behind the active-set shortcut) or a :class:`~wbc.solvers.Solver`.
            duration: Simulated time [s] (default: the scenario's).
            seed: Random seed.
            progress: Called with the time every 500 cycles.
            observer: Called with ``(t, world)`` after every cycle's step (e.g. to
                take a picture).
            on_event: Called with each event of the scenario's :meth:`monitor`
                as it is raised (e.g. to print it).
        """
        duration = check_duration(self.default_duration if duration is None else duration)
        world, state, controller = self.setup(solver=solver, seed=seed)
        monitor = self.monitor(world, state, controller)
        if monitor is not None and on_event is not None:
            monitor.on_event = on_event
        log = simulate(
            world,
            state,
            controller,
            duration=duration,
            on_tick=self.on_tick,
            record=self.record,
            progress=progress,
            observer=observer,
            object_state=self.object_state,
            monitor=monitor,
        )
        self.describe(log)
        wall = log.wall_time  # type: ignore[attr-defined]
        notes = self.notes()
        return RunResult(
            self.name,
            dict(self.params),
            log,
            self.metrics(log),
            wall,
            duration,
            extra={"notes": notes} if notes else {},
        )

    def describe(self, log: Log) -> None:
        """Give ``log`` its units (the loop's and :attr:`units`) and the :meth:`derived` columns."""
        log.units.update(LOOP_UNITS)
        log.units.update(self.units)
        for key, (values, unit) in self.derived(log).items():
            log.add_column(key, values, unit)


def check_duration(duration: float) -> float:
    """``duration`` as a float [s].

    Raises:
        ConfigurationError: If it is not a finite number > 0 (the message names it).
    """
    value = float(duration)
    if not np.isfinite(value) or value <= 0:
        raise ConfigurationError(f"duration must be > 0, got {value!r}")
    return value


# ---------------------------------------------------------------- discovery


def scenarios_dir() -> Path:
    """The scenario scripts' folder: ``$WBC_SCENARIOS``, else the checkout's
    ``scenarios/`` beside the package, else the copy installed with it
    (``wbc/scenarios``)."""
    env = os.environ.get("WBC_SCENARIOS")
    if env:
        return Path(env)
    here = Path(__file__).resolve().parent
    checkout = here.parent / "scenarios"
    return checkout if checkout.is_dir() else here / "scenarios"


def available_scenarios() -> list[str]:
    """Names of the scenario scripts in :func:`scenarios_dir`."""
    folder = scenarios_dir()
    if not folder.is_dir():
        return []
    return sorted(p.stem for p in folder.glob("*.py") if not p.stem.startswith("_"))


def load_scenario(name_or_path: str) -> type[Scenario]:
    """The :class:`Scenario` class of a scenario name or script path.

    Raises:
        ConfigurationError: If no such scenario exists or the script defines none.
    """
    path = Path(name_or_path)
    if path.suffix != ".py":
        path = scenarios_dir() / f"{name_or_path}.py"
        if not path.is_file():
            raise ConfigurationError(
                f"unknown scenario {name_or_path!r}; available: {available_scenarios()}"
            )
    elif not path.is_file():
        raise ConfigurationError(f"scenario script not found: {str(path)!r}")
    folder = str(path.resolve().parent)
    if folder not in sys.path:
        sys.path.insert(0, folder)
    module_name = f"wbc_scenario_{path.stem}"
    spec = importlib.util.spec_from_file_location(module_name, path)
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    sys.modules[module_name] = module
    spec.loader.exec_module(module)
    cls = getattr(module, "SCENARIO", None)
    if not (isinstance(cls, type) and issubclass(cls, Scenario)):
        raise ConfigurationError(f"{str(path)!r} defines no SCENARIO (a wbc.scenario.Scenario)")
    return cls


def parse_overrides(items: Sequence[str]) -> Mapping[str, str]:
    """``["a=1", "b=x"]`` → ``{"a": "1", "b": "x"}``.

    Raises:
        ConfigurationError: If an item is not ``NAME=VALUE`` with a name, or a
            name is given twice (which one should win would be a guess).
    """
    out: dict[str, str] = {}
    for item in items:
        key, sep, value = item.partition("=")
        key = key.strip()
        if not sep or not key:
            raise ConfigurationError(f"--set expects NAME=VALUE, got {item!r}")
        if key in out:
            raise ConfigurationError(
                f"--set {key} is given twice ({key}={out[key]} and {key}={value.strip()}); "
                "give each parameter once"
            )
        out[key] = value.strip()
    return out
