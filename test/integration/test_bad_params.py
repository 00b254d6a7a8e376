"""Every node validates its private parameters: a bad value ends the node at once with
an error that names the parameter (and the node), instead of running on a wrong value."""

import os
import queue
import signal
import subprocess
import threading
import time

import pytest

from airground_formation.ports import free_port

LAUNCH = os.path.join(os.path.dirname(os.path.dirname(os.path.abspath(__file__))), "launch",
                      "one_node.launch")

# "yaml:..." values are set with <rosparam> (lists, mappings); others with <param value=>
CASES = [
    ("ground_controller", "v_max", "-1.0", "~v_max: must be positive"),
    ("ground_controller", "k_rep", "nan", "~k_rep: must be finite"),
    ("ground_controller", "role", "g3", "~role must be g1 or g2"),
    ("ground_controller", "command_latency", "fast", "~command_latency fast: 'fast': need seconds"),
    ("ground_controller", "command_latency", "g7=0.1", "~command_latency g7=0.1: no body 'g7'"),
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
    ("tcp_bridge", "insecure", "maybe", "~insecure: must be true or false, got 'maybe'"),
    ("tcp_bridge", "key_file", "/nonexistent/links.key",
     "~key_file: key file /nonexistent/links.key: No such file or directory"),
    ("formation_supervisor", "agents", "yaml:[drone, g9]", "~agents: must be a non-empty list"),
    ("formation_supervisor", "record_topics", "yaml:{a: 1}", "~record_topics: must be a list"),
    ("formation_supervisor", "start_lead", "-1", "~start_lead: must be >= 0"),
]


def _one_node(node, key, value, env):
    """roslaunch of one_node.launch: NODE with the private parameter KEY set to VALUE (and,
    for tcp_bridge, the ~key_file of AIRGROUND_KEY_FILE in ``env``, if any)."""
    port = free_port()
    env = dict(env, ROS_MASTER_URI="http://127.0.0.1:{}".format(port))
    as_yaml = value.startswith("yaml:")
    return ["roslaunch", "-p", str(port), LAUNCH, "type:=" + node, "key:=" + key,
            "value:=" + value[5:] if as_yaml else "value:=" + value,
            "yaml:={}".format(str(as_yaml).lower())], env


def _run_to_its_end(node, key, value, env):
    cmd, env = _one_node(node, key, value, env)
    return subprocess.run(cmd, env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                          universal_newlines=True, timeout=90).stdout


def _stopped(out):
    return "/under_test" in out and ("process has died" in out or "exit code 2" in out)


@pytest.mark.parametrize("node,key,value,message", CASES,
                         ids=["{}-{}".format(c[0], c[1]) for c in CASES])
def test_bad_parameter_is_named_and_stops_the_node(node, key, value, message, ros_env):
    out = _run_to_its_end(node, key, value, ros_env)
    assert message in out, out[-3000:]
    assert "/under_test" in out
    assert "process has died" in out or "exit code 2" in out, out[-2000:]


def _without_key(ros_env):
    env = dict(ros_env)
    env.pop("AIRGROUND_KEY_FILE", None)   # one_node.launch gives the bridge no ~key_file
    return env


def test_tcp_bridge_with_neither_key_file_nor_insecure_names_both_and_stops(ros_env):
    """Issue 31: unsigned links only when asked for. A valid parameter (~stop_drone), no
    ~key_file, no ~insecure: the bridge ends at start with an error naming the two."""
    out = _run_to_its_end("tcp_bridge", "stop_drone", "hover", _without_key(ros_env))
    assert "neither ~key_file nor ~insecure: the command links are signed" in out, out[-3000:]
    assert "key_file:=FILE, or insecure:=true" in out, out[-3000:]
    assert _stopped(out), out[-2000:]


def test_tcp_bridge_with_insecure_and_no_key_runs_unsigned_with_a_warning(ros_env):
    """The same start with ~insecure true: the bridge runs, its links unsigned, and says so
    (it is stopped once the line is there)."""
    cmd, env = _one_node("tcp_bridge", "insecure", "true", _without_key(ros_env))
    proc = subprocess.Popen(cmd, env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                            universal_newlines=True, start_new_session=True)
    lines = queue.Queue()

    def read():
        for line in proc.stdout:
            lines.put(line)
        lines.put(None)   # the launch ended
    reader = threading.Thread(target=read, daemon=True)
    reader.start()
    seen, deadline = [], time.monotonic() + 60.0
    try:
        while not seen or "the command links are unsigned" not in seen[-1]:
            try:
                line = lines.get(timeout=max(0.01, deadline - time.monotonic()))
            except queue.Empty:
                pytest.fail("no 'unsigned' warning within 60 s:\n" + "".join(seen)[-3000:])
            assert line is not None, "the launch ended:\n" + "".join(seen)[-3000:]
            seen.append(line)
    finally:
        os.killpg(proc.pid, signal.SIGINT)
        proc.wait(timeout=60)
        reader.join(timeout=10)
    assert "no ~key_file, ~insecure" in seen[-1], seen[-1]
    assert not _stopped("".join(seen)), "".join(seen)[-3000:]
