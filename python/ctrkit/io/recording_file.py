"""Which robot made a recording: ``DIR/recording.json`` beside a session's
master.csv and telemetry.csv (``ctrkit teleop --record DIR``).

It names the robot (name, hash of its canonical description, its file or
built-in name) and how the command line named what the session ran on (a
built-in name, or the absolute path of a robot or model file): ``ctrkit replay
DIR/master.csv`` replays on that, and refuses a robot given with ``--robot``
whose hash differs. Written atomically; read through the untrusting reader
(a regular file of at most 1 MiB), every field checked.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path
from typing import Optional

from .. import _core
from ..errors import InputError
from .atomic import atomic_write

__all__ = ["RECORDING_FILE", "RecordingInfo", "read_recording_info", "write_recording_info"]

RECORDING_FILE = "recording.json"
FORMAT = "ctrkit-recording"
VERSION = 1
MAX_BYTES = 1 << 20


@dataclass(frozen=True)
class RecordingInfo:
    """What recording.json says."""

    path: Path  #: the recording.json file
    robot_name: str
    robot_hash: str  #: SHA-256 of the robot's canonical description (Robot.hash)
    robot_file: Optional[str]  #: absolute path of the robot file, or None (a built-in robot, a model's robot)
    builtin: Optional[str]  #: the built-in robot's name, or None
    source: str  #: what the session ran on as the command line named it (built-in name or absolute path)


def write_recording_info(out: Path, robot, source: Optional[str] = None) -> Path:
    """Writes out/recording.json for a session on `robot`; `source` is how the command line
    named the robot or model (default: the robot's built-in name or file)."""
    robot_file = None if robot.builtin or not robot.spec.source else str(Path(robot.spec.source).resolve())
    if source is None:
        source = robot.builtin or robot_file or robot.name
    elif Path(source).exists():
        source = str(Path(source).resolve())
    data = {"format": FORMAT, "version": VERSION, "source": source,
            "robot": {"name": robot.name, "hash": robot.hash, "file": robot_file, "builtin": robot.builtin}}
    path = Path(out) / RECORDING_FILE
    with atomic_write(path, "w") as f:
        f.write(json.dumps(data, indent=1, sort_keys=True) + "\n")
    return path


def read_recording_info(csv_path) -> Optional[RecordingInfo]:
    """The recording.json beside the recording's CSV file `csv_path`, or None when there is none."""
    path = Path(csv_path).parent / RECORDING_FILE
    if not path.exists():
        return None
    raw = _core.read_input_file(str(path), MAX_BYTES, "recording file")
    try:
        data = json.loads(raw.decode("utf-8"))
    except (UnicodeDecodeError, ValueError) as exc:
        raise InputError(f"{path}: not a recording file: {exc}") from None

    def field(obj, key, where, optional=False):
        value = obj.get(key) if isinstance(obj, dict) else None
        if value is None and optional:
            return None
        if not isinstance(value, str) or not value:
            raise InputError(f"{path}: {where}{key}: must be a non-empty string, got {value!r}")
        return value

    if not isinstance(data, dict) or data.get("format") != FORMAT or data.get("version") != VERSION:
        raise InputError(f"{path}: not a {FORMAT} file of version {VERSION}")
    robot = data.get("robot")
    if not isinstance(robot, dict):
        raise InputError(f"{path}: robot: must be an object, got {robot!r}")
    return RecordingInfo(path=path, robot_name=field(robot, "name", "robot."), robot_hash=field(robot, "hash", "robot."),
                         robot_file=field(robot, "file", "robot.", True), builtin=field(robot, "builtin", "robot.", True),
                         source=field(data, "source", ""))
