"""Seeing a run: the log's units, ``wbc plot``, ``wbc run --video`` and ``--view``."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from wbc.log import read_log
from wbc.tools.cli import main

PNG = b"\x89PNG\r\n\x1a\n"


@pytest.fixture(scope="module")
def lift_log(tmp_path_factory: pytest.TempPathFactory) -> Path:
    path = tmp_path_factory.mktemp("log") / "lift.npz"
    main(["run", "lift", "--duration", "0.3", "--log", str(path)])
    return path


def test_the_log_carries_a_units_table_and_the_grasp_seen_from_mujoco(lift_log: Path) -> None:
    columns, units, _ = read_log(lift_log)
    n = len(columns["t"])
    slip, offset = columns["slip"], columns["pad_offset"]
    squeeze, wrenches = columns["squeeze_measured"], columns["wrench_measured"]
    assert units["t"] == "s" and units["tau"] == "N·m" and units["slip"] == "m"
    assert units["wrench_measured"].startswith("N, N·m")
    missing = {c for c in columns if c not in units}
    assert missing == set(), f"columns without a unit: {sorted(missing)}"
    assert n == 300 and slip.shape == (n, 2)
    np.testing.assert_array_equal(slip, np.hypot(offset[:, :, 0], offset[:, :, 1]))
    np.testing.assert_array_equal(squeeze, wrenches[:, :, 2].mean(axis=1))


def test_wbc_plot_draws_the_log_into_a_png(lift_log: Path, tmp_path: Path) -> None:
    out = tmp_path / "lift.png"
    assert main(["plot", str(lift_log), "-o", str(out)]) == 0
    data = out.read_bytes()
    assert data.startswith(PNG) and len(data) > 20_000  # six drawn panels, not an empty page
    assert [p.name for p in tmp_path.iterdir()] == ["lift.png"]  # no temporary file left


def test_wbc_plot_says_which_panels_a_log_cannot_fill(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    log = tmp_path / "bare.npz"
    np.savez(log, t=np.linspace(0.0, 1.0, 11), tank=np.ones(11))
    assert main(["plot", str(log)]) == 0
    err = capsys.readouterr().err
    assert "not drawn: slip (no slip)" in err and "tank" not in err
    assert (tmp_path / "bare.png").read_bytes().startswith(PNG)


def test_wbc_plot_refuses_what_is_not_a_log(tmp_path: Path) -> None:
    assert main(["plot", str(tmp_path / "absent.npz")]) == 2
    (tmp_path / "text.npz").write_text("not a log")
    assert main(["plot", str(tmp_path / "text.npz")]) == 2
    assert main(["plot", str(tmp_path / "text.npz"), "-o", str(tmp_path / "x.jpg")]) == 2


def test_wbc_run_video_writes_a_playable_mp4(tmp_path: Path) -> None:
    import imageio_ffmpeg

    video = tmp_path / "lift.mp4"
    assert main(
        ["run", "lift", "--duration", "0.25", "--video", str(video), "--video-fps", "8"]
    ) in (
        0,
        1,  # a run this short misses its post-lift metrics; the video is what is tested
    )
    frames = imageio_ffmpeg.read_frames(str(video))
    meta = next(frames)
    first = np.frombuffer(next(frames), np.uint8).reshape(meta["size"][1], meta["size"][0], 3)
    assert meta["size"] == (640, 480) and meta["fps"] == 8
    assert first.std() > 10  # a rendered scene, not a blank frame
    assert 1 + sum(1 for _ in frames) == 3  # t = 0, 0.125 and 0.25 s
    assert [p.name for p in tmp_path.iterdir()] == ["lift.mp4"]


def test_wbc_run_view_without_a_display_is_refused_before_the_run(
    monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    assert main(["run", "lift", "--duration", "0.1", "--view"]) == 2
    out = capsys.readouterr()
    assert "--view needs a display" in out.err and "running" not in out.out
