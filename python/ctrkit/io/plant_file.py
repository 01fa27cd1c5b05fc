"""Plant files: the simulated actuators of the control loop (docs/plant-format.md)."""

from __future__ import annotations

import math
from importlib import resources
from pathlib import Path
from typing import Optional, Union

import yaml

from .. import _core
from ..errors import PlantFileError

__all__ = ["PlantFileError", "load_plant"]

_KEYS = ("max_velocity", "max_acceleration", "viscous", "coulomb", "encoder_resolution", "kp", "ki", "kd")


def load_plant(path: Optional[Union[str, Path]] = None):
    """A _core.PlantSettings from a plant YAML file (default: the built-in one)."""
    if path is None:
        path = Path(str(resources.files("ctrkit") / "plants" / "default.yaml"))
    path = Path(path)
    try:
        data = yaml.safe_load(path.read_text())
    except (OSError, yaml.YAMLError) as exc:
        raise PlantFileError(f"{path}: cannot read: {exc}") from None
    if not isinstance(data, dict) or set(data) - {"rotation", "translation"}:
        raise PlantFileError(f"{path}: needs the mappings 'rotation' and 'translation' only")
    plant = _core.PlantSettings()
    for group in ("rotation", "translation"):
        section = data.get(group, {}) or {}
        if not isinstance(section, dict):
            raise PlantFileError(f"{path}: {group}: must be a mapping")
        act = getattr(plant, group)
        for key, value in section.items():
            if key not in _KEYS:
                raise PlantFileError(f"{path}: {group}: unknown key {key!r} (allowed: {', '.join(_KEYS)})")
            if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value) \
                    or value < 0 or (key in ("max_velocity", "max_acceleration") and value == 0):
                raise PlantFileError(f"{path}: {group}.{key}: must be a finite number >= 0 "
                                     f"(> 0 for limits), got {value!r}")
            setattr(act, key, float(value))
        setattr(plant, group, act)
    return plant
