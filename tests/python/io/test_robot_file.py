"""Robot YAML files: the built-ins, and every error naming file, field and value."""

import copy
import math
import os
import subprocess
import sys
import textwrap
from importlib import resources

import pytest
import yaml
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import ctrkit
from ctrkit import RobotFileError, parse_robot, read_robot_file


def test_builtins_are_listed_and_load():
    assert ctrkit.builtin_robots() == ["dupont2010", "niti4", "niti6", "twotube"]
    for name in ctrkit.builtin_robots():
        robot = ctrkit.load_robot(name)
        assert robot.name == name
        assert robot.builtin == name


def test_dupont2010_is_table_1_as_model_md_reads_it(dupont):
    c = dupont.spec.canonical
    assert c["poisson_ratio"] == 0.3
    t1, t2, t3 = c["tubes"]
    assert [(s["length"], s["curvature"]) for s in t1["sections"]] == [(0.150, 1 / 0.242)]
    assert [(s["length"], s["curvature"]) for s in t2["sections"]] == [(0.018, 0.0), (0.150, 1 / 0.260)]
    assert [(s["length"], s["curvature"]) for s in t3["sections"]] == [(0.186, 0.0), (0.057, 1 / 0.035)]
    assert [s["EI"] for s in t1["sections"] + t2["sections"] + t3["sections"]] == [1, 1.53, 1.53, 0.21, 0.07]
    for tube in c["tubes"]:
        for s in tube["sections"]:
            assert s["GJ"] == pytest.approx(s["EI"] / 1.3, rel=1e-15)
    assert [(t["outer_diameter"], t["inner_diameter"]) for t in c["tubes"]] == [
        (2.77e-3, 2.55e-3), (2.41e-3, 1.97e-3), (1.85e-3, 1.65e-3)]
    assert dupont.joint_names == ["theta1", "theta2", "theta3", "l1", "l3"]
    lim = dupont.joint_limits
    assert list(lim[3]) == [0.0, 0.05] and list(lim[4]) == [-0.075, -0.018]
    assert math.isinf(lim[0, 0]) and math.isinf(lim[0, 1])
    tr = c["joints"]["translations"]
    assert tr[0]["tubes"] == [1, 2] and not tr[0]["relative_to_tube1"]
    assert tr[1]["tubes"] == [3] and tr[1]["relative_to_tube1"]
    assert dupont.ik_gamma == pytest.approx(0.180 / math.pi)


def test_niti4_stiffness_from_young_modulus_and_diameters(niti4):
    c = niti4.spec.canonical
    od, id_ = 2.8e-3, 2.4e-3
    expected = 60e9 * math.pi * (od**4 - id_**4) / 64
    assert c["tubes"][0]["sections"][0]["EI"] == pytest.approx(expected, rel=1e-14)
    # Strain to straighten stays below 0.6 %: (OD / 2) * kappa.
    for tube in c["tubes"]:
        for s in tube["sections"]:
            assert tube["outer_diameter"] / 2 * s["curvature"] < 0.006


def test_hash_depends_on_the_numbers_not_the_spelling():
    with open(_builtin("twotube")) as f:
        base = yaml.safe_load(f)
    a = parse_robot(base, "a")
    other = copy.deepcopy(base)
    other["tubes"][0]["sections"][0] = {"length": 0.1, "curvature": 1 / 0.15}  # radius -> curvature
    b = parse_robot(other, "b")
    assert a.hash == b.hash
    other["tubes"][0]["sections"][0]["length"] = 0.11
    assert parse_robot(other, "c").hash != a.hash


def _builtin(name):
    from importlib import resources
    return str(resources.files("ctrkit") / "robots" / f"{name}.yaml")


def _dupont_dict():
    with open(_builtin("dupont2010")) as f:
        return yaml.safe_load(f)


def _error(data, source="robot.yaml"):
    with pytest.raises(RobotFileError) as info:
        parse_robot(data, source)
    return str(info.value)


