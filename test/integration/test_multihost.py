"""Two hosts: the robots' side and the ground station in two network namespaces joined by a
veth pair, as a lab's robots and station machine are joined by its network.

* namespace "robots", 10.77.0.1/24: the stub (standing in for FL-AIR, the JetBot drivers and
  Optitrack) listening for commands on 10.77.0.1:7410 and playing Motive (NatNet unicast:
  command port 10.77.0.1:1510, frames to the station at 10.77.0.2:1511), and a ROS node (the
  checker below) with ROS_IP=10.77.0.1;
* namespace "station", 10.77.0.2/24: launch/lab.launch with the ROS master
  (ROS_MASTER_URI=http://10.77.0.2:11311, ROS_IP=10.77.0.2), the relay bound to 10.77.0.2 and
  the bridge's peers at 10.77.0.1:7410, on wall-clock time.

Neither side can reach the other through 127.0.0.1, so the formation is reached only if the
stub's TCP and UDP sockets and ROS's own XML-RPC and TCPROS connections all cross the veth.
Needs root and iproute2 ('ip netns'); skipped, with the exact reason, where namespaces cannot
be made.
"""

import json
import math
import os
import re
import secrets
import shutil
import signal
import subprocess
import sys
import time

import pytest

ROBOTS_IP = "10.77.0.1"
STATION_IP = "10.77.0.2"
PREFIX = 24
MASTER_URI = "http://{}:11311".format(STATION_IP)
COMMAND_PORT = 7410
MOCAP_PORT = 7411
SCENARIO = "exp_triangle_top"   # experimental gains: t-bar about 5 s offline
HOLD = 1.0                      # s the checker across the veth must see the formation held
LAUNCH_HOLD = 5.0               # s after which lab.launch ends itself (its hold_time)
FORMATION_TIMEOUT = 75.0        # s of wall time, from the start, for the checker to see HOLD
BODIES = ("drone", "g1", "g2")

# The ROS node on the robots' side: subscribes across the veth to the monitor and the
# bridge's link status, waits (on an Event, with a deadline) until the formation has held
# HOLD seconds and every link is up to the robots' address, then prints one JSON line.
CHECKER = r'''
import json, math, sys, threading, time
import rosgraph, rospy
from airground_formation.msg import FormationError, LinkStatus

hold, timeout, peer = float(sys.argv[1]), float(sys.argv[2]), sys.argv[3]
bodies = sys.argv[4].split(",")
deadline = time.monotonic() + timeout
master = rosgraph.Master("/multihost_check")
while not master.is_online():           # the master lives in the other namespace
    if time.monotonic() > deadline:
        print(json.dumps({"ok": False, "why": "master never reachable"}), flush=True)
        sys.exit(1)
    time.sleep(0.1)
rospy.init_node("multihost_check", disable_signals=True)
lock, done = threading.Lock(), threading.Event()
state = {"n": 0, "first_error": None, "held_for": 0.0, "t_bar": None, "reached_at": None,
         "collision": False, "min_d12": math.inf, "links": {}}

def check():
    links = state["links"]
    if state["reached_at"] is not None and all(
            links.get(b, {}).get("connected") and links[b]["peer"] == peer for b in bodies):
        done.set()

def on_error(msg):
    with lock:
        state["n"] += 1
        if state["first_error"] is None:
            state["first_error"] = time.time()
        state["collision"] |= msg.collision
        state["min_d12"] = min(state["min_d12"], msg.center_distance_12)
        state["held_for"] = max(state["held_for"], msg.held_for)
        if msg.held_for >= hold and state["reached_at"] is None:
            state["reached_at"] = time.time()
            state["t_bar"] = msg.t_bar
        check()

def on_status(msg):
    with lock:
        state["links"][msg.body] = {"connected": msg.connected, "peer": msg.peer,
                                    "frames_sent": msg.frames_sent}
        check()

rospy.Subscriber("/formation/error", FormationError, on_error, queue_size=50)
for body in bodies:
    rospy.Subscriber("/bridge/{}/status".format(body), LinkStatus, on_status, queue_size=5)
ok = done.wait(max(0.0, deadline - time.monotonic()))
with lock:
    out = dict(state, ok=ok, node_uri=rospy.get_node_uri(), min_d12=state["min_d12"]
               if math.isfinite(state["min_d12"]) else None)
try:
    out["monitor_uri"] = master.lookupNode("/formation_monitor")
    out["bridge_uri"] = master.lookupNode("/tcp_bridge")
except Exception as exc:
    out["lookup_error"] = str(exc)
print(json.dumps(out), flush=True)
rospy.signal_shutdown("done")
sys.exit(0 if ok else 1)
'''


def _run(cmd):
    return subprocess.run(cmd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                          universal_newlines=True, timeout=30)


def _must(cmd):
    proc = _run(cmd)
    if proc.returncode != 0:
        pytest.fail("{} failed ({}): {}".format(" ".join(cmd), proc.returncode,
                                                proc.stdout.strip()))


def _netns_pids(ns):
    return [int(p) for p in _run(["ip", "netns", "pids", ns]).stdout.split() if p.isdigit()]


