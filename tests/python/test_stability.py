"""Elastic stability in Python (docs/stability.md): the fields of robot.fk and
fk_batch, the cold start's branch search on a snapping robot, and the maps."""

import math
from pathlib import Path

import numpy as np
import pytest

import ctrkit
from ctrkit.stability import stability_map

ROBOTS = Path(__file__).resolve().parents[1] / "robots"


@pytest.fixture(scope="module")
def snap2():
    return ctrkit.load_robot(ROBOTS / "snap2.yaml")


def test_fk_reports_stability_and_status(dupont):
    res = dupont.fk([0.3, 1.0, -2.0, 0.01, -0.05])
    assert res.converged and res.stable is True and res.status == "stable"
    assert 0.0 < res.stability <= 1.0
    assert res.stable_branches == 1
    warm = dupont.fk([0.31, 1.0, -2.0, 0.01, -0.05], twist_guess=res.twist)
    assert warm.status == "stable" and warm.stable_branches is None


def test_snapping_robot_is_bistable_and_its_unstable_branch_is_reported(snap2):
    # Fully overlapped curved tips, anti-aligned: lambda = 2.28 > pi/2.
    q = [0.0, math.pi, 0.0, 0.0]
    cold = snap2.fk(q)
    assert cold.status == "bistable" and cold.stable_branches == 2 and cold.stable
    assert abs(cold.twist[1] - cold.twist[0]) > 0.1
    # The untwisted anti-aligned state is an equilibrium, and unstable.
    warm = snap2.fk(q, twist_guess=[0.0, 0.0])
    assert warm.converged and warm.status == "unstable" and warm.stable is False
    assert warm.stability < 0.0
    j = warm.to_json()
    assert j["stable"] is False and j["status"] == "unstable" and j["stability"] < 0


def test_fk_batch_carries_the_measure(snap2):
    q = snap2.random_joints(40, np.random.default_rng(3))
    batch = snap2.fk_batch(q)
    assert batch.stability.shape == (40,) and batch.stable.dtype == bool
    assert set(batch.status) <= {"stable", "bistable", "unstable", "not_converged"}
    for k in (0, 7, 21):
        one = snap2.fk(q[k])
        assert one.status == batch.status[k] and one.stability == pytest.approx(batch.stability[k], abs=1e-12)
    # A warm-started batch runs the search only where Newton from the previous row
    # fails (the first row is cold); the others say -1 (no search).
    warm = snap2.fk_batch(q, warm_start=True)
    assert warm.stable_branches[0] >= 1 and np.mean(warm.stable_branches[1:] == -1) > 0.5
    assert np.all(warm.converged)


def test_map_of_a_snap_free_robot(twotube):
    smap = stability_map(twotube, 40)
    assert smap.stable_fraction == 1.0 and smap.unstable_examples == []
    lim = twotube.joint_limits
    # Every translation is snap-free: the box is the limits.
    assert smap.stable_translation_box == {"l1": [lim[2, 0], lim[2, 1]], "l2": [lim[3, 0], lim[3, 1]]}


def test_map_of_a_snapping_robot(snap2, tmp_path):
    smap = stability_map(snap2, 200, np.random.default_rng(1))
    assert 0.0 < smap.stable_fraction < 1.0
    ex = smap.unstable_examples[0]
    assert set(ex["joints"]) == set(snap2.joint_names)
    assert ex["status"] in ("bistable", "unstable")
    box = smap.stable_translation_box
    assert box is not None and set(box) == {"l1", "l2"}
    # Full overlap (l2 = 0) snaps, a retracted inner tube does not: the box starts
    # at the lower limit; l1 is rigid, its whole range.
    assert box["l2"][0] == -0.1 and box["l2"][1] < 0.0 and box["l1"] == [0.0, 0.05]
    # Every node inside the box is snap-free, the node just above it is not.
    nodes = smap.nodes[smap.translation_names.index("l2")]
    inside = (nodes >= box["l2"][0]) & (nodes <= box["l2"][1])
    assert np.all(smap.snap_free[inside]) and not smap.snap_free[np.flatnonzero(inside)[-1] + 1]
    from ctrkit.stability import plot_stability_map

    out = tmp_path / "map.png"
    plot_stability_map(out, snap2, smap)
    assert out.stat().st_size > 10_000


def test_bad_samples_are_refused(twotube):
    with pytest.raises(ctrkit.InputError, match="samples"):
        stability_map(twotube, 3)


def test_map_counts_only_what_the_coupled_limits_let_the_robot_reach(tmp_path):
    # snap2 snaps unless its inner tube is retracted beyond about 87 mm. A coupled
    # limit l1 - (l1 + l2) >= 0.095 m keeps it there: the robot cannot snap, and
    # the map must say so, not count the grid nodes it can never reach.
    text = (ROBOTS / "snap2.yaml").read_text()
    path = tmp_path / "snap2_spaced.yaml"
    path.write_text(text.rstrip() + "\n  coupled: {carriage_spacing: 0.095}\n")
    robot = ctrkit.load_robot(path)
    smap = stability_map(robot, 200, np.random.default_rng(1))
    summary = smap.to_json()
    assert smap.stable_fraction == 1.0
    assert 0 < summary["reachable_nodes"] < summary["grid_nodes"]
    assert summary["snap_free_nodes"] == summary["reachable_nodes"]
    assert summary["worst_stability"] > 0.0
    # The box holds reachable nodes only, all of them at l2 <= -0.095.
    lo, hi = smap.stable_translation_box["l2"]
    assert lo == -0.1 and hi <= -0.095 + 1e-12
    assert np.all(np.isnan(smap.worst[~smap.reachable]))