@pytest.mark.parametrize(
    "mutate, expected",
    [
        (lambda d: d.update(colour="red"), "robot.yaml: unknown key 'colour'"),
        (lambda d: d["tubes"][1]["sections"][0].update(lenght=0.1), "tube 2, section 1: unknown key 'lenght'"),
        (lambda d: d["tubes"][1]["sections"][0].update(length=-0.01), "tube 2, section 1 length: must be > 0, got -0.01"),
        (lambda d: d["tubes"][1]["sections"][0].update(length=0), "tube 2, section 1 length: must be > 0"),
        (lambda d: d["tubes"][1]["sections"][0].update(length="abc"), "tube 2, section 1 length: must be a number, got 'abc'"),
        (lambda d: d["tubes"][1]["sections"][0].update(length=float("nan")), "must be a finite number"),
        (lambda d: d["tubes"][0].update(inner_diameter=2.9e-3), "tube 1: inner_diameter 0.0029 m must be smaller than outer_diameter 0.00277 m"),
        (lambda d: d["tubes"][2].update(outer_diameter=2.0e-3), "tube 3: outer diameter 0.002 m does not fit inside tube 2"),
        (lambda d: d["joints"]["translations"][1].update(limits=[-0.01, -0.05]), "joints.translations[2] limits: lower limit -0.01 is above upper limit -0.05"),
        (lambda d: d["joints"]["translations"][1].update(limits=[-0.01]), "must be a list [lower, upper]"),
        (lambda d: d["joints"]["translations"][1].update(limits=[-2000, -1]), "within +-1000 m"),
        (lambda d: d["joints"]["translations"][1].update(tubes=[4]), "tube numbers run from 1 to 3, got 4"),
        (lambda d: d["joints"]["translations"][1].update(tubes=[2]), "tube 2 is already moved by another translation joint"),
        (lambda d: d["tubes"][0]["sections"][0].update(radius=0.2, curvature=5.0), "give curvature or radius, not both"),
        (lambda d: d["tubes"][0]["sections"][0].update(radius=-0.2), "radius: must be > 0"),
        (lambda d: d["tubes"][2]["sections"][1].pop("relative_EI"), "tube 3, section 2: needs a bending stiffness"),
        (lambda d: d["tubes"][2]["sections"][1].update(EI=0.5), "give one bending stiffness, got EI, relative_EI"),
        (lambda d: d["tubes"][2]["sections"][1].pop("relative_EI") and d["tubes"][2]["sections"][1].update(EI=0.5), "mixes relative and absolute stiffnesses"),
        (lambda d: d["tubes"][0]["sections"][0].update(relative_EI=2.0), "must be 1, got 2"),
        (lambda d: d.update(poisson_ratio=0.7), "poisson_ratio: must be in (-1, 0.5]"),
        (lambda d: d.update(tubes=[]), "tubes: must be a non-empty list"),
        (lambda d: d.pop("tubes"), "missing key 'tubes'"),
        (lambda d: d["tubes"][0].update(sections=[]), "tube 1: 'sections' must be a non-empty list"),
        (lambda d: d["joints"].update(rotations=[{}, {}]), "must list one rotation per tube (3)"),
        (lambda d: d["joints"].update(rotations=[{"limits": [1, 0]}, {}, {}]), "lower limit 1 is above upper limit 0"),
        (lambda d: d["joints"]["translations"][0].update(name="theta2"), "joint name 'theta2' is used twice"),
        (lambda d: d["joints"]["translations"][0].update(relative_to_tube1="yes"), "must be true or false"),
        (lambda d: d["joints"]["translations"][0].update(relative_to_tube1=True), "cannot be relative to tube 1"),
        (lambda d: d.update(ik_gamma=-1), "ik_gamma: must be >= 0"),
        (lambda d: d["tubes"][1].update(sections="x"), "'sections' must be a non-empty list"),
        (lambda d: d["tubes"].__setitem__(0, 5), "tube 1: must be a mapping"),
    ],
)
def test_errors_name_file_field_and_value(mutate, expected):
    data = _dupont_dict()
    mutate(data)
    message = _error(data)
    assert expected in message, message
    assert message.startswith("robot.yaml: ")


