"""Design study files (docs/design-format.md): YAML in, a checked :class:`Study` out.

A study names a base robot, the design variables of each of its tubes (ranges of
curvature and lengths, sizes from a catalogue of vendor tubes), the constraints,
the task (targets, a bead scene) and the settings of the evaluation and the search.
The file is read with the rules of robot files (a regular file of at most 1 MiB,
UTF-8, one YAML document, no repeated or unknown keys, SI units, finite numbers);
every error is one line naming the file, the field and the value, a
:class:`ctrkit.errors.InputError` (the command line exits 2).

The study is orchestration only (no C++ program reads it), so it is read here;
the robot and the scene it names are read by their C++ readers when the study
is set up (``ctrkit.design.setup``).
"""

from __future__ import annotations

import hashlib
import math
import os
import re
import stat
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Optional

import numpy as np
import yaml

from ..errors import InputError

__all__ = ["CatalogueTube", "Range", "Study", "StudyTarget", "TubeVariables", "read_study"]

MAX_BYTES = 1 << 20
MAX_TARGETS = 10_000
MAX_EQUILIBRIA = 1_000_000  # translation samples x distal-angle points, per design


@dataclass(frozen=True)
class Range:
    """A design variable's range [lo, hi]; lo == hi: fixed."""
    lo: float
    hi: float

    @property
    def fixed(self) -> bool:
        """True when the range is one value (not a design variable)."""
        return self.lo == self.hi


@dataclass(frozen=True)
class CatalogueTube:
    """A tube a vendor sells: diameters (m), Young's modulus (Pa), price per metre."""
    name: str
    outer_diameter: float
    inner_diameter: float
    E: float
    cost_per_metre: float


@dataclass(frozen=True)
class TubeVariables:
    """What may change in one tube: its curved section's curvature (1/m) and length
    (m), its straight section's length (m), and its size (catalogue names)."""
    curvature: Range
    curved_length: Range
    straight_length: Range
    sizes: tuple


@dataclass(frozen=True)
class StudyTarget:
    """A target: a position (m), and a tangent (None: any tangent) accepted within
    the study's angle tolerance, or within ``cone`` (rad) when given."""
    position: np.ndarray
    tangent: Optional[np.ndarray]
    cone: Optional[float]


@dataclass(frozen=True)
class Study:
    """A checked study file (docs/design-format.md); paths resolved against its folder."""
    source: str
    name: str
    robot: str  #: a built-in robot's name, or a robot file's resolved path
    catalogue: dict  #: name -> CatalogueTube
    tubes: tuple  #: TubeVariables, outermost tube first
    stability_margin: float
    max_strain: float
    nesting_gap: float
    max_length: Optional[float]
    scene: Optional[str]  #: resolved path of the bead scene (its beads are targets), or None
    targets: tuple  #: StudyTarget given in the file (the scene's beads are added at setup)
    position_tolerance: float
    angle_tolerance: float
    translation_samples: int
    angle_grid: int
    seeds_per_target: int
    ik_evaluations: int
    population: int
    sha256: str  #: of the file's bytes (a results folder belongs to one study)


class _StrictLoader(yaml.SafeLoader):
    """SafeLoader that refuses a key repeated in a mapping."""


def _mapping(loader, node, deep=False):
    seen = set()
    for key_node, _ in node.value:
        key = loader.construct_object(key_node, deep=True)
        if key in seen:
            raise yaml.constructor.ConstructorError(None, None, f"repeated key {key!r}", key_node.start_mark)
        seen.add(key)
    return yaml.SafeLoader.construct_mapping(loader, node, deep)


_StrictLoader.add_constructor(yaml.resolver.BaseResolver.DEFAULT_MAPPING_TAG, _mapping)
# YAML 1.2 floats, as the C++ readers of robot files take them: PyYAML (YAML 1.1) reads
# 60.0e9 or 1e-4 (no dot, or no exponent sign) as strings.
_StrictLoader.add_implicit_resolver(
    "tag:yaml.org,2002:float",
    re.compile(r"^[-+]?(?:[0-9][0-9_]*(?:\.[0-9_]*)?|\.[0-9_]+)(?:[eE][-+]?[0-9]+)?$"),
    list("-+0123456789."))


