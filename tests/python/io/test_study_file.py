"""Study files (docs/design-format.md): what they read to, and one clear line per bad field."""

import math

import pytest

from ctrkit.errors import InputError
from ctrkit.io.study_file import read_study
from study_helpers import STUDY, write_study


def test_a_study_reads_with_its_defaults(tmp_path):
    s = read_study(write_study(tmp_path))
    assert s.name == "small" and s.robot == "niti6"
    assert s.catalogue["a"].E == 60e9 and s.catalogue["c"].cost_per_metre == 1.0
    assert s.tubes[0].curvature.lo == 0.0 and s.tubes[0].curvature.hi == 20.0
    assert s.tubes[0].straight_length.fixed and not s.tubes[1].curved_length.fixed
    assert s.tubes[1].sizes == ("b", "c")
    assert (s.stability_margin, s.max_strain, s.nesting_gap, s.max_length) == (0.1, 0.06, 0.0, None)
    assert (s.position_tolerance, s.angle_tolerance) == (1e-6, 1e-5)
    assert (s.translation_samples, s.angle_grid, s.seeds_per_target, s.ik_evaluations) == (8, 6, 4, 30)
    assert s.population == 8 and len(s.sha256) == 64


def test_targets_paths_and_cones(tmp_path):
    text = STUDY.replace("  scene: SCENE", """\
  targets:
    - {position: [0.01, 0.0, 0.2]}
    - {position: [0.01, 0.0, 0.2], tangent: [0, 0, 2]}
    - {position: [0.01, 0.0, 0.2], tangent: [0, 1, 1], cone: 0.3}""").replace("robot: niti6", "robot: sub/r.yaml")
    s = read_study(write_study(tmp_path, text))
    assert s.scene is None and s.robot == str(tmp_path.resolve() / "sub" / "r.yaml")
    assert s.targets[0].tangent is None and s.targets[0].cone is None
    assert s.targets[1].tangent.tolist() == [0.0, 0.0, 1.0]
    assert s.targets[2].cone == 0.3 and math.isclose(s.targets[2].tangent[1], 2 ** -0.5)


BAD = [
    ("robot: niti6\n", "", "robot is required"),
    ("name: small\n", "name: small\nnmae: x\n", "unknown key 'nmae'"),
    ("name: small\n", "name: small\nname: again\n", "repeated key 'name'"),
    ("outer_diameter: 1.40e-3", "outer_diameter: 1.4", "catalogue[0].outer_diameter: must be in (0, 0.05] m"),
    ("E: 60.0e9, cost_per_metre: 3.0", "E: 60, cost_per_metre: 3.0", "catalogue[0].E: must be in [1e+09, 1e+12] Pa"),
    ("inner_diameter: 1.20e-3", "inner_diameter: 1.50e-3", "catalogue[0].inner_diameter: 0.0015 m must be below"),
    ("cost_per_metre: 2.0}", "cost_per_metre: 2.0}\n  - {name: a, outer_diameter: 1e-3, inner_diameter: 0, E: 6e10}",
     "catalogue[2].name: 'a' is listed twice"),
    ("curvature: [0.0, 20.0]", "curvature: [20.0, 0.0]", "tubes[0].curvature: the range's low end 20 is above"),
    ("curvature: [0.0, 20.0]", "curvature: [0.0, 20.0, 3]", "tubes[0].curvature: must be one number or a range"),
    ("curvature: [0.0, 20.0]", "curvature: [0.0, .inf]", "tubes[0].curvature: must be finite"),
    ("curved_length: [0.03, 0.07], straight_length: 0.2", "curved_length: [0.0, 0.07], straight_length: 0.2",
     "tubes[0].curved_length: must be in (0, 10] m, got 0"),
    ("straight_length: 0.4", "straight_length: true", "tubes[2].straight_length: must be a number in m, got True"),
    ("sizes: [c]}", "sizes: [z]}", "tubes[2].sizes: 'z' is not in the catalogue (a, b, c)"),
    ("sizes: [c]}", "sizes: [c, c]}", "tubes[2].sizes: lists a size twice"),
    ("sizes: [c]}", "sizes: []}", "tubes[2].sizes: must be a non-empty list"),
    ("sizes: [c]}", "}", "tubes[2]: sizes is required"),
    ("  scene: SCENE", "  position_tolerance: 1e-4", "task: needs a scene"),
    ("  scene: SCENE", "  targets: [{position: [0, 0]}]", "task.targets[0].position: must be 3 numbers"),
    ("  scene: SCENE", "  targets: [{position: [0, 0, 20]}]", "task.targets[0].position: must be in [-10, 10] m"),
    ("  scene: SCENE", "  targets: [{position: [0, 0, 0.1], tangent: [0, 0, 0]}]", "task.targets[0].tangent: must not"),
    ("  scene: SCENE", "  targets: [{position: [0, 0, 0.1], cone: 0.2}]", "task.targets[0].cone: needs a tangent"),
    ("  scene: SCENE", "  targets: [{position: [0, 0, 0.1], tangent: [0, 0, 1], cone: 4}]",
     "task.targets[0].cone: must be in (0, 3.14159] rad"),
    ("  scene: SCENE", "  scene: SCENE\n  angle_tolerance: 0", "task.angle_tolerance: must be in (0, 3.14159) rad"),
    ("search:\n  population: 8", "search:\n  population: 8.0", "search.population: must be an integer, got 8.0"),
    ("search:\n  population: 8", "search:\n  population: 2", "search.population: must be in [4, 10000], got 2"),
    ("evaluation: {", "constraints: {max_strain: 0.5}\nevaluation: {", "constraints.max_strain: must be in (0, 0.2]"),
    ("evaluation: {", "constraints: {stability_margin: 1}\nevaluation: {",
     "constraints.stability_margin: must be in [0, 1), got 1"),
    ("evaluation: {translation_samples: 8,", "evaluation: {translation_samples: 0,",
     "evaluation.translation_samples: must be in [1, 100000], got 0"),
    ("name: small\n", "name: small\n---\nname: other\n", "a study file holds one YAML document, found 2"),
    ("name: small\n", "name: [small\n", "not valid YAML (line"),
    ("tubes:\n", "tubes: 3\nx:\n", "unknown key 'x'"),
]


@pytest.mark.parametrize("old,new,message", BAD, ids=[m for _, _, m in BAD])
def test_a_bad_field_is_one_line_naming_file_and_field(tmp_path, old, new, message):
    assert old in STUDY
    path = write_study(tmp_path, STUDY.replace(old, new, 1))
    with pytest.raises(InputError) as exc:
        read_study(path)
    text = str(exc.value)
    assert "\n" not in text and text.startswith(f"{path}: ")
    assert message in text


def test_files_that_are_not_study_text(tmp_path):
    with pytest.raises(InputError, match="cannot read the study file"):
        read_study(tmp_path / "missing.yaml")
    with pytest.raises(InputError, match="not a regular file"):
        read_study(tmp_path)
    (tmp_path / "bin.yaml").write_bytes(b"name: \xff\n")
    with pytest.raises(InputError, match="not UTF-8"):
        read_study(tmp_path / "bin.yaml")
    (tmp_path / "big.yaml").write_text("#" * (1 << 20) + "\n")
    with pytest.raises(InputError, match="at most 1048576"):
        read_study(tmp_path / "big.yaml")
    (tmp_path / "list.yaml").write_text("- 1\n")
    with pytest.raises(InputError, match="must be a mapping"):
        read_study(tmp_path / "list.yaml")