def test_numeric_strings_are_accepted():
    data = _dupont_dict()
    data["tubes"][0]["sections"][0]["length"] = "150e-3"  # YAML 1.1 reads this as text
    assert parse_robot(data).canonical["tubes"][0]["sections"][0]["length"] == 0.150


def test_file_level_errors(tmp_path):
    missing = tmp_path / "missing.yaml"
    with pytest.raises(RobotFileError, match="missing.yaml: cannot read"):
        read_robot_file(missing)
    bad = tmp_path / "bad.yaml"
    bad.write_text("tubes: [\n  - {length: 1\n")
    with pytest.raises(RobotFileError, match=r"bad.yaml: invalid YAML: line \d+, column \d+"):
        read_robot_file(bad)
    empty = tmp_path / "empty.yaml"
    empty.write_text("")
    with pytest.raises(RobotFileError, match="empty.yaml: the file is empty"):
        read_robot_file(empty)
    binary = tmp_path / "binary.yaml"
    binary.write_bytes(b"\xff\xfe\x00")
    with pytest.raises(RobotFileError, match="not UTF-8"):
        read_robot_file(binary)
    listing = tmp_path / "list.yaml"
    listing.write_text("- 1\n- 2\n")
    with pytest.raises(RobotFileError, match="must be a mapping"):
        read_robot_file(listing)


def test_unknown_robot_name():
    with pytest.raises(RobotFileError, match="unknown robot 'nope'.*dupont2010"):
        ctrkit.load_robot("nope")


# --- hostile files (issue 9, defects 8, 10 and 11): one reader, in C++ ---------

def _dupont_text():
    with open(_builtin("dupont2010")) as f:
        return f.read()


def _alias_bomb():
    """9^9 leaves through nine levels of aliases, in 400 bytes."""
    levels = ["&a [" + ",".join(['"lol"'] * 9) + "]"]
    for prev, name in zip("abcdefgh", "bcdefghi"):
        levels.append(f"&{name} [" + ",".join([f"*{prev}"] * 9) + "]")
    return "[" + ", ".join(levels) + "]"


def test_an_alias_bomb_is_refused_at_once(tmp_path):
    # Before: 77 s and 3.4 GB, then a MemoryError traceback.
    path = tmp_path / "bomb.yaml"
    path.write_text(_dupont_text().replace("name: dupont2010", "name: " + _alias_bomb()))
    with pytest.raises(RobotFileError, match=r"bomb.yaml: name: must be a string, got \[\['lol', 'lol'"):
        read_robot_file(path)
    many = "[&s {length: 0.001, relative_EI: 1.0}" + ", *s" * 150000 + "]"
    path.write_text(_dupont_text().replace(
        "sections:\n      - {length: 0.150, radius: 0.242, relative_EI: 1.0}", "sections: " + many, 1))
    with pytest.raises(RobotFileError, match="more than 100000 YAML values"):
        read_robot_file(path)


def test_devices_and_fifos_are_refused_not_read(tmp_path):
    # Before: /dev/zero read until memory ran out; a FIFO waited for a writer forever.
    with pytest.raises(RobotFileError, match="/dev/zero: cannot read: a character device, not a regular file"):
        read_robot_file("/dev/zero")
    fifo = tmp_path / "robot.yaml"
    os.mkfifo(fifo)
    with pytest.raises(RobotFileError, match="a FIFO, not a regular file"):
        ctrkit.load_robot(fifo)
    big = tmp_path / "big.yaml"
    big.write_text(_dupont_text() + "#" + "x" * (1 << 20) + "\n")
    with pytest.raises(RobotFileError, match="big.yaml: is 10\\d+ bytes; a robot file is at most 1 MiB"):
        read_robot_file(big)


