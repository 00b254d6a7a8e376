"""Shared fixtures of the test suite."""

import json
import os
import sys

import pytest

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
SRC = os.path.join(ROOT, "src")
if SRC not in sys.path:
    sys.path.insert(0, SRC)

CONFIG = os.path.join(ROOT, "config")
INTEGRATION = os.path.join(ROOT, "test", "integration") + os.sep


#: Graph lanes: the tests of test/integration are split into this many xdist groups
#: (``AIRGROUND_GRAPH_LANES``, default 1), each run on one worker, one test after another,
#: so that at most this many ROS graphs run at once. Every graph has ports of its own
#: (the rostests' stub ports, a free master port each) and the stub paces its clock to
#: the station, so two graphs side by side give each other load, not wrong results.
GRAPH_LANES_ENV = "AIRGROUND_GRAPH_LANES"
#: Seconds each integration test took in a measured run (scripts/test.sh, --durations):
#: the lanes are balanced on them; a test not listed counts DEFAULT_SECONDS.
DURATIONS = os.path.join(ROOT, "test", "integration", "durations.json")
DEFAULT_SECONDS = 5.0


def graph_lanes(config=None) -> int:
    """The number of graph lanes asked for (>= 1); a bad value is an error that names it."""
    raw = os.environ.get(GRAPH_LANES_ENV, "1")
    try:
        lanes = int(raw)
    except ValueError:
        lanes = 0
    if lanes < 1:
        raise pytest.UsageError("{}={!r}: must be an integer >= 1".format(GRAPH_LANES_ENV, raw))
    return lanes


def balance_lanes(seconds, lanes):
    """Longest first onto the least loaded lane (LPT): {key: lane}, the lanes' loads.
    Ties go to the lower lane, so the split is the same on every worker."""
    load = [0.0] * lanes
    lane_of = {}
    for key in sorted(seconds, key=lambda k: (-seconds[k], k)):
        lane = min(range(lanes), key=lambda i: (load[i], i))
        lane_of[key] = lane
        load[lane] += seconds[key]
    return lane_of, load


def _expected_seconds():
    try:
        with open(DURATIONS, encoding="utf-8") as handle:
            return {str(k): float(v) for k, v in json.load(handle).items()}
    except FileNotFoundError:
        return {}


@pytest.hookimpl(tryfirst=True)   # before xdist's own hook reads the groups
def pytest_collection_modifyitems(config, items):
    """One pytest-xdist group per graph lane for the tests of test/integration. Under
    'make test' (``-n N --dist loadgroup``) each lane runs on one worker, its tests one
    after another: at most ``AIRGROUND_GRAPH_LANES`` ROS graphs at once. The lanes are
    balanced on the measured durations of test/integration/durations.json, the same on
    every worker (every worker must collect the same groups). The unit tests, which share
    no port, file or global state, are spread over the workers. Without xdist the mark
    is inert."""
    lanes = graph_lanes(config)
    graph = [item for item in items if str(item.fspath).startswith(INTEGRATION)]
    if not graph:
        return
    known = _expected_seconds()
    seconds = {}
    for item in graph:
        key = item.nodeid.split("test/integration/", 1)[-1]
        seconds[item.nodeid] = known.get(key, DEFAULT_SECONDS)
    lane_of, _load = balance_lanes(seconds, lanes)
    for item in graph:
        item.add_marker(pytest.mark.xdist_group("ros_graph_{}".format(lane_of[item.nodeid])))


_GROUP_WORKERS = {}


def pytest_runtest_logreport(report):
    """(xdist's controller) which workers ran the tests of each graph lane."""
    node = getattr(report, "node", None)
    if node is not None and report.when == "call" and \
            report.nodeid.startswith("test/integration/") and "@" in report.nodeid:
        group = report.nodeid.rsplit("@", 1)[1]
        _GROUP_WORKERS.setdefault(group, set()).add(node.workerinput["workerid"])


def pytest_sessionfinish(session, exitstatus):
    """A lane run on two workers at once would break what the groups promise (a
    pytest-xdist that ignores xdist_group did so once): the run fails, saying so."""
    split = {group: workers for group, workers in _GROUP_WORKERS.items() if len(workers) > 1}
    if split:
        writer = session.config.get_terminal_writer()
        writer.line()
        for group, workers in sorted(split.items()):
            writer.line(
                "conftest: the tests of the graph lane {} ran on {} workers ({}), not on "
                "one: the xdist_group did not hold".format(group, len(workers),
                                                          ", ".join(sorted(workers))),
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
