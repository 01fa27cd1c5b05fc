"""The default model of a robot: fitted once, then read from the cache."""

from __future__ import annotations

from ..errors import FitError, ModelFileError
from ..io.model_file import cached_model_path
from ..model import Model, load_model
from ..robot import Robot
from .fit import fit_model

__all__ = ["cached_model"]


def cached_model(robot: Robot, on_fit=None, progress=None) -> Model:
    """The robot's default model from the cache (io.model_file.cache_dir), fitted and
    saved there on first use. ``on_fit(path)`` is called before a fit starts (it
    takes a while); ``progress(phase, fraction)`` during it (``fit_model``'s)."""
    path = cached_model_path(robot)
    if path.exists():
        try:
            return load_model(path, robot)
        except ModelFileError:
            pass  # damaged or stale: fit again
    if on_fit is not None:
        on_fit(path)
    try:
        model = fit_model(robot, progress=progress).model
    except FitError as exc:
        raise FitError(f"{exc}. So {robot.name} has no default real-time model: fit one with other settings "
                       f"(ctrkit fit {robot.argument} ..., then --model FILE), or use the exact IK (--ik exact)") from None
    model.save(path)
    return load_model(path, robot)
