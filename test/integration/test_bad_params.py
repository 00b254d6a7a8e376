"""Every node validates its private parameters: a bad value ends the node at once with
an error that names the parameter (and the node), instead of running on a wrong value."""

import os
import subprocess

import pytest

from airground_formation.ports import free_port

LAUNCH = os.path.join(os.path.dirname(os.path.dirname(os.path.abspath(__file__))), "launch",
                      "one_node.launch")

# "yaml:..." values are set with <rosparam> (lists, mappings); others with <param value=>
CASES = [
    ("ground_controller", "v_max", "-1.0", "~v_max: must be positive"),
    ("ground_controller", "k_rep", "nan", "~k_rep: must be finite"),
    ("ground_controller", "role", "g3", "~role must be g1 or g2"),
    ("drone_controller", "scenario", "no_such_scenario", "neither a file nor a shipped scenario"),
    ("mocap_relay", "port", "70000", "~port: must be a port in 1..65535"),
    ("mocap_relay", "stamp", "sendr", "~stamp: must be one of sender, receipt"),
    ("mocap_relay", "arena_max", "[1.0, 1.0]", "~arena_max: must be a list of 3 numbers"),
    ("mocap_relay", "arena_max", "yaml:[1.0, 1.0]", "~arena_max: must have 3 entries, got 2"),
    ("mocap_relay", "body_max_speed", "yaml:{g9: 2.0}", "~body_max_speed: unknown body 'g9'"),
    ("mocap_relay", "stale_timeout", "0", "~stale_timeout: must be positive"),
    ("tcp_bridge", "max_backoff", "0", "~max_backoff: must be positive"),
    ("tcp_bridge", "peers/g1", "127.0.0.1:99999", "~peers/g1: must be a port in 1..65535"),
    ("tcp_bridge", "peers/g2", "robot-g2", "~peers/g2: expected host:port"),
    ("tcp_bridge", "bodies", "yaml:[drone, g7]", "~bodies: must be a non-empty list"),
    ("tcp_bridge", "peers", "yaml:[g1, g2]", "~peers: must be a mapping"),
    ("formation_monitor", "epsilon", "wide", "~epsilon: must be a number"),
    ("obstacles", "jammer_radius", "-0.1", "~jammer_radius: must be >= 0"),
    ("jammer_script", "scenario", "triangle_top", "has no jammer.path"),
    ("teleop_joy", "enable_button", "-2", "~enable_button: must be an integer >= 0"),
    ("teleop_joy", "stop_button", "-1", "~stop_button: must be an integer >= 0"),
    ("tcp_bridge", "stop_drone", "crash", "~stop_drone: must be one of hover, land"),
    ("formation_supervisor", "agents", "yaml:[drone, g9]", "~agents: must be a non-empty list"),
    ("formation_supervisor", "record_topics", "yaml:{a: 1}", "~record_topics: must be a list"),
    ("formation_supervisor", "start_lead", "-1", "~start_lead: must be >= 0"),
]


@pytest.mark.parametrize("node,key,value,message", CASES,
                         ids=["{}-{}".format(c[0], c[1]) for c in CASES])
def test_bad_parameter_is_named_and_stops_the_node(node, key, value, message, ros_env):
    port = free_port()
    env = dict(ros_env, ROS_MASTER_URI="http://127.0.0.1:{}".format(port))
    as_yaml = value.startswith("yaml:")
    proc = subprocess.run(["roslaunch", "-p", str(port), LAUNCH, "type:=" + node, "key:=" + key,
                           "value:=" + value[5:] if as_yaml else "value:=" + value,
                           "yaml:={}".format(str(as_yaml).lower())], env=env,
                          stdout=subprocess.PIPE,
                          stderr=subprocess.STDOUT, universal_newlines=True, timeout=90)
    assert message in proc.stdout, proc.stdout[-3000:]
    assert "/under_test" in proc.stdout
    assert "process has died" in proc.stdout or "exit code 2" in proc.stdout, proc.stdout[-2000:]
