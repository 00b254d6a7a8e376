"""Shared fixtures of the test suite."""

import os
import sys

import pytest

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
SRC = os.path.join(ROOT, "src")
if SRC not in sys.path:
    sys.path.insert(0, SRC)

CONFIG = os.path.join(ROOT, "config")
INTEGRATION = os.path.join(ROOT, "test", "integration") + os.sep


def pytest_collection_modifyitems(config, items):
    """One pytest-xdist group for every test of test/integration. Under 'make test'
    (``-n 2 --dist loadgroup``) they run on one worker, one after another as without
    xdist: each starts a ROS graph, some on sim.launch's default ports, and the unpaced
    rate test measures a machine that runs no second graph. The unit tests, which share no
    port, file or global state, are spread over the workers. Without xdist the mark is
    inert."""
    for item in items:
        if str(item.fspath).startswith(INTEGRATION):
            item.add_marker(pytest.mark.xdist_group("ros_graph"))


@pytest.fixture(scope="session")
def root():
    return ROOT


@pytest.fixture(scope="session")
def sim_config():
    from airground_formation.synthesis.gains import load_gains_config
    return load_gains_config(os.path.join(CONFIG, "gains_simulation.yaml"))


@pytest.fixture(scope="session")
def exp_config():
    from airground_formation.synthesis.gains import load_gains_config
    return load_gains_config(os.path.join(CONFIG, "gains_experiment.yaml"))
