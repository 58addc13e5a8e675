"""Output files: written whole or not at all, at the path given."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from wbc.io import atomic_write
from wbc.log import Log, read_log, write_json
from wbc.tools.render import write_png


class _Unpicklable:
    """A log value whose saving fails half-way through the file."""

    def __init__(self, error: type[BaseException]) -> None:
        self.error = error

    def __reduce__(self):  # type: ignore[override]
        raise self.error("cannot pickle this")


def _files(folder: Path) -> list[str]:
    return sorted(p.name for p in folder.iterdir())


def test_a_failing_write_leaves_the_old_file_and_nothing_else(tmp_path: Path) -> None:
    path = tmp_path / "out.json"
    path.write_text("old\n")
    with pytest.raises(RuntimeError), atomic_write(path) as file:
        file.write(b"new, but only half of it")
        raise RuntimeError("disk full")
    assert path.read_text() == "old\n"
    assert _files(tmp_path) == ["out.json"]


@pytest.mark.parametrize("error", [RuntimeError, KeyboardInterrupt])
def test_a_log_whose_save_fails_midway_leaves_the_old_log(
    tmp_path: Path, error: type[BaseException]
) -> None:
    path = tmp_path / "log.npz"
    good = Log()
    for k in range(3):
        good.append(t=0.1 * k, tau=np.full(2, float(k)))
    good.save(path)
    bad = Log()
    bad.append(t=0.0, tau=np.zeros(2), junk=_Unpicklable(error))
    with pytest.raises(error):
        bad.save(path)  # t and tau are in the archive by then, junk fails
    assert _files(tmp_path) == ["log.npz"]
    saved = read_log(path)
    assert sorted(saved.columns) == ["t", "tau"] and saved.events == []
    np.testing.assert_array_equal(saved.columns["tau"][:, 0], [0.0, 1.0, 2.0])


def test_json_and_png_replace_the_old_file_whole(tmp_path: Path) -> None:
    summary = tmp_path / "m.json"
    write_json(summary, {"ok": True})
    with pytest.raises(TypeError):
        write_json(summary, {"ok": False, "what": object()})
    assert json.loads(summary.read_text()) == {"ok": True}
    write_json(summary, {"ok": False, "value": np.float64(1.5)})
    assert json.loads(summary.read_text()) == {"ok": False, "value": 1.5}

    picture = tmp_path / "p.png"
    write_png(picture, np.zeros((4, 5, 3), np.uint8))
    assert picture.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert _files(tmp_path) == ["m.json", "p.png"]


def test_a_new_file_gets_the_usual_permissions(tmp_path: Path) -> None:
    import os

    mask = os.umask(0o022)
    try:
        write_json(tmp_path / "m.json", {})
    finally:
        os.umask(mask)
    assert (tmp_path / "m.json").stat().st_mode & 0o777 == 0o644


def test_a_path_is_used_as_given_or_refused(tmp_path: Path) -> None:
    log = Log()
    log.append(t=0.0)
    with pytest.raises(ValueError, match=r"does not end in \.npz"):
        log.save(tmp_path / "a.csv")
    with pytest.raises(ValueError, match=r"PNG only.*does not end in \.png"):
        write_png(tmp_path / "x.jpg", np.zeros((2, 2, 3), np.uint8))
    assert _files(tmp_path) == []
    log.save(tmp_path / "a.NPZ")
    assert _files(tmp_path) == ["a.NPZ"]
