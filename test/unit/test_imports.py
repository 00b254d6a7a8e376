"""The import rule of fast start-up (issue 16): numba is imported only by the offline
study's kernels, cvxpy only by the gain synthesis, matplotlib only when a plot is asked
for. Everything else (``--help``, ``analyze``, the stub, the station cores, the ROS
nodes' modules) imports none of the three. Checked on what a fresh process imports
(``sys.modules``, or ``python -X importtime`` for a whole command), not on a time."""

import importlib.util
import json
import os
import subprocess
import sys

import pytest

from airground_formation.study.bags import typestore

from test_analysis import hand_bag

HEAVY = ("numba", "cvxpy", "matplotlib")

#: Run in a fresh interpreter: imports (and calls) what the caller gives, then prints the
#: top-level names of the heavy packages in sys.modules as the last line, in JSON.
PROBE = """
import json, sys
{code}
print(json.dumps(sorted({{m.partition(".")[0] for m in sys.modules}} & set({heavy!r}))))
"""

#: The generated messages live in the catkin devel space; with the package's sources first
#: on the path (a worktree, a checkout), its folder is added to the package's path.
FIND_MSG = """
import os, sys
import airground_formation
try:
    import airground_formation.msg
except ImportError:
    for entry in sys.path:
        folder = os.path.join(entry, "airground_formation")
        if os.path.isfile(os.path.join(folder, "msg", "__init__.py")):
            airground_formation.__path__.append(folder)
            break
"""

STATION_MODULES = ("drone_control", "ground_control", "links", "monitor", "protocol", "relay",
                   "schedule", "start", "tracking")
ROS_MODULES = ("controller_loop", "drone_controller", "formation_monitor", "ground_controller",
               "jammer_script", "jetbot_backend", "mocap_relay", "obstacles", "params",
               "start_stop", "subscriptions", "supervisor", "tcp_bridge", "teleop_joy",
               "teleop_keyboard", "wiring")


def _env(root, **extra):
    env = dict(os.environ, MPLBACKEND="Agg")
    env.pop("AIRGROUND_NO_NUMBA", None)
    env["PYTHONPATH"] = os.path.join(root, "src") + os.pathsep + env.get("PYTHONPATH", "")
    env.update(extra)
    return env


def heavy_after(root, code, **extra):
    """The heavy packages a fresh interpreter holds after running ``code``."""
    proc = subprocess.run([sys.executable, "-c", PROBE.format(code=code, heavy=HEAVY)],
                          cwd=root, env=_env(root, **extra), stdout=subprocess.PIPE,
                          stderr=subprocess.PIPE, universal_newlines=True, timeout=300)
    assert proc.returncode == 0, proc.stderr
    return set(json.loads(proc.stdout.splitlines()[-1]))


def command_imports(root, *args, **extra):
    """(completed process, top-level names of every module imported) of a whole
    ``python -m airground_formation ARGS`` process, from ``-X importtime``."""
    proc = subprocess.run([sys.executable, "-X", "importtime", "-m", "airground_formation"]
                          + list(args), cwd=root, env=_env(root, **extra),
                          stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                          universal_newlines=True, timeout=300)
    names = set()
    for line in proc.stderr.splitlines():
        if line.startswith("import time:") and line.count("|") == 2:
            name = line.rsplit("|", 1)[1].strip()
            if name != "imported package":  # the header line
                names.add(name.partition(".")[0])
    return proc, names


def numba_installed():
    return importlib.util.find_spec("numba") is not None


@pytest.fixture(scope="module")
def small_bag(tmp_path_factory):
    path = str(tmp_path_factory.mktemp("imports") / "small.bag")
    hand_bag(path, 0.0)
    return path


@pytest.fixture(scope="module")
def guard_bag(tmp_path_factory):
    """A small bag with the guard topics (analyze reads them with rosbags)."""
    store = typestore()
    bool_type = "std_msgs/msg/Bool"
    extra = [(100.0 + k * 0.02, "/g1/guard", bool_type, store.types[bool_type](data=k > 50))
             for k in range(200)]
    path = str(tmp_path_factory.mktemp("imports") / "guard.bag")
    hand_bag(path, 0.0, extra=extra)
    return path