def _read_text(path: Path) -> bytes:
    src = str(path)
    try:
        st = os.stat(path)
    except OSError as exc:
        raise InputError(f"{src}: cannot read the study file: {exc.strerror or exc}") from None
    if not stat.S_ISREG(st.st_mode):
        raise InputError(f"{src}: not a regular file")
    if st.st_size > MAX_BYTES:
        raise InputError(f"{src}: {st.st_size} bytes; a study file has at most {MAX_BYTES}")
    try:
        with open(path, "rb") as f:
            data = f.read(MAX_BYTES + 1)
    except OSError as exc:
        raise InputError(f"{src}: cannot read the study file: {exc.strerror or exc}") from None
    if len(data) > MAX_BYTES:
        raise InputError(f"{src}: more than {MAX_BYTES} bytes; a study file has at most that")
    return data


class _Fields:
    """Checks of one mapping of the file; every error names the file and the field."""

    def __init__(self, src: str, where: str, value: Any, allowed: tuple, required: tuple = ()):
        self.src, self.where = src, where
        if not isinstance(value, dict):
            raise self.error("", f"must be a mapping, got {_show(value)}")
        for key in value:
            if key not in allowed:
                raise self.error("", f"unknown key {key!r} (expected {', '.join(allowed)})")
        for key in required:
            if key not in value:
                raise self.error("", f"{key} is required")
        self.value = value

    def name(self, key: str) -> str:
        return f"{self.where}.{key}" if self.where else key

    def error(self, key: str, text: str) -> InputError:
        field = self.name(key) if key else self.where
        return InputError(f"{self.src}: {field + ': ' if field else ''}{text}")

    def has(self, key: str) -> bool:
        return key in self.value

    def number(self, key: str, default: Optional[float], lo: float, hi: float, *, open_lo: bool = False,
               open_hi: bool = False, unit: str = "") -> Optional[float]:
        if key not in self.value:
            return default
        return _number(self.value[key], lo, hi, open_lo, open_hi, unit, lambda t: self.error(key, t))

    def integer(self, key: str, default: int, lo: int, hi: int) -> int:
        if key not in self.value:
            return default
        v = self.value[key]
        if isinstance(v, bool) or not isinstance(v, int):
            raise self.error(key, f"must be an integer, got {_show(v)}")
        if not lo <= v <= hi:
            raise self.error(key, f"must be in [{lo}, {hi}], got {v}")
        return v

    def text(self, key: str, default: Optional[str] = None) -> Optional[str]:
        if key not in self.value:
            return default
        v = self.value[key]
        if not isinstance(v, str) or not v.strip():
            raise self.error(key, f"must be a non-empty string, got {_show(v)}")
        return v

    def range(self, key: str, lo: float, hi: float, unit: str, *, positive: bool) -> Range:
        v = self.value[key]

        def err(t):
            return self.error(key, t)

        if isinstance(v, list):
            if len(v) != 2:
                raise err(f"must be one number or a range [low, high], got a list of {len(v)}")
            a = _number(v[0], lo, hi, positive, False, unit, err)
            b = _number(v[1], lo, hi, positive, False, unit, err)
            if a > b:
                raise err(f"the range's low end {a:g} is above its high end {b:g}")
            return Range(a, b)
        a = _number(v, lo, hi, positive, False, unit, err)
        return Range(a, a)

    def vector3(self, key: str, bound: float, unit: str) -> np.ndarray:
        v = self.value[key]
        if not isinstance(v, list) or len(v) != 3:
            raise self.error(key, f"must be 3 numbers [x, y, z], got {_show(v)}")
        return np.array([_number(c, -bound, bound, False, False, unit, lambda t: self.error(key, t)) for c in v])


