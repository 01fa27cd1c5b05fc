"""Hypothesis-driven robustness: no input crashes the process or passes a NaN on.

Random and mutated robot dictionaries, random YAML text, random joint vectors
(NaN, inf, huge, wrong length) and random command lines: every one either works
or raises the documented error with a message.
"""

import contextlib
import copy
import io
import math

import numpy as np
import yaml
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import ctrkit
from ctrkit import RobotFileError, parse_robot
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
    except RobotFileError:
        pass


@settings(max_examples=200, deadline=None)
@given(st.text(max_size=200))
def test_arbitrary_yaml_text_errors_cleanly(tmp_path_factory, text):
    path = tmp_path_factory.mktemp("y") / "r.yaml"
    path.write_text(text)
    try:
        ctrkit.read_robot_file(path)
    except RobotFileError:
        pass


joint_values = st.one_of(
    st.floats(allow_nan=True, allow_infinity=True),
    st.floats(-1e6, 1e6), st.sampled_from([0.0, -0.018, -0.075, 0.05, 1e300, -1e-300]),
)


@settings(max_examples=500, deadline=None)
@given(st.lists(joint_values, min_size=0, max_size=7))
def test_random_joint_vectors_never_crash_or_return_nan(q):
    robot = ctrkit.load_robot("dupont2010")
    for check in (True, False):
        try:
            res = robot.fk(q, check_limits=check)
        except ValueError as exc:
            assert str(exc)
            continue
        assert len(q) == 5 and all(math.isfinite(v) for v in q)
        assert np.all(np.isfinite(res.position)) and np.all(np.isfinite(res.rotation))


@settings(max_examples=100, deadline=None)
@given(st.lists(st.one_of(st.text(max_size=12), st.sampled_from(
    ["fk", "dupont2010", "--joints", "--json", "0,0,0,0,-0.02", "robots", "niti4", "-1,2", "nan"])),
    max_size=5))
def test_random_command_lines_exit_0_1_or_2(argv):
    sink = io.StringIO()
    with contextlib.redirect_stdout(sink), contextlib.redirect_stderr(sink):
        try:
            code = main(argv)
        except SystemExit as exc:  # argparse usage errors and --help
            code = exc.code
    assert code in (0, 1, 2)
