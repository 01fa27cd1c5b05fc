"""Robot files: YAML in, a validated robot description out.

The format is documented in docs/robot-format.md. Every error names the file,
the place in it and the offending value, and is a :class:`RobotFileError`.
"""

from __future__ import annotations

import hashlib
import json
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Mapping

import yaml

from .. import _core
from ..errors import RobotFileError

__all__ = ["RobotFileError", "RobotSpec", "parse_robot", "read_robot_file"]

DEFAULT_POISSON_RATIO = 0.3

_TOP_KEYS = {"name", "description", "poisson_ratio", "ik_gamma", "tubes", "joints"}
_TUBE_KEYS = {"name", "outer_diameter", "inner_diameter", "E", "sections"}
_SECTION_KEYS = {"length", "curvature", "radius", "EI", "relative_EI", "E", "GJ", "relative_GJ"}
_JOINT_KEYS = {"rotations", "translations"}
_ROTATION_KEYS = {"name", "limits"}
_TRANSLATION_KEYS = {"name", "tubes", "relative_to_tube1", "limits"}


@dataclass(frozen=True)
class RobotSpec:
    """A parsed robot: the C++ description and its canonical form.

    ``canonical`` holds every resolved number in SI units (stiffnesses as
    EI and GJ); ``hash`` is the SHA-256 of its JSON text, so two files that
    describe the same robot have the same hash.
    """

    description: Any  # _core.RobotDescription
    canonical: dict
    hash: str
    source: str
    text: str


class _Context:
    def __init__(self, source: str):
        self.source = source

    def fail(self, where: str, what: str) -> RobotFileError:
        prefix = f"{self.source}: " if self.source else ""
        return RobotFileError(f"{prefix}{where}: {what}" if where else f"{prefix}{what}")


def _keys(ctx: _Context, data: Any, allowed: set, where: str) -> Mapping:
    if not isinstance(data, Mapping):
        raise ctx.fail(where, f"must be a mapping of keys to values, got {_show(data)}")
    for key in data:
        if key not in allowed:
            raise ctx.fail(
                where, f"unknown key {key!r} (allowed: {', '.join(sorted(allowed))})"
            )
    return data


def _show(value: Any) -> str:
    text = repr(value)
    return text if len(text) <= 60 else text[:57] + "..."


def _number(ctx: _Context, value: Any, where: str, allow_inf: bool = False) -> float:
    # YAML 1.1 reads 1e-3 (no dot) as a string; accept numeric strings too.
    if isinstance(value, bool) or value is None:
        raise ctx.fail(where, f"must be a number, got {_show(value)}")
    if isinstance(value, (int, float)):
        result = float(value)
    elif isinstance(value, str):
        try:
            result = float(value.strip())
        except ValueError:
            raise ctx.fail(where, f"must be a number, got {_show(value)}") from None
    else:
        raise ctx.fail(where, f"must be a number, got {_show(value)}")
    if math.isnan(result) or (math.isinf(result) and not allow_inf):
        raise ctx.fail(where, f"must be a finite number, got {_show(value)}")
    return result


def _positive(ctx: _Context, value: Any, where: str) -> float:
    result = _number(ctx, value, where)
    if result <= 0.0:
        raise ctx.fail(where, f"must be > 0, got {_show(value)}")
    return result


def _string(ctx: _Context, value: Any, where: str) -> str:
    if not isinstance(value, str):
        raise ctx.fail(where, f"must be a string, got {_show(value)}")
    return value


def _limits(ctx: _Context, value: Any, where: str, allow_inf: bool) -> tuple[float, float]:
    if not isinstance(value, (list, tuple)) or len(value) != 2:
        raise ctx.fail(where, f"must be a list [lower, upper], got {_show(value)}")
    lower = _number(ctx, value[0], where + " lower", allow_inf)
    upper = _number(ctx, value[1], where + " upper", allow_inf)
    if lower > upper:
        raise ctx.fail(where, f"lower limit {lower:g} is above upper limit {upper:g}")
    return lower, upper


