"""The design study's results table (appended, fsynced, read back on resume) and its outputs."""

import json

import numpy as np
import pytest

import ctrkit
from ctrkit.apps.design_study import DesignTable, _columns, pareto_mask, run_study
from ctrkit.design import setup_problem
from ctrkit.errors import InputError
from ctrkit.io.study_file import read_study
from study_helpers import NARROW, write_study


@pytest.fixture(scope="module")
def problem(tmp_path_factory):
    return setup_problem(read_study(write_study(tmp_path_factory.mktemp("study"))))


def _row(problem, key, value):
    row = {c: 0 if c in ("poses", "translation_samples", "equilibria", "seeds", "ik_evaluations", "ik_tries") else 0.0
           for c in _columns(problem)}
    row.update(key=key, kind="search", generation=0, member=1, worker="tcp://127.0.0.1:1", x=[value, 1 / 3],
               feasible=True, reached=2, targets=6, reached_mask="110000", error="a, b", min_stability=value,
               violation_length=-np.inf, cost=float("nan"))
    for i in range(problem.num_tubes):
        row[f"tube{i + 1}_size"] = "a"
    return row


def test_rows_read_back_exactly_and_a_torn_line_is_dropped(tmp_path, problem):
    path = tmp_path / "designs.csv"
    table = DesignTable(path, _columns(problem))
    table.append(_row(problem, "k1", 0.1 + 0.2))
    table.append(_row(problem, "k2", 1e-300))
    table.close()
    with open(path, "a") as f:
        f.write("k3,search,0,2,tcp:")  # killed in the middle of a row
    back = DesignTable(path, _columns(problem))
    back.close()
    assert list(back.rows) == ["k1", "k2"]
    r = back.rows["k1"]
    assert r["min_stability"] == 0.1 + 0.2 and r["x"] == [0.1 + 0.2, 1 / 3]  # round-trip exact
    assert r["feasible"] is True and r["reached"] == 2 and r["reached_mask"] == "110000" and r["error"] == "a, b"
    assert r["violation_length"] == -np.inf and np.isnan(r["cost"])
    assert path.read_text().endswith("\n") and path.read_text().count("\n") == 3


def test_a_foreign_or_damaged_table_is_refused(tmp_path, problem):
    path = tmp_path / "designs.csv"
    path.write_text("a,b\n1,2\n")
    with pytest.raises(InputError, match="not the results table of this study"):
        DesignTable(path, _columns(problem))
    path.write_text(",".join(_columns(problem)) + "\nk1,search\n")
    with pytest.raises(InputError, match="line 2 has 2 cells"):
        DesignTable(path, _columns(problem))
    cells = ["x"] * len(_columns(problem))
    path.write_text(",".join(_columns(problem)) + "\n" + ",".join(cells) + "\n")
    with pytest.raises(InputError, match="line 2, column generation: 'x' is not"):
        DesignTable(path, _columns(problem))


def test_pareto_mask():
    rows = [{"reached_fraction": f, "min_stability": s, "cost": c, "feasible": ok,
             **{k: -1.0 for k in ("violation_strain", "violation_nesting", "violation_length", "violation_stability",
                                  "violation_robot")}}
            for f, s, c, ok in ((1.0, 0.5, 2.0, True), (1.0, 0.4, 2.0, True), (0.5, 0.9, 2.0, True),
                                (1.0, 0.9, 1.0, False), (0.5, 0.5, 1.0, True))]
    assert pareto_mask(rows).tolist() == [True, False, True, False, True]


def test_a_study_on_a_local_cluster(tmp_path):
    """End to end in this process: one worker, two generations of niti6-like designs; the
    outputs (best.yaml, best_scene.yaml planned as the demo plans it) and a resume that
    evaluates nothing."""
    problem = setup_problem(read_study(write_study(tmp_path, NARROW)))
    out = tmp_path / "out"
    seen = []
    summary = run_study(problem, out, budget=12, seed=2, workers=1, on_progress=lambda s: seen.append(s.done))
    assert summary["designs_evaluated"] == 12 and summary["evaluated_this_run"] == 12 and summary["workers"] == 1
    assert seen[-1] == 12 and seen == sorted(seen)
    assert summary["start"]["targets_reached"] == 6  # niti6 reaches its own beads
    for name in ("designs.csv", "pareto.png", "pareto.pdf", "summary.json", "study.json"):
        assert (out / name).stat().st_size > 0
    assert json.loads((out / "summary.json").read_text())["designs_evaluated"] == 12
    assert summary["best"]["targets_reached"] == 6 and summary["feasible_designs"] == 12
    if summary["best"] is not None:
        best = ctrkit.load_robot(out / "best.yaml")
        assert best.num_tubes == 3 and best.fk(best.home()).converged
        assert [t["curvature"] for t in summary["best"]["tubes"]] == [
            s.curvature for s in (t.sections[1] for t in best.core.description.tubes)]
        # best_scene.yaml: the reached beads the demo's planner visits; the others named as dropped
        assert sorted(summary["best_scene_beads"] + summary["best_scene_dropped"]) == sorted(summary["best"]["reached"])
        if summary["best_scene"] is not None:
            from ctrkit.io.scene_file import load_scene

            assert len(load_scene(out / "best_scene.yaml").beads) == len(summary["best_scene_beads"]) > 0
    again = run_study(problem, out, budget=12, seed=2, workers=1)
    assert again["evaluated_this_run"] == 0 and again["designs_evaluated"] == 12
    with pytest.raises(InputError, match="holds the results of seed 2"):
        run_study(problem, out, budget=12, seed=3, workers=1)
