"""Fitted real-time models: evaluation, and model files (docs/model-format.md).

A :class:`Model` is the product Fourier approximation of a robot's forward
kinematics. Files are written atomically (a temporary file in the same folder,
flushed, then renamed) so that a crash never leaves half a model, and read by
the C++ loader, which checks signature, version, sizes and checksum.
"""

from __future__ import annotations

import datetime
import json
import os
import struct
import tempfile
import zlib
from dataclasses import dataclass
from pathlib import Path
from typing import Optional, Union

import numpy as np

from . import _core
from ._version import __version__
from .robot import Robot
from .robot_file import RobotFileError, json_safe, parse_robot

__all__ = ["MODEL_FORMAT_VERSION", "Model", "ModelFileError", "ModelOutput", "cached_model", "load_model"]

MODEL_FORMAT_VERSION = 1
_MAGIC = b"CTRKMODL"
_PREFIX = struct.Struct("<8sIIQQ")  # magic, version, flags, header length, payload length


class ModelFileError(ValueError):
    """A model file that cannot be used, and why (the message names the file)."""


@dataclass(frozen=True)
class ModelOutput:
    """Approximated tips: positions (N, 3) m, unit tangents (N, 3), and optionally
    the Jacobian (N, 6, inputs) of (p, t) with respect to the inputs."""

    position: np.ndarray
    tangent: np.ndarray
    jacobian: Optional[np.ndarray] = None
    seconds: float = 0.0  #: time in the C++ loop


class Model:
    """A fitted model: the robot, the basis, the coefficients, the validation figures."""

    def __init__(self, robot: Robot, core, header: dict):
        self.robot = robot
        self.core = core
        self.header = header

    # --- description -----------------------------------------------------
    @property
    def angle_orders(self) -> list[int]:
        return [a["order"] for a in self.header["angles"]]

    @property
    def translations(self) -> list[dict]:
        return self.header["translations"]

    @property
    def num_coefficients(self) -> int:
        """Fitted coefficients per output (the paper counts these: 125 for its model).
        A spline basis stores more (second derivatives too); they follow from these."""
        return int(self.header.get("fitted_coefficients_per_output", self.core.coefficients_per_output))

    @property
    def validation(self) -> dict:
        return self.header.get("validation", {})

    def __repr__(self) -> str:
        return (f"Model({self.robot.name!r}, angle orders {self.angle_orders}, "
                f"{self.num_coefficients} coefficients per output)")

    # --- evaluation ------------------------------------------------------
    def evaluate(self, q, *, jacobian: bool = False) -> ModelOutput:
        """Approximate tip (base frame, eq. 6) for joints q: one row or (N, num_joints)."""
        arr = np.ascontiguousarray(np.atleast_2d(np.asarray(q, dtype=float)))
        if arr.ndim != 2 or arr.shape[1] != self.robot.num_joints:
            raise ValueError(f"expected (N, {self.robot.num_joints}) joint values, got shape {arr.shape}")
        out = self.core.evaluate(arr, np.zeros((arr.shape[0], 0)), True, jacobian)
        return ModelOutput(out["out"][:, :3], out["out"][:, 3:], out.get("jacobian"), out["seconds"])

    def evaluate_reduced(self, alpha, translations=None, *, jacobian: bool = False) -> ModelOutput:
        """Approximate g1 for input angles alpha_2..n (N, n-1) and free translation offsets (N, n_free)."""
        a = np.ascontiguousarray(np.atleast_2d(np.asarray(alpha, dtype=float)))
        nt = self.core.num_translations
        if translations is None:
            t = np.zeros((a.shape[0], nt))
        else:
            t = np.ascontiguousarray(np.asarray(translations, dtype=float).reshape(a.shape[0], nt))
        out = self.core.evaluate(a, t, False, jacobian)
        return ModelOutput(out["out"][:, :3], out["out"][:, 3:], out.get("jacobian"), out["seconds"])

    # --- files -------------------------------------------------------------
    def save(self, path: Union[str, Path]) -> Path:
        """Writes the model atomically; returns the path."""
        return write_model_file(path, self.header, self.core.get_coefficients())


def _build_header(robot: Robot, angle_orders, translations, coefficients: np.ndarray, extra: dict) -> dict:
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


def make_model(robot: Robot, angle_orders, translations, coefficients: np.ndarray, extra: dict) -> Model:
    """A Model from fitted coefficients (blocks, angle_basis_size, 6)."""
    coefficients = np.ascontiguousarray(coefficients, dtype=float)
    core = _core.TipModel(robot.core, [int(q) for q in angle_orders], translations, coefficients)
    header = _build_header(robot, angle_orders, translations, coefficients, extra)
    return Model(robot, core, header)


def write_model_file(path: Union[str, Path], header: dict, coefficients: np.ndarray) -> Path:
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


def load_model(path: Union[str, Path], robot: Optional[Robot] = None) -> Model:
    """Reads a model file. With ``robot``, also checks that the model was fitted for it."""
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
    embedded = Robot(spec)
    if spec.hash != header.get("robot_hash"):
        raise ModelFileError(f"{path}: the embedded robot does not match its recorded hash")
    if robot is not None and robot.hash != spec.hash:
        raise ModelFileError(
            f"{path}: this model was fitted for robot '{embedded.name}' (hash {spec.hash[:12]}), "
            f"not for '{robot.name}' (hash {robot.hash[:12]})")
    return Model(robot or embedded, core, _json_unsafe(header))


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


def cached_model(robot: Robot, on_fit=None) -> Model:
    """The robot's default model from the cache, fitted and saved there on first use.

    The file name carries the robot's hash, so an edited robot file gets its own
    model. ``on_fit(path)`` is called before a fit starts (it takes a while)."""
    from .fitting import fit_model

    path = cache_dir() / f"{robot.name}-{robot.hash[:16]}.ctrkmodel"
    if path.exists():
        try:
            return load_model(path, robot)
        except ModelFileError:
            pass  # damaged or stale: fit again
    if on_fit is not None:
        on_fit(path)
    model = fit_model(robot).model
    model.save(path)
    return load_model(path, robot)
