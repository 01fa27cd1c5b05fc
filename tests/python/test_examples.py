"""examples/my_robot: a robot file written from docs/robot-format.md alone, run through the command line
as its README does (fk, stability, ik --ik exact), with the answers checked independently."""

import json
import math
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import ctrkit
from ctrkit.stability import stability_map

ROBOT = Path(__file__).resolve().parents[2] / "examples" / "my_robot" / "lab3.yaml"

# The file's tubes (outer, middle, inner), copied here so that the check below does not read the file
# through ctrkit: E, OD, ID (m), then the sections (length m, curvature 1/m) from the proximal end.
E = 70.0e9
TUBES = [(2.40e-3, 2.10e-3, [(0.050, 0.0), (0.050, 1 / 0.180)]),
         (1.80e-3, 1.50e-3, [(0.240, 0.0), (0.060, 1 / 0.100)]),
         (1.20e-3, 0.90e-3, [(0.340, 0.0), (0.060, 1 / 0.060)])]


def run(*args, cache):
    env = dict(os.environ, CTRKIT_CACHE=str(cache))
    return subprocess.run([sys.executable, "-m", "ctrkit.cli", *args], capture_output=True, text=True, env=env)


def planar_tip(l2, l3):
    """Tip of the aligned robot (every theta_i = 0): no torsion, every tube bends toward +x, so the
    backbone is a chain of circular arcs whose curvature is the EI-weighted mean of the present tubes'
    precurvatures (the outer tube's proximal end at the front plate, s = 0; nothing bends behind it).
    Returns (x, z, bending angle) in m, m, rad."""
    starts = [0.0, l2, l3]  # proximal ends: the outer tube is moved by no joint (l = 0)
    ei = [E * math.pi * (od ** 4 - id_ ** 4) / 64 for od, id_, _ in TUBES]
    breaks = {0.0}
    for start, (_, _, sections) in zip(starts, TUBES):
        s = start
        for length, _ in sections:
            s += length
            breaks.add(s)
        breaks.add(start)
    end = max(start + sum(L for L, _ in t[2]) for start, t in zip(starts, TUBES))
    breaks = sorted(b for b in breaks if 0.0 <= b <= end)
    phi = x = z = 0.0
    for a, b in zip(breaks, breaks[1:]):
        mid, num, den = 0.5 * (a + b), 0.0, 0.0
        for start, k_ei, (_, _, sections) in zip(starts, ei, TUBES):
            s = start
            for length, kappa in sections:
                if s <= mid < s + length:
                    num, den = num + k_ei * kappa, den + k_ei
                s += length
        kappa, ds = num / den, b - a
        if abs(kappa) < 1e-15:
            x, z = x + ds * math.sin(phi), z + ds * math.cos(phi)
        else:
            x += (math.cos(phi) - math.cos(phi + kappa * ds)) / kappa
            z += (math.sin(phi + kappa * ds) - math.sin(phi)) / kappa
        phi += kappa * ds
    return x, z, phi


def fk_json(joints, cache):
    out = run("fk", str(ROBOT), "--joints", ",".join(f"{v:.15g}" for v in joints), "--json", cache=cache)
    assert out.returncode == 0, out.stderr
    return json.loads(out.stdout)


@pytest.mark.parametrize("l2, l3", [(-0.16, -0.22), (-0.20, -0.30), (-0.12, -0.17), (-0.14, -0.23)])
def test_fk_of_the_aligned_robot_is_the_chain_of_arcs(tmp_path, l2, l3):
    x, z, phi = planar_tip(l2, l3)
    data = fk_json([0.0, 0.0, 0.0, l2, l3], tmp_path)
    assert data["status"] == "stable" and data["converged"]
    assert np.allclose(data["position"], [x, 0.0, z], atol=1e-9)
    assert np.allclose(data["tangent"], [math.sin(phi), 0.0, math.cos(phi)], atol=1e-9)


