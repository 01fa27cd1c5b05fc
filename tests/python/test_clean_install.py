"""What a user installs is what runs: the built wheel in a fresh virtual environment with its
run-time dependencies only (no test or docs extras), every command of the command line once on
good input, each exit 0. A module imported at run time but listed only in an extra fails here
(scipy, imported by calibrate, was in the test extra only)."""

import os
import subprocess
import sys
import venv
from pathlib import Path

import numpy as np
import yaml
from ports import free_port
import pytest

import ctrkit
from ctrkit import phantoms
from ctrkit.calibration import synthetic_measurements
from ctrkit.cli.main import COMMANDS
from ctrkit.io.measurement_file import write_measurements
from study_helpers import NARROW, write_study

pytestmark = pytest.mark.slow

ROOT = Path(__file__).resolve().parents[2]


def pip(python, *args):
    res = subprocess.run([python, "-m", "pip", "-q", *args], capture_output=True, text=True)
    assert res.returncode == 0, f"pip {' '.join(args)}: {res.stdout[-2000:]}{res.stderr[-2000:]}"


@pytest.fixture(scope="module")
def clean_ctrkit(tmp_path_factory):
    """The ctrkit executable of a fresh venv holding the wheel built from this checkout
    (``CTRKIT_WHEEL``: that wheel, already built)."""
    base = tmp_path_factory.mktemp("clean")
    if os.environ.get("CTRKIT_WHEEL"):  # the wheel tools/run_tests.sh built and installed
        wheel = Path(os.environ["CTRKIT_WHEEL"])
    else:  # built once with this environment's build tools
        wheels = base / "wheels"
        pip(sys.executable, "wheel", "--no-deps", "--no-build-isolation", "-w", str(wheels), str(ROOT))
        wheel = next(wheels.glob("ctrkit-*.whl"))
    env_dir = base / "venv"
    venv.EnvBuilder(with_pip=True, system_site_packages=False, clear=True).create(env_dir)
    py = env_dir / "bin" / "python"
    # --no-compile: byte-compiling every file of numpy, scipy, matplotlib, dask... was half of
    # this install's minute, and is not what the test checks (imports compile what they use).
    pip(str(py), "install", "--no-compile", str(wheel))
    return env_dir / "bin" / "ctrkit"


def test_every_command_runs_from_a_runtime_only_install(clean_ctrkit, tmp_path):
    robot = ctrkit.load_robot("dupont2010")
    rng = np.random.default_rng(3)
    measured = tmp_path / "measured.csv"
    write_measurements(measured, robot.joint_names,
                       synthetic_measurements(robot, robot.random_joints(12, rng), truth={}, rng=rng))
    master = tmp_path / "master.csv"
    tip = robot.fk(robot.home())
    master.write_text("time_s,x,y,z,tx,ty,tz\n" + "".join(
        f"{t},{tip.position[0]},{tip.position[1]},{tip.position[2]},{','.join(map(str, tip.tangent))}\n"
        for t in (0.0, 0.5)))
    model = tmp_path / "paper.ctrkmodel"
    port = free_port()  # for the viewer
    study = write_study(tmp_path, NARROW)  # every design niti6-like: feasible; a one-worker local cluster
    home = ",".join(map(str, robot.home()))
    phantoms.write_stl(tmp_path / "lumen.stl", *phantoms.robot_lumen(robot, robot.home(), 0.005))
    lumen = tmp_path / "lumen.yaml"  # a 5 mm lumen around the home's backbone: clear there
    lumen.write_text("anatomy:\n  - {mesh: lumen.stl, units: mm, side: inside}\nclearance: 0.0003\n")
    # The demo on its first die's first bead: the whole task runs in the demo's own tests; here
    # the command needs only to run from this install.
    from ctrkit.io.scene_file import builtin_scene_path

    short = yaml.safe_load(builtin_scene_path().read_text())
    short["dice"] = [dict(short["dice"][0], beads=short["dice"][0]["beads"][:1])]
    short_scene = tmp_path / "one_bead.yaml"
    short_scene.write_text(yaml.safe_dump(short))
    commands = {
        "robots": ["robots"],
        "fk": ["fk", "dupont2010", "--joints", "0,1,2,0.01,-0.05"],
        "shape": ["shape", "dupont2010", "--joints", "0,1,2,0.01,-0.05", "-o", str(tmp_path / "shape.csv")],
        "clearance": ["clearance", "dupont2010", "--joints", home, "--scene", str(lumen)],
        "workspace": ["workspace", "twotube", "-o", str(tmp_path / "workspace.png")],
        "stability": ["stability", "twotube", "-o", str(tmp_path / "map.png")],
        "fit": ["fit", "dupont2010", "--paper", "--threads", "1", "-o", str(model)],
        "eval": ["eval", str(model), "--joints", "0,1,2,0.01,-0.05"],
        "plot_fit": ["plot-fit", str(model), "-o", str(tmp_path / "fit.png")],
        "ik": ["ik", "dupont2010", "--ik", "exact", "--position", ",".join(map(str, tip.position)),
               "--tangent", ",".join(map(str, tip.tangent))],
        "calibrate": ["calibrate", "dupont2010", str(measured), "-o", str(tmp_path / "calibrated.yaml")],
        "teleop": ["teleop", "dupont2010", "--ik", "exact", "--scene", "none", "--port", str(port),
                   "--duration", "2", "--record", str(tmp_path / "rec")],
        "replay": ["replay", str(master), "--robot", "dupont2010", "--ik", "exact",
                   "--output", str(tmp_path / "replay")],
        "demo": ["demo", "dupont2010", "--ik", "exact", "--scene", str(short_scene), "--output", str(tmp_path / "demo")],
        "design": ["design", str(study), "-o", str(tmp_path / "design"), "--workers", "1", "--budget", "8"],
    }
    assert set(commands) == set(COMMANDS), "every command of the CLI runs here once"
    env = dict(os.environ, CTRKIT_CACHE=str(tmp_path / "cache"), MPLBACKEND="Agg")
    env.pop("PYTHONPATH", None)
    failed = []
    for name in COMMANDS:
        res = subprocess.run([str(clean_ctrkit), *commands[name]], capture_output=True, text=True, env=env,
                             cwd=tmp_path, timeout=900)
        print(f"ctrkit {' '.join(commands[name])}: exit {res.returncode}")
        if res.returncode != 0:
            failed.append(f"{name}: exit {res.returncode}: {res.stderr.strip()[-400:]}")
    assert not failed, "\n".join(failed)
