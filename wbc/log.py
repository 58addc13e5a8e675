"""Per-cycle log of a run: one row per control cycle, one column per quantity."""

from __future__ import annotations

import json
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

from .exceptions import ConfigurationError

#: Rows an array column has room for before it first doubles.
_INITIAL_CAPACITY = 1024
#: Types kept as they are in a list column: immutable scalars that
#: ``numpy.array`` turns into the same column (``float64``, ``int64``, ``bool``).
_SCALARS = frozenset({float, int, bool, np.float64, np.int64, np.bool_})


class Log:
    """Columns of per-cycle values.

    ``log.append(t=..., tau=...)`` adds a row; ``log["tau"]`` is then an array
    of shape ``(n_rows, ...)``. Every row must give the same keys, and a
    column's values the same shape.

    A column whose first value is a Python or NumPy scalar is a list of the
    values (immutable, nothing to copy). Any other column is one
    preallocated array, written in place and doubled when full, so a row
    allocates no array: logging in a control loop leaves the heap (and the
    cache) much as it found it. A column takes the dtype of its values
    (an ``int`` column meeting a ``float`` becomes ``float64``).
    """

    def __init__(self) -> None:
        self._lists: dict[str, list[Any]] = {}  # scalar columns
        self._blocks: dict[str, np.ndarray] = {}  # array columns, (capacity, *shape)
        # per array column: the (dtype, shape) an ndarray is written unchecked with
        self._fast: dict[str, tuple[np.dtype, tuple[int, ...]]] = {}
        self._keys: dict[str, None] = {}  # every column, in the first row's order
        self._arrays: dict[str, np.ndarray] = {}  # list columns as arrays, until the next row
        self._capacity = 0
        self.n = 0

    def append(self, **values: Any) -> None:
        """Add one row (arrays are copied: later changes to them are not logged).

        Raises:
            ConfigurationError: If the keys differ from the first row's, or a
                value's shape from its array column's.
        """
        lists, blocks, fast, n = self._lists, self._blocks, self._fast, self.n
        if not n:
            self._start(values)
        elif values.keys() != self._keys.keys():
            missing = set(self._keys) ^ set(values)
            raise ConfigurationError(f"log row keys differ from the first row's: {sorted(missing)}")
        elif n == self._capacity:
            for key, block in blocks.items():
                blocks[key] = np.concatenate([block, np.empty_like(block)])
            self._capacity *= 2
        try:
            for key, value in values.items():
                column = lists.get(key)
                if column is not None:
                    if type(value) not in _SCALARS:  # kept as a copy, sorted out by numpy.array
                        value = np.array(value, copy=True)
                    column.append(value)
                    continue
                if type(value) is not np.ndarray or (value.dtype, value.shape) != fast[key]:
                    self._admit(key, value)
                blocks[key][n] = value
        except Exception:
            for column in lists.values():  # no partial row
                del column[n:]
            raise
        self.n = n + 1
        if self._arrays:
            self._arrays.clear()

    def _start(self, values: dict[str, Any]) -> None:
        """Make the columns of the first row's keys."""
        self._capacity = _INITIAL_CAPACITY
        self._keys = dict.fromkeys(values)
        for key, value in values.items():
            if type(value) in _SCALARS:
                self._lists[key] = []
            else:
                first = np.asarray(value)
                self._blocks[key] = np.empty((_INITIAL_CAPACITY, *first.shape), first.dtype)
                self._fast[key] = (first.dtype, first.shape)

    def _admit(self, key: str, value: Any) -> None:
        """Promote array column ``key`` if ``value`` needs a wider dtype.

        Raises:
            ConfigurationError: If ``value``'s shape is not the column's.
        """
        block = self._blocks[key]
        value = np.asarray(value)
        if value.shape != block.shape[1:]:
            raise ConfigurationError(
                f"log column {key!r} holds values of shape {block.shape[1:]}, "
                f"got shape {value.shape}"
            )
        dtype = np.result_type(block.dtype, value.dtype)
        if dtype != block.dtype:
            self._blocks[key] = block.astype(dtype)
            self._fast[key] = (dtype, block.shape[1:])

    def __getitem__(self, key: str) -> np.ndarray:
        """The column ``key``, shape ``(n_rows, ...)``."""
        if key in self._blocks:
            return self._blocks[key][: self.n]
        if key not in self._lists:
            raise KeyError(f"no column {key!r} in the log; columns are {sorted(self._keys)}")
        if key not in self._arrays:
            self._arrays[key] = np.array(self._lists[key])
        return self._arrays[key]

    def __contains__(self, key: object) -> bool:
        return key in self._keys

    def keys(self) -> list[str]:
        """Column names."""
        return list(self._keys)

    def save(self, path: str | Path) -> None:
        """Write every column to a compressed ``.npz`` file."""
        arrays = {k: self[k] for k in self._keys}
        np.savez_compressed(Path(path), **arrays)  # type: ignore[arg-type]


def write_json(path: str | Path, payload: Mapping[str, Any]) -> None:
    """Write a JSON file (numpy scalars converted)."""

    def default(obj: Any) -> Any:
        if isinstance(obj, np.generic):
            return obj.item()
        if isinstance(obj, np.ndarray):
            return obj.tolist()
        raise TypeError(f"cannot serialise {type(obj)}")

    Path(path).write_text(json.dumps(payload, indent=2, default=default) + "\n")
