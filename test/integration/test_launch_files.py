"""Launch files parse, name only nodes that exist, and hold no machine-specific paths."""

import glob
import os
import re
import subprocess

import pytest

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
LAUNCH = sorted(glob.glob(os.path.join(ROOT, "launch", "*.launch")))


@pytest.mark.parametrize("path", LAUNCH, ids=os.path.basename)
def test_launch_file_parses_and_is_portable(path, ros_env):
    extra = ["bag:=/tmp/x.bag"] if path.endswith("replay.launch") else []
    proc = subprocess.run(["roslaunch", "--nodes", path] + extra, env=ros_env,
                          stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                          universal_newlines=True, timeout=60)
    assert proc.returncode == 0, proc.stdout
    nodes = proc.stdout.split()
    assert "/formation_monitor" in nodes
    if not extra:
        assert "/tcp_bridge" in nodes and "/g2_controller" in nodes
    text = open(path).read()
    # every file path goes through $(find ...); no absolute paths, no home folders
    assert not re.search(r'"(/home|/work|/root|/opt|/usr)/', text)
    for exe in re.findall(r'type="([^"]+)"', text):
        if re.search(r'pkg="airground_formation"[^>]*type="{}"'.format(re.escape(exe)), text):
            assert os.access(os.path.join(ROOT, "nodes", exe), os.X_OK), exe


def test_there_are_launch_files():
    names = {os.path.basename(p) for p in LAUNCH}
    assert {"sim.launch", "lab.launch", "replay.launch"} <= names


@pytest.mark.parametrize("launch", ["lab.launch", "sim.launch"])
def test_jammer_argument_bridges_the_jammer(launch, ros_env):
    import yaml
    path = os.path.join(ROOT, "launch", launch)
    bodies = {}
    for flag in ("true", "false"):
        out = subprocess.run(["roslaunch", "--dump-params", path, "jammer:=" + flag], env=ros_env,
                             stdout=subprocess.PIPE, universal_newlines=True, timeout=60,
                             check=True).stdout
        bodies[flag] = yaml.safe_load(out).get("/tcp_bridge/bodies", ["drone", "g1", "g2"])
    assert "jammer" in bodies["true"] and "jammer" not in bodies["false"], bodies
