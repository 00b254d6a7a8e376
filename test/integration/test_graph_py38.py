"""The live graph with every node of the package executed by CPython 3.8, Noetic's
interpreter, with Noetic's NumPy 1.17.4 and PyYAML 5.3.1 and no numba (the venv
.venv38-node that scripts/py38.sh makes; 'make test' exports its path as
AIRGROUND_VENV38_NODE).

roslaunch starts a node from the relay script catkin wrote into the workspace's
lib/airground_formation/, whose shebang is the interpreter catkin was built with. An overlay
workspace (a ``.catkin`` marker and lib/airground_formation/, first on CMAKE_PREFIX_PATH, so
roslaunch takes its executables) holds one shell script per node that runs the same relay
script under 3.8, adding ROS 1's Python packages (pure Python, the same source for 3.8 and
3.11: rospy, genpy, the generated messages) after the venv's own, so that the venv's NumPy
and PyYAML are the ones imported. Each start is logged. roslaunch and rosbag record stay the
host's (they are ROS, not this package).

What is asserted: each of the package's nodes of sim.launch was started under 3.8 with
NumPy 1.17.4, and the fleet formed as the offline study says (t-bar within 10 %, no
collision): a node that failed under 3.8 would leave the formation unmade or the bag
without the monitor's result."""

import json
import os
import subprocess

import pytest

from airground_formation.live.runs import run_live
from airground_formation.study.scenario import load_scenario
from airground_formation.study.simulation import make_setup, simulate

SCENARIO = "exp_triangle_top"
# the package's nodes that sim.launch starts (type -> how many), without rviz, jammer, teleop
NODES = {"stub": 1, "mocap_relay": 1, "drone_controller": 1, "ground_controller": 2,
         "formation_supervisor": 1, "obstacles": 1, "formation_monitor": 1, "tcp_bridge": 1}

BOOT = '''\
import json, os, runpy, sys
sys.argv = sys.argv[1:]
sys.path[0] = os.path.dirname(os.path.abspath(sys.argv[0]))
sys.path.append({ros_python!r})
import numpy
with open({log!r}, "a") as f:
    f.write(json.dumps({{"script": os.path.basename(sys.argv[0]),
                        "python": list(sys.version_info[:3]), "numpy": numpy.__version__,
                        "executable": sys.executable}}) + "\\n")
runpy.run_path(sys.argv[0], run_name="__main__")
'''


@pytest.fixture()
def venv38():
    venv = os.environ.get("AIRGROUND_VENV38_NODE")
    if not venv:
        pytest.skip("AIRGROUND_VENV38_NODE is not set: no CPython 3.8 venv "
                    "(make test sets it after scripts/py38.sh --setup-only)")
    python = os.path.join(venv, "bin", "python")
    out = subprocess.run([python, "-c", "import sys, numpy; print(sys.version_info[:2] == "
                          "(3, 8), numpy.__version__)"], stdout=subprocess.PIPE,
                         universal_newlines=True, check=True).stdout.split()
    assert out == ["True", "1.17.4"], "{} is not CPython 3.8 with NumPy 1.17.4: {}".format(
        python, out)
    return python


def test_the_nodes_run_under_python38_and_the_fleet_forms(ros_env, venv38, tmp_path):
    import rospy
    ros_python = os.path.dirname(os.path.dirname(os.path.abspath(rospy.__file__)))
    log = tmp_path / "started.jsonl"
    boot = tmp_path / "boot38.py"
    boot.write_text(BOOT.format(ros_python=ros_python, log=str(log)))
    prefixes = ros_env.get("CMAKE_PREFIX_PATH", "").split(os.pathsep)
    libexec = [os.path.join(p, "lib", "airground_formation") for p in prefixes
               if os.path.isdir(os.path.join(p, "lib", "airground_formation"))]
    assert libexec, "no lib/airground_formation on CMAKE_PREFIX_PATH {}".format(prefixes)
    overlay = tmp_path / "overlay"
    (overlay / "lib" / "airground_formation").mkdir(parents=True)
    (overlay / ".catkin").write_text("")
    # every node of the package, so that a node sim.launch starts by default and NODES
    # lacks is counted below instead of running unseen under the host's Python
    relays = sorted(n for n in os.listdir(libexec[0])
                    if os.access(os.path.join(libexec[0], n), os.X_OK))
    assert set(NODES) <= set(relays), (sorted(NODES), relays)
    for node in relays:
        relay = os.path.join(libexec[0], node)
        script = overlay / "lib" / "airground_formation" / node
        script.write_text('#!/bin/sh\nexec "{}" "{}" "{}" "$@"\n'.format(venv38, boot, relay))
        script.chmod(0o755)
    env = dict(ros_env, CMAKE_PREFIX_PATH=os.pathsep.join([str(overlay)] + prefixes))

    run = run_live(SCENARIO, 0, 3.0, str(tmp_path / "runs"), env=env, keep=True)   # logs in tmp_path

    started = [json.loads(line) for line in log.read_text().splitlines()] \
        if log.exists() else []
    counts = {}
    for entry in started:
        assert entry["python"][:2] == [3, 8] and entry["numpy"] == "1.17.4", entry
        counts[entry["script"]] = counts.get(entry["script"], 0) + 1
    assert counts == NODES, "started under 3.8: {}".format(counts)
    assert run.error is None and run.returncode == 0, run
    offline = simulate(make_setup(load_scenario(SCENARIO), "ideal"))[0].t_bar
    assert run.t_bar is not None and abs(run.t_bar - offline) <= 0.10 * offline, \
        (run.t_bar, offline)
    assert not run.collided and run.min_d12 > 0.26, run
