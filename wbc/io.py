"""Output files: checked before a run, written whole or not at all.

:func:`atomic_write` is the one way wbc writes a file (JSON summaries, ``.npz``
logs, PNG pictures): the bytes go to a temporary file in the target's folder,
are flushed and synced to disk, and the temporary file then replaces the
target in one ``os.replace``. A reader sees the old file or the new one,
never a part; a write that fails (full disk, an exception, Ctrl-C) leaves
the old file as it was and no temporary file behind.

:func:`check_output_path` tells before a run whether a path can be written
(its folder exists and is writable, its suffix is the format's), so that a
bad path is refused before hours of simulation rather than after.
"""

from __future__ import annotations

import contextlib
import os
import tempfile
from collections.abc import Iterator
from pathlib import Path
from typing import BinaryIO

from .exceptions import ConfigurationError

#: What a file of each suffix is, for the message that refuses another suffix.
_FORMATS = {
    ".json": "the file is JSON",
    ".npz": "the log is a NumPy .npz archive",
    ".png": "pictures are PNG only",
}


class OutputPathError(ConfigurationError):
    """An output path that cannot be written as given (message: the path and why)."""


def check_output_path(path: str | os.PathLike[str], suffix: str, what: str) -> Path:
    """``path`` as a :class:`~pathlib.Path`, if a file of the format ``suffix`` can be
    written there.

    Args:
        path: The output file.
        suffix: The format's suffix (``".json"``, ``".npz"``, ``".png"``); compared
            without regard to case.
        what: What the file is, for the message (e.g. ``"--json"``).

    Raises:
        OutputPathError: If the suffix differs, the folder does not exist, is not a
            folder or is not writable, or ``path`` is a folder (one line naming
            ``path`` and what is wrong).
    """
    text = os.fspath(path)
    if not text:
        raise OutputPathError(f"{what}: empty path")
    target = Path(text)
    if target.suffix.lower() != suffix:
        kind = _FORMATS.get(suffix, f"the file is {suffix}")
        raise OutputPathError(
            f"{what} {text}: the name must end in {suffix} "
            f"({kind}, written at exactly the path given)"
        )
    if target.is_dir():
        raise OutputPathError(f"{what} {text}: is a folder")
    folder = target.parent
    if not folder.exists():
        raise OutputPathError(f"{what} {text}: folder {folder} does not exist")
    if not folder.is_dir():
        raise OutputPathError(f"{what} {text}: {folder} is not a folder")
    if not os.access(folder, os.W_OK | os.X_OK):
        raise OutputPathError(f"{what} {text}: folder {folder} is not writable")
    return target


def _umask() -> int:
    """The process's file mode creation mask."""
    mask = os.umask(0)
    os.umask(mask)
    return mask


@contextlib.contextmanager
def atomic_write(path: str | os.PathLike[str]) -> Iterator[BinaryIO]:
    """Open a temporary file beside ``path`` for writing bytes; on a clean exit of the
    block it is flushed, synced and moved onto ``path`` (``os.replace``). Its
    ``name`` is the temporary file's path, for writers that need a path.

    If the block raises (also ``KeyboardInterrupt``), the temporary file is removed
    and ``path`` is left as it was. The new file gets the mode of the file it
    replaces, or the usual ``0o666 & ~umask`` of a new file.

    Raises:
        OSError: If the folder cannot be written, the disk is full, ...
    """
    target = Path(path)
    folder = target.parent
    fd, tmp = tempfile.mkstemp(prefix=f".{target.name}.", suffix=".tmp", dir=folder)
    os.close(fd)  # reopened by name, so that ``file.name`` is the temporary path
    try:
        with open(tmp, "wb") as file:
            yield file
            file.flush()
            os.fsync(file.fileno())
        try:
            mode = os.stat(target).st_mode & 0o7777
        except FileNotFoundError:
            mode = 0o666 & ~_umask()
        os.chmod(tmp, mode)
        os.replace(tmp, target)
    except BaseException:
        with contextlib.suppress(FileNotFoundError):
            os.unlink(tmp)
        raise
    _sync_folder(folder)


def _sync_folder(folder: Path) -> None:
    """Sync a folder's entries (the rename) to disk, where the system allows it."""
    try:
        fd = os.open(folder, os.O_RDONLY)
    except OSError:
        return
    try:
        with contextlib.suppress(OSError):
            os.fsync(fd)
    finally:
        os.close(fd)


def write_bytes(path: str | os.PathLike[str], data: bytes) -> None:
    """Write ``data`` to ``path`` atomically (see :func:`atomic_write`)."""
    with atomic_write(path) as file:
        file.write(data)