def _show(v: Any) -> str:
    text = repr(v)
    return text if len(text) <= 60 else text[:57] + "..."


def _number(v: Any, lo: float, hi: float, open_lo: bool, open_hi: bool, unit: str, err) -> float:
    if isinstance(v, bool) or not isinstance(v, (int, float)):
        raise err(f"must be a number{' in ' + unit if unit else ''}, got {_show(v)}")
    x = float(v)
    if not math.isfinite(x):
        raise err(f"must be finite, got {x}")
    below = x <= lo if open_lo else x < lo
    above = x >= hi if open_hi else x > hi
    if below or above:
        left, right = "(" if open_lo else "[", ")" if open_hi else "]"
        raise err(f"must be in {left}{lo:g}, {hi:g}{right}{' ' + unit if unit else ''}, got {x:g}")
    return x


def _resolve(folder: Path, text: str) -> str:
    p = Path(text)
    return str(p if p.is_absolute() else (folder / p))


def _catalogue(src: str, value: Any) -> dict:
    if not isinstance(value, list) or not value:
        raise InputError(f"{src}: catalogue: must be a non-empty list of tubes, got {_show(value)}")
    out: dict = {}
    for k, entry in enumerate(value):
        f = _Fields(src, f"catalogue[{k}]", entry, ("name", "outer_diameter", "inner_diameter", "E", "cost_per_metre"),
                    ("name", "outer_diameter", "inner_diameter", "E"))
        name = f.text("name")
        if name in out:
            raise f.error("name", f"{name!r} is listed twice")
        od = f.number("outer_diameter", None, 0.0, 0.05, open_lo=True, unit="m (1.4 mm is 1.4e-3)")
        inner = f.number("inner_diameter", None, 0.0, 0.05, unit="m")
        if not inner < od:
            raise f.error("inner_diameter", f"{inner:g} m must be below the outer diameter {od:g} m")
        e = f.number("E", None, 1e9, 1e12, unit="Pa (NiTi: 60e9)")
        cost = f.number("cost_per_metre", 1.0, 0.0, 1e9)
        out[name] = CatalogueTube(name, od, inner, e, cost)
    return out


def _tube(src: str, k: int, value: Any, catalogue: dict) -> TubeVariables:
    keys = ("curvature", "curved_length", "straight_length", "sizes")
    f = _Fields(src, f"tubes[{k}]", value, keys, keys)
    curvature = f.range("curvature", -1e4, 1e4, "1/m", positive=False)
    curved = f.range("curved_length", 0.0, 10.0, "m", positive=True)
    straight = f.range("straight_length", 0.0, 10.0, "m", positive=True)
    sizes = value["sizes"]
    if not isinstance(sizes, list) or not sizes:
        raise f.error("sizes", f"must be a non-empty list of catalogue names, got {_show(sizes)}")
    for s in sizes:
        if s not in catalogue:
            raise f.error("sizes", f"{_show(s)} is not in the catalogue ({', '.join(catalogue)})")
    if len(set(sizes)) != len(sizes):
        raise f.error("sizes", "lists a size twice")
    return TubeVariables(curvature, curved, straight, tuple(sizes))


def _targets(src: str, value: Any) -> tuple:
    if not isinstance(value, list):
        raise InputError(f"{src}: task.targets: must be a list of targets, got {_show(value)}")
    if len(value) > MAX_TARGETS:
        raise InputError(f"{src}: task.targets: at most {MAX_TARGETS} targets, got {len(value)}")
    out = []
    for k, entry in enumerate(value):
        f = _Fields(src, f"task.targets[{k}]", entry, ("position", "tangent", "cone"), ("position",))
        p = f.vector3("position", 10.0, "m")
        t = None
        if f.has("tangent"):
            t = f.vector3("tangent", 1e6, "")
            if np.linalg.norm(t) < 1e-9:
                raise f.error("tangent", "must not be zero")
            t = t / np.linalg.norm(t)
        cone = f.number("cone", None, 0.0, math.pi, open_lo=True, unit="rad")
        if cone is not None and t is None:
            raise f.error("cone", "needs a tangent (the cone's axis)")
        out.append(StudyTarget(p, t, cone))
    return tuple(out)


