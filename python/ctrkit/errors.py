"""The errors ctrkit raises on purpose: one hierarchy, rooted at :class:`Error`.

* :class:`InputError`: the input cannot be used (a robot, model, plant, scene or
  trajectory file, a joint vector, a command-line option, a fit that cannot be
  made as asked). The message names the file, field and value. The command line
  exits with status 2 on these, and only on these.
* The C++ core's one input error (``ctrkit::InputError``, and the file errors
  derived from it) arrives in Python as these classes: the bindings translate
  it once (python/bindings/error_bindings.cpp).
* Any other :class:`Error` (and any other exception) is a failure of ctrkit
  itself or of the machine: the command line exits with status 1.

``InputError`` is also a ``ValueError``, so code written against the older
per-module errors keeps working.
"""

from __future__ import annotations

__all__ = [
    "Error",
    "FitError",
    "InputError",
    "ModelFileError",
    "PacketError",
    "PlantFileError",
    "RobotFileError",
    "RobotFileWarning",
    "SceneError",
    "TrajectoryFileError",
    "UsageError",
]


class Error(Exception):
    """Base class of every error ctrkit raises on purpose."""


class InputError(Error, ValueError):
    """Bad input, and why (the message names the file, field and value)."""


class UsageError(InputError):
    """A command-line option or argument that cannot be used."""


class RobotFileError(InputError):
    """A robot file (or robot dictionary) that cannot be used, and why."""


class ModelFileError(InputError):
    """A model file that cannot be used, and why (the message names the file)."""


class PlantFileError(InputError):
    """A plant file (simulated actuators) that cannot be used, and why."""


class SceneError(InputError):
    """A bead scene that cannot be used or laid out, and why."""


class TrajectoryFileError(InputError):
    """A master trajectory (CSV) that cannot be used, and why."""


class PacketError(InputError):
    """A network packet that is not a valid ctrkit packet, and why."""


class FitError(InputError):
    """The model cannot be fitted as asked (fold, accuracy targets, bad options), and why."""


class RobotFileWarning(UserWarning):
    """A robot file's value that is valid but implausible for a concentric tube robot
    (``Robot.implausible_values``: usually a unit slip); the CLI prints it as one
    ``ctrkit: warning:`` line."""