@pytest.mark.parametrize("old, new, message", [
    ("length: 0.150", "length: 1" + "0" * 400, "tube 1, section 1 length: must be a finite number, got 10000"),
    ("length: 0.150", "length: 1e400", "tube 1, section 1 length: must be a finite number, got 1e400"),
    ("outer_diameter: 2.77e-3", "outer_diameter: 1e308", "tube 1: diameters must be at most 1000 m"),
])
def test_huge_numbers_give_one_line_errors(tmp_path, old, new, message):
    # Before: OverflowError tracebacks (int too large to convert to float; od**4 out of range).
    path = tmp_path / "huge.yaml"
    path.write_text(_dupont_text().replace(old, new, 1))
    with pytest.raises(RobotFileError, match=message):
        read_robot_file(path)
    niti = (resources.files("ctrkit") / "robots" / "niti4.yaml").read_text()
    path.write_text(niti.replace("outer_diameter: 2.8e-3", "outer_diameter: 1e308"))
    result = subprocess.run([sys.executable, "-m", "ctrkit.cli", "fk", str(path), "--joints", "0,0,0,0,0,0,0,0"],
                            capture_output=True, text=True)
    assert result.returncode == 2
    assert result.stderr.strip().count("\n") == 0 and "Traceback" not in result.stderr
    assert "huge.yaml: tube 1: diameters must be at most 1000 m" in result.stderr


def test_numbers_do_not_depend_on_the_locale(tmp_path):
    """A comma locale (as Qt-based controllers set) must not change what a robot
    file or a model file reads (defect 11: "0.1234" read as 0)."""
    if subprocess.run(["locale", "-a"], capture_output=True, text=True).stdout.lower().find("de_de.utf8") < 0:
        made = subprocess.run(["localedef", "-i", "de_DE", "-f", "UTF-8", "de_DE.UTF-8"], capture_output=True)
        if made.returncode != 0:
            pytest.skip("locale de_DE.UTF-8 is missing and localedef could not make it: "
                        + made.stderr.decode(errors="replace").strip())
    script = textwrap.dedent("""
        import locale, sys, ctrkit
        locale.setlocale(locale.LC_ALL, "")
        assert locale.localeconv()["decimal_point"] == ",", locale.localeconv()["decimal_point"]
        r = ctrkit.load_robot("dupont2010")
        print(r.hash, repr(r.spec.canonical["tubes"][2]["sections"][1]["curvature"]))
    """)
    runs = {}
    for lang in ("C.UTF-8", "de_DE.UTF-8"):
        env = dict(os.environ, LC_ALL=lang)
        code = script if lang != "C.UTF-8" else script.replace('assert locale', '# assert locale')
        out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env)
        assert out.returncode == 0, out.stderr
        runs[lang] = out.stdout
    assert runs["de_DE.UTF-8"] == runs["C.UTF-8"]
    assert "28.57142857142857" in runs["C.UTF-8"]


_HOSTILE = [b"[", b"]", b"{", b"}", b": ", b", ", b"- ", b"&a ", b"*a", b"!!str ", b"!!python/object ", b"'",
            b'"', b"\n", b"\t", b"~", b"yes", b"1e400", b"-1e308", b"9" * 400, b".nan", b".inf", b"\x00", b"\xff",
            b"\xc3\xa9", b"? ", b"|\n", b"---\n", b"<<: *a", b"[" * 300, b","]


@settings(max_examples=300, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.lists(st.tuples(st.integers(0, 2000), st.sampled_from(_HOSTILE)), max_size=5), st.binary(max_size=8))
def test_hostile_edits_are_read_or_refused_with_the_file_named(tmp_path_factory, edits, junk):
    """Insertions of YAML syntax, aliases, huge numbers, NUL and non-UTF-8 bytes into
    a real robot file: the C++ reader gives a robot or a RobotFileError naming the file."""
    data = _dupont_text().encode()
    for at, token in edits:
        at = min(at, len(data))
        data = data[:at] + token + data[at:]
    data += junk
    path = tmp_path_factory.mktemp("h") / "h.yaml"
    path.write_bytes(data)
    try:
        spec = read_robot_file(path)
    except RobotFileError as exc:
        assert str(exc).startswith(f"{path}: ") and "\n" not in str(exc).strip()
        return
    assert len(spec.hash) == 64 and ctrkit.Robot(spec).num_joints >= 1
