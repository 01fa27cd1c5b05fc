"""The demo's report is swapped in whole (issue 9, defect 9): a ``ctrkit demo``
killed while it writes demo-report/ (SIGKILL: nothing can clean up) leaves the
previous report as it was, not a mix of two runs; the next run replaces it."""

import json
import os
import signal
import subprocess
import sys
import textwrap
from importlib import resources

import pytest
import yaml

# A ctrkit demo whose report writing is killed with SIGKILL after summary.json
# and telemetry.csv are written (before the fix they went straight into the
# report folder, over the previous run's).
_KILLED_DEMO = textwrap.dedent("""
    import os, signal, sys
    import ctrkit.apps.bead_task as bead_task
    from ctrkit.cli.main import main

    def killed(path, tel):
        print("writing the report", flush=True)
        os.kill(os.getpid(), signal.SIGKILL)

    bead_task.write_master_csv = killed
    sys.exit(main(sys.argv[1:]))
""")


def _one_bead_scene(tmp_path):
    """The built-in scene cut to its first bead (a short run)."""
    scene = yaml.safe_load((resources.files("ctrkit") / "scenes" / "beads_dupont2010.yaml").read_text())
    scene["dice"] = scene["dice"][:1]
    scene["dice"][0]["beads"] = scene["dice"][0]["beads"][:1]
    path = tmp_path / "one_bead.yaml"
    path.write_text(yaml.safe_dump(scene))
    return path


def _snapshot(folder):
    return {p.name: p.read_bytes() for p in sorted(folder.iterdir())}


@pytest.mark.realtime
def test_a_demo_killed_while_writing_leaves_the_previous_report_whole(tmp_path, model_file):
    scene = _one_bead_scene(tmp_path)
    report = tmp_path / "demo-report"
    args = ["demo", "--model", str(model_file), "--scene", str(scene), "--output", str(report)]
    first = subprocess.run([sys.executable, "-m", "ctrkit.cli", *args], capture_output=True, text=True)
    assert first.returncode == 0, first.stdout + first.stderr
    before = _snapshot(report)
    assert sorted(before) == ["master.csv", "recording.json", "summary.json", "telemetry.csv", "tip_path.png"]
    assert len(json.loads(before["summary.json"])["beads"]) == 1

    killed = subprocess.run([sys.executable, "-c", _KILLED_DEMO, *args], capture_output=True, text=True)
    assert killed.returncode == -signal.SIGKILL, killed.stdout + killed.stderr
    assert "writing the report" in killed.stdout
    assert _snapshot(report) == before  # every file of the first run, byte for byte, and nothing else
    leftovers = [p for p in tmp_path.iterdir() if p.name.startswith(".demo-report.")]
    assert len(leftovers) == 1 and leftovers[0].name.endswith(".tmp")  # SIGKILL cannot be cleaned up after

    # The next run replaces the report whole and removes what the killed one left
    # (once it is older than the guard of ten minutes).
    old = os.stat(leftovers[0]).st_mtime - 3600
    os.utime(leftovers[0], (old, old))
    again = subprocess.run([sys.executable, "-m", "ctrkit.cli", *args], capture_output=True, text=True)
    assert again.returncode == 0, again.stdout + again.stderr
    after = _snapshot(report)
    assert sorted(after) == sorted(before) and after["telemetry.csv"] != before["telemetry.csv"]
    assert sorted(p.name for p in tmp_path.iterdir()) == ["demo-report", "one_bead.yaml"]


def test_a_driver_timeout_of_zero_is_refused_not_taken_for_the_default(tmp_path):
    """run_demo's driver_timeout_s reaches the external plant's own check (None: the default)."""
    import ctrkit
    from ctrkit.apps.demo import run_demo
    from ctrkit.ik import ExactKinematics
    from ctrkit.io.plant_file import load_plant
    from ctrkit.io.scene_file import builtin_scene_path, load_scene

    robot = ctrkit.load_robot("dupont2010")
    with pytest.raises(ctrkit.InputError, match="lost_after_s must be finite and > 0 s, got 0"):
        run_demo(ExactKinematics(robot), load_scene(builtin_scene_path()), load_plant(None), tmp_path / "report",
                 actuator_port=0, driver_timeout_s=0.0)
    assert not (tmp_path / "report").exists()
