import os
import sys

import pytest

sys.path.insert(0, os.path.dirname(__file__))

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
