"""``ctrkit stability`` and the stability keys of ``ctrkit fk``, as a user runs them."""

import json
import subprocess
import sys
from pathlib import Path

SNAP2 = str(Path(__file__).resolve().parents[2] / "robots" / "snap2.yaml")


def run(*args):
    return subprocess.run([sys.executable, "-m", "ctrkit.cli", *args], capture_output=True, text=True)


def test_stability_json_keys_and_png(tmp_path):
    png = tmp_path / "map.png"
    out = run("stability", SNAP2, "--samples", "60", "--json", "-o", str(png))
    assert out.returncode == 0, out.stderr
    data = json.loads(out.stdout)
    assert {"stable_fraction", "unstable_examples", "stable_translation_box"} <= set(data)
    assert 0.0 < data["stable_fraction"] < 1.0
    assert set(data["unstable_examples"][0]["joints"]) == {"theta1", "theta2", "l1", "l2"}
    assert png.stat().st_size > 10_000 and data["file"] == str(png)


def test_stability_text_and_bad_samples():
    out = run("stability", "twotube", "--samples", "30")
    assert out.returncode == 0, out.stderr
    assert "stable fraction 1.0000" in out.stdout and "stable translation box" in out.stdout
    bad = run("stability", "twotube", "--samples", "5")
    assert bad.returncode == 2 and "--samples" in bad.stderr


def test_fk_on_an_unstable_branch_is_no_success():
    # Cold: the search finds the stable (bistable) solution and succeeds.
    out = run("fk", SNAP2, "--joints", "0,3.14159,0,0", "--json")
    assert out.returncode == 0, out.stderr
    data = json.loads(out.stdout)
    assert data["status"] == "bistable" and data["stable"] is True and data["stable_branches"] == 2