class NetnsPair:
    """Two namespaces joined by a veth pair; processes started in them; all of it undone
    by close(), which the fixture calls whatever happens."""

    def __init__(self, tmp_path):
        token = "{}{}".format(os.getpid() % 10000, secrets.token_hex(3))
        self.robots = "agf_robots_" + token
        self.station = "agf_station_" + token
        self.tmp = tmp_path
        self.made = []
        self.procs = []
        self.veth = ("agr" + token)[:15], ("ags" + token)[:15]

    def make(self):
        for ns in (self.robots, self.station):
            proc = _run(["ip", "netns", "add", ns])
            if proc.returncode != 0:
                pytest.skip("cannot make a network namespace: 'ip netns add {}' failed: {}".format(
                    ns, proc.stdout.strip()))
            self.made.append(ns)
        veth_r, veth_s = self.veth
        proc = _run(["ip", "link", "add", veth_r, "netns", self.robots, "type", "veth",
                     "peer", "name", veth_s, "netns", self.station])
        if proc.returncode != 0:
            pytest.skip("cannot join the namespaces: 'ip link add ... type veth' failed: "
                        + proc.stdout.strip())
        for ns, dev, addr in ((self.robots, veth_r, ROBOTS_IP), (self.station, veth_s, STATION_IP)):
            _must(["ip", "-n", ns, "link", "set", "lo", "up"])
            _must(["ip", "-n", ns, "addr", "add", "{}/{}".format(addr, PREFIX), "dev", dev])
            _must(["ip", "-n", ns, "link", "set", dev, "up"])

    def start(self, ns, name, cmd, env):
        """cmd in namespace ns, in its own process group, output to <tmp>/<name>.log."""
        log = open(str(self.tmp / (name + ".log")), "w")
        proc = subprocess.Popen(["ip", "netns", "exec", ns] + cmd, env=env, stdout=log,
                                stderr=subprocess.STDOUT, start_new_session=True)
        log.close()
        self.procs.append(proc)
        return proc

    def log(self, name, tail=4000):
        path = self.tmp / (name + ".log")
        text = path.read_text() if path.exists() else ""
        return text[-tail:]

    def stop(self, proc, timeout=15.0):
        """SIGINT (roslaunch and the stub shut down cleanly on it), then SIGKILL."""
        if proc.poll() is None:
            try:
                proc.send_signal(signal.SIGINT)
                proc.wait(timeout)
            except subprocess.TimeoutExpired:
                os.killpg(proc.pid, signal.SIGKILL)
                proc.wait(5.0)
        return proc.returncode

    def close(self):
        for proc in reversed(self.procs):
            try:
                self.stop(proc)
            except (OSError, subprocess.TimeoutExpired):
                pass
        # whatever is still inside our namespaces (roslaunch's nodes run in sessions of
        # their own) was started by this test: end it by pid before the namespace goes
        for ns in self.made:
            for sig in (signal.SIGTERM, signal.SIGKILL):
                pids = _netns_pids(ns)
                for pid in pids:
                    try:
                        os.kill(pid, sig)
                    except OSError:
                        pass
                deadline = time.monotonic() + 5.0
                while pids and time.monotonic() < deadline:
                    time.sleep(0.05)   # polling for the processes to go, with a deadline
                    pids = _netns_pids(ns)
                if not pids:
                    break
        for ns in self.made:
            _run(["ip", "netns", "del", ns])   # takes the veth pair with it


@pytest.fixture
def netns_pair(tmp_path):
    if not hasattr(os, "geteuid") or os.geteuid() != 0:
        pytest.skip("network namespaces need root (running as uid {})".format(
            os.geteuid() if hasattr(os, "geteuid") else "?"))
    if shutil.which("ip") is None:
        pytest.skip("no 'ip' command (iproute2) on PATH")
    pair = NetnsPair(tmp_path)
    try:
        pair.make()
        yield pair
    finally:
        pair.close()


def _host_env(ros_env, tmp_path, ip):
    env = dict(ros_env)
    env.pop("ROS_HOSTNAME", None)   # it would override ROS_IP
    env["ROS_MASTER_URI"] = MASTER_URI
    env["ROS_IP"] = ip
    env["ROS_HOME"] = str(tmp_path / "ros_home_{}".format(ip))
    env["PYTHONUNBUFFERED"] = "1"
    return env


