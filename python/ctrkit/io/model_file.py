"""Model files (docs/model-format.md): writing them, reading them through the C++
loader, and where default models are cached.

Files are written atomically (ctrkit.io.atomic: a temporary file in the same
folder, fsynced, then renamed; mode 0644 under the usual umask) so that a crash
never leaves half a model, and read by the C++ loader (src/model_file.cpp), which
makes every check.
"""

from __future__ import annotations

import datetime
import json
import os
import struct
import zlib
from pathlib import Path
from typing import Union

import numpy as np

from .. import _core
from .._version import __version__
from ..errors import ModelFileError
from .atomic import atomic_write_bytes
from .robot_file import RobotSpec, json_safe, spec_from_core

__all__ = ["MODEL_FORMAT_VERSION", "ModelFileError", "build_header", "cache_dir", "cached_model_path",
           "read_model_file", "write_model_file"]

#: The newest format version. A model without a translation map is written as version 2
#: (older ctrkit reads it); one with a map as version 3 (older ctrkit refuses it).
MODEL_FORMAT_VERSION = 3
_MAGIC = b"CTRKMODL"
_PREFIX = struct.Struct("<8sIIQQ")  # magic, version, flags, header length, payload length


def build_header(robot, angle_orders, translations, coefficients: np.ndarray, extra: dict) -> dict:
    """The JSON header of a model file for `robot` (a ctrkit.Robot) and its coefficients."""
    header = {
        "format": "ctrkit-model",
        "version": 3 if "translation_map" in extra else 2,
        "ctrkit_version": __version__,
        "created": datetime.datetime.now(datetime.timezone.utc).isoformat(timespec="seconds"),
        "robot": json_safe(robot.spec.canonical),
        "robot_hash": robot.hash,
        "outputs": ["x", "y", "z", "tx", "ty", "tz"],
        "angles": [{"joint": robot.joint_names[i + 1], "order": int(q)} for i, q in enumerate(angle_orders)],
        "translations": translations,
        "coefficients": {"blocks": int(coefficients.shape[0]), "angle_basis_size": int(coefficients.shape[1]),
                         "outputs": 6, "count": int(coefficients.size), "dtype": "<f8"},
    }
    header.update(extra)
    return header


def _json_unsafe(v):
    if v == "inf":
        return float("inf")
    if v == "-inf":
        return float("-inf")
    if isinstance(v, dict):
        return {k: _json_unsafe(x) for k, x in v.items()}
    if isinstance(v, list):
        return [_json_unsafe(x) for x in v]
    return v


def write_model_file(path: Union[str, Path], header: dict, coefficients: np.ndarray) -> Path:
    """Writes header and coefficients atomically (ctrkit.io.atomic); returns the path."""
    path = Path(path)
    coefficients = np.ascontiguousarray(coefficients, dtype="<f8")
    header = dict(header)
    header["coefficients"] = dict(header["coefficients"], count=int(coefficients.size))
    payload = coefficients.tobytes()
    version = int(header.get("version", MODEL_FORMAT_VERSION))  # build_header's: 3 with a translation map, else 2
    head = json.dumps(json_safe(header), sort_keys=True, allow_nan=False).encode()
    body = _PREFIX.pack(_MAGIC, version, 0, len(head), len(payload)) + head + payload
    atomic_write_bytes(path, body + struct.pack("<I", zlib.crc32(body) & 0xFFFFFFFF))
    return path


def read_model_file(path: Union[str, Path]) -> tuple[object, dict, RobotSpec]:
    """(the C++ TipModel, the header, the embedded robot) of a model file. Every
    check is the C++ loader's (regular files only, sizes, checksum, header, the
    embedded robot and its recorded hash); Python only reads the header's JSON."""
    core, robot_file, header_text = _core.load_model_file(str(path))  # ModelFileError from C++
    return core, _json_unsafe(json.loads(header_text)), spec_from_core(robot_file)


def cache_dir() -> Path:
    """Where default models are kept: $CTRKIT_CACHE, else $XDG_CACHE_HOME/ctrkit, else ~/.cache/ctrkit."""
    if os.environ.get("CTRKIT_CACHE"):
        return Path(os.environ["CTRKIT_CACHE"])
    base = os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache")
    return Path(base) / "ctrkit"


def cached_model_path(robot) -> Path:
    """The cache file of a robot's default model. The name carries the robot's
    hash, so an edited robot file gets its own model."""
    return cache_dir() / f"{robot.name}-{robot.hash[:16]}.ctrkmodel"
