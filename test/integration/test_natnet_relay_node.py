"""The relay node against a NatNet server, with the issue's own command line:

    rosrun airground_formation mocap_relay _source:=natnet _server:=127.0.0.1
        _command_port:=P1 _data_port:=P2 _multicast_group:="" _up_axis:=y
        _bodies_map:="{SomeName: drone}"

The server here is not the package's: it answers NAT_CONNECT and NAT_REQUEST_MODELDEF and
streams NAT_FRAMEOFDATA with datagrams written field by field from the SDK's layouts
(test/unit/test_natnet.py's builders), NatNet 3.1, unicast to P2. Its one rigid body is
named SomeName (streaming ID 7) at Motive (x, y, z) = (0.5, 1.2, -0.3), Y up; the relay must
publish /vrpn_client_node/drone/pose at world (x, -z, y) = (0.5, 0.3, 1.2) (REP 103, z up),
and the transform world -> drone on /tf."""

import csv
import io
import os
import socket
import subprocess
import sys
import threading
import time

from airground_formation.ports import free_port

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, os.path.join(os.path.dirname(HERE), "unit"))

from test_natnet import cstr, f32, f64, i32, packet, rb_desc, u16, u32, u64  # noqa: E402

V = (3, 1)
MOTIVE = (0.5, 1.2, -0.3)
WORLD = (0.5, 0.3, 1.2)


def server_info():
    """NAT_SERVERINFO, the SDK's sSender (char[256] name, u8[4] version, u8[4] NatNet
    version)."""
    name = b"Motive".ljust(256, b"\0")
    return packet(1, name + bytes((2, 3, 0, 0)) + bytes(V + (0, 0)))


def model_def():
    body = rb_desc(V, "SomeName", 7, -1, (0.0, 0.0, 0.0), [])
    return packet(5, i32(1) + i32(1) + body)


def frame(number, timestamp):
    p = i32(number)
    p += i32(0)                       # marker sets
    p += i32(0)                       # legacy unlabelled markers
    p += i32(1) + i32(7) + f32(*MOTIVE) + f32(0.0, 0.0, 0.0, 1.0) + f32(0.0005) + u16(0x01)
    p += i32(0)                       # skeletons
    p += i32(0)                       # labelled markers
    p += i32(0)                       # force plates
    p += i32(0)                       # devices
    p += u32(0, 0) + f64(timestamp) + u64(0, 0, 0) + u16(0) + i32(0)
    return packet(7, p)


class FakeMotive:
    """Answers the command channel, streams frames at 100 Hz to the client's data port."""

    def __init__(self, data_port):
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sock.bind(("127.0.0.1", 0))
        self.sock.settimeout(0.01)
        self.port = self.sock.getsockname()[1]
        self.data_port = data_port
        self.requests = []
        self.stop = threading.Event()
        self.thread = threading.Thread(target=self.run, daemon=True)
        self.thread.start()

    def run(self):
        number, t0 = 0, time.monotonic()
        while not self.stop.is_set():
            try:
                data, peer = self.sock.recvfrom(2048)
            except socket.timeout:
                data = None
            if data and len(data) >= 4:
                mid = int.from_bytes(data[:2], "little")
                self.requests.append(mid)
                if mid == 0:
                    self.sock.sendto(server_info(), peer)
                elif mid == 4:
                    self.sock.sendto(model_def(), peer)
            number += 1
            # the frame's timestamp is Motive's: seconds since it started, on its clock
            self.sock.sendto(frame(number, time.monotonic() - t0),
                             ("127.0.0.1", self.data_port))

    def close(self):
        self.stop.set()
        self.thread.join(5.0)
        self.sock.close()


def _stop(proc):
    if proc.poll() is None:
        proc.terminate()
        try:
            proc.wait(timeout=15)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait()


def test_the_issues_rosrun_command_publishes_the_mapped_converted_pose(ros_env, tmp_path):
    env = dict(ros_env)
    env["ROS_MASTER_URI"] = "http://127.0.0.1:{}".format(free_port())
    data_port = free_port("udp")
    motive = FakeMotive(data_port)
    procs = []
    try:
        procs.append(subprocess.Popen(["roscore", "-p", env["ROS_MASTER_URI"].rsplit(":", 1)[1]],
                                      env=env, stdout=subprocess.DEVNULL,
                                      stderr=subprocess.DEVNULL))
        deadline = time.monotonic() + 60.0   # the master up before the node sets params
        while subprocess.run(["rostopic", "list"], env=env, stdout=subprocess.DEVNULL,
                             stderr=subprocess.DEVNULL).returncode != 0:
            assert time.monotonic() < deadline, "roscore did not come up"
            time.sleep(0.2)
        line = ("rosrun airground_formation mocap_relay _source:=natnet _server:=127.0.0.1 "
                "_command_port:={} _data_port:={} _multicast_group:=\"\" _up_axis:=y "
                "_bodies_map:=\"{{SomeName: drone}}\"").format(motive.port, data_port)
        log = open(str(tmp_path / "relay.log"), "w")
        procs.append(subprocess.Popen(["bash", "-c", line], env=env, stdout=log,
                                      stderr=subprocess.STDOUT))
        out = {}
        for topic, n in (("/vrpn_client_node/drone/pose", 3), ("/tf", 3)):
            deadline = time.monotonic() + 60.0
            while time.monotonic() < deadline:
                proc = subprocess.run(["rostopic", "echo", "-p", "-n", str(n), topic], env=env,
                                      stdout=subprocess.PIPE, stderr=subprocess.DEVNULL,
                                      universal_newlines=True, timeout=60)
                text = proc.stdout[proc.stdout.find("%time"):]   # after any warning line
                if proc.returncode == 0 and "%time" in proc.stdout and text.count("\n") > n:
                    out[topic] = list(csv.DictReader(io.StringIO(text)))
                    break
            assert topic in out, (topic, (tmp_path / "relay.log").read_text()[-3000:])
    finally:
        for proc in reversed(procs):
            _stop(proc)
        motive.close()
    assert 0 in motive.requests and 4 in motive.requests, motive.requests
    for row in out["/vrpn_client_node/drone/pose"]:
        got = tuple(float(row["field.pose.position." + a]) for a in "xyz")
        assert all(abs(g - w) < 1e-6 for g, w in zip(got, WORLD)), got   # float32 on the wire
        assert row["field.header.frame_id"] == "world"
    for row in out["/tf"]:
        assert row["field.transforms0.child_frame_id"] == "drone", row
        got = tuple(float(row["field.transforms0.transform.translation." + a]) for a in "xyz")
        assert all(abs(g - w) < 1e-6 for g, w in zip(got, WORLD)), got