def test_formation_across_two_hosts(ros_env, netns_pair, tmp_path):
    pair = netns_pair
    station_env = _host_env(ros_env, tmp_path, STATION_IP)
    robots_env = _host_env(ros_env, tmp_path, ROBOTS_IP)
    peer = "{}:{}".format(ROBOTS_IP, COMMAND_PORT)
    key = ros_env["AIRGROUND_KEY_FILE"]   # the links signed: the stub and the bridge share it
    t0 = time.time()
    start = time.monotonic()
    launch = pair.start(pair.station, "lab_launch", [
        "roslaunch", "airground_formation", "lab.launch", "scenario:=" + SCENARIO,
        "mocap_bind:=" + STATION_IP, "mocap_port:={}".format(MOCAP_PORT),
        "natnet_server:=" + ROBOTS_IP, "multicast_group:=unicast",   # NatNet unicast from the stub
        "drone_peer:=" + peer, "g1_peer:=" + peer, "g2_peer:=" + peer,
        "hold_time:={}".format(LAUNCH_HOLD), "auto_start:=true", "key_file:=" + key],
        station_env)
    stub = pair.start(pair.robots, "stub", [
        sys.executable, "-m", "airground_formation", "stub", "--scenario", SCENARIO,
        "--host", ROBOTS_IP, "--command-port", str(COMMAND_PORT), "--mocap-host", STATION_IP,
        "--mocap-port", str(MOCAP_PORT), "--log-level", "INFO", "--duration", "300",
        "--key-file", key], robots_env)
    checker = pair.start(pair.robots, "checker", [
        sys.executable, "-c", CHECKER, str(HOLD), str(FORMATION_TIMEOUT), peer,
        ",".join(BODIES)], robots_env)

    def logs():
        return "\n".join("--- {} ---\n{}".format(n, pair.log(n))
                         for n in ("checker", "stub", "lab_launch"))

    try:
        checker.wait(FORMATION_TIMEOUT + 20.0)
    except subprocess.TimeoutExpired:
        pytest.fail("the checker did not finish in {:.0f} s\n{}".format(
            FORMATION_TIMEOUT + 20.0, logs()))
    lines = [ln for ln in pair.log("checker", tail=100000).splitlines() if ln.startswith("{")]
    assert lines, "the checker printed no result\n" + logs()
    result = json.loads(lines[-1])
    assert result["ok"] and checker.returncode == 0, (
        "formation not held {} s with every link up to {} within {:.0f} s: {}\n{}".format(
            HOLD, peer, FORMATION_TIMEOUT, result, logs()))
    # ROS crossed the veth both ways: this node is on the robots' address, the monitor and
    # the bridge (whose topics it received) on the station's, with the master
    assert re.match(r"http://{}:\d+/?$".format(re.escape(ROBOTS_IP)), result["node_uri"]), result
    for key in ("monitor_uri", "bridge_uri"):
        assert re.match(r"http://{}:\d+/?$".format(re.escape(STATION_IP)),
                        result.get(key, "")), result
    assert not result["collision"] and result["min_d12"] > 0.26, result
    t_bar = result["t_bar"]
    assert t_bar is not None and math.isfinite(t_bar) and 0.0 < t_bar < 40.0, result
    for body in BODIES:
        assert result["links"][body]["frames_sent"] > 0, result
    # lab.launch's hold_time ends the launch by itself, cleanly
    try:
        launch.wait(max(5.0, FORMATION_TIMEOUT + 30.0 - (time.monotonic() - start)))
    except subprocess.TimeoutExpired:
        pytest.fail("lab.launch did not end after hold_time:={}\n{}".format(LAUNCH_HOLD, logs()))
    launch_out = pair.log("lab_launch", tail=100000)
    assert launch.returncode == 0, logs()
    assert "auto-starting new master" in launch_out and MASTER_URI in launch_out, logs()
    held = re.search(r"formation held for ([0-9.]+) s, t_bar ([0-9.]+) s; collisions 0",
                     launch_out)
    assert held and float(held.group(1)) >= LAUNCH_HOLD, logs()
    # the stub's sockets crossed: three command links from the station, commands used
    assert pair.stop(stub) == 0, logs()
    stub_out = pair.log("stub", tail=100000)
    assert "commands on tcp {}:{}, mocap to udp {}:{}".format(
        ROBOTS_IP, COMMAND_PORT, STATION_IP, MOCAP_PORT) in stub_out, stub_out
    assert len(re.findall(r"link from {}:\d+".format(re.escape(STATION_IP)), stub_out)) >= 3, \
        stub_out
    assert not re.search(r"link from (?!{})".format(re.escape(STATION_IP)), stub_out), stub_out
    stats = re.search(r"links (\d+) opened\b.*?\bframes (\d+) used, (\d+) rejected",
                      stub_out)
    assert stats and int(stats.group(1)) >= 3 and int(stats.group(2)) > 100, stub_out
    assert int(stats.group(3)) == 0, stub_out
    # every command frame that crossed was signed with the fleet's key, none refused
    assert "stub: signed link (HMAC-SHA256, unsigned frames refused)" in stub_out, stub_out
    signed = re.search(r"stub: command links: signed (\d+) accepted, (\d+) unsigned accepted, "
                       r"refused (\d+) ", stub_out)
    assert signed and int(signed.group(1)) > 100 and signed.group(2) == "0" and \
        signed.group(3) == "0", stub_out
    print("multihost: formation held {:.1f} s seen from {} {:.1f} s after the start (t_bar "
          "{:.2f} s from the first command; monitor's t_bar {} s); wall {:.1f} s".format(
              HOLD, ROBOTS_IP, result["reached_at"] - t0, t_bar, held.group(2),
              time.monotonic() - start))
