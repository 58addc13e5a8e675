"""Named robots: arm descriptions of the ``example-robot-data`` package.

``example-robot-data`` (PyPI, ≈ 130 MB, ``pip install 'wbc[robots]'``)
ships URDFs with meshes under its share folder. Each :class:`Robot` here
names one: the file, the flange link the pads are welded to and how far in
front of the flange the pad surface sits; :mod:`wbc.setup` reads it when an
:class:`~wbc.setup.Arm` names a robot instead of a file.
"""

from __future__ import annotations

import importlib.metadata
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .exceptions import ConfigurationError


@dataclass(frozen=True)
class Robot:
    """One arm of ``example-robot-data``.

    Attributes:
        name: Registry name (``"ur5"``).
        file: URDF path inside the package's ``robots`` folder.
        flange: Link the pads are welded to (what hangs below is removed).
        pad_offset: Distance from the flange origin to the pad surface along
            the flange ``z`` axis [m].
        summary: One line for ``wbc list``.
        home: A posture with the flange in front of the base at about table
            height [rad], ``(n_joints,)`` (the start of grasp searches).
    """

    name: str
    file: str
    flange: str
    pad_offset: float
    summary: str
    home: tuple[float, ...]


#: The registered robots, by name.
ROBOTS: dict[str, Robot] = {
    r.name: r
    for r in (
        Robot(
            "panda",
            "panda_description/urdf/panda.urdf",
            "panda_hand",
            0.1,
            "Franka Panda, 7 DoF (fingers replaced by the pad)",
            (0.0, -0.785, 0.0, -2.356, 0.0, 1.571, 0.785),
        ),
        *(
            Robot(
                f"ur{size}",
                f"ur_description/urdf/ur{size}_robot.urdf",
                "tool0",
                0.05,
                f"Universal Robots UR{size}, 6 DoF",
                (0.0, -1.57, 1.57, -1.57, -1.57, 0.0),
            )
            for size in (3, 5, 10)
        ),
        Robot(
            "xarm7",
            "xarm_description/urdf/xarm7.urdf",
            "link_eef",
            0.05,
            "UFACTORY xArm7, 7 DoF",
            (0.0, -0.3, 0.0, 0.9, 0.0, 1.2, 0.0),
        ),
    )
}


def home_posture(description: str, lower: np.ndarray, upper: np.ndarray) -> np.ndarray:
    """The registered home posture of ``description``, else the middle of the
    joint ranges ``lower``, ``upper`` ``(n,)`` [rad] (0 where unlimited)."""
    robot = ROBOTS.get(description)
    if robot is not None and len(robot.home) == len(lower):
        return np.array(robot.home, dtype=float)
    middle = 0.5 * (np.asarray(lower) + np.asarray(upper))
    return np.where(np.isfinite(middle), middle, 0.0)


def example_robot_data() -> Path:
    """The ``robots`` folder of the installed ``example-robot-data`` package.

    Raises:
        ConfigurationError: If the package is not installed.
    """
    try:
        dist = importlib.metadata.distribution("example-robot-data")
    except importlib.metadata.PackageNotFoundError:
        raise ConfigurationError(
            "the named robots need the example-robot-data package: pip install 'wbc[robots]'"
        ) from None
    folder = Path(str(dist.locate_file("cmeel.prefix/share/example-robot-data/robots")))
    if not folder.is_dir():
        raise ConfigurationError(f"example-robot-data has no robots folder at {str(folder)!r}")
    return folder


def robot_path(name: str) -> Path:
    """URDF file of the registered robot ``name``.

    Raises:
        ConfigurationError: If ``name`` is not registered or the package is missing.
    """
    if name not in ROBOTS:
        raise ConfigurationError(f"unknown robot {name!r}; robots are {sorted(ROBOTS)}")
    return example_robot_data() / ROBOTS[name].file
