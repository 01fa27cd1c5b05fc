"""Hypothesis-driven robustness: no input crashes the process or passes a NaN on.

Random and mutated robot dictionaries, random YAML text, random joint vectors
(NaN, inf, huge, wrong length) and random command lines: every one either works
or raises the documented error class with the documented message, and the
command line exits with the documented status (2 for bad input, never 1 for it).
"""

import contextlib
import copy
import io
import math

import numpy as np
import pytest
import yaml
from hypothesis import HealthCheck, example, given, settings
from hypothesis import strategies as st

import ctrkit
from ctrkit import InputError, RobotFileError, parse_robot
from ctrkit.cli.main import main

from importlib import resources

with (resources.files("ctrkit") / "robots" / "dupont2010.yaml").open() as f:
    DUPONT = yaml.safe_load(f)

scalars = st.one_of(
    st.none(), st.booleans(), st.integers(-10**6, 10**6),
    st.floats(allow_nan=True, allow_infinity=True), st.text(max_size=8),
    st.lists(st.integers(-3, 5), max_size=3),
)
values = st.recursive(scalars, lambda inner: st.one_of(
    st.lists(inner, max_size=4), st.dictionaries(st.text(max_size=6), inner, max_size=4)), max_leaves=12)


def _paths(obj, prefix=()):
    yield prefix
    if isinstance(obj, dict):
        for k, v in obj.items():
            yield from _paths(v, prefix + (k,))
    elif isinstance(obj, list):
        for i, v in enumerate(obj):
            yield from _paths(v, prefix + (i,))


PATHS = [p for p in _paths(DUPONT) if p]


@settings(max_examples=400, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.sampled_from(PATHS), values)
def test_mutated_robot_files_error_cleanly(path, value):
    data = copy.deepcopy(DUPONT)
    target = data
    for key in path[:-1]:
        target = target[key]
    target[path[-1]] = value
    try:
        spec = parse_robot(data, "fuzz.yaml")
    except RobotFileError as exc:
        assert str(exc).startswith("fuzz.yaml")
        return
    robot = ctrkit.Robot(spec)  # a robot that validates must also solve
    res = robot.fk(robot.home(), check_limits=False)
    assert np.all(np.isfinite(res.position))


@settings(max_examples=300, deadline=None)
@given(values)
def test_arbitrary_documents_error_cleanly(doc):
    try:
        parse_robot(doc, "doc.yaml")
    except RobotFileError as exc:
        assert str(exc).startswith("doc.yaml: ")  # names the source, then field and value


@settings(max_examples=200, deadline=None)
@given(st.text(max_size=200))
def test_arbitrary_yaml_text_errors_cleanly(tmp_path_factory, text):
    path = tmp_path_factory.mktemp("y") / "r.yaml"
    path.write_text(text)
    try:
        ctrkit.read_robot_file(path)
    except RobotFileError as exc:
        assert str(exc).startswith(f"{path}: ")


joint_values = st.one_of(
    st.floats(allow_nan=True, allow_infinity=True),
    st.floats(-1e6, 1e6), st.sampled_from([0.0, -0.018, -0.075, 0.05, 1e300, -1e-300]),
)


def _expected_joint_error(robot, q, check):
    """The documented refusal for joints q (the first failing joint, in order), or None."""
    if len(q) != robot.num_joints:
        return f"expected {robot.num_joints} joint values"
    lim = robot.joint_limits
    for j, v in enumerate(q):
        if not math.isfinite(v):
            return "must be finite"
        if j >= robot.num_tubes and abs(v) > MAX_TRANSLATION:
            return "is beyond any robot"
        tol = 1e-12 * (1 + abs(lim[j, 0]) + abs(lim[j, 1]))
        if check and not lim[j, 0] - tol <= v <= lim[j, 1] + tol:
            return "is outside its limits"
    return None


MAX_TRANSLATION = 1e3  # m: kMaxTranslation in include/ctrkit/robot.hpp


@settings(max_examples=500, deadline=None)
@given(st.lists(joint_values, min_size=0, max_size=7))
def test_random_joint_vectors_are_refused_as_documented_or_solved_finite(q):
    robot = ctrkit.load_robot("dupont2010")
    for check in (True, False):
        expected = _expected_joint_error(robot, q, check)
        if expected is not None:
            with pytest.raises(InputError, match=expected):
                robot.fk(q, check_limits=check)
            continue
        res = robot.fk(q, check_limits=check)
        assert np.all(np.isfinite(res.position)) and np.all(np.isfinite(res.rotation))


def _main(argv):
    err = io.StringIO()
    with contextlib.redirect_stdout(io.StringIO()), contextlib.redirect_stderr(err):
        try:
            code = main(argv)
        except SystemExit as exc:  # argparse usage errors and --help
            code = exc.code
    return code, err.getvalue()


@settings(max_examples=100, deadline=None)
@given(st.lists(st.one_of(st.text(max_size=12), st.sampled_from(
    ["fk", "dupont2010", "--joints", "--json", "0,0,0,0,-0.02", "robots", "niti4", "-1,2", "nan"])),
    max_size=5))
@example(["robots", "\n0"])  # argparse quoted the newline: a usage error of two lines
def test_random_command_lines_succeed_or_exit_2_with_a_usage_or_input_error(argv):
    """Nothing here is a failed solve (the only valid fk joints converge), so a
    command line either works (0) or is bad input (2) with one error line: never 1,
    never an internal error or a traceback."""
    code, err = _main(argv)
    assert code in (0, 2), (argv, code, err)
    assert "internal error" not in err and "Traceback" not in err
    if code == 2:
        last = err.strip().split("\n")[-1]  # not splitlines: argv may hold \x1e
        assert last.startswith("ctrkit") and ": error: " in last, err


@settings(max_examples=150, deadline=None)
@given(st.sampled_from(["dupont2010", "niti4", "nope", "/nonexistent/robot.yaml"]),
       st.lists(joint_values, min_size=0, max_size=9))
def test_fk_command_exit_status_and_message_are_the_documented_ones(name, q):
    text = ",".join(repr(v) for v in q) or "''"
    code, err = _main(["fk", name, "--joints", text, "--json"])
    if name == "nope":
        expected = "unknown robot 'nope'"
    elif name.startswith("/"):
        expected = "cannot read"
    elif not q:
        expected = "is not a number"
    elif not all(math.isfinite(v) for v in q):
        expected = "is not a finite number"
    else:
        robot = ctrkit.load_robot(name)
        expected = (f"{name} has {robot.num_joints} joints" if len(q) != robot.num_joints
                    else _expected_joint_error(robot, q, True))
    if expected is None:
        assert code == 0, err
        assert err == ""
    else:
        assert code == 2, (q, err)
        lines = err.strip().splitlines()
        assert len(lines) == 1 and lines[0].startswith("ctrkit: error: ") and expected in lines[0], err