def read_study(path) -> Study:
    """Reads and checks a study file; an :class:`InputError` names the first bad field."""
    path = Path(path)
    src = str(path)
    data = _read_text(path)
    try:
        text = data.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise InputError(f"{src}: not UTF-8 text (byte {exc.start})") from None
    try:
        docs = list(yaml.load_all(text, Loader=_StrictLoader))
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        where = f" (line {mark.line + 1}, column {mark.column + 1})" if mark else ""
        what = getattr(exc, "problem", None) or str(exc)
        raise InputError(f"{src}: not valid YAML{where}: {' '.join(str(what).split())}") from None
    if len(docs) != 1:
        raise InputError(f"{src}: a study file holds one YAML document, found {len(docs)}")
    top = _Fields(src, "", docs[0], ("name", "robot", "catalogue", "tubes", "constraints", "task", "evaluation",
                                     "search"), ("robot", "catalogue", "tubes", "task"))
    folder = path.resolve().parent
    robot = top.text("robot")
    if robot.endswith((".yaml", ".yml")) or "/" in robot:
        robot = _resolve(folder, robot)
    catalogue = _catalogue(src, top.value["catalogue"])
    tubes_value = top.value["tubes"]
    if not isinstance(tubes_value, list) or not tubes_value:
        raise InputError(f"{src}: tubes: must be a list with one entry per tube of the robot, got {_show(tubes_value)}")
    tubes = tuple(_tube(src, k, t, catalogue) for k, t in enumerate(tubes_value))
    c = _Fields(src, "constraints", top.value.get("constraints", {}),
                ("stability_margin", "max_strain", "nesting_gap", "max_length"))
    task = _Fields(src, "task", top.value["task"], ("scene", "targets", "position_tolerance", "angle_tolerance"))
    if not task.has("scene") and not task.has("targets"):
        raise task.error("", "needs a scene (its beads are targets) or targets, or both")
    scene = task.text("scene")
    targets = _targets(src, task.value["targets"]) if task.has("targets") else ()
    ev = _Fields(src, "evaluation", top.value.get("evaluation", {}),
                 ("translation_samples", "angle_grid", "seeds_per_target", "ik_evaluations"))
    samples = ev.integer("translation_samples", 24, 1, 100_000)
    grid = ev.integer("angle_grid", 8, 2, 64)
    search = _Fields(src, "search", top.value.get("search", {}), ("population",))
    study = Study(
        source=src,
        name=top.text("name", path.stem),
        robot=robot,
        catalogue=catalogue,
        tubes=tubes,
        stability_margin=c.number("stability_margin", 0.1, 0.0, 1.0, open_hi=True),
        max_strain=c.number("max_strain", 0.06, 0.0, 0.2, open_lo=True),
        nesting_gap=c.number("nesting_gap", 0.0, 0.0, 0.01, unit="m"),
        max_length=c.number("max_length", None, 0.0, 10.0, open_lo=True, unit="m"),
        scene=_resolve(folder, scene) if scene is not None else None,
        targets=targets,
        position_tolerance=task.number("position_tolerance", 1e-6, 0.0, 0.01, open_lo=True, unit="m"),
        angle_tolerance=task.number("angle_tolerance", 1e-5, 0.0, math.pi, open_lo=True, open_hi=True, unit="rad"),
        translation_samples=samples,
        angle_grid=grid,
        seeds_per_target=ev.integer("seeds_per_target", 4, 1, 100),
        ik_evaluations=ev.integer("ik_evaluations", 60, 1, 10_000),
        population=search.integer("population", 16, 4, 10_000),
        sha256=hashlib.sha256(data).hexdigest(),
    )
    return study
