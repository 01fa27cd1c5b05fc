"""The clearance of a robot from a scene's anatomy (docs/clearance.md): the signed
distance from every tube's outer surface to the anatomy over the whole backbone, on
the exact model, with exact mesh distances (the C++ ``BackboneClearance``).

    from ctrkit.clearance import Clearance
    c = Clearance(robot, load_scene("lumen.yaml"))
    report = c(q)            # ClearanceReport: clearance (m, < 0 through a wall), where, meets
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Optional

import numpy as np

from . import _core
from .errors import InputError

__all__ = ["CHECKED_LOWEST", "CHECKED_SAMPLE", "Clearance", "ClearanceReport", "loop_anatomy", "measured_clearance"]


@dataclass(frozen=True)
class ClearanceReport:
    """The smallest clearance of one joint vector and where it is."""

    clearance: float          #: m: signed distance of the nearest tube surface from the anatomy (< 0: through it)
    arc_length: float         #: m along the backbone (s = 0: the front plate, or tube 1's proximal end)
    tube: str                 #: the outermost tube present there (its surface is the robot's)
    radius: float             #: that tube's outer radius, m
    point: np.ndarray         #: the backbone point, m, base frame
    surface_point: np.ndarray  #: the tube surface point nearest the anatomy
    anatomy_point: np.ndarray  #: the nearest anatomy point
    mesh: str                 #: the anatomy mesh it belongs to
    margin: float             #: the scene's ``clearance``, m
    converged: bool = True    #: the exact model converged at these joints

    @property
    def meets(self) -> bool:
        """True when the clearance is at least the scene's margin."""
        return self.converged and self.clearance >= self.margin

    def to_json(self) -> dict:
        """JSON-ready dict (what ``ctrkit clearance --json`` prints)."""
        def vec(v):
            return [float(x) for x in v]

        return {"clearance": float(self.clearance), "arc_length": float(self.arc_length), "tube": self.tube,
                "radius": float(self.radius), "point": vec(self.point), "surface_point": vec(self.surface_point),
                "anatomy_point": vec(self.anatomy_point), "mesh": self.mesh, "margin": float(self.margin),
                "meets": bool(self.meets), "converged": bool(self.converged)}


class Clearance:
    """The clearance of `robot` from the anatomy of `scene` (a :class:`~ctrkit.io.scene_file.Scene`
    with anatomy; its meshes are read here unless `anatomy` holds them already) or of a
    ready ``_core.Anatomy`` (then `margin` gives the clearance to meet, default 0). Exact distances, the whole
    backbone resolved (samples every ``sample_spacing`` m, minima refined).
    Every tube needs an ``outer_diameter``."""

    def __init__(self, robot, scene, *, anatomy=None, margin: Optional[float] = None, sample_spacing: float = 1e-3):
        from .io.anatomy import load_anatomy

        self.robot = robot
        if isinstance(scene, _core.Anatomy):
            self.anatomy = scene
            self.margin = 0.0 if margin is None else float(margin)
            self._names = [f"mesh {k + 1}" for k in range(scene.num_meshes)]
        else:
            # `anatomy`: the scene's meshes already read (load_anatomy), not read again.
            self.anatomy = anatomy if anatomy is not None else load_anatomy(scene)
            self.margin = float(scene.clearance if margin is None else margin)
            self._names = [e.mesh for e in scene.anatomy]
        try:
            self._core = _core.BackboneClearance(robot.core, self.anatomy, True, max(4e-3, sample_spacing),
                                                 sample_spacing)
        except ValueError as exc:
            raise InputError(str(exc)) from None

    def __call__(self, q) -> ClearanceReport:
        """The clearance at joints q (checked against the robot's joints and limits)."""
        arr = self._joints(q)
        out = self._core.evaluate(arr)
        if not out["converged"] or not out["valid"]:
            nan3 = np.full(3, math.nan)
            return ClearanceReport(math.nan, math.nan, "", math.nan, nan3, nan3, nan3, "", self.margin, False)
        c = out["closest"]
        tube = self.robot.tube_names[c["tube"]] if c["tube"] >= 0 else ""
        mesh = self._names[c["mesh"]] if 0 <= c["mesh"] < len(self._names) else ""
        return ClearanceReport(float(c["clearance"]), float(c["arc_length"]), tube, float(c["radius"]),
                               np.asarray(c["point"]), np.asarray(c["surface_point"]),
                               np.asarray(c["anatomy_point"]), mesh, self.margin)

    def batch(self, q) -> np.ndarray:
        """The smallest clearance of each row of q (N x num_joints), NaN where the exact
        model does not converge."""
        arr = np.ascontiguousarray(np.atleast_2d(np.asarray(q, dtype=float)))
        try:
            return np.asarray(self._core.evaluate_batch(arr))
        except ValueError as exc:
            raise InputError(f"joints: {exc}") from None

    def _joints(self, q) -> np.ndarray:
        try:
            arr = np.ascontiguousarray(np.asarray(q, dtype=float).reshape(-1))
        except (TypeError, ValueError):
            raise InputError("joints must be numbers") from None
        if arr.shape != (self.robot.num_joints,):
            raise InputError(f"joints: {self.robot.name} has {self.robot.num_joints} joints "
                             f"({', '.join(self.robot.joint_names)}), got {arr.size} values")
        err = self.robot.core.check_joints(arr, True)  # finite, and inside the joint limits
        if err:
            raise InputError(f"joints: {err}")
        return arr


