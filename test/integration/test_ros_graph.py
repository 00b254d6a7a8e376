"""The real graph: rostests of design.md section 4 (run here so that one pytest run is the
whole suite) and a recorded run read back from its bag."""

import glob
import os
import re
import subprocess
import xml.etree.ElementTree as ET

import pytest

from airground_formation.analysis.bag_analysis import analyze_bag
from airground_formation.live.runs import monitor_and_analysis, read_run
from airground_formation.ports import free_port
from airground_formation.study.scenario import load_scenario
from airground_formation.study.simulation import make_setup, simulate

ROSTESTS = ("formation_triangle_top.test", "formation_line_segment.test",
            "formation_triangle_right.test", "faster_than_real_time.test",
            "no_apf_halt.test", "teleop.test", "avoid_cones.test", "avoid_cones_swapped.test",
            "jammer_script.test", "fault_dropout_drone.test", "fault_dropout_g1.test",
            "fault_bad_poses.test", "fault_link_loss.test", "fault_respawn.test",
            "start_skew_estop.test", "start_no_barrier.test", "start_bridge_late.test",
            "fault_mocap_pause.test", "supervisor_resubscribe.test",
            "jetbot_ros_backend.test", "safe_deadlock_pair.test",
            "delay_certified_120ms.test", "delay_paper_120ms.test")


#: The stub's ports a rostest of the graph takes as arguments (sim.launch's).
STUB_PORTS = (("command_port", "tcp"), ("mocap_port", "udp"), ("natnet_command_port", "udp"),
              ("natnet_data_port", "udp"))


def stub_port_args(root, name):
    """``port:=N`` arguments with free ports for a rostest whose launch declares the stub's
    ports (its own master port is rostest's choice): a rostest of another checkout, or of
    another lane, on the same machine never shares a socket with it."""
    declared = {a.get("name") for a in ET.parse(os.path.join(root, "test", "rostest", name))
                .getroot().findall("arg")}
    return ["{}:={}".format(arg, free_port(kind)) for arg, kind in STUB_PORTS
            if arg in declared]


@pytest.mark.parametrize("name", ROSTESTS)
def test_rostest(name, root, ros_env, tmp_path):
    results = tmp_path / "results"
    proc = subprocess.run(["rostest", "--results-base-dir", str(results), "airground_formation",
                           name] + stub_port_args(root, name), env=ros_env,
                          stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                          universal_newlines=True, timeout=600)
    files = glob.glob(str(results / "**" / "*.xml"), recursive=True)
    tests = failures = 0
    for path in files:
        root = ET.parse(path).getroot()
        suites = [root] if root.tag == "testsuite" else root.findall("testsuite")
        for suite in suites:
            tests += int(suite.get("tests", 0))
            failures += int(suite.get("failures", 0)) + int(suite.get("errors", 0))
    summary = "\n".join(line for line in proc.stdout.splitlines()[-60:])
    assert proc.returncode == 0, summary
    assert tests >= 1 and failures == 0, summary
    if "stub: scenario" in proc.stdout:   # the graph's command links ran signed (ros_env's key)
        assert "stub: signed link" in proc.stdout, summary
        counts = re.findall(r"stub: command links: signed (\d+) accepted, (\d+) unsigned "
                            r"accepted, refused (\d+) ", proc.stdout)
        assert all(int(n) > 0 and u == "0" and r == "0" for n, u, r in counts), counts


def test_recorded_bag_is_complete_and_agrees(ros_env, tmp_path):
    """roslaunch with record:=true until the formation has held 2 s: the bag is closed
    (indexed, not .active), has every topic, and analyses to the monitor's result."""
    bag_dir = tmp_path / "bags"
    bag_dir.mkdir()
    # a master and stub ports of its own: another lane's graph may run beside it
    master = free_port()
    env = dict(ros_env, ROS_MASTER_URI="http://127.0.0.1:{}".format(master))
    cmd = ["roslaunch", "-p", str(master), "airground_formation", "sim.launch",
           "scenario:=line_segment", "rate:=3", "update_frequency:=50", "record:=true",
           "bag_dir:={}".format(bag_dir), "hold_time:=2",
           "command_port:={}".format(free_port()), "mocap_port:={}".format(free_port("udp")),
           "natnet_command_port:={}".format(free_port("udp")),
           "natnet_data_port:={}".format(free_port("udp"))]
    proc = subprocess.run(cmd, env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                          universal_newlines=True, timeout=300)
    assert proc.returncode == 0, proc.stdout[-3000:]
    assert "formation held" in proc.stdout
    bags = glob.glob(str(bag_dir / "*.bag"))
    assert len(bags) == 1 and not glob.glob(str(bag_dir / "*.active")), os.listdir(bag_dir)
    from rosbags.rosbag1 import Reader
    with Reader(bags[0]) as reader:
        topics = {c.topic: c.msgcount for c in reader.connections}
    for topic in ("/vrpn_client_node/drone/pose", "/vrpn_client_node/g1/pose",
                  "/vrpn_client_node/g2/pose", "/drone/cmd_attitude", "/g1/cmd_vel",
                  "/g2/cmd_vel", "/formation/error", "/obstacles"):
        assert topics.get(topic, 0) > 100, (topic, topics)
    scenario = load_scenario("line_segment")
    result = analyze_bag(bags[0], scenario)
    offline = simulate(make_setup(scenario, "ideal"))[0]
    assert result.formation_reached and not result.collided
    # t-bar from the supervisor's start (the bag's first pose comes earlier, by however
    # long the graph took to come up): the offline one within 10 %
    run = read_run(bags[0], "line_segment")
    assert abs(run["t_bar"] - offline.t_bar) <= 0.10 * offline.t_bar, (run, offline.t_bar)
    # the monitor's t-bar is analyze's on the samples it had seen
    monitor, seen = monitor_and_analysis(bags[0], "line_segment")
    assert seen == pytest.approx(monitor, abs=1e-6), (seen, monitor)


def test_every_rostest_is_listed(root):
    """A .test file in test/rostest that ROSTESTS misses would never run."""
    files = {os.path.basename(p) for p in glob.glob(os.path.join(root, "test", "rostest",
                                                                 "*.test"))}
    assert files == set(ROSTESTS), files ^ set(ROSTESTS)
    # and catkin run_tests runs each of them too
    with open(os.path.join(root, "CMakeLists.txt"), encoding="utf-8") as handle:
        cmake = set(re.findall(r"add_rostest\(test/rostest/([^)\s]+)\)", handle.read()))
    assert cmake == files, cmake ^ files


def test_rostests_use_ports_of_their_own(root):
    """Each rostest of the graph gives sim.launch its stub ports as arguments of its own
    (test_rostest passes free ones), whose defaults are its own too, so that two never
    share a socket (and run side by side however they are started)."""
    seen = {}
    for path in glob.glob(os.path.join(root, "test", "rostest", "*.test")):
        launch = ET.parse(path).getroot()
        include = launch.find("include")
        if include is None or not include.get("file", "").endswith("sim.launch"):
            continue
        defaults = {a.get("name"): a.get("default") for a in launch.findall("arg")}
        ports = {}
        for a in include.findall("arg"):
            name = a.get("name", "")
            if name.endswith("_port"):
                assert a.get("value") == "$(arg {})".format(name), (path, name, a.get("value"))
                ports[name] = int(defaults[name])
        assert set(ports) == {"command_port", "mocap_port", "natnet_command_port",
                              "natnet_data_port"}, (path, ports)
        for name, port in ports.items():
            assert port not in seen, (path, name, port, seen[port])
            seen[port] = (os.path.basename(path), name)
    assert len(seen) >= 4 * 10
