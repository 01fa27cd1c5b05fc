"""The search: the same seed and results give the same designs (what resuming relies on)."""

import numpy as np
import pytest

from ctrkit.design import Search, objectives, setup_problem
from ctrkit.io.study_file import read_study
from study_helpers import write_study


def _fake_row(x):
    """A deterministic stand-in for an evaluation (the search only sees these fields)."""
    return {"reached_fraction": float(x[0] / 20), "min_stability": float(np.cos(x[1] * 30)), "cost": float(x.sum()),
            "violation_strain": -1.0, "violation_nesting": -1.0, "violation_length": -float("inf"),
            "violation_stability": float(0.5 - np.cos(x[1] * 30)), "violation_robot": 0.0}


def _run(problem, seed, generations=4):
    s = Search(problem, seed)
    asked = []
    for _ in range(generations):
        xs = s.ask()
        asked.append(xs)
        s.tell([_fake_row(x) for x in xs])
    return np.concatenate(asked)


def test_same_seed_same_designs_other_seed_others(tmp_path):
    problem = setup_problem(read_study(write_study(tmp_path)))
    a, b, c = _run(problem, 3), _run(problem, 3), _run(problem, 4)
    assert a.shape == (32, len(problem.variables))
    assert np.array_equal(a, b) and not np.array_equal(a, c)
    lo, hi = problem.bounds()
    assert np.all(a >= lo) and np.all(a <= hi)


def test_objectives_minimise_and_keep_constraints_finite():
    row = _fake_row(np.array([10.0, 0.0, 1.0]))
    f, g = objectives(row)
    assert f.tolist() == [-0.5, -1.0, 11.0]
    assert g.tolist() == [-1.0, -1.0, -1.0, -0.5, 0.0]
    row["min_stability"] = float("nan")
    assert objectives(row)[0][1] == 1.0
