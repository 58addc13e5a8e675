"""Per-cycle log of a run: one row per control cycle, one column per quantity."""

from __future__ import annotations

import json
from collections.abc import Mapping
from pathlib import Path
from typing import Any, NamedTuple

import numpy as np

from .exceptions import ConfigurationError
from .io import atomic_write, write_bytes

#: Rows an array column has room for before it first doubles.
_INITIAL_CAPACITY = 1024
#: Units of the columns the closed loop (:func:`wbc.loop.simulate`) writes.
LOOP_UNITS = {
    "t": "s",
    "tau": "N·m",
    "q": "rad, m (Pinocchio order; the object's free-flyer as estimated)",
    "v": "rad/s, m/s (Pinocchio order)",
    "tau_ratio": "-",
    "fallback": "bool",
    "reason": "-",
    "blend": "-",
    "overrun": "bool",
    "success": "bool",
    "iterations": "-",
    "shortcut": "bool",
    "primal_residual": "-",
    "dual_residual": "-",
    "duality_gap": "-",
    "clipped": "N·m",
    "t_model": "s",
    "t_after": "s",
    "t_assembly": "s",
    "t_solve": "s",
    "t_step": "s",
    "cpu_step": "s",
    "t_tick": "s",
    "t_record": "s",
    "t_monitor": "s",
}

#: Types kept as they are in a list column: immutable scalars that
#: ``numpy.array`` turns into the same column (``float64``, ``int64``, ``bool``,
#: ``str`` as a fixed-width unicode column as wide as its longest value).
_SCALARS = frozenset({float, int, bool, str, np.float64, np.int64, np.bool_})


class _Block:
    """An array column: its storage ``(capacity, *shape)``, and the dtype and shape an
    ndarray needs to be written unchecked."""

    __slots__ = ("data", "dtype", "shape", "key")

    def __init__(self, key: str, first: np.ndarray) -> None:
        self.data = np.empty((_INITIAL_CAPACITY, *first.shape), first.dtype)
        self.dtype, self.shape, self.key = first.dtype, first.shape, key


class Log:
    """Columns of per-cycle values.

    ``log.append(t=..., tau=...)`` adds a row; ``log["tau"]`` is then an array
    of shape ``(n_rows, ...)``. Every row must give the same keys, and a
    column's values the same shape.

    A column whose first value is a Python or NumPy scalar or a string is a
    list of the values (immutable, nothing to copy; strings read back as one
    unicode array as wide as the longest). Any other column is one
    preallocated array, written in place and doubled when full, so a row
    allocates no array: logging in a control loop leaves the heap (and the
    cache) much as it found it. A column takes the dtype of its values
    (an ``int`` column meeting a ``float`` becomes ``float64``).

    Attributes:
        units: Unit of each column that has one (``{"t": "s", ...}``), saved
            with the columns.
    """

    def __init__(self) -> None:
        self._lists: dict[str, list[Any]] = {}  # scalar columns
        self._blocks: dict[str, _Block] = {}  # array columns
        self._order: tuple[str, ...] = ()  # the first row's keys, in its order
        self._slots: list[list[Any] | _Block] = []  # the columns, in that order
        self._arrays: dict[str, np.ndarray] = {}  # list columns as arrays, until the next row
        self._capacity = 0
        self.n = 0
        self.units: dict[str, str] = {}
        #: Events of the run (:class:`wbc.monitor.Event`), saved with the columns.
        self.events: list[Any] = []

    def append(self, **values: Any) -> None:
        """Add one row (arrays are copied: later changes to them are not logged).

        Raises:
            ConfigurationError: If the keys differ from the first row's, or a
                value's shape from its array column's.
        """
        n = self.n
        if not n:
            self._start(values)
        elif tuple(values) != self._order:
            if values.keys() != set(self._order):
                missing = set(self._order) ^ set(values)
                raise ConfigurationError(
                    f"log row keys differ from the first row's: {sorted(missing)}"
                )
            values = {key: values[key] for key in self._order}
        if n == self._capacity:
            self._grow()
        try:
            for value, slot in zip(values.values(), self._slots, strict=True):
                if isinstance(slot, list):  # of scalars
                    if type(value) not in _SCALARS:  # kept as a copy, sorted out by numpy.array
                        value = np.array(value, copy=True)
                    slot.append(value)
                    continue
                if (
                    type(value) is not np.ndarray
                    or value.dtype != slot.dtype
                    or value.shape != slot.shape
                ):
                    self._admit(slot, value)
                slot.data[n] = value
        except BaseException:  # also Ctrl-C: the log keeps whole rows
            for column in self._lists.values():  # no partial row
                del column[n:]
            raise
        self.n = n + 1
        if self._arrays:
            self._arrays.clear()

    def _start(self, values: dict[str, Any]) -> None:
        """Make the columns of the first row's keys."""
        self._capacity = _INITIAL_CAPACITY
        self._order = tuple(values)
        for key, value in values.items():
            if type(value) in _SCALARS:
                column: list[Any] = []
                self._lists[key] = column
                self._slots.append(column)
            else:
                block = self._blocks[key] = _Block(key, np.asarray(value))
                self._slots.append(block)

    def _grow(self) -> None:
        """Double every array column's room."""
        for block in self._blocks.values():
            block.data = np.concatenate([block.data, np.empty_like(block.data)])
        self._capacity *= 2

    @staticmethod
    def _admit(block: _Block, value: Any) -> None:
        """Promote an array column if ``value`` needs a wider dtype.

        Raises:
            ConfigurationError: If ``value``'s shape is not the column's.
        """
        value = np.asarray(value)
        if value.shape != block.shape:
            raise ConfigurationError(
                f"log column {block.key!r} holds values of shape {block.shape}, "
                f"got shape {value.shape}"
            )
        dtype = np.result_type(block.dtype, value.dtype)
        if dtype != block.dtype:
            block.data, block.dtype = block.data.astype(dtype), dtype

    def __getitem__(self, key: str) -> np.ndarray:
        """The column ``key``, shape ``(n_rows, ...)``."""
        if key in self._blocks:
            return self._blocks[key].data[: self.n]
        if key not in self._lists:
            raise KeyError(f"no column {key!r} in the log; columns are {sorted(self._order)}")
        if key not in self._arrays:
            self._arrays[key] = np.array(self._lists[key])
        return self._arrays[key]

    def __contains__(self, key: object) -> bool:
        return key in self._lists or key in self._blocks

    def add_column(self, key: str, values: Any, unit: str | None = None) -> None:
        """Add a column computed after the run (one value per row).

        Raises:
            ConfigurationError: If ``key`` is taken or ``values`` has not one row per cycle.
        """
        values = np.asarray(values)
        if key in self:
            raise ConfigurationError(f"the log already has a column {key!r}")
        if values.ndim == 0 or len(values) != self.n or not self.n:
            rows = len(values) if values.ndim else "no"
            raise ConfigurationError(f"column {key!r} has {rows} rows, the log has {self.n}")
        block = self._blocks[key] = _Block(key, values[0])
        block.data = np.empty((self._capacity, *values.shape[1:]), values.dtype)
        block.data[: self.n] = values
        self._order = (*self._order, key)
        self._slots.append(block)
        if unit is not None:
            self.units[key] = unit

    def keys(self) -> list[str]:
        """Column names."""
        return list(self._order)

    def save(self, path: str | Path) -> None:
        """Write every column to a compressed ``.npz`` file at ``path`` exactly,
        whole or not at all (:func:`wbc.io.atomic_write`); :attr:`units` goes in
        as the JSON string ``__units__``.

        The events go in four arrays of one entry per event: ``event_time`` [s],
        ``event_kind``, ``event_severity`` and ``event_message`` (strings; empty
        when there were none).

        Raises:
            ConfigurationError: If ``path`` does not end in ``.npz`` (NumPy would
                add the suffix: the file would not be where it was asked for).
            OSError: If the file cannot be written.
        """
        if Path(path).suffix.lower() != ".npz":
            raise ConfigurationError(f"a log is an .npz file: {str(path)!r} does not end in .npz")
        arrays = {k: self[k] for k in self._order}
        units = {k: u for k, u in self.units.items() if k in arrays}
        if units:
            arrays["__units__"] = np.array(json.dumps(units, ensure_ascii=False))
        events = self.events
        arrays["event_time"] = np.array([e.time for e in events], dtype=float)
        for field in _EVENT_FIELDS[1:]:
            arrays[f"event_{field}"] = np.array([getattr(e, field) for e in events], dtype=str)
        with atomic_write(path) as file:
            np.savez_compressed(file, **arrays)  # type: ignore[arg-type]


