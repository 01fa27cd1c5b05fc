"""ctrkit: kinematics and real-time control of concentric tube robots.

Quick start::

    import ctrkit
    robot = ctrkit.load_robot("dupont2010")
    tip = robot.fk([0.0, 0.0, 0.0, 0.0, -0.018])
    print(tip.position, tip.tangent)
"""

from ._version import __version__
from .robot import (
    FKBatch,
    FKResult,
    FKSettings,
    IntegrationSettings,
    JacobianMethod,
    Robot,
    Shape,
    TipBatch,
    builtin_robots,
    load_robot,
)
from .robot_file import RobotFileError, parse_robot, read_robot_file

__all__ = [
    "FKBatch",
    "FKResult",
    "FKSettings",
    "IntegrationSettings",
    "JacobianMethod",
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
