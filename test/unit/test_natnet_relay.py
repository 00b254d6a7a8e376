"""The stub playing Motive and the relay's NatNet client over real UDP on 127.0.0.1: for
each NatNet version, unicast and multicast on the loopback; a blackout streams the body
untracked, so the relay has no fresh pose of it; garbage on the stub's command port and on
the client's sockets. Ports are free ones picked by the system."""

import math
import random
import socket
import struct
import threading
import time

import pytest

from airground_formation import cli
from airground_formation import natnet as nn
from airground_formation.ports import free_port
from airground_formation.station.natnet_client import NatNetClient
from airground_formation.station.relay import RelayCore
from airground_formation.station.tracking import PoseLimits
from airground_formation.stub.build import NatNetOptions, StubOptions, build_stub
from airground_formation.stub.natnet_server import RIGID_BODY_IDS, NatNetServer
from airground_formation.stub.world import StubConfig, StubWorld

VERSIONS = ["3.0", "3.1", "4.0", "4.1", "4.2"]
GROUP = "239.255.42.99"
STARTS = {"drone": (0.5, 1.0, 0.0), "g1": (1.0, 2.0, 0.3), "g2": (-1.0, -1.5, -0.2)}


def multicast_on_loopback():
    """'' when a datagram sent to GROUP with IP_MULTICAST_IF 127.0.0.1 reaches a socket
    that joined GROUP on 127.0.0.1, else why not."""
    r = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    try:
        r.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        r.bind((GROUP, 0))
        r.setsockopt(socket.IPPROTO_IP, socket.IP_ADD_MEMBERSHIP,
                     struct.pack("4s4s", socket.inet_aton(GROUP), socket.inet_aton("127.0.0.1")))
        s.setsockopt(socket.IPPROTO_IP, socket.IP_MULTICAST_IF, socket.inet_aton("127.0.0.1"))
        s.setsockopt(socket.IPPROTO_IP, socket.IP_MULTICAST_LOOP, 1)
        s.sendto(b"probe", (GROUP, r.getsockname()[1]))
        r.settimeout(1.0)
        return "" if r.recv(16) == b"probe" else "a different datagram arrived"
    except OSError as exc:
        return "multicast on the loopback does not work here: {}".format(exc)
    finally:
        r.close()
        s.close()


class Rig:
    """A stub (world, StubServer with its NatNet server, in a thread) and a client."""

    def __init__(self, version="3.1", multicast="", up_axis="y", duration=1.5, config=None,
                 bodies_map=None, **client_kw):
        cfg = config or StubConfig(mocap_noise=0.0, mocap_heading_noise=0.0,
                                   stream_untracked=True)
        data_port = free_port("udp")
        stub = build_stub(StubOptions(
            STARTS, cfg, command_port=0, mocap_addr=("127.0.0.1", free_port("udp")),
            natnet=NatNetOptions(version, command_port=0, data_port=data_port,
                                 multicast=multicast, up_axis=up_axis)))
        self.world, self.natnet, self.server = stub.world, stub.natnet, stub.server
        self.client = NatNetClient("127.0.0.1", self.natnet.port, data_port, multicast,
                                   up_axis=up_axis, bodies_map=bodies_map,
                                   request_period=0.1, **client_kw)
        # room for the whole run's frames, should this thread read none of them until the
        # end (the system caps it at net.core.rmem_max)
        self.client.data.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 1 << 22)
        self.thread = threading.Thread(target=self.server.run, kwargs={"duration": duration})

    def handshake(self, wall_limit=30.0):
        """Connect the client and get the model def before the world runs: the test thread
        serves the stub's command port itself, so the stream reaches the client from the
        world's first sample on, however late this thread is scheduled."""
        deadline = time.monotonic() + wall_limit
        while self.client.server_info is None or self.client.names is None:
            assert time.monotonic() < deadline, "the client did not connect"
            self.natnet.poll()
            assert self.client.receive(0.01) == []   # nothing streams yet
        assert self.world.time == 0.0 and self.natnet.counters.frames_sent == 0

    def run(self, on_items=None, wall_limit=30.0):
        """Connect, then run the stub to its end; the client's poses as (world time at
        receipt, pose)."""
        got = []
        self.handshake(wall_limit)
        self.thread.start()
        t0 = time.monotonic()
        try:
            while self.thread.is_alive() and time.monotonic() - t0 < wall_limit:
                for pose in self.client.receive(0.02):
                    got.append((self.world.time, pose))
            for pose in self.client.receive(0.1):   # the last frames
                got.append((self.world.time, pose))
        finally:
            self.server.stop()
            self.thread.join()
            self.server.close()
            self.client.close()
        return got


