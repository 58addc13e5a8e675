"""``wbc plot LOG.npz``: the grasp of a run against time, in one picture.

Six panels from a log written by ``wbc run ... --log LOG.npz``: the squeeze
(its setpoint, what the QP planned and what MuJoCo measured), each pad's
measured force and moment, each pad's cone margin, the slip of each pad on
the box, the tank's energy with its floor, and the tracking error of the box.
A panel whose columns the log lacks (a scenario without a box, a log from a
baseline) says so instead of being drawn.

Needs matplotlib (``pip install "wbc[view]"``).
"""

from __future__ import annotations

import os
from collections.abc import Mapping
from pathlib import Path

import numpy as np

from ..exceptions import ConfigurationError
from ..io import atomic_write


def plot_log(
    columns: Mapping[str, np.ndarray],
    path: str | os.PathLike[str],
    *,
    title: str = "",
) -> list[str]:
    """Draw the six grasp panels of a log into a PNG at ``path`` (written atomically).

    Returns:
        The panels that could not be drawn, each with the missing column.

    Raises:
        ConfigurationError: If ``path`` does not end in ``.png``.
    """
    if Path(path).suffix.lower() != ".png":
        raise ConfigurationError(f"plots are PNG files: {os.fspath(path)!r} does not end in .png")
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    t = np.asarray(columns["t"])
    fig, axes = plt.subplots(3, 2, figsize=(12, 9), sharex=True, layout="constrained")
    missing: list[str] = []

    def need(ax, panel: str, *keys: str) -> bool:
        absent = [k for k in keys if k not in columns]
        if absent:
            missing.append(f"{panel} (no {', '.join(absent)})")
            ax.text(0.5, 0.5, f"no {', '.join(absent)} in the log", ha="center", va="center")
            ax.set_title(panel)
        return not absent

    ax = axes[0, 0]
    if need(ax, "squeeze", "squeeze_setpoint", "wrench_qp", "wrench_measured"):
        ax.plot(t, columns["squeeze_setpoint"], "k--", label="setpoint")
        if "squeeze_target" in columns:  # the grip reflex's raise over the setpoint
            ax.plot(t, columns["squeeze_target"], "k:", label="target")
        ax.plot(t, columns["wrench_qp"][:, :, 2].mean(axis=1), label="QP")
        ax.plot(t, columns["wrench_measured"][:, :, 2].mean(axis=1), label="measured (MuJoCo)")
        ax.set(title="squeeze (mean pad normal force)", ylabel="N")
        ax.legend(loc="lower right")

    ax = axes[0, 1]
    if need(ax, "pad wrenches", "wrench_measured"):
        w = columns["wrench_measured"]
        twin = ax.twinx()
        for k in range(w.shape[1]):
            (line,) = ax.plot(t, np.linalg.norm(w[:, k, :3], axis=1), label=f"pad {k} |f|")
            twin.plot(t, np.linalg.norm(w[:, k, 3:], axis=1), ":", color=line.get_color())
        ax.set(title="measured pad wrench: |f| (solid), |m| (dotted)", ylabel="N")
        twin.set_ylabel("N·m")
        ax.legend(loc="lower right")

    ax = axes[1, 0]
    if need(ax, "cone margin", "cone_margin"):
        margin = columns["cone_margin"]
        for k in range(margin.shape[1]):
            ax.plot(t, margin[:, k], label=f"pad {k}")
        ax.axhline(0.0, color="r", lw=0.8)
        ax.set(title="cone margin of the measured wrench (≥ 0: inside)", ylabel="-")
        ax.legend(loc="lower right")

    ax = axes[1, 1]
    if need(ax, "slip", "slip"):
        slip = columns["slip"]
        for k in range(slip.shape[1]):
            ax.plot(t, 1e3 * slip[:, k], label=f"pad {k}")
        ax.set(title="pad slip on the box since the grasp (MuJoCo)", ylabel="mm")
        ax.legend(loc="upper left")

    ax = axes[2, 0]
    if need(ax, "tank", "tank"):
        ax.plot(t, columns["tank"], label="T")
        if "tank_floor" in columns:
            ax.plot(t, columns["tank_floor"], "r--", label="floor")
        ax.set(title="energy tank", ylabel="J", xlabel="t [s]")
        ax.legend(loc="upper right")

    ax = axes[2, 1]
    if need(ax, "tracking error", "object_position", "target_position"):
        error = np.linalg.norm(columns["object_position"] - columns["target_position"], axis=1)
        ax.plot(t, 1e3 * error)
        ax.set(title="box position error to its reference (MuJoCo)", ylabel="mm", xlabel="t [s]")

    if title:
        fig.suptitle(title)
    with atomic_write(path) as file:
        fig.savefig(file, format="png", dpi=90)
    plt.close(fig)
    return missing
