"""A design study as a problem: its variables, how a design becomes a robot, and
what the evaluation needs (docs/design-format.md).

:func:`setup_problem` turns a checked :class:`~ctrkit.io.study_file.Study` into a
:class:`DesignProblem`: the base robot read (its canonical form, so a worker on
another machine needs no file), the task's targets as one array (the scene's
beads and the file's targets), the design variables with their bounds. A problem
pickles small; every Dask task carries it.

A design gives each tube one straight section then one curved section, the
size of a catalogue tube (diameters, E). The base robot keeps its joints, front
plate and coupled limits; a tube's translation limits move with its length so
that its distal end travels as in the base robot (the same reach in front of
the plate): for a tube made dL longer, the limits are lowered by dL.
"""

from __future__ import annotations

import copy
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Optional

import numpy as np

from ..errors import InputError, RobotFileError, SceneError
from ..io.robot_file import json_safe, parse_robot
from ..io.scene_file import load_scene
from ..io.study_file import MAX_EQUILIBRIA, Study
from ..robot import Robot, load_robot

__all__ = ["DesignProblem", "TubeDesign", "Variable", "design_key", "design_robot_data", "setup_problem"]

KINDS = ("curvature", "curved_length", "straight_length", "size")


@dataclass(frozen=True)
class Variable:
    """One design variable: a tube's (0-based) quantity and its bounds. A size is the
    index into that tube's list of sizes, encoded as a real in [-0.5, count - 0.5]
    and rounded (so that the optimiser's real operators apply)."""
    tube: int
    kind: str
    lo: float
    hi: float


@dataclass(frozen=True)
class TubeDesign:
    """One tube of a design."""
    curvature: float  #: 1/m, the curved section's precurvature
    curved_length: float  #: m
    straight_length: float  #: m
    size: str  #: catalogue name

    @property
    def length(self) -> float:
        """The tube's length, m."""
        return self.straight_length + self.curved_length


@dataclass(frozen=True)
class DesignProblem:
    """Everything an evaluation needs (picklable, no files): the checked study (its
    settings, catalogue and tube ranges), the base robot, the variables and targets."""
    study: Study
    base_name: str
    base: dict  #: the base robot's canonical form
    base_hash: str
    variables: tuple  #: Variable, in the order of the optimiser's vector
    #: (R, 7) poses the IK is asked for: position, tangent, cone (NaN: angle tolerance; pi: any tangent)
    poses: np.ndarray
    pose_target: np.ndarray  #: (R,) the target each pose belongs to (a bead has two: touch and approach)
    target_names: tuple  #: a label per target ("bead 0 (die 0 face 3)", "target 2")

    @property
    def num_targets(self) -> int:
        """Targets (a bead counts once, its two poses together)."""
        return len(self.target_names)

    @property
    def name(self) -> str:
        """The study's name."""
        return self.study.name

    @property
    def sha256(self) -> str:
        """The study file's SHA-256."""
        return self.study.sha256

    @property
    def catalogue(self) -> dict:
        """Catalogue name -> CatalogueTube."""
        return self.study.catalogue

    @property
    def tubes(self) -> tuple:
        """TubeVariables per tube, outermost first."""
        return self.study.tubes

    @property
    def num_tubes(self) -> int:
        """Tubes of the base robot (and of every design)."""
        return len(self.tubes)

    def bounds(self) -> tuple[np.ndarray, np.ndarray]:
        """The optimiser's box: (lower, upper) of every variable."""
        return (np.array([v.lo for v in self.variables], dtype=float),
                np.array([v.hi for v in self.variables], dtype=float))

    def decode(self, x) -> tuple:
        """The design (a TubeDesign per tube) of an optimiser vector."""
        x = np.asarray(x, dtype=float).reshape(-1)
        if x.shape != (len(self.variables),):
            raise InputError(f"a design of {self.name} has {len(self.variables)} variables, got {x.size}")
        values = [{"curvature": t.curvature.lo, "curved_length": t.curved_length.lo,
                   "straight_length": t.straight_length.lo, "size": 0} for t in self.tubes]
        for v, value in zip(self.variables, x):
            if v.kind == "size":
                values[v.tube]["size"] = int(min(max(round(value), 0), len(self.tubes[v.tube].sizes) - 1))
            else:
                values[v.tube][v.kind] = float(min(max(value, v.lo), v.hi))
        return tuple(TubeDesign(d["curvature"], d["curved_length"], d["straight_length"],
                                self.tubes[i].sizes[d["size"]]) for i, d in enumerate(values))

    def robot_data(self, design: tuple, name: Optional[str] = None) -> dict:
        """The robot-file mapping of a design (docs/robot-format.md)."""
        return design_robot_data(self.base, self.catalogue, design, name or f"{self.base_name}-design",
                                 f"A design of study {self.name} on {self.base_name}")

    def robot(self, design: tuple, name: Optional[str] = None) -> Robot:
        """The design as a validated robot (a RobotFileError when its limits contradict)."""
        return Robot(parse_robot(json_safe(self.robot_data(design, name)), f"{self.name} design"))


