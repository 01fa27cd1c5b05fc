"""Elastic stability in Python (docs/stability.md): the fields of robot.fk and
fk_batch, the cold start's branch search on a snapping robot, and the maps."""

import itertools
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


# --- the map drawn from the same joint vectors as the stable fraction -------

LAB3 = Path(__file__).resolve().parents[2] / "examples" / "my_robot" / "lab3.yaml"


def _snap2_lambda(l2: float) -> float:
    """snap2's two-tube number over its curved overlap at translation l2 (tests/robots/snap2.yaml:
    both curves 0.1 m of radius 50 mm from 0.1 m on, the inner tube retracted by -l2, nu = 0.3)."""
    overlap = max(0.0, 0.1 + l2)
    return overlap * math.sqrt(1.3) / 0.05


def test_the_map_is_snap_free_where_the_closed_form_says_and_snaps_beyond_pi_over_2(snap2):
    from ctrkit.stability import snap_share_grid

    smap = stability_map(snap2, 4000, np.random.default_rng(5))
    share, count, l2_edges, angle_edges = snap_share_grid(snap2, smap, "l2", "theta2", bins=20)
    assert count.sum() == 4000
    # Below lambda = 0.2 the untwisted state's det X stays above 0.5 even with the whole 0.1 m of
    # straight tube behind the curve as a transmission (cos(l) - beta (k_eff/k_z) (l/L) sin(l),
    # docs/stability.md): no rotation snaps, every sample there is stable.
    quiet = [i for i in range(20) if _snap2_lambda(l2_edges[i + 1]) < 0.2]
    assert quiet and np.all(share[quiet] == 0.0)
    # Beyond lambda = pi/2 the anti-aligned state is unstable whatever the transmission: near a half
    # turn (either side) most samples can snap.
    loud = [i for i in range(20) if _snap2_lambda(l2_edges[i]) > math.pi / 2]
    half_turn = [0, len(angle_edges) - 2]
    assert loud and np.all(share[np.ix_(loud, half_turn)] >= 0.5)


def test_the_map_averages_to_one_minus_the_stable_fraction_and_is_symmetric(snap2):
    from ctrkit.stability import snap_share_grid

    smap = stability_map(snap2, 4000, np.random.default_rng(5))
    for x, y in (("l2", "theta2"), ("l1", "theta2"), ("l1", "l2")):
        share, count, _, _ = snap_share_grid(snap2, smap, x, y)
        assert np.nansum(share * count) / count.sum() == pytest.approx(1.0 - smap.stable_fraction, abs=1e-12)
    # A mirror image of the joints (every angle negated) is a mirror image of the robot: its
    # stability is the same, so the map's angle bins, symmetric about 0, hold the same shares
    # up to sampling noise (about 20 samples a cell).
    share, count, _, angle_edges = snap_share_grid(snap2, smap, "l2", "theta2")
    np.testing.assert_allclose(angle_edges, -angle_edges[::-1], atol=1e-15)
    assert np.nanmean(np.abs(share - share[:, ::-1])) < 0.08
    # Broken on purpose (the old grid from -pi in steps of 2 pi / p, one bin shifted) it is not.
    assert np.nanmean(np.abs(share - np.roll(share[:, ::-1], 3, axis=1))) > 0.08


def test_the_map_shows_no_sample_in_grey_not_as_stable(tmp_path):
    from ctrkit.stability import snap_share_grid, stability_figure

    robot = ctrkit.load_robot(LAB3)
    smap = stability_map(robot, 600, np.random.default_rng(0))
    share, count, l2e, l3e = snap_share_grid(robot, smap, "l2", "l3")
    # Cells wholly outside the coupled limits (carriage spacing l2 - l3 >= 20 mm; the inner tube's
    # curve not beyond the middle one's distal end, l2 - l3 <= 100 mm) hold no sample: NaN, not 0.
    c2, c3 = np.meshgrid(l2e, l3e, indexing="ij")
    corners = np.stack([c2[:-1, :-1] - c3[:-1, :-1], c2[1:, :-1] - c3[:-1, :-1],
                        c2[:-1, :-1] - c3[:-1, 1:], c2[1:, 1:] - c3[:-1, 1:]])
    outside = (corners.max(axis=0) < 0.02) | (corners.min(axis=0) > 0.1)
    assert outside.any() and np.all(count[outside] == 0) and np.all(np.isnan(share[outside]))
    fig = stability_figure(robot, smap)
    import matplotlib.collections
    import matplotlib.pyplot as plt

    meshes = [c for ax in fig.axes if ax.get_xlabel().endswith("(mm)")  # not the colour bar's
              for c in ax.collections if isinstance(c, matplotlib.collections.QuadMesh)]
    assert len(meshes) == 5  # theta2, theta3 against l2 and l3, and the translation pair
    pair = meshes[-1]
    assert np.ma.getmaskarray(pair.get_array()).sum() == np.isnan(share).sum() > 0
    bad = pair.get_cmap().get_bad()
    assert bad[:3] != pytest.approx(pair.get_cmap()(0.0)[:3], abs=0.05)  # "none there" is not "never snaps"
    plt.close(fig)
    for suffix in (".png", ".pdf", ".svg"):
        from ctrkit.stability import plot_stability_map

        out = tmp_path / f"map{suffix}"
        plot_stability_map(out, robot, smap)
        assert out.stat().st_size > 5_000


@pytest.mark.parametrize("name", [str(LAB3), "niti6"])
def test_the_stable_box_lies_inside_the_coupled_limits(name):
    robot = ctrkit.load_robot(name)
    smap = stability_map(robot, 600, np.random.default_rng(0))
    box, bounds = smap.stable_translation_box, smap.stable_translation_bounds
    assert box is not None and bounds is not None
    names = list(box)
    idx = [robot.joint_names.index(nm) for nm in names]
    corners = np.array(list(itertools.product(*[box[nm] for nm in names])))
    q = np.broadcast_to(robot.home(), (len(corners), robot.num_joints)).copy()
    q[:, idx] = corners
    assert np.all(robot.within_coupled_limits(q)), corners[~robot.within_coupled_limits(q)]
    # Every grid node inside it is reachable and snap-free.
    inside = np.ones(smap.snap_free.shape, dtype=bool)
    for d, nm in enumerate(smap.translation_names):
        v = smap.nodes[d].reshape([-1 if k == d else 1 for k in range(len(smap.nodes))])
        inside &= (v >= box[nm][0] - 1e-12) & (v <= box[nm][1] + 1e-12)
    assert inside.any() and np.all(smap.snap_free[inside]) and np.all(smap.reachable[inside])
    if name == str(LAB3):
        # On lab3 the bounds reach corners the carriages cannot: why there are two boxes.
        corners = np.array(list(itertools.product(*[bounds[nm] for nm in names])))
        q = np.broadcast_to(robot.home(), (len(corners), robot.num_joints)).copy()
        q[:, idx] = corners
        assert not np.all(robot.within_coupled_limits(q))