def test_help_imports_none_of_them(root):
    for args in ((), ("analyze",), ("gains",), ("simulate",), ("stub",), ("reproduce",)):
        proc, names = command_imports(root, *(args + ("--help",)))
        assert proc.returncode == 0, proc.stderr[-2000:]
        assert "airground_formation" in names       # the parse of -X importtime works
        assert not names & set(HEAVY), (args, names & set(HEAVY))


def test_analyze_command_imports_none_of_them(root, small_bag, guard_bag):
    for bag in (small_bag, guard_bag):
        proc, names = command_imports(root, "analyze", bag, "--scenario", "triangle_top",
                                      "--json")
        assert proc.returncode == 0, proc.stderr[-2000:]
        assert "t_bar" in json.loads(proc.stdout)
        assert "numpy" in names and not names & set(HEAVY), names & set(HEAVY)


def test_analyze_imports_matplotlib_only_for_a_plot(root, small_bag, tmp_path):
    proc, names = command_imports(root, "analyze", small_bag, "--scenario", "triangle_top",
                                  "--plot", str(tmp_path / "run.png"))
    assert proc.returncode == 0, proc.stderr[-2000:]
    assert "matplotlib" in names and not names & {"numba", "cvxpy"}


def test_analyze_library_call_imports_none_of_them(root, small_bag):
    code = ("from airground_formation.analysis.bag_analysis import analyze_bag\n"
            "from airground_formation.study.scenario import load_scenario\n"
            "analyze_bag({!r}, load_scenario('triangle_top'))".format(small_bag))
    assert heavy_after(root, code) == set()


def test_stub_and_station_cores_import_none_of_them(root):
    modules = (["airground_formation.cli", "airground_formation.cli.stub",
                "airground_formation.stub.server", "airground_formation.stub.world"]
               + ["airground_formation.station." + m for m in STATION_MODULES])
    # ... nor does calling the control core, as a node does on floats.
    code = "\n".join("import " + m for m in modules) + """
import numpy as np
from airground_formation.core import control, guard, models
from airground_formation.core.control import FormationTarget, GroundLimits
empty = np.zeros(0)
target = FormationTarget(0.0, 0.0, 0.5, 0.0, 0.5, 0.0)
control.g1_command(0.1, 1.0, 1.0, 0.0, 0.0, target, np.eye(2), np.array([2.0]),
                   np.array([2.0]), GroundLimits(), 0.02, True, 0.0, 0.0)
guard.guard_command(0.0, 0.0, 0.0, 0.3, 0.1, *([empty] * 8), 0.5, 0.5, 0.02, 25.0, 0.0, 0.03)
models.unicycle_step(0.0, 0.0, 0.0, 0.3, 0.1, 0.02)
"""
    assert heavy_after(root, code) == set()


def test_ros_modules_import_none_of_them(root):
    probe = subprocess.run([sys.executable, "-c", FIND_MSG + "import rospy\n"],
                           env=_env(root), stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    if probe.returncode != 0:
        pytest.skip("rospy or the generated messages are not importable here")
    code = FIND_MSG + "\n".join("import airground_formation.ros." + m for m in ROS_MODULES)
    assert heavy_after(root, code) == set()


def test_gains_help_and_synthesis(root):
    assert heavy_after(root, "import airground_formation.synthesis.gains") == set()
    code = ("import airground_formation.synthesis.lmi as lmi\n"
            "from airground_formation.synthesis.gains import load_gains_config\n"
            "lmi.synthesize_gains(load_gains_config('config/gains_simulation.yaml'))")
    assert heavy_after(root, code) == {"cvxpy"}   # so the rule above is not vacuous


def test_the_study_imports_numba_when_installed(root):
    """The rule is not vacuous: the offline study's kernel does compile (numba installed),
    and AIRGROUND_NO_NUMBA still keeps it out."""
    proc, names = command_imports(root, "simulate", "--scenario", "line_segment", "--json")
    assert proc.returncode == 0, proc.stderr[-2000:]
    assert ("numba" in names) == numba_installed()
    assert not names & {"cvxpy", "matplotlib"}
    proc, names = command_imports(root, "simulate", "--scenario", "line_segment", "--json",
                                  AIRGROUND_NO_NUMBA="1")
    assert proc.returncode == 0, proc.stderr[-2000:]
    assert not names & set(HEAVY)
