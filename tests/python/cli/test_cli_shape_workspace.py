"""ctrkit shape and ctrkit workspace, as a user runs them."""

import csv
import json
import subprocess
import sys

import numpy as np
import pytest

Q = "0,1,2,0.01,-0.05"


def run(*args):
    return subprocess.run([sys.executable, "-m", "ctrkit.cli", *args], capture_output=True, text=True)


def test_shape_json_matches_the_api_and_ends_at_the_fk_tip(dupont):
    out = run("shape", "dupont2010", "--joints", Q, "--num", "50", "--json")
    assert out.returncode == 0, out.stderr
    data = json.loads(out.stdout)
    assert set(data) == {"robot", "joints", "converged", "s", "position", "rotation", "tubes"}
    assert data["joints"] == {"theta1": 0.0, "theta2": 1.0, "theta3": 2.0, "l1": 0.01, "l3": -0.05}
    assert len(data["s"]) == 50 and data["s"][0] == 0.0
    shape = dupont.shape([0, 1, 2, 0.01, -0.05], num=50)
    assert np.array_equal(np.array(data["position"]), shape.position)
    assert np.linalg.norm(shape.position[-1] - dupont.fk([0, 1, 2, 0.01, -0.05]).position) < 1e-8  # FK accuracy
    assert [t["name"] for t in data["tubes"]] == dupont.tube_names
    inner = data["tubes"][2]
    assert inner["present"][-1] is True  # the innermost tube reaches the tip
    assert all((th is None) == (not p) for th, p in zip(inner["theta"], inner["present"]))


def test_shape_csv_has_units_in_its_columns(tmp_path, dupont):
    path = tmp_path / "shape.csv"
    out = run("shape", "dupont2010", "--joints", Q, "--num", "20", "-o", str(path))
    assert out.returncode == 0, out.stderr
    assert f"wrote {path}" in out.stdout
    rows = list(csv.reader(path.open()))
    assert rows[0][:4] == ["s_m", "x_m", "y_m", "z_m"] and rows[0][4:13] == [f"r{i}{j}" for i in "123" for j in "123"]
    assert rows[0][13:] == [c for n in dupont.tube_names for c in (f"{n}_present", f"{n}_theta_rad")]
    assert len(rows) == 21
    r = np.array([float(v) for v in rows[-1][4:13]]).reshape(3, 3)
    assert np.allclose(r @ r.T, np.eye(3), atol=1e-9)


@pytest.mark.parametrize("args, message", [
    (["--num", "1"], "--num must be in [2, 100000], got 1"),
    (["--num", "99999999999"], "--num must be in [2, 100000], got 99999999999"),
    (["-o", "shape.txt"], "-o shape.txt: the file name must end in .csv, .json, .png, .pdf or .svg"),
])
def test_shape_refuses_bad_options(args, message):
    out = run("shape", "dupont2010", "--joints", Q, *args)
    assert out.returncode == 2 and out.stderr.strip() == f"ctrkit: error: {message}"


def test_shape_figures_with_and_without_a_scene(tmp_path):
    import yaml

    import ctrkit
    from ctrkit import phantoms

    robot = ctrkit.load_robot("niti6")
    lumen_q = np.array([0.0, 2.0, -1.0, -0.16, -0.2, -0.25])
    phantoms.write_stl(tmp_path / "lumen.stl", *phantoms.robot_lumen(robot, lumen_q, 0.004))
    scene = tmp_path / "lumen.yaml"
    scene.write_text(yaml.safe_dump({"clearance": 3e-4,
                                     "anatomy": [{"mesh": "lumen.stl", "units": "mm", "side": "inside"}]}))
    magic = {".png": b"\x89PNG", ".pdf": b"%PDF", ".svg": b"<?xml"}
    for suffix, extra in [(".png", ["--scene", str(scene)]), (".pdf", ["--scene", str(scene)]), (".svg", [])]:
        path = tmp_path / f"shape{suffix}"
        out = run("shape", "niti6", "--joints", ",".join(map(str, lumen_q)), "-o", str(path), *extra)
        assert out.returncode == 0, out.stderr
        assert path.read_bytes().startswith(magic[suffix]) and f"wrote {path}" in out.stdout
        assert ("clearance 3.2" in out.stdout) == bool(extra)  # the lumen's 4 mm less tube 1's 0.7 mm
    data = json.loads(run("shape", "niti6", "--joints", ",".join(map(str, robot.home())), "--scene", str(scene),
                          "--json").stdout)
    assert data["clearance"]["clearance"] < 0 and data["clearance"]["meets"] is False  # the home leaves the lumen
    bad = run("shape", "niti6", "--joints", ",".join(map(str, lumen_q)), "--scene", str(tmp_path / "no.yaml"))
    assert bad.returncode == 2 and bad.stderr.count("\n") == 1


def test_workspace_png_and_json(tmp_path):
    png = tmp_path / "ws.png"
    out = run("workspace", "dupont2010", "--samples", "300", "-o", str(png), "--json")
    assert out.returncode == 0, out.stderr
    data = json.loads(out.stdout)
    assert data["samples"] == 300 and data["converged"] == 300
    assert data["colour"] in ("stability", "det_dalpha_dpsi")
    assert data["unstable"] == 0 and data["bistable"] == 0 and data["stable_fraction"] == 1.0  # cannot snap
    assert all(lo < hi for lo, hi in zip(data["min_mm"], data["max_mm"]))
    assert png.stat().st_size > 20000


def test_workspace_counts_the_bistable_joint_vectors_stability_counts(tmp_path):
    """A cold start reports a stable solution where the robot is bistable: the workspace said
    '0 unstable' on a robot ctrkit stability finds bistable (examples/my_robot's lab3, about
    18 % of its joint vectors); it now counts them, and its stable fraction is stability's."""
    from pathlib import Path

    lab3 = Path(__file__).resolve().parents[3] / "examples" / "my_robot" / "lab3.yaml"
    out = run("workspace", str(lab3), "--samples", "400", "-o", str(tmp_path / "ws.png"), "--json")
    assert out.returncode == 0, out.stderr
    data = json.loads(out.stdout)
    assert data["unstable"] == 0 and 0.05 * 400 < data["bistable"] < 0.4 * 400, data
    assert data["stable_fraction"] == pytest.approx(1.0 - data["bistable"] / data["converged"])
    text = run("workspace", str(lab3), "--samples", "400", "-o", str(tmp_path / "ws2.png"))
    assert f"{data['bistable']} bistable" in text.stdout, text.stdout


def test_workspace_needs_an_output():
    out = run("workspace", "dupont2010")
    assert out.returncode == 2 and out.stderr.strip() == "ctrkit: error: give -o FILE (.png, .pdf or .svg), --json, or both"



@pytest.mark.parametrize("command", ["workspace", "stability"])
@pytest.mark.parametrize("suffix, magic", [(".pdf", b"%PDF"), (".svg", b"<?xml")])
def test_workspace_and_stability_figures_for_a_paper(tmp_path, command, suffix, magic):
    out = tmp_path / f"figure{suffix}"
    res = run(command, "twotube", "--samples", "50", "-o", str(out))
    assert res.returncode == 0, res.stderr
    assert out.read_bytes().startswith(magic)
    bad = run(command, "twotube", "--samples", "50", "-o", str(tmp_path / "figure.jpg"))
    assert bad.returncode == 2 and "must end in .png, .pdf or .svg" in bad.stderr
