"""The MJCF files that ship with wbc, found wherever wbc is installed.

They live beside the scenario scripts (``scenarios/assets`` in a checkout,
``wbc/scenarios/assets`` in an installed package)::

    from wbc import RobotModel, assets

    robot = RobotModel.from_mjcf(assets.path("dual_panda.xml"))
"""

from __future__ import annotations

from pathlib import Path

from .exceptions import ConfigurationError


def folder() -> Path:
    """The folder of the shipped MJCF files (the checkout's, else the installed copy)."""
    here = Path(__file__).resolve().parent
    checkout = here.parent / "scenarios" / "assets"
    return checkout if checkout.is_dir() else here / "scenarios" / "assets"


def names() -> list[str]:
    """File names of the shipped models, sorted."""
    return sorted(p.name for p in folder().glob("*.xml"))


def path(name: str) -> Path:
    """The shipped model ``name`` (e.g. ``"dual_panda.xml"``).

    Raises:
        ConfigurationError: If no shipped model has that name.
    """
    found = folder() / name
    if Path(name).name != name or not found.is_file():
        raise ConfigurationError(f"no shipped model {name!r}; there are {names()}")
    return found
