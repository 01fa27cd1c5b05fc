"""Model files (docs/model-format.md): writing them, reading them through the C++
loader, and where default models are cached.

Files are written atomically (a temporary file in the same folder, flushed, then
renamed) so that a crash never leaves half a model, and read by the C++ loader,
which checks signature, version, sizes and checksum.
"""

from __future__ import annotations

import datetime
import json
import os
import struct
import tempfile
import zlib
from pathlib import Path
from typing import Union

import numpy as np

from .. import _core
from .._version import __version__
from ..errors import ModelFileError, RobotFileError
from .robot_file import RobotSpec, json_safe, parse_robot

__all__ = ["MODEL_FORMAT_VERSION", "ModelFileError", "build_header", "cache_dir", "cached_model_path",
           "read_model_file", "write_model_file"]

MODEL_FORMAT_VERSION = 1
_MAGIC = b"CTRKMODL"
_PREFIX = struct.Struct("<8sIIQQ")  # magic, version, flags, header length, payload length


def build_header(robot, angle_orders, translations, coefficients: np.ndarray, extra: dict) -> dict:
    """The JSON header of a model file for `robot` (a ctrkit.Robot) and its coefficients."""
    header = {
        "format": "ctrkit-model",
        "version": MODEL_FORMAT_VERSION,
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


_FILE_MODE = 0o666  # as open() would create it: 0644 under the usual umask 022


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


def write_model_file(path: Union[str, Path], header: dict, coefficients: np.ndarray) -> Path:
    """Writes header and coefficients atomically; returns the path."""
    path = Path(path)
    coefficients = np.ascontiguousarray(coefficients, dtype="<f8")
    header = dict(header)
    header["coefficients"] = dict(header["coefficients"], count=int(coefficients.size))
    head = json.dumps(json_safe(header), sort_keys=True, allow_nan=False).encode()
    payload = coefficients.tobytes()
    body = _PREFIX.pack(_MAGIC, MODEL_FORMAT_VERSION, 0, len(head), len(payload)) + head + payload
    data = body + struct.pack("<I", zlib.crc32(body) & 0xFFFFFFFF)
    folder = path.parent if str(path.parent) else Path(".")
    folder.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=folder)
    try:
        os.fchmod(fd, _FILE_MODE & ~_umask())  # mkstemp makes 0600: models are for the lab to read
        with os.fdopen(fd, "wb") as f:
            f.write(data)
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, path)
    except BaseException:
        try:
            os.unlink(tmp)
        except OSError:
            pass
        raise
    return path


def read_model_file(path: Union[str, Path]) -> tuple[object, dict, RobotSpec]:
    """(the C++ TipModel, the header, the embedded robot) of a model file; every
    check of the file is the C++ loader's."""
    path = Path(path)
    try:
        data = path.read_bytes()
    except OSError as exc:
        raise ModelFileError(f"{path}: cannot read: {exc.strerror or exc}") from None
    try:
        core = _core.load_model_bytes(data, str(path))  # all file checks are in C++
    except ValueError as exc:
        raise ModelFileError(str(exc)) from None
    _, _, _, hlen, _ = _PREFIX.unpack_from(data, 0)
    header = json.loads(data[_PREFIX.size:_PREFIX.size + hlen])
    try:
        spec = parse_robot(_json_unsafe(_canonical_to_file(header["robot"])), f"{path} (embedded robot)")
    except (RobotFileError, KeyError, TypeError) as exc:
        raise ModelFileError(f"{path}: embedded robot: {exc}") from None
    if spec.hash != header.get("robot_hash"):
        raise ModelFileError(f"{path}: the embedded robot does not match its recorded hash")
    return core, _json_unsafe(header), spec


def _canonical_to_file(c: dict) -> dict:
    """The canonical description written back in robot-file form (EI and GJ explicit)."""
    return {
        "name": c["name"],
        "description": c.get("description", ""),
        "poisson_ratio": c["poisson_ratio"],
        "ik_gamma": c["ik_gamma"],
        "tubes": [
            {"name": t["name"], "outer_diameter": t["outer_diameter"], "inner_diameter": t["inner_diameter"],
             "sections": [{"length": s["length"], "curvature": s["curvature"], "EI": s["EI"], "GJ": s["GJ"]}
                          for s in t["sections"]]}
            for t in c["tubes"]
        ],
        "joints": c["joints"],
    }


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