class SavedLog(NamedTuple):
    """A log read back from its ``.npz`` file (:func:`read_log`).

    Attributes:
        columns: One array per column, one row per control cycle.
        units: Unit of each column that has one (``{}`` for an old log).
        events: The run's events as dicts (``time`` [s], ``kind``, ``severity``,
            ``message``), in the order they were raised.
    """

    columns: dict[str, np.ndarray]
    units: dict[str, str]
    events: list[dict[str, Any]]


_EVENT_FIELDS = ("time", "kind", "severity", "message")


def read_log(path: str | Path) -> SavedLog:
    """Read a log written by :meth:`Log.save`: its columns, units and events apart.

    Raises:
        ConfigurationError: If the file is missing or not a log (no ``t`` column).
    """
    path = Path(path)
    if not path.is_file():
        raise ConfigurationError(f"no log at {str(path)!r}")
    try:
        with np.load(path, allow_pickle=False) as npz:
            arrays = {key: npz[key] for key in npz.files}
    except (OSError, ValueError) as exc:
        raise ConfigurationError(f"{str(path)!r} is not an .npz log: {exc}") from None
    units = json.loads(str(arrays.pop("__units__"))) if "__units__" in arrays else {}
    fields = {name: arrays.pop(f"event_{name}", np.array([])) for name in _EVENT_FIELDS}
    events = [
        {name: value.item() for name, value in zip(_EVENT_FIELDS, row, strict=True)}
        for row in zip(*fields.values(), strict=True)
    ]
    if "t" not in arrays:
        raise ConfigurationError(f"{str(path)!r} has no time column 't': not a wbc log")
    return SavedLog(arrays, units, events)


def write_json(path: str | Path, payload: Mapping[str, Any]) -> None:
    """Write a JSON file (numpy scalars converted), whole or not at all
    (:func:`wbc.io.atomic_write`)."""

    def default(obj: Any) -> Any:
        if isinstance(obj, np.generic):
            return obj.item()
        if isinstance(obj, np.ndarray):
            return obj.tolist()
        raise TypeError(f"cannot serialise {type(obj)}")

    text = json.dumps(payload, indent=2, default=default) + "\n"  # fails before any write
    write_bytes(path, text.encode())
