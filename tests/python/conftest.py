import os
import signal
import sys

import pytest

sys.path.insert(0, os.path.dirname(__file__))

# A suite started in the background by a non-interactive shell (nohup, `&`, some CI
# runners) inherits SIGINT ignored, and so would every process it starts: Python
# then installs no KeyboardInterrupt handler, and the tests that stop a child with
# Ctrl-C (SIGINT) would wait for it in vain. A handler here is reset to the default
# on exec, so the children get the SIGINT a terminal would give them.
signal.signal(signal.SIGINT, signal.default_int_handler)

import ctrkit  # noqa: E402


# Compute-bound tests run this much nicer than the real-time ones (tools/run_tests.sh runs
# more workers than there are cores: see pytest_collection_modifyitems).
COMPUTE_NICENESS = 10
# The real-time tests in two groups of about equal length (60-160 s each on a 2-core machine),
# each run by one worker: the first the apps' own, the second the rest.
REALTIME_GROUPS = ("realtime-apps", "realtime-loop")


def _realtime_group(item) -> str:
    path = item.nodeid.split("::")[0]
    apps = path.startswith("tests/python/apps/") and not path.endswith("test_external_plant.py")
    return REALTIME_GROUPS[0] if apps else REALTIME_GROUPS[1]


def pytest_collection_modifyitems(config, items):
    """The real-time tests run the loop against the wall clock and sleep most of it: one
    worker takes each group of them, one test after another (pytest-xdist's `--dist
    loadgroup`), first, while the others run the compute-bound tests. So no more than two
    loops run at once, and the workers beyond the cores fill the real-time tests' idle time."""
    realtime = [item for item in items if item.get_closest_marker("realtime")]
    for item in realtime:
        item.add_marker(pytest.mark.xdist_group(_realtime_group(item)))
    # Then the slow ones (a clean install: over a minute), so that none of them starts last.
    rest = [item for item in items if not item.get_closest_marker("realtime")]
    items[:] = realtime + [item for item in rest if item.get_closest_marker("slow")] + [
        item for item in rest if not item.get_closest_marker("slow")]


def pytest_runtest_setup(item):
    """Under pytest-xdist, a worker's first compute-bound test makes it (and what it starts)
    nicer, so the real-time tests' processes get a core whenever they wake: with two busy
    workers at the same priority a loop was stalled 35-55 ms on two cores. The real-time
    groups run first, so their workers are still at the default priority (raising it back
    needs root)."""
    if item.get_closest_marker("realtime") or "PYTEST_XDIST_WORKER" not in os.environ:
        return
    if os.getpriority(os.PRIO_PROCESS, 0) < COMPUTE_NICENESS:
        os.setpriority(os.PRIO_PROCESS, 0, COMPUTE_NICENESS)


@pytest.fixture(scope="session")
def dupont():
    return ctrkit.load_robot("dupont2010")


@pytest.fixture(scope="session")
def niti4():
    return ctrkit.load_robot("niti4")


@pytest.fixture(scope="session")
def twotube():
    return ctrkit.load_robot("twotube")


@pytest.fixture(scope="session")
def default_fit(dupont, tmp_path_factory):
    """The default model of dupont2010 (searched orders), fitted once per run. Under
    pytest-xdist every worker is its own session: the first to need the model fits it and
    saves it (the model file and its validation) in the run's shared temporary folder, the
    others wait on a lock and read it back, so the suite pays for one fit, not one a worker."""
    import dataclasses
    import fcntl
    import json

    from ctrkit.fitting import FitResult, fit_model
    from ctrkit.model import load_model

    base = tmp_path_factory.getbasetemp()
    shared = base.parent if os.environ.get("PYTEST_XDIST_WORKER") else base
    model_path, info_path = shared / "dupont2010-default.ctrkmodel", shared / "dupont2010-default.json"
    with open(shared / "dupont2010-default.lock", "w") as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)
        if info_path.exists():
            return FitResult(model=load_model(model_path, dupont), **json.loads(info_path.read_text()))
        fit = fit_model(dupont)
        fit.model.save(model_path)
        info = {f.name: getattr(fit, f.name) for f in dataclasses.fields(fit) if f.name != "model"}
        info_path.write_text(json.dumps(info, default=lambda v: v.tolist() if hasattr(v, "tolist") else float(v)))
        return fit


@pytest.fixture(scope="session")
def model_file(default_fit, tmp_path_factory):
    return default_fit.model.save(tmp_path_factory.mktemp("model") / "dupont2010.ctrkmodel")


def snapper_yaml(lower: float) -> str:
    """Two tubes with curved tips of radius 50 mm (they snap where the curves overlap
    most), tube 2's translation l2 in [lower, 0] m: a robot file's text."""
    return ("name: snapper2\ntubes:\n  - sections: [{length: 0.10, radius: 0.05, EI: 1.0}]\n"
            "  - sections: [{length: 0.12, radius: 0.05, EI: 1.0}]\njoints:\n"
            f"  translations: [{{name: l2, tubes: [2], relative_to_tube1: true, limits: [{lower}, 0.0]}}]\n")