def _area_moment(od: float, id_: float) -> float:
    return math.pi * (od**4 - id_**4) / 64.0


def parse_robot(data: Any, source: str = "", text: str = "") -> RobotSpec:
    """Validates a robot given as a dictionary (the parsed YAML)."""
    ctx = _Context(source)
    top = _keys(ctx, data, _TOP_KEYS, "")
    if "tubes" not in top:
        raise ctx.fail("", "missing key 'tubes'")
    name = _string(ctx, top.get("name", Path(source).stem if source else "robot"), "name")
    description_text = _string(ctx, top.get("description", ""), "description")
    nu = _number(ctx, top.get("poisson_ratio", DEFAULT_POISSON_RATIO), "poisson_ratio")
    if not -1.0 < nu <= 0.5:
        raise ctx.fail("poisson_ratio", f"must be in (-1, 0.5], got {nu:g}")
    gamma = _number(ctx, top.get("ik_gamma", 0.0), "ik_gamma")
    if gamma < 0.0:
        raise ctx.fail("ik_gamma", f"must be >= 0 (m/rad), got {gamma:g}")

    tubes_data = top["tubes"]
    if not isinstance(tubes_data, list) or not tubes_data:
        raise ctx.fail("tubes", f"must be a non-empty list of tubes, got {_show(tubes_data)}")
    if len(tubes_data) > _core.MAX_TUBES:
        raise ctx.fail("tubes", f"at most {_core.MAX_TUBES} tubes are supported, got {len(tubes_data)}")

    relative_style: bool | None = None  # all stiffnesses relative, or all absolute
    canonical_tubes = []
    core_tubes = []
    for ti, tube_data in enumerate(tubes_data):
        tw = f"tube {ti + 1}"
        tube = _keys(ctx, tube_data, _TUBE_KEYS, tw)
        tube_name = _string(ctx, tube.get("name", f"tube{ti + 1}"), tw + " name")
        od = _number(ctx, tube.get("outer_diameter", 0.0), tw + " outer_diameter")
        id_ = _number(ctx, tube.get("inner_diameter", 0.0), tw + " inner_diameter")
        if od < 0.0 or id_ < 0.0:
            raise ctx.fail(tw, f"diameters must be >= 0, got outer {od:g}, inner {id_:g}")
        if od > 0.0 and id_ >= od:
            raise ctx.fail(tw, f"inner_diameter {id_:g} m must be smaller than outer_diameter {od:g} m")
        tube_e = _positive(ctx, tube["E"], tw + " E") if "E" in tube else None
        sections_data = tube.get("sections")
        if not isinstance(sections_data, list) or not sections_data:
            raise ctx.fail(tw, f"'sections' must be a non-empty list, got {_show(sections_data)}")
        core_sections = []
        canonical_sections = []
        for si, sec_data in enumerate(sections_data):
            sw = f"{tw}, section {si + 1}"
            sec = _keys(ctx, sec_data, _SECTION_KEYS, sw)
            if "length" not in sec:
                raise ctx.fail(sw, "missing key 'length'")
            length = _positive(ctx, sec["length"], sw + " length")
            if "curvature" in sec and "radius" in sec:
                raise ctx.fail(sw, "give curvature or radius, not both")
            curvature = 0.0
            if "curvature" in sec:
                curvature = _number(ctx, sec["curvature"], sw + " curvature")
            elif "radius" in sec:
                curvature = 1.0 / _positive(ctx, sec["radius"], sw + " radius")
            given = [k for k in ("EI", "relative_EI", "E") if k in sec]
            if len(given) > 1:
                raise ctx.fail(sw, f"give one bending stiffness, got {', '.join(given)}")
            is_relative = given == ["relative_EI"]
            if given == ["EI"]:
                ei = _positive(ctx, sec["EI"], sw + " EI")
            elif is_relative:
                ei = _positive(ctx, sec["relative_EI"], sw + " relative_EI")
                if ti == 0 and si == 0 and ei != 1.0:
                    raise ctx.fail(sw + " relative_EI", f"stiffnesses are relative to tube 1: must be 1, got {ei:g}")
            else:
                e = _positive(ctx, sec["E"], sw + " E") if given == ["E"] else tube_e
                if e is None:
                    raise ctx.fail(sw, "needs a bending stiffness: EI, relative_EI or E (here or on the tube)")
                if od <= 0.0:
                    raise ctx.fail(sw, "E needs the tube's outer_diameter (and inner_diameter)")
                ei = e * _area_moment(od, id_)
            if relative_style is None:
                relative_style = is_relative
            elif relative_style != is_relative:
                raise ctx.fail(sw, "mixes relative and absolute stiffnesses: use relative_EI everywhere or nowhere")
            if "GJ" in sec and "relative_GJ" in sec:
                raise ctx.fail(sw, "give GJ or relative_GJ, not both")
            if "GJ" in sec:
                if is_relative:
                    raise ctx.fail(sw, "GJ is absolute; with relative_EI use relative_GJ")
                gj = _positive(ctx, sec["GJ"], sw + " GJ")
            elif "relative_GJ" in sec:
                if not is_relative:
                    raise ctx.fail(sw, "relative_GJ needs relative_EI; with absolute stiffness use GJ")
                gj = _positive(ctx, sec["relative_GJ"], sw + " relative_GJ")
            else:
                gj = ei / (1.0 + nu)
            core_sec = _core.Section()
            core_sec.length = length
            core_sec.curvature = curvature
            core_sec.bending_stiffness = ei
            core_sec.torsional_stiffness = gj
            core_sections.append(core_sec)
            canonical_sections.append({"length": length, "curvature": curvature, "EI": ei, "GJ": gj})
        core_tube = _core.Tube()
        core_tube.name = tube_name
        core_tube.sections = core_sections
        core_tube.outer_diameter = od
        core_tube.inner_diameter = id_
        core_tubes.append(core_tube)
        canonical_tubes.append(
            {"name": tube_name, "outer_diameter": od, "inner_diameter": id_, "sections": canonical_sections}
        )

    n = len(core_tubes)
    joints = _keys(ctx, top.get("joints", {}) or {}, _JOINT_KEYS, "joints")
    rotations_data = joints.get("rotations", None)
    core_rotations = []
    canonical_rotations = []
    if rotations_data is None:
        rotations_data = [{} for _ in range(n)]
    if not isinstance(rotations_data, list) or len(rotations_data) != n:
        raise ctx.fail("joints.rotations", f"must list one rotation per tube ({n}), got {_show(rotations_data)}")
    for ri, rot_data in enumerate(rotations_data):
        rw = f"joints.rotations[{ri + 1}]"
        rot = _keys(ctx, rot_data if rot_data is not None else {}, _ROTATION_KEYS, rw)
        lower, upper = _limits(ctx, rot.get("limits", [-math.inf, math.inf]), rw + " limits", True)
        joint = _core.RotationJoint()
        joint.name = _string(ctx, rot.get("name", f"theta{ri + 1}"), rw + " name")
        joint.lower, joint.upper = lower, upper
        core_rotations.append(joint)
        canonical_rotations.append({"name": joint.name, "limits": [lower, upper]})
    translations_data = joints.get("translations", []) or []
    if not isinstance(translations_data, list):
        raise ctx.fail("joints.translations", f"must be a list, got {_show(translations_data)}")
    core_translations = []
    canonical_translations = []
    for ji, tr_data in enumerate(translations_data):
        jw = f"joints.translations[{ji + 1}]"
        tr = _keys(ctx, tr_data, _TRANSLATION_KEYS, jw)
        tubes = tr.get("tubes")
        if not isinstance(tubes, list) or not tubes:
            raise ctx.fail(jw, f"'tubes' must be a non-empty list of tube numbers (1 = outermost), got {_show(tubes)}")
        indices = []
        for t in tubes:
            if isinstance(t, bool) or not isinstance(t, int) or not 1 <= t <= n:
                raise ctx.fail(jw + " tubes", f"tube numbers run from 1 to {n}, got {_show(t)}")
            indices.append(t - 1)
        if "limits" not in tr:
            raise ctx.fail(jw, "missing key 'limits' ([lower, upper] in m)")
        lower, upper = _limits(ctx, tr["limits"], jw + " limits", False)
        relative = tr.get("relative_to_tube1", False)
        if not isinstance(relative, bool):
            raise ctx.fail(jw + " relative_to_tube1", f"must be true or false, got {_show(relative)}")
        joint = _core.TranslationJoint()
        joint.name = _string(ctx, tr.get("name", f"l{indices[0] + 1}"), jw + " name")
        joint.tubes = indices
        joint.relative_to_tube1 = relative
        joint.lower, joint.upper = lower, upper
        core_translations.append(joint)
        canonical_translations.append(
            {"name": joint.name, "tubes": [i + 1 for i in indices], "relative_to_tube1": relative,
             "limits": [lower, upper]}
        )

    desc = _core.RobotDescription()
    desc.name = name
    desc.tubes = core_tubes
    desc.rotations = core_rotations
    desc.translations = core_translations
    desc.ik_gamma = gamma
    desc.relative_stiffness = bool(relative_style)
    try:
        _core.Robot(desc)  # the C++ checks: geometry, joints
    except ValueError as exc:
        raise ctx.fail("", str(exc)) from None

    canonical = {
        "name": name,
        "description": description_text,
        "poisson_ratio": nu,
        "ik_gamma": gamma,
        "tubes": canonical_tubes,
        "joints": {"rotations": canonical_rotations, "translations": canonical_translations},
    }
    digest = hashlib.sha256(canonical_json(canonical).encode()).hexdigest()
    return RobotSpec(desc, canonical, digest, source, text)