def test_fk_turning_every_tube_together_turns_the_tip_about_z(tmp_path):
    # Twisted tubes this time (relative angles 1.0 and -0.8 rad): only the rigid rotation is known in closed form.
    q = np.array([0.0, 1.0, -0.8, -0.17, -0.20])
    base = fk_json(q, tmp_path)
    turned = fk_json(q + np.r_[0.7, 0.7, 0.7, 0.0, 0.0], tmp_path)
    c, s = math.cos(0.7), math.sin(0.7)
    rz = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
    assert abs(np.linalg.norm(base["position"][:2])) > 0.01  # off the axis, so the check can fail
    assert np.allclose(turned["position"], rz @ base["position"], atol=1e-9)
    assert np.allclose(turned["tangent"], rz @ base["tangent"], atol=1e-9)


def test_stability_finds_the_snap_of_the_overlapping_curves(tmp_path):
    # With the inner tube's curve (60 mm, R 60 mm) inside the middle one's (60 mm, R 100 mm), the two-tube
    # number lambda = L sqrt((1 + nu) k2 k3) = 0.06 sqrt(1.33 * 10 * 16.7) = 0.89 gives lambda tan(lambda) = 1.1,
    # five times the bound L_c / L_s = 0.06 / 0.3 of the no-snap condition in docs/robot-format.md: it must snap there;
    # with the inner curve out beyond the middle tube (l3 near its upper limit) the curves do not overlap.
    out = run("stability", str(ROBOT), "--samples", "100", "--json", cache=tmp_path)
    assert out.returncode == 0, out.stderr
    data = json.loads(out.stdout)
    assert data["samples"] == 100 and sum(data["status_counts"].values()) == 100
    assert data["worst_stability"] < 0
    assert 0 < data["snap_free_nodes"] < data["grid_nodes"]
    box = data["stable_translation_box"]
    assert set(box) == {"l2", "l3"}
    assert -0.200 <= box["l2"][0] <= box["l2"][1] <= -0.120
    # The bounds (with the coupled limits, the fit's domain) start where the curves stop overlapping.
    assert data["stable_translation_bounds"]["l3"][0] > -0.22
    assert 0 < data["reachable_nodes"] < data["grid_nodes"]  # distal_extension: 0 cuts the grid diagonally
    # Snap-free exactly where the inner curve is out beyond the middle tube's: every
    # snap-free node has l3 - l2 above every reachable node that snaps.
    smap = stability_map(ctrkit.load_robot(ROBOT), 100, np.random.default_rng(0))
    l2, l3 = np.meshgrid(*smap.nodes, indexing="ij")
    out_beyond = l3 - l2
    snaps = smap.reachable & ~smap.snap_free
    assert smap.snap_free.any() and snaps.any()
    assert out_beyond[smap.snap_free].min() > out_beyond[snaps].max()


def test_ik_exact_reaches_a_tip_of_fk(tmp_path):
    q = [0.3, 1.0, -0.5, -0.175, -0.20]
    target = fk_json(q, tmp_path)
    p = ",".join(f"{v:.15g}" for v in target["position"])
    t = ",".join(f"{v:.15g}" for v in target["tangent"])
    out = run("ik", str(ROBOT), "--ik", "exact", "--position", p, "--tangent", t, "--json", cache=tmp_path)
    assert out.returncode == 0, out.stderr
    data = json.loads(out.stdout)
    assert data["ik"] == "exact" and data["status"] == "converged"
    assert data["position_error"] < 1e-6 and data["angle_error"] < 1e-6
    joints = data["joints"]
    lo, hi = [-0.200, -0.300], [-0.120, -0.170]
    assert all(lo[k] - 1e-12 <= joints[3 + k] <= hi[k] + 1e-12 for k in range(2))
    assert joints[3] - joints[4] >= 0.020 - 1e-12  # carriage_spacing
    check = fk_json(joints, tmp_path)  # an independent solve of the answer: the tip is the target
    assert np.allclose(check["position"], target["position"], atol=1e-6)
    assert np.allclose(check["tangent"], target["tangent"], atol=1e-6)
    assert list(tmp_path.iterdir()) == []  # no model fitted or cached


