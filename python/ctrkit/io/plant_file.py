"""Plant files: the simulated actuators of the control loop (docs/plant-format.md)."""

from __future__ import annotations

from importlib import resources
from pathlib import Path
from typing import Optional, Union

from .. import _core
from ..errors import PlantFileError

__all__ = ["PlantFileError", "load_plant"]


def load_plant(path: Optional[Union[str, Path]] = None):
    """A _core.PlantSettings from a plant YAML file (default: the built-in one).

    Reading and checks are in C++ (``ctrkit::load_plant_file``); keys the file
    leaves out keep their defaults."""
    if path is None:
        path = Path(str(resources.files("ctrkit") / "plants" / "default.yaml"))
    return _core.load_plant_file(str(path))  # PlantFileError from C++
