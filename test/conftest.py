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


@pytest.hookimpl(tryfirst=True)   # before xdist's own hook reads the groups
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


_GRAPH_WORKERS = set()


def pytest_runtest_logreport(report):
    """(xdist's controller) which workers ran a test of test/integration."""
    node = getattr(report, "node", None)
    if node is not None and report.when == "call" and \
            report.nodeid.startswith("test/integration/"):
        _GRAPH_WORKERS.add(node.workerinput["workerid"])


def pytest_sessionfinish(session, exitstatus):
    """Two ROS graphs at once would break what the group promises (a pytest-xdist that
    ignores xdist_group did so once): the run fails, saying so."""
    if len(_GRAPH_WORKERS) > 1:
        writer = session.config.get_terminal_writer()
        writer.line()
        writer.line(
            "conftest: the tests of test/integration ran on {} workers at once ({}), not on "
            "one: the xdist_group did not hold".format(len(_GRAPH_WORKERS),
                                                      ", ".join(sorted(_GRAPH_WORKERS))),
            red=True)
        session.exitstatus = pytest.ExitCode.TESTS_FAILED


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