@pytest.mark.parametrize("version", VERSIONS)
@pytest.mark.parametrize("mode", ["unicast", "multicast"])
def test_the_stub_streams_and_the_client_reads_each_version(version, mode):
    if mode == "multicast":
        why = multicast_on_loopback()
        if why:
            pytest.skip(why)
    rig = Rig(version, GROUP if mode == "multicast" else "")
    got = rig.run()
    c = rig.client
    assert c.server_info.name == "Motive" and c.version == nn.Version.of(version)
    assert c.names == {RIGID_BODY_IDS[b]: b for b in STARTS}
    assert c.counters.rejected == 0 and c.counters.unmapped == 0
    frames = rig.natnet.counters.frames_sent
    # at 120 Hz for 1.5 s of sim time, to a client connected before the world started
    assert frames >= 1.5 * 120 - 1 and c.counters.frames >= 0.9 * frames
    for name, (x, y, yaw) in STARTS.items():
        poses = [p for _, p in got if p.name == name]
        assert len(poses) >= 0.9 * frames, name
        p = poses[-1]
        z = 1.0 if name == "drone" else 0.0   # the drone hovers at its start
        assert (p.x, p.y, p.z) == pytest.approx((x, y, z), abs=1e-6), name
        assert (p.qz, p.qw) == pytest.approx((math.sin(yaw / 2), math.cos(yaw / 2)), abs=1e-6)
        assert (p.qx, p.qy) == pytest.approx((0.0, 0.0), abs=1e-7)
    stamps = [p.stamp for _, p in got if p.name == "g1"]
    assert all(b > a for a, b in zip(stamps, stamps[1:]))   # capture times, in order
    assert list(rig.natnet.clients) == ["127.0.0.1"]   # the connect's source
    assert rig.natnet.targets() == ([(GROUP, rig.natnet.data_port)] if mode == "multicast"
                                    else [("127.0.0.1", rig.natnet.data_port)])


@pytest.mark.parametrize("up_axis", ["y", "z"])
def test_both_up_axes_give_the_world_pose(up_axis):
    got = Rig("4.1", up_axis=up_axis, duration=0.5).run()
    p = [p for _, p in got if p.name == "g2"][-1]
    assert (p.x, p.y, p.z) == pytest.approx((-1.0, -1.5, 0.0), abs=1e-6)


def test_a_blackout_streams_the_body_untracked_and_the_relay_has_no_fresh_pose():
    cfg = StubConfig(mocap_noise=0.0, mocap_heading_noise=0.0, stream_untracked=True,
                     blackouts=(("g1", 0.6, 1.0),))
    rig = Rig("3.1", config=cfg, duration=1.6)
    got = rig.run()
    g1 = [p.stamp for _, p in got if p.name == "g1"]
    assert g1 and not [t for t in g1 if 0.6 + 1e-9 < t < 1.0 - 1e-9]
    assert [t for t in g1 if t > 1.0] and [t for t in g1 if t < 0.6]
    assert rig.client.counters.untracked["g1"] >= 0.9 * 0.4 * 120
    assert "g2" not in rig.client.counters.untracked
    # the relay's view (stamp: sender, as in simulation): stale through the blackout
    core = RelayCore(list(STARTS), PoseLimits(stale_timeout=0.1), 120.0)
    stale_at = {}
    for _, pose in sorted(got, key=lambda item: item[1].stamp):
        core.pose(pose, pose.stamp)
        stale_at[round(pose.stamp, 4)] = core.tracks["g1"].stale(pose.stamp)
    inside = [s for t, s in stale_at.items() if 0.6 + 0.1 + 0.01 < t < 1.0 - 0.01]
    assert inside and all(inside)
    after = [s for t, s in stale_at.items() if t > 1.05]
    assert after and not any(after)