def json_safe(v: Any) -> Any:
    """A copy with infinities as the strings "inf" / "-inf" (JSON has none) and
    numpy scalars as Python numbers."""
    if isinstance(v, dict):
        return {k: json_safe(x) for k, x in v.items()}
    if isinstance(v, (list, tuple)):
        return [json_safe(x) for x in v]
    if hasattr(v, "item") and not isinstance(v, (str, bytes)):  # numpy scalar
        v = v.item()
    if isinstance(v, float) and math.isinf(v):
        return "inf" if v > 0 else "-inf"
    return v


def canonical_json(data: Any) -> str:
    """JSON text with sorted keys and round-trip floats (infinities as strings)."""
    return json.dumps(json_safe(data), sort_keys=True, separators=(",", ":"), allow_nan=False)


def read_robot_file(path: str | Path) -> RobotSpec:
    """Reads and validates a robot YAML file."""
    path = Path(path)
    source = str(path)
    try:
        raw = path.read_bytes()
    except OSError as exc:
        raise RobotFileError(f"{source}: cannot read: {exc.strerror or exc}") from None
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise RobotFileError(f"{source}: not UTF-8 text (byte {exc.start})") from None
    try:
        data = yaml.safe_load(text)
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        where = f"line {mark.line + 1}, column {mark.column + 1}: " if mark else ""
        problem = getattr(exc, "problem", None) or str(exc).splitlines()[0]
        raise RobotFileError(f"{source}: invalid YAML: {where}{problem}") from None
    except RecursionError:
        raise RobotFileError(f"{source}: invalid YAML: nested too deeply") from None
    if data is None:
        raise RobotFileError(f"{source}: the file is empty")
    return parse_robot(data, source, text)