def design_robot_data(base: dict, catalogue: dict, design: tuple, name: str, description: str = "") -> dict:
    """The robot-file mapping of a design on a base robot (its canonical form): each
    tube a straight then a curved section of its catalogue size; translation limits
    lowered by how much longer the tube is than the base robot's (module docstring)."""
    data = copy.deepcopy(base)
    data.pop("relative_stiffness", None)
    base_lengths = [sum(s["length"] for s in t["sections"]) for t in base["tubes"]]
    for i, (tube, d) in enumerate(zip(data["tubes"], design)):
        c = catalogue[d.size]
        section = {"length": d.curved_length}
        if d.curvature != 0.0:
            section["curvature"] = d.curvature
        data["tubes"][i] = {"name": tube.get("name", f"tube{i + 1}"), "outer_diameter": c.outer_diameter,
                            "inner_diameter": c.inner_diameter, "E": c.E,
                            "sections": [{"length": d.straight_length}, section]}
    for joint in data["joints"]["translations"]:
        tube = joint["tubes"][0] - 1
        shift = design[tube].length - base_lengths[tube]
        joint["limits"] = [joint["limits"][0] - shift, joint["limits"][1] - shift]
    data["name"] = name
    data["description"] = description or f"A tube design on {base.get('name', 'a robot')}"
    return data


def design_key(design: tuple) -> str:
    """A design's identity in the results table: its values, exactly (round-trip floats)."""
    return "|".join(f"{d.curvature!r},{d.curved_length!r},{d.straight_length!r},{d.size}" for d in design)


def _check_layout(study: Study, robot: Robot) -> None:
    """The base robot must be one whose tubes each ride their own carriage behind a front plate."""
    if len(study.tubes) != robot.num_tubes:
        raise InputError(f"{study.source}: tubes: lists {len(study.tubes)} tubes; the robot {robot.name} has "
                         f"{robot.num_tubes}")
    if robot.num_tubes < 2:
        raise InputError(f"{study.source}: robot: {robot.name} has one tube; a study needs two or more")
    desc = robot.core.description
    moved = [list(t.tubes) for t in desc.translations]
    if not desc.front_plate or sorted(sum(moved, [])) != list(range(robot.num_tubes)) or any(
            len(m) != 1 for m in moved):
        raise InputError(
            f"{study.source}: robot: {robot.name} is not a robot a study can vary: it needs front_plate: true and "
            "one translation joint per tube (as niti6), so that a tube's length moves its limits alone")
    if desc.relative_stiffness:
        raise InputError(f"{study.source}: robot: {robot.name} gives relative stiffnesses; a study needs E")


def _targets(study: Study) -> tuple[np.ndarray, np.ndarray, tuple]:
    """The poses of the targets, the target of each pose, the targets' names. A bead of
    the scene is touched along its normal and approached from APPROACH_DISTANCE back
    along it, as the bead task does: two poses, reached together or not at all."""
    rows, owner, names = [], [], []
    if study.scene is not None:
        if not Path(study.scene).exists():
            raise InputError(f"{study.source}: task.scene: no file {study.scene}")
        try:
            scene = load_scene(study.scene)
            scene.check_bead_task("a design study")
        except SceneError as exc:
            raise SceneError(f"{study.source}: task.scene: {exc}") from None
        radius = scene.bead_diameter / 2
        for k, b in enumerate(scene.beads):
            for p, t in (b.touch_pose(radius), b.approach_pose(radius)):
                rows.append([*p, *t, math.nan])
                owner.append(len(names))
            names.append(f"bead {k} (die {b.die} face {b.face})")
    for k, t in enumerate(study.targets):
        if t.tangent is None:
            rows.append([*t.position, 0.0, 0.0, 1.0, math.pi])
        else:
            rows.append([*t.position, *t.tangent, math.nan if t.cone is None else t.cone])
        owner.append(len(names))
        names.append(f"target {k}")
    if not rows:
        raise InputError(f"{study.source}: task: the scene has no beads and there are no targets")
    return np.array(rows, dtype=float), np.array(owner, dtype=int), tuple(names)


def _variables(study: Study) -> tuple:
    out = []
    for i, t in enumerate(study.tubes):
        for kind in KINDS[:3]:
            r = getattr(t, kind)
            if not r.fixed:
                out.append(Variable(i, kind, r.lo, r.hi))
        if len(t.sizes) > 1:
            out.append(Variable(i, "size", -0.5, len(t.sizes) - 0.5))
    if not out:
        raise InputError(f"{study.source}: tubes: every value is fixed; give a range or several sizes somewhere")
    return tuple(out)


def setup_problem(study: Study) -> DesignProblem:
    """The problem of a study: its base robot and scene read and checked against it."""
    try:
        robot = load_robot(study.robot)
    except RobotFileError as exc:
        raise RobotFileError(f"{study.source}: robot: {exc}") from None
    _check_layout(study, robot)
    poses, owner, names = _targets(study)
    grid_points = study.angle_grid ** (robot.num_tubes - 1)
    if study.translation_samples * grid_points > MAX_EQUILIBRIA:
        raise InputError(f"{study.source}: evaluation: {study.translation_samples} translation samples x "
                         f"{grid_points} distal-angle points is more than {MAX_EQUILIBRIA} equilibria a design")
    return DesignProblem(study=study, base_name=robot.name, base=robot.spec.canonical, base_hash=robot.hash,
                         variables=_variables(study), poses=poses, pose_target=owner, target_names=names)
