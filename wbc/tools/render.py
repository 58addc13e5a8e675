"""Offscreen pictures of a MuJoCo world (``MUJOCO_GL=egl`` on machines without a display)."""

from __future__ import annotations

import os
import struct
import zlib
from pathlib import Path

import numpy as np

from ..exceptions import ConfigurationError
from ..io import write_bytes


def write_png(path: str | os.PathLike[str], image: np.ndarray) -> None:
    """Write an ``(h, w, 3)`` ``uint8`` RGB image as PNG (no imaging library needed),
    whole or not at all (:func:`wbc.io.atomic_write`).

    Raises:
        ConfigurationError: If ``path`` does not end in ``.png`` (PNG is the only
            format written: another suffix would name the file's format wrongly),
            or ``image`` is not ``(h, w, 3)``.
        OSError: If the file cannot be written.
    """
    if Path(path).suffix.lower() != ".png":
        raise ConfigurationError(
            f"pictures are written as PNG only: {os.fspath(path)!r} does not end in .png"
        )
    image = np.ascontiguousarray(image, dtype=np.uint8)
    if image.ndim != 3 or image.shape[2] != 3:
        raise ConfigurationError(f"expected an (h, w, 3) RGB image, got shape {image.shape}")
    h, w, _ = image.shape
    raw = b"".join(b"\x00" + image[row].tobytes() for row in range(h))

    def chunk(kind: bytes, data: bytes) -> bytes:
        body = kind + data
        crc = zlib.crc32(body) & 0xFFFFFFFF
        return struct.pack(">I", len(data)) + body + struct.pack(">I", crc)

    png = b"\x89PNG\r\n\x1a\n"
    png += chunk(b"IHDR", struct.pack(">IIBBBBB", w, h, 8, 2, 0, 0, 0))
    png += chunk(b"IDAT", zlib.compress(raw, 9))
    png += chunk(b"IEND", b"")
    write_bytes(path, png)


def snapshot(
    model,
    data,
    path: str | os.PathLike[str],
    *,
    camera: str = "front",
    width: int = 640,
    height: int = 480,
) -> None:
    """Render ``data`` from an MJCF camera and write it as PNG (see :func:`write_png`)."""
    import mujoco  # MUJOCO_GL is chosen in wbc/__init__.py

    if mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_CAMERA, camera) < 0:
        raise ConfigurationError(f"unknown camera {camera!r}")
    try:
        renderer = mujoco.Renderer(model, height, width)
    except mujoco.FatalError as exc:
        raise ConfigurationError(
            f"cannot render offscreen ({exc}); without a display set MUJOCO_GL=egl before "
            "mujoco is first imported (import wbc first, or export it in the shell)"
        ) from exc
    with renderer:
        renderer.update_scene(data, camera=camera)
        write_png(path, renderer.render())