def loop_anatomy(scene, anatomy=None, *, threads: int = 0, **fields) -> "_core.AnatomySettings":
    """The 1 kHz loop's anatomy settings of `scene` (``LoopSettings.anatomy``;
    docs/clearance.md, "In the loop"): its meshes (`anatomy`: already read, else read
    here) with their distance grid built (0.5 mm, 3 mm band; seconds for a lumen, on
    `threads` threads, 0: all) and its clearance; `fields` set the others
    (``command_margin``, ``sample_spacing``, ``fixture_range``, ``fixture_stiffness``)."""
    from .io.anatomy import load_anatomy

    a = anatomy if anatomy is not None else load_anatomy(scene)
    if not a.field_info()["built"]:
        try:
            a.build_field(threads=threads)
        except ValueError as exc:
            raise InputError(f"{scene.source or scene.name}: anatomy: {exc}") from None
    s = _core.AnatomySettings()
    s.anatomy = a
    s.clearance = float(scene.clearance)
    for name, value in fields.items():
        if name.startswith("_") or not hasattr(s, name):
            raise TypeError(f"AnatomySettings has no field {name!r}")
        setattr(s, name, value)
    return s


#: The cycles of a run whose measured clearance is checked with exact mesh distances:
#: the loop's own lowest ones (its grid's, every cycle) and an even sample.
CHECKED_LOWEST, CHECKED_SAMPLE = 200, 200


def measured_clearance(robot, scene, anatomy, tel) -> dict:
    """The clearance a run kept, from its telemetry (``Loop.drain``): the loop's own
    measurement of every cycle (the grid, on the exact model of the measured joints)
    and, at its CHECKED_LOWEST lowest cycles and CHECKED_SAMPLE evenly spread ones, the
    exact distance of the exact model of the measured joints (:class:`Clearance`):
    ``{min_clearance_m, min_clearance_grid_m, cycles_checked, clearance_holds, fixture_cycles,
    max_wall_force_n}`` (min_clearance_m the exact one; None without cycles)."""
    grid = np.asarray(tel["clearance"], dtype=float)
    finite = np.flatnonzero(np.isfinite(grid))
    bits = _core.SAFETY_FLAGS
    out = {"margin_m": float(scene.clearance), "min_clearance_m": None, "min_clearance_grid_m": None,
           "cycles_checked": 0, "clearance_holds": int(np.count_nonzero(tel["safety"] & bits["clearance"])),
           "fixture_cycles": int(np.count_nonzero(tel["safety"] & bits["fixture"])),
           "max_wall_force_n": float(np.linalg.norm(tel["wall_force"], axis=1).max()) if len(tel) else 0.0}
    if finite.size == 0:
        return out
    lowest = finite[np.argsort(grid[finite])[:CHECKED_LOWEST]]
    spread = finite[np.linspace(0, finite.size - 1, min(CHECKED_SAMPLE, finite.size)).astype(int)]
    rows = np.unique(np.concatenate([lowest, spread]))
    exact = Clearance(robot, scene, anatomy=anatomy).batch(np.asarray(tel["q_measured"])[rows])
    out.update(min_clearance_m=float(np.nanmin(exact)), min_clearance_grid_m=float(grid[finite].min()),
               cycles_checked=int(rows.size))
    return out
