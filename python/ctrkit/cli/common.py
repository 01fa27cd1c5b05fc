"""Shared pieces of the command line: number lists, robots and models named on it."""

from __future__ import annotations

import math
import sys
from pathlib import Path

from ..errors import UsageError

__all__ = ["IK_CHOICES", "UsageError", "add_ik_argument", "fit_default_model", "kinematics_from_arg", "model_from_arg",
           "parse_numbers", "random_generator"]


def parse_numbers(text: str, what: str) -> list[float]:
    """'1,2.5,-3' -> [1.0, 2.5, -3.0]; a clear UsageError otherwise."""
    values = []
    for part in text.split(","):
        part = part.strip()
        try:
            v = float(part)
        except ValueError:
            raise UsageError(f"{what}: {part!r} is not a number") from None
        if not math.isfinite(v):
            raise UsageError(f"{what}: {part!r} is not a finite number")
        values.append(v)
    return values


def random_generator(seed: int):
    """numpy's random Generator for ``--seed N``, N a whole number in [0, 2^64); a UsageError otherwise."""
    import numpy as np

    if not 0 <= seed < 2 ** 64:
        raise UsageError(f"--seed must be a whole number in [0, 2^64), got {seed}")
    return np.random.default_rng(seed)


def scene_path(arg: str) -> Path:
    """A scene named on the command line: a file, else a shipped scene of that name
    (``lumen_niti6``, ``chamber_dupont2010``, ...: python/ctrkit/scenes/), else the file
    as given (whose reader then says it does not exist)."""
    from ..io.scene_file import builtin_scene_path

    path = Path(arg)
    if path.exists() or "/" in arg or path.suffix:
        return path
    shipped = builtin_scene_path(arg)
    return shipped if shipped is not None else path


def model_from_arg(arg: str):
    """A model file, or a robot (built-in name or YAML file): its cached default model."""
    from ..model import load_model
    from ..robot import load_robot

    if _is_model_file(Path(arg)):
        return load_model(arg)
    robot = load_robot(arg)
    return fit_default_model(robot, lambda text: print(f"ctrkit: {text}", file=sys.stderr))


def fit_default_model(robot, say):
    """The robot's cached default model, fitted once if missing: ``say`` tells that it
    fits, and the fit's progress goes to stderr (bars on a terminal, else lines)."""
    from ..apps.progress import ProgressReport
    from ..fitting import cached_model

    with ProgressReport(f"fit {robot.name}") as report:
        return cached_model(robot, on_fit=lambda p: say(f"fitting the default model of {robot.name} once "
                                                        f"(cached in {p})"), progress=report)


IK_CHOICES = ("auto", "exact", "model")


def _is_model_file(path: Path) -> bool:
    return path.is_file() and path.suffix not in (".yaml", ".yml")


def add_ik_argument(parser) -> None:
    """Adds ``--ik exact|model|auto`` to a command that solves IK."""
    parser.add_argument("--ik", choices=IK_CHOICES, default="auto",
                        help="which IK: 'model' (the fitted real-time model, fitted once and cached if "
                             "needed), 'exact' (the exact model: no model file, no fit) or 'auto' "
                             "(default: a fitted model where one exists and is valid, else exact; says which)")


def kinematics_from_arg(arg: str, mode: str, model_file: str = None, say=None, loop: bool = True):
    """What the IK runs on for ``--ik MODE`` (the Kinematics protocol): a fitted
    :class:`~ctrkit.model.Model` or :class:`~ctrkit.ik.ExactKinematics`.

    `arg` is a robot (built-in name or YAML file) or a model file; `model_file` an
    explicit model file (``ctrkit demo --model``). ``model``: that model, or the robot's
    cached default model (fitted once if missing). ``exact``: the exact model (no model
    file, no fit). ``auto``: a model file given, else the robot's cached default model if
    one exists and loads for this robot, else the exact model. ``loop``: for the 1 kHz
    loop (``ctrkit ik`` passes False), which holds rather than command joints outside a
    model's domain and does not switch solvers mid-run: ``auto`` then passes over a
    cached model whose domain is only the snap-free part of the robot's joint space (a
    fit that found a fold, ``fit.stable_domain`` in its header) and takes the exact
    model. Which one is said through ``say`` (default: stderr, so that stdout stays
    clean for --json)."""
    from ..errors import ModelFileError
    from ..ik import ExactKinematics
    from ..io.model_file import cached_model_path
    from ..model import load_model
    from ..robot import load_robot

    if mode not in IK_CHOICES:
        raise UsageError(f"--ik must be one of {', '.join(IK_CHOICES)}, got {mode!r}")
    say = say or (lambda text: print(f"ctrkit: {text}", file=sys.stderr))
    path = Path(arg)
    given = Path(model_file) if model_file else (path if _is_model_file(path) else None)
    if given is not None:
        model = load_model(given, load_robot(arg) if model_file else None)
        if mode == "exact":
            return ExactKinematics(model.robot)
        if mode == "auto":
            say(f"--ik auto: the fitted model {given}")
        return model
    robot = load_robot(arg)
    if mode == "exact":
        return ExactKinematics(robot)
    if mode == "model":
        return fit_default_model(robot, say)
    cached = cached_model_path(robot)
    if cached.exists():
        try:
            model = load_model(cached, robot)
        except ModelFileError as exc:
            say(f"--ik auto: the cached model of {robot.name} is not usable ({exc}): the exact model's IK")
            return ExactKinematics(robot)
        fit = model.header.get("fit") or {}
        if loop and fit.get("stable_domain"):
            share = fit.get("domain_fraction")
            held = f"{100 * share:.0f} % of " if isinstance(share, (int, float)) else "part of "
            say(f"--ik auto: the fitted model of {robot.name} ({cached}) covers only {held}its stable joint space "
                "(the snap-free part; the loop would hold outside it): the exact model's IK (--ik model uses the "
                "model)")
            return ExactKinematics(robot)
        say(f"--ik auto: the fitted model of {robot.name} ({cached})")
        return model
    say(f"--ik auto: no fitted model of {robot.name} (none cached; `ctrkit fit {robot.argument}` makes one): "
        f"the exact model's IK")
    return ExactKinematics(robot)