def test_a_name_map_and_an_id_map_over_udp():
    rig = Rig("4.0", bodies_map={"g1": "g2", RIGID_BODY_IDS["g2"]: "jammer"}, duration=0.5)
    got = rig.run()
    names = {p.name for _, p in got}
    # Motive's g1 feeds g2, ID 3 (Motive's g2) feeds the jammer, the drone by its name;
    # nothing is named or mapped to g1
    assert names == {"drone", "g2", "jammer"}
    last = {p.name: p for _, p in got}
    assert (last["g2"].x, last["jammer"].x) == pytest.approx((1.0, -1.0), abs=1e-6)
    assert rig.client.counters.unmapped == 0


def test_garbage_on_both_sides_is_counted_and_the_stream_goes_on():
    rig = Rig("4.1", duration=1.5)
    rng = random.Random(5)
    junk = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    stop = threading.Event()
    replies = []

    def spray():
        junk.settimeout(0.001)
        while not stop.is_set():
            kind = rng.randrange(4)
            data = bytes(rng.randrange(256) for _ in range(rng.randrange(0, 400)))
            if kind == 1:   # a well-formed request of an unknown id
                data = struct.pack("<HH", rng.choice([2, 6, 7, 42, 999]), 3) + b"abc"
            elif kind == 2:   # a request cut short, or too long
                data = struct.pack("<HH", nn.NAT_ECHOREQUEST, 8) + data[:rng.randrange(12)]
            for target in ((("127.0.0.1", rig.natnet.port)), ("127.0.0.1",
                                                               rig.client.data_port),
                           rig.client.command.getsockname()):
                try:
                    junk.sendto(data, target)
                except OSError:
                    pass
            try:
                replies.append(junk.recv(65536))
            except OSError:
                pass
            time.sleep(0.0005)

    sprayer = threading.Thread(target=spray)
    sprayer.start()
    try:
        got = rig.run()
    finally:
        stop.set()
        sprayer.join()
        junk.close()
    c, s = rig.client.counters, rig.natnet.counters
    assert s.rejected > 50 and s.unrecognized > 20 and c.rejected > 50
    assert any(nn.message_id(r) == nn.NAT_UNRECOGNIZED_REQUEST for r in replies)
    assert rig.client.version == nn.Version(4, 1) and rig.client.names
    assert len([p for _, p in got if p.name == "drone"]) > 100


def test_the_stub_command_port_serves_echo_modeldef_and_is_bounded():
    world = StubWorld(STARTS, StubConfig())
    server = NatNetServer(world.bodies, "4.1", command_port=0, data_port=free_port("udp"))
    peer = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    peer.bind(("127.0.0.1", 0))
    peer.settimeout(1.0)
    try:
        addr = ("127.0.0.1", server.port)
        for _ in range(100):
            peer.sendto(nn.encode_packet(nn.EchoRequest(77)), addr)
        time.sleep(0.1)
        server.poll()
        assert server.counters.requests == 64          # at most 64 per poll
        first = nn.decode_packet(peer.recv(65536))
        assert isinstance(first, nn.EchoResponse) and first.token == 77
        server.poll()
        assert server.counters.requests == 100
        assert server.targets() == []                 # unicast: nobody connected
        peer.sendto(nn.encode_packet(nn.RequestModelDef()) + b"\0", addr)   # the SDK's NUL
        time.sleep(0.05)
        server.poll()
        replies = []
        peer.settimeout(0.2)
        try:
            while True:
                replies.append(peer.recv(65536))
        except socket.timeout:
            pass
        model = nn.decode_packet(replies[-1], "4.1")
        assert [(d.name, d.id) for d in model.rigid_bodies] == [
            ("drone", 1), ("g1", 2), ("g2", 3)]
        assert all(isinstance(nn.decode_packet(r), nn.EchoResponse) and
                   nn.decode_packet(r).token == 77 for r in replies[:-1])
    finally:
        server.close()
        peer.close()


def test_stub_options_default_to_natnet_as_motive():
    args = cli.build_parser().parse_args(["stub", "--scenario", "triangle_top"])
    assert (args.mocap_format, args.natnet_version, args.natnet_command_port,
            args.natnet_data_port, args.multicast, args.up_axis) == (
                "natnet", "3.1", 1510, 1511, False, "y")
    with pytest.raises(SystemExit):
        cli.build_parser().parse_args(["stub", "--scenario", "x", "--natnet-version", "2.9"])
