"""Backbone shape files (``ctrkit shape``): the frames along the backbone at
chosen arc lengths, and per tube whether it is present there and its angle.

CSV: one row per arc length; columns ``s_m, x_m, y_m, z_m``, the rotation's
rows ``r11 .. r33`` (Bishop frame, column 3 the tangent), then per tube
``<tube>_present`` (0/1) and ``<tube>_theta_rad`` (empty where absent).
JSON: the same as arrays (see :func:`shape_to_json`). Both written atomically
(io/atomic.py): a reader sees the old file or the new one.
"""

from __future__ import annotations

import csv
from pathlib import Path

from . import json_text
from .atomic import atomic_write, atomic_write_bytes

__all__ = ["shape_to_json", "write_shape_csv", "write_shape_json"]


def shape_to_json(robot, q, shape) -> dict:
    """A JSON-ready dict of a ctrkit.Shape of `robot` at joints `q`."""
    return {
        "robot": robot.name,
        "joints": {name: float(v) for name, v in zip(robot.joint_names, q)},
        "converged": bool(shape.fk.converged),
        "s": [float(v) for v in shape.s],
        "position": shape.position.tolist(),
        "rotation": shape.rotation.tolist(),
        "tubes": [{"name": name,
                   "proximal_offset": float(shape.offsets[i]),
                   "present": [bool(v) for v in shape.present[:, i]],
                   "theta": [float(t) if p else None for t, p in zip(shape.theta[:, i], shape.present[:, i])]}
                  for i, name in enumerate(robot.tube_names)],
    }


def write_shape_csv(path: Path, robot, shape) -> None:
    """Writes the shape as CSV (columns in the module docstring)."""
    names = robot.tube_names
    with atomic_write(path, "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["s_m", "x_m", "y_m", "z_m", *[f"r{i}{j}" for i in (1, 2, 3) for j in (1, 2, 3)],
                    *[c for n in names for c in (f"{n}_present", f"{n}_theta_rad")]])
        for k in range(len(shape.s)):
            tubes = []
            for i in range(len(names)):
                present = bool(shape.present[k, i])
                tubes += [int(present), f"{shape.theta[k, i]:.12g}" if present else ""]
            w.writerow([f"{shape.s[k]:.12g}", *[f"{v:.12g}" for v in shape.position[k]],
                        *[f"{v:.12g}" for v in shape.rotation[k].reshape(-1)], *tubes])


def write_shape_json(path: Path, data: dict) -> None:
    """Writes :func:`shape_to_json`'s dict as a JSON file (strict JSON: no NaN or Infinity)."""
    atomic_write_bytes(path, (json_text.dumps(data) + "\n").encode("utf-8"))
