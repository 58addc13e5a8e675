"""The package's metadata agrees with what its dependencies accept."""

from __future__ import annotations

import importlib.metadata
import tomllib
from pathlib import Path

from packaging.requirements import Requirement
from packaging.specifiers import SpecifierSet

PYPROJECT = Path(__file__).resolve().parents[1] / "pyproject.toml"


def test_the_python_floor_is_one_every_dependency_accepts():
    """``requires-python``'s floor must be a Python that each installed runtime
    dependency declares it supports, or pip on that Python fails to resolve
    the dependency instead of saying that wbc needs a newer Python."""
    project = tomllib.loads(PYPROJECT.read_text())["project"]
    (floor,) = (s.version for s in SpecifierSet(project["requires-python"]) if s.operator == ">=")
    refused = {}
    for line in project["dependencies"]:
        name = Requirement(line).name
        accepts = importlib.metadata.metadata(name).get("Requires-Python")
        if accepts and not SpecifierSet(accepts).contains(floor):
            refused[name] = accepts
    assert not refused, f"requires-python >= {floor}, but these refuse Python {floor}: {refused}"
