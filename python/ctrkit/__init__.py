"""ctrkit: kinematics and real-time control of concentric tube robots.

Quick start::

    import ctrkit
    robot = ctrkit.load_robot("dupont2010")
    tip = robot.fk([0.0, 0.0, 0.0, 0.0, -0.018])
    print(tip.position, tip.tangent)
"""

from ._version import __version__
from .errors import Error, InputError, RobotFileError
from .io.robot_file import parse_robot, read_robot_file
from .robot import (
    FKBatch,
    FKResult,
    FKSettings,
    IntegrationSettings,
    JacobianMethod,
    LoadedFKBatch,
    LoadedFKResult,
    LoadedFKSettings,
    Robot,
    Shape,
    TipBatch,
    builtin_robots,
    load_robot,
)

__all__ = [
    "Error",
    "FKBatch",
    "FKResult",
    "FKSettings",
    "InputError",
    "IntegrationSettings",
    "JacobianMethod",
    "LoadedFKBatch",
    "LoadedFKResult",
    "LoadedFKSettings",
    "Robot",
    "RobotFileError",
    "Shape",
    "TipBatch",
    "__version__",
    "builtin_robots",
    "load_robot",
    "parse_robot",
    "read_robot_file",
]
