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
def default_fit(dupont):
    """The default model of dupont2010 (searched orders), fitted once per session."""
    from ctrkit.fitting import fit_model

    return fit_model(dupont)


@pytest.fixture(scope="session")
def model_file(default_fit, tmp_path_factory):
    return default_fit.model.save(tmp_path_factory.mktemp("model") / "dupont2010.ctrkmodel")


def snapper_yaml(lower: float) -> str:
    """Two tubes with curved tips of radius 50 mm (they snap where the curves overlap
    most), tube 2's translation l2 in [lower, 0] m: a robot file's text."""
    return ("name: snapper2\ntubes:\n  - sections: [{length: 0.10, radius: 0.05, EI: 1.0}]\n"
            "  - sections: [{length: 0.12, radius: 0.05, EI: 1.0}]\njoints:\n"
            f"  translations: [{{name: l2, tubes: [2], relative_to_tube1: true, limits: [{lower}, 0.0]}}]\n")
