"""Write the README's pictures from one run of ``lift``: a strip of video frames
(``docs/lift_strip.png``) and the plot of its log (``docs/lift_plot.png``).

Usage: ``python docs/make_pictures.py`` (needs the ``view`` extra). It runs
``wbc run lift --log ... --video ...`` into a temporary folder, then picks
four frames of the video and draws the log with ``wbc plot``.
"""

from __future__ import annotations

import sys
import tempfile
from pathlib import Path

import numpy as np

from wbc.tools.cli import main
from wbc.tools.render import write_png

DOCS = Path(__file__).resolve().parent
#: Times of the strip's frames [s]: grasp, lifted, mid-circle, end of the circle.
STRIP_TIMES = (0.0, 2.3, 4.3, 6.3)
FPS = 10


def frames_at(video: Path, times: tuple[float, ...], fps: float) -> list[np.ndarray]:
    """The video's frames nearest ``times`` [s], as ``(h, w, 3)`` arrays."""
    import imageio_ffmpeg

    reader = imageio_ffmpeg.read_frames(str(video))
    width, height = next(reader)["size"]
    wanted = {round(t * fps) for t in times}
    frames = [
        np.frombuffer(raw, np.uint8).reshape(height, width, 3)
        for k, raw in enumerate(reader)
        if k in wanted
    ]
    return frames


def main_pictures() -> int:
    with tempfile.TemporaryDirectory() as folder:
        log, video = Path(folder) / "lift.npz", Path(folder) / "lift.mp4"
        argv = ["run", "lift", "--duration", "6.5", "--log", str(log)]
        code = main([*argv, "--video", str(video), "--video-fps", str(FPS)])
        if code != 0:
            print(f"wbc run lift failed (exit {code}): no pictures written", file=sys.stderr)
            return code
        frames = frames_at(video, STRIP_TIMES, FPS)
        strip = np.concatenate([f[40:-40:2, 40:-40:2] for f in frames], axis=1)
        write_png(DOCS / "lift_strip.png", strip)
        return main(["plot", str(log), "-o", str(DOCS / "lift_plot.png")])


if __name__ == "__main__":
    raise SystemExit(main_pictures())
