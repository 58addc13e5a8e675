"""Per-cycle log of a run: one row per control cycle, one column per quantity."""

from __future__ import annotations

import json
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

from .exceptions import ConfigurationError

#: Types stored as they are: immutable scalars that ``numpy.array`` turns into
#: the same column (``float64``, ``int64``, ``bool``) as their 0-d array copies.
_SCALARS = frozenset({float, int, bool, np.float64, np.int64, np.bool_})


class Log:
    """Columns of per-cycle values.

    ``log.append(t=..., tau=...)`` adds a row; ``log["tau"]`` is then an array
    of shape ``(n_rows, ...)``. Every row must give the same keys.
    """

    def __init__(self) -> None:
        self._rows: dict[str, list[Any]] = {}
        self._arrays: dict[str, np.ndarray] = {}
        self.n = 0

    def append(self, **values: Any) -> None:
        """Add one row (arrays are copied: later changes to them are not logged)."""
        rows = self._rows
        if not self.n:
            rows.update((key, []) for key in values)
        elif values.keys() != rows.keys():
            missing = set(rows) ^ set(values)
            raise ConfigurationError(f"log row keys differ from the first row's: {sorted(missing)}")
        for key, value in values.items():
            if type(value) not in _SCALARS:
                value = value.copy() if type(value) is np.ndarray else np.array(value, copy=True)
            rows[key].append(value)
        self.n += 1
        if self._arrays:
            self._arrays.clear()

    def __getitem__(self, key: str) -> np.ndarray:
        if key not in self._rows:
            raise KeyError(f"no column {key!r} in the log; columns are {sorted(self._rows)}")
        if key not in self._arrays:
            self._arrays[key] = np.array(self._rows[key])
        return self._arrays[key]

    def __contains__(self, key: object) -> bool:
        return key in self._rows

    def keys(self) -> list[str]:
        """Column names."""
        return list(self._rows)

    def save(self, path: str | Path) -> None:
        """Write every column to a compressed ``.npz`` file."""
        arrays = {k: self[k] for k in self._rows}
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
