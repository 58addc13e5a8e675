"""Offscreen pictures of a MuJoCo world (``MUJOCO_GL=egl`` on machines without a display)."""

from __future__ import annotations

import contextlib
import os
import struct
import zlib
from pathlib import Path

import numpy as np

from ..exceptions import ConfigurationError
from ..io import atomic_write, write_bytes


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


def check_display() -> None:
    """Refuse a viewer where there is no display.

    Raises:
        ConfigurationError: If neither ``DISPLAY`` nor ``WAYLAND_DISPLAY`` is set.
    """
    if not (os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY")):
        raise ConfigurationError(
            "--view needs a display (DISPLAY is not set); on a machine without one, "
            "render offscreen with --video PATH.mp4"
        )


def check_video_encoder() -> None:
    """Refuse a video where its encoder is not installed.

    Raises:
        ConfigurationError: If ``imageio-ffmpeg`` cannot be imported.
    """
    try:
        import imageio_ffmpeg  # noqa: F401
    except ImportError:
        raise ConfigurationError('videos need imageio-ffmpeg: pip install "wbc[view]"') from None


class VideoRecorder:
    """Offscreen MP4 of a run: an observer (``recorder(t, world)`` after each cycle)
    that renders a frame each ``1 / fps`` of simulated time and encodes it with
    FFmpeg (``imageio-ffmpeg``, H.264).

    The frames go to a temporary file beside ``path``; :meth:`close` finishes the
    encoding and moves it onto ``path`` (a video is there whole or not at all),
    :meth:`abort` removes it.

    Args:
        model: The MuJoCo model (``world.model``).
        path: Where the MP4 goes (``.mp4``).

    Keyword Args:
        fps: Frames per simulated second.
        camera: MJCF camera name.
        width, height: Frame size [px] (multiples of 16).

    Raises:
        ConfigurationError: If ``path`` is not ``.mp4``, the camera is unknown,
            ``imageio-ffmpeg`` is missing or offscreen rendering is unavailable.
    """

    def __init__(
        self,
        model,
        path: str | os.PathLike[str],
        *,
        fps: float = 30.0,
        camera: str = "front",
        width: int = 640,
        height: int = 480,
    ) -> None:
        import mujoco

        self.path = Path(path)
        if self.path.suffix.lower() != ".mp4":
            raise ConfigurationError(
                f"videos are MP4 files: {os.fspath(path)!r} does not end in .mp4"
            )
        if not (np.isfinite(fps) and 1.0 <= fps <= 240.0):
            raise ConfigurationError(f"video fps = {fps!r} is outside [1, 240]")
        if mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_CAMERA, camera) < 0:
            raise ConfigurationError(f"unknown camera {camera!r}")
        check_video_encoder()
        import imageio_ffmpeg

        try:
            self._renderer = mujoco.Renderer(model, height, width)
        except mujoco.FatalError as exc:
            raise ConfigurationError(
                f"cannot render offscreen ({exc}); without a display set MUJOCO_GL=egl"
            ) from exc
        self.camera, self.fps = camera, float(fps)
        self.frames = 0
        self._next = 0.0
        self._stack = contextlib.ExitStack()
        self._file = self._stack.enter_context(atomic_write(self.path))
        self._encoder = imageio_ffmpeg.write_frames(
            self._file.name,
            (width, height),
            fps=self.fps,
            codec="libx264",
            pix_fmt_in="rgb24",
            output_params=["-f", "mp4"],  # the temporary file's suffix is not .mp4
            macro_block_size=16,
        )
        self._encoder.send(None)  # start FFmpeg

    def __call__(self, t: float, world) -> None:
        if t + 1e-9 < self._next:
            return
        self._next += 1.0 / self.fps
        self._renderer.update_scene(world.data, camera=self.camera)
        self._encoder.send(np.ascontiguousarray(self._renderer.render()).tobytes())
        self.frames += 1

    def close(self) -> None:
        """Finish the video and move it onto :attr:`path`."""
        self._encoder.close()
        self._renderer.close()
        self._stack.close()

    def abort(self) -> None:
        """Stop and leave no file."""
        with contextlib.suppress(Exception):
            self._encoder.close()
        self._renderer.close()
        self._stack.__exit__(RuntimeError, RuntimeError("aborted"), None)


class Viewer:
    """MuJoCo's passive viewer at real time: an observer that shows each cycle and
    waits for the wall clock to catch up with the simulation.

    Raises:
        ConfigurationError: If no display is available (``DISPLAY`` or
            ``WAYLAND_DISPLAY`` unset), with what to do instead.
    """

    def __init__(self, model, data) -> None:
        check_display()
        import time

        import mujoco.viewer

        self._clock = time.perf_counter
        self._sleep = time.sleep
        self._handle = mujoco.viewer.launch_passive(model, data)
        self._start: float | None = None

    def __call__(self, t: float, world) -> None:
        if not self._handle.is_running():
            return
        now = self._clock()
        if self._start is None:
            self._start = now - t
        ahead = t - (now - self._start)
        if ahead > 0:
            self._sleep(ahead)
        self._handle.sync()

    def close(self) -> None:
        """Close the window."""
        self._handle.close()