def test_fk_without_convergence_does_not_claim_a_snap(monkeypatch, capsys):
    # Every joint vector has an equilibrium, so an unconverged FK is a solver failure, rare and
    # changing as the solver improves: force one (2 Newton steps, no search) and check what `ctrkit
    # fk` prints. The iterate's measure means nothing: the output must not call it unstable.
    from ctrkit import FKSettings
    from ctrkit.cli.main import main
    from ctrkit.robot import Robot

    original = Robot.fk

    def starved_fk(self, q, **kwargs):
        s = FKSettings()
        s.max_iterations, s.cold_search = 2, False
        return original(self, q, **{**kwargs, "settings": s})

    monkeypatch.setattr(Robot, "fk", starved_fk)
    code = main(["fk", str(ROBOT), "--joints", "2.242,-2.651,-0.7331,-0.1868,-0.2506"])
    out = capsys.readouterr().out
    assert code == 1
    assert "Newton did not converge, no equilibrium found" in out and "NOT converged in 2 iterations" in out
    assert "UNSTABLE" not in out and "snaps away" not in out


def test_cold_fk_finds_the_stable_equilibrium_the_short_way_round_misses():
    # Joint vectors of this snapping robot where turning the tubes the shortest way round from
    # alignment ends at a fold (they were 6 of 40 000 random cold starts that ended not_converged).
    # A slow rotation reaches a stable equilibrium at each; the cold start must find it.
    robot = ctrkit.load_robot(ROBOT)
    for q in ([-1.62, 0.9532, -2.35, -0.1221, -0.18], [-1.54, -1.643, 1.588, -0.1514, -0.207],
              [-3.004, -0.5491, 2.437, -0.1252, -0.1827]):
        res = robot.fk(q)
        assert res.converged and res.stable and res.stability > 0.1, (q, res.status)
        # An equilibrium of these joints, not of others: the twists turn the distal angles back to q.
        again = robot.fk(q, twist_guess=res.twist)
        assert again.converged and np.allclose(again.position, res.position, atol=1e-9)


def test_demo_names_the_bead_it_cannot_approach(tmp_path):
    # A die facing the tip of joints where the robot cannot back off 10 mm along its tangent (the IK
    # misses by 2.7 mm): the demo refuses the scene before the loop starts, naming the bead.
    scene = tmp_path / "scene.yaml"
    scene.write_text("robot: lab3\ndice:\n  - center: [0.065581, 0.008962, 0.177757]\n"
                     "    rotation: [[0.266991409678, 0.754179339215, 0.599940923309], "
                     "[-0.199324220859, 0.652294697088, -0.731287551603], "
                     "[-0.942860245284, 0.075664737182, 0.324483289878]]\n    beads: [0]\n")
    out = run("demo", str(ROBOT), "--ik", "exact", "--scene", str(scene), "--output", str(tmp_path / "report"),
              cache=tmp_path / "cache")
    assert out.returncode == 2, out.stderr
    assert "bead 1 cannot be approached" in out.stderr
    assert "10 mm out along its normal" in out.stderr


def test_every_cold_start_finds_an_equilibrium():
    # 7 of these 3000 cold starts ended not converged while the branch search shared
    # one budget of 8 x max_iterations Newton steps with the continuation (a slow
    # rotation from the aligned tubes reaches a stable equilibrium at each of them);
    # with 16 x, none does.
    import ctrkit

    robot = ctrkit.load_robot(str(ROBOT))
    batch = robot.fk_batch(robot.random_joints(3000, np.random.default_rng(0)))
    assert batch.converged.all(), np.flatnonzero(~batch.converged)
    assert (batch.stability > 0).all()
