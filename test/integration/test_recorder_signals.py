"""The recorder of sim.launch (rosbag record) stopped by SIGINT or SIGTERM while the graph
runs leaves a closed bag: renamed from .active, indexed (every chunk in the index, no
recovery needed) and readable by rosbags and by the package's own reader."""

import glob
import os
import signal
import subprocess
import time
import xmlrpc.client

import pytest

from airground_formation.analysis.bag_analysis import analyze_bag
from airground_formation.ports import free_port
from airground_formation.study.scenario import load_scenario


def _wait(condition, timeout, what):
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        value = condition()
        if value:
            return value
        time.sleep(0.1)
    pytest.fail("timed out waiting for " + what)


def _recorder_pid(master_uri):
    import rosgraph
    try:
        uri = rosgraph.Master("/test_recorder_signals", master_uri=master_uri).lookupNode(
            "/recorder")
    except Exception:  # not registered yet
        return None
    code, _, pid = xmlrpc.client.ServerProxy(uri).getPid("/test_recorder_signals")
    return pid if code == 1 else None


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM], ids=["SIGINT", "SIGTERM"])
def test_recorder_stopped_by_a_signal_leaves_an_indexed_bag(sig, ros_env, tmp_path):
    bag_dir = tmp_path / "bags"
    bag_dir.mkdir()
    port = free_port()
    env = dict(ros_env, ROS_MASTER_URI="http://127.0.0.1:{}".format(port))
    launch = subprocess.Popen(
        ["roslaunch", "-p", str(port), "airground_formation", "sim.launch",
         "scenario:=exp_triangle_top", "rate:=2", "update_frequency:=50", "record:=true",
         "bag_dir:={}".format(bag_dir), "command_port:={}".format(free_port()),
         "mocap_port:={}".format(free_port("udp")),
         "natnet_command_port:={}".format(free_port("udp")),
         "natnet_data_port:={}".format(free_port("udp"))],
        env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, universal_newlines=True)
    try:
        def recording():
            active = glob.glob(str(bag_dir / "*.bag.active"))
            return active and os.path.getsize(active[0]) > 200000 and active[0]
        active = _wait(recording, 120, "the recorder to write 200 kB")
        pid = _wait(lambda: _recorder_pid(env["ROS_MASTER_URI"]), 30, "the recorder's pid")
        os.kill(pid, sig)
        closed = active[:-len(".active")]
        _wait(lambda: os.path.exists(closed) and not os.path.exists(active), 30,
              "the bag to be closed after {}".format(sig.name))
    finally:
        launch.send_signal(signal.SIGINT)
        try:
            out, _ = launch.communicate(timeout=60)
        except subprocess.TimeoutExpired:
            launch.kill()
            out, _ = launch.communicate()
    from rosbags.rosbag1 import Reader
    with Reader(closed) as reader:   # raises on an unindexed bag
        topics = {c.topic: c.msgcount for c in reader.connections}
    for topic in ("/vrpn_client_node/g1/pose", "/formation/error", "/g1/cmd_vel"):
        assert topics.get(topic, 0) > 10, (topic, topics, out[-2000:])
    result = analyze_bag(closed, load_scenario("exp_triangle_top"))
    assert not result.report.damaged, result.report
    assert result.report.indexed_chunks == result.report.chunks > 0
