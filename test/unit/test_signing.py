"""Signed command links (docs/protocol.md, "Signed frames"), over real sockets on 127.0.0.1.

An attacker who knows the format but not the key moves no robot: a station with another
key, a recording replayed on the same connection, on a new one and after a restart of the
driver, a truncated signature, a rewound timestamp and the old unsigned frames are each
refused, counted by reason, close their connection and leave the motors (the JetBot
driver's fake back end) and the stub's bodies at rest; the station holding the key drives
them. The signed-frame parser is fuzzed; key files are checked for their mode.
"""

import io
import json
import os
import random
import socket
import stat
import time
import zlib

import pytest

from airground_formation import cli
from airground_formation.robot.backends import FakeBackend, JsonLines
from airground_formation.robot.jetbot import JetbotDriver, unicycle_server
from airground_formation.robot.kinematics import DriveGeometry
from airground_formation.station import protocol as p
from airground_formation.station import signing
from airground_formation.station.links import RobotLink
from airground_formation.stub.build import StubOptions, build_stub

KEY = bytes(range(32))
OTHER = bytes(range(100, 132))
DEADLINE = 10.0
N_FUZZ = 100000


# --- a station (or an attacker) on a raw socket --------------------------------------------
class Peer:
    """A raw client: reads the server's CHALLENGE, signs with ``key`` (None: unsigned)."""

    def __init__(self, port, key=KEY, pump=None):
        self.sock = socket.create_connection(("127.0.0.1", port), timeout=DEADLINE)
        self.pump = pump        # serves the server while we wait for it
        self.key = key
        self.session = None
        self.seq = 0

    def challenge(self):
        """The server's CHALLENGE frame (checked with our key) and our session on its nonce."""
        decoder = p.StreamDecoder()
        self.sock.setblocking(False)
        deadline = time.monotonic() + DEADLINE
        while time.monotonic() < deadline:
            if self.pump is not None:
                self.pump()
            try:
                data = self.sock.recv(4096)
            except BlockingIOError:
                continue
            frames = decoder.feed(data)
            if frames:
                frame = frames[0]
                assert frame.type == p.FrameType.CHALLENGE and frame.sig is not None
                auth = signing.Auth(self.key if self.key is not None else KEY)
                self.session = auth.session("client", signing.decode_challenge(frame))
                return frame
        raise AssertionError("no CHALLENGE within {} s".format(DEADLINE))

    def frame(self, raw):
        """``raw`` (an unsigned frame) as this peer sends it."""
        if self.key is None:
            return raw
        return self.session.sign(raw)

    def next_seq(self):
        self.seq += 1
        return self.seq

    def hello(self, body="g1"):
        return self.frame(p.encode_hello(self.next_seq(), body))

    def twist(self, v=0.2, omega=0.1):
        return self.frame(p.encode_twist(self.next_seq(), p.Twist(1.0, v, omega)))

    def send(self, data):
        self.sock.sendall(data)

    def closed_by_server(self):
        """True once the server has closed this connection (polled with the pump)."""
        deadline = time.monotonic() + DEADLINE
        while time.monotonic() < deadline:
            if self.pump is not None:
                self.pump()
            try:
                if self.sock.recv(4096) == b"":
                    return True
            except BlockingIOError:
                continue
            except ConnectionResetError:
                return True
        return False

    def close(self):
        self.sock.close()


def _until(pump, cond, what):
    deadline = time.monotonic() + DEADLINE
    while time.monotonic() < deadline:
        pump()
        if cond():
            return
    raise AssertionError("{} within {} s".format(what, DEADLINE))


def _resign(frame_bytes, key, nonce, timestamp, sig_size=p.SIG_SIZE,
            direction=signing.CLIENT_TO_SERVER):
    """A frame (signed or not) signed again with an explicit timestamp and signature size."""
    length = frame_bytes[8] | frame_bytes[9] << 8
    unsigned = p.encode(p.FrameType(frame_bytes[3]),
                        int.from_bytes(frame_bytes[4:8], "little"),
                        bytes(frame_bytes[10:10 + length]))
    return signing.sign_frame(unsigned, key, direction, nonce, signing.LINK_STATION, timestamp,
                              sig_size)


# --- the JetBot driver with its fake back end ----------------------------------------------
class Robot:
    """A JetBot driver (fake back end, motor commands recorded) behind a signed LinkServer,
    stepped by the test (its loop's dispatch and watchdog, without the loop's thread)."""

    def __init__(self, auth, port=0):
        self.geometry = DriveGeometry()
        self.out = io.StringIO()
        self.server = unicycle_server("g1", "127.0.0.1", port, auth=auth)
        self.driver = JetbotDriver(self.server, FakeBackend(self.geometry, JsonLines(self.out)),
                                   self.geometry, watchdog=5.0, status_stream=io.StringIO())
        self.port = self.server.port
        self.ups = 0

    def pump(self):
        events = self.server.poll(0.005)
        self.ups += sum(1 for e in events if e.kind == "up")
        self.driver._dispatch(events, time.monotonic())

    def motors(self):
        return [json.loads(line) for line in self.out.getvalue().splitlines()]

    def moved(self):
        return any(m["left"] != 0.0 or m["right"] != 0.0 for m in self.motors())

    def close(self):
        self.driver._dispatch(self.server.close(), time.monotonic())


@pytest.fixture
def robot():
    r = Robot(signing.Auth(KEY))
    yield r
    r.close()


def _refused(robot, peer, reason, data):
    """``data`` sent on ``peer``: refused for ``reason``, counted, the connection closed."""
    before = getattr(robot.server.auth.counters, reason)
    commands = robot.server.counters.commands
    peer.send(data)
    assert peer.closed_by_server(), "the connection stays open after a {} frame".format(reason)
    assert getattr(robot.server.auth.counters, reason) == before + 1
    assert robot.server.counters.commands == commands   # nothing reached the driver


def test_the_station_with_the_key_drives_the_motors(robot):
    peer = Peer(robot.port, pump=robot.pump)
    frame = peer.challenge()
    assert len(frame.sig.mac) == p.SIG_SIZE
    peer.send(peer.hello() + peer.twist(0.2, 0.1))
    _until(robot.pump, robot.moved, "the motors move")
    c = robot.server.auth.counters
    assert (c.signed, c.refused, c.insecure) == (2, 0, 0)
    assert robot.ups == 1
    peer.close()


def test_another_key_moves_no_motor(robot):
    peer = Peer(robot.port, key=OTHER, pump=robot.pump)
    peer.challenge()
    _refused(robot, peer, "bad_signature", peer.hello() + peer.twist())
    assert robot.ups == 0 and not robot.moved()


def test_a_replay_on_the_same_connection_is_refused(robot):
    peer = Peer(robot.port, pump=robot.pump)
    peer.challenge()
    hello = peer.hello()
    twist = peer.twist(0.2, 0.0)
    peer.send(hello + twist)
    _until(robot.pump, lambda: robot.server.counters.commands == 1, "the first TWIST")
    _refused(robot, peer, "replay", twist)
    # the driving link closed: the motors are stopped, not driven by the replay
    assert robot.motors()[-1] == {"t": robot.motors()[-1]["t"], "left": 0.0, "right": 0.0}


def test_a_rewound_timestamp_is_refused(robot):
    peer = Peer(robot.port, pump=robot.pump)
    peer.challenge()
    nonce = peer.session.nonce
    hello = _resign(p.encode_hello(1, "g1"), KEY, nonce, 2000000)
    first = _resign(p.encode_twist(2, p.Twist(1.0, 0.0, 0.0)), KEY, nonce, 2000001)
    peer.send(hello + first)
    _until(robot.pump, lambda: robot.server.counters.commands == 1, "the first TWIST")
    # a newer sequence number, a validly signed frame, but an older timestamp
    _refused(robot, peer, "rewound",
             _resign(p.encode_twist(3, p.Twist(1.0, 0.3, 0.0)), KEY, nonce, 1999999))
    assert not robot.moved()


def test_a_recording_replayed_on_a_new_connection_is_refused(robot):
    station = Peer(robot.port, pump=robot.pump)
    station.challenge()
    recording = station.hello() + station.twist(0.3, 0.0)
    station.close()          # not sent: a capture of what the station would have said
    attacker = Peer(robot.port, key=None, pump=robot.pump)
    attacker.challenge()
    _refused(robot, attacker, "bad_signature", recording)
    assert robot.ups == 0 and not robot.moved()


def test_a_recording_replayed_after_a_restart_of_the_driver_is_refused():
    first = Robot(signing.Auth(KEY))
    port = first.port
    station = Peer(port, pump=first.pump)
    station.challenge()
    recording = station.hello() + station.twist(0.3, 0.0)
    station.send(recording)
    _until(first.pump, first.moved, "the motors move in the first run")
    station.close()
    first.close()
    second = Robot(signing.Auth(KEY), port=port)   # the driver restarted, on the same port
    try:
        attacker = Peer(port, key=None, pump=second.pump)
        attacker.challenge()
        _refused(second, attacker, "bad_signature", recording)
        assert second.ups == 0 and not second.moved()
        # the station itself connects again and drives (a restart locks nobody out)
        station = Peer(port, pump=second.pump)
        station.challenge()
        station.send(station.hello() + station.twist(0.2, 0.0))
        _until(second.pump, second.moved, "the motors move after the restart")
    finally:
        second.close()


def test_the_robots_own_challenge_sent_back_is_refused(robot):
    """A reflection: the robot's signed CHALLENGE carries the robot's direction byte."""
    peer = Peer(robot.port, key=None, pump=robot.pump)
    frame = peer.challenge()
    _refused(robot, peer, "bad_signature", frame.sig.signed + frame.sig.mac + p.CRC.pack(
        zlib.crc32(frame.sig.signed[2:] + frame.sig.mac) & 0xFFFFFFFF))
    assert robot.ups == 0


@pytest.mark.parametrize("size", [0, 4, 5, 7, 32])
def test_a_signature_of_another_length_is_refused(robot, size):
    peer = Peer(robot.port, pump=robot.pump)
    peer.challenge()
    hello = _resign(p.encode_hello(1, "g1"), KEY, peer.session.nonce, signing.now_stamp(),
                    sig_size=size)
    _refused(robot, peer, "truncated", hello)
    assert robot.ups == 0


def test_unsigned_frames_of_the_old_format_are_refused(robot):
    peer = Peer(robot.port, key=None, pump=robot.pump)
    peer.challenge()
    _refused(robot, peer, "unsigned", p.encode_hello(1, "g1") + p.encode_twist(
        2, p.Twist(1.0, 0.3, 0.0)))
    assert robot.ups == 0 and not robot.moved()


def test_insecure_takes_unsigned_frames_and_still_refuses_another_key():
    r = Robot(signing.Auth(KEY, insecure=True))
    try:
        old = Peer(r.port, key=None, pump=r.pump)
        old.challenge()     # an old peer reads it as nothing and goes on
        old.send(p.encode_hello(1, "g1") + p.encode_twist(2, p.Twist(1.0, 0.2, 0.0)))
        _until(r.pump, r.moved, "the motors move for an old peer under --insecure")
        assert r.server.auth.counters.insecure == 2
        old.close()
        forger = Peer(r.port, key=OTHER, pump=r.pump)
        forger.challenge()
        _refused(r, forger, "bad_signature", forger.hello())
    finally:
        r.close()


def test_a_peer_without_a_key_refuses_signed_frames():
    r = Robot(signing.Auth(None))
    try:
        peer = socket.create_connection(("127.0.0.1", r.port), timeout=DEADLINE)
        peer.setblocking(False)
        frame = signing.sign_frame(p.encode_hello(1, "g1"), KEY, signing.CLIENT_TO_SERVER,
                                   bytes(16), signing.LINK_STATION, signing.now_stamp())
        peer.sendall(frame)
        _until(r.pump, lambda: r.server.auth.counters.no_key == 1, "the no-key refusal")
        assert r.ups == 0
        peer.close()
    finally:
        r.close()


# --- the bridge's end (RobotLink) against the stub -----------------------------------------
def _stub(auth):
    return build_stub(StubOptions({"drone": (0.0, 0.0), "g1": (1.0, 0.0, 0.0)},
                                  command_port=0, mocap_addr=("127.0.0.1", 9), auth=auth))


def _drive(stub, link, seconds=DEADLINE, until=lambda: False):
    deadline = time.monotonic() + seconds
    while time.monotonic() < deadline and not until():
        link.poll()
        stub.server._serve(0.005)
        stub.server._expire()


def test_the_bridge_link_with_the_key_drives_the_stub():
    stub = _stub(signing.Auth(KEY))
    link = RobotLink("g1", "127.0.0.1", stub.server.port, auth=signing.Auth(KEY))
    try:
        _drive(stub, link, until=lambda: link.connected)
        assert link.connected and link.session.nonce != b""
        g1 = stub.world.unicycles["g1"]
        _drive(stub, link, until=lambda: link.send_twist(1.0, 0.25, 0.0) and g1.v == 0.25)
        assert g1.v == 0.25
        assert stub.server.auth.counters.refused == 0 and link.auth.counters.signed == 1
    finally:
        link.close()
        stub.server.close()


def test_a_bridge_with_another_key_is_refused_and_the_stub_stays_at_rest():
    stub = _stub(signing.Auth(KEY))
    link = RobotLink("g1", "127.0.0.1", stub.server.port, auth=signing.Auth(OTHER),
                     min_backoff=0.01, max_backoff=0.01)
    try:
        _drive(stub, link, until=lambda: link.counters.refused >= 2)
        assert not link.connected and link.counters.connects == 0
        assert "bad signature" in link.last_refusal
        assert link.auth.counters.bad_signature >= 2
        assert stub.world.unicycles["g1"].v == 0.0
    finally:
        link.close()
        stub.server.close()


def test_a_bridge_with_a_key_waits_for_a_challenge_a_keyless_stub_never_sends():
    stub = _stub(None)
    link = RobotLink("g1", "127.0.0.1", stub.server.port, auth=signing.Auth(KEY),
                     challenge_timeout=0.2, min_backoff=0.01, max_backoff=0.01)
    try:
        _drive(stub, link, until=lambda: link.counters.no_challenge >= 1)
        assert link.counters.no_challenge >= 1 and link.counters.connects == 0
        assert "no CHALLENGE" in link.last_refusal
    finally:
        link.close()
        stub.server.close()


def test_a_keyless_bridge_is_refused_by_a_signed_stub():
    stub = _stub(signing.Auth(KEY))
    link = RobotLink("g1", "127.0.0.1", stub.server.port, min_backoff=0.01, max_backoff=0.01)
    try:
        _drive(stub, link, until=lambda: stub.server.auth.counters.unsigned >= 1)
        assert stub.server.auth.counters.unsigned >= 1
        assert not any(l.body for l in stub.server.links.values())
        assert stub.world.unicycles["g1"].v == 0.0
    finally:
        link.close()
        stub.server.close()


# --- the signed-frame parser, fuzzed -------------------------------------------------------
def _signed_frames(rng, session):
    kinds = [lambda s: p.encode_hello(s, rng.choice(["g1", "g2", "drone"])),
             lambda s: p.encode_twist(s, p.Twist(rng.random(), rng.random(), rng.random())),
             lambda s: p.encode_keepalive(s, rng.random())]
    return [session.sign(rng.choice(kinds)(i)) for i in range(1, 200)]


def test_fuzz_no_mutated_signed_frame_is_accepted():
    """N_FUZZ mutations of valid signed frames (a flipped byte or bit, a truncation, bytes
    added, a timestamp, link id or signature length changed with the CRC fixed): the
    datagram decoder raises only FrameError, and whatever parses is refused by the check;
    the unmutated frames all pass."""
    rng = random.Random(31)
    nonce = bytes(rng.randrange(256) for _ in range(16))
    sender = signing.Auth(KEY).session("client", nonce)
    frames = _signed_frames(rng, sender)
    receiver = signing.Auth(KEY).session("server", nonce)
    for f in frames:
        assert receiver.check(p.decode(f)) is None
    parsed = refused = raised = 0
    for _ in range(N_FUZZ):
        f = bytearray(rng.choice(frames))
        how = rng.randrange(5)
        if how == 0:
            f[rng.randrange(len(f))] ^= 1 << rng.randrange(8)
        elif how == 1:
            del f[rng.randrange(1, len(f)):]
        elif how == 2:
            f[rng.randrange(len(f))] = rng.randrange(256)
        elif how == 3:
            f += bytes(rng.randrange(256) for _ in range(rng.randrange(1, 8)))
        else:   # a field of the signed part changed and the CRC made right again
            length = f[8] | f[9] << 8
            at = rng.choice([10 + length, 11 + length + rng.randrange(6), 17 + length,
                             rng.randrange(3, 10), 10 + rng.randrange(max(1, length))])
            f[at] = (f[at] + rng.randrange(1, 256)) & 0xFF
            if f[2] == p.VERSION_SIGNED and len(f) == 10 + length + 8 + f[17 + length] + 4:
                f[-4:] = p.CRC.pack(zlib.crc32(bytes(f[2:-4])) & 0xFFFFFFFF)
        if bytes(f) in frames:
            continue    # a mutation that changed nothing (a byte set to its own value)
        check = signing.Auth(KEY).session("server", nonce)
        try:
            frame = p.decode(bytes(f))
        except p.FrameError:
            raised += 1
            continue
        parsed += 1
        assert check.check(frame) is not None, bytes(f).hex()
        refused += 1
    assert parsed + raised >= 0.99 * N_FUZZ and parsed == refused
    assert parsed > 1000 and raised > 1000


def test_fuzz_the_stream_decoder_on_signed_frames_in_pieces():
    """Signed frames with garbage and mutated frames between them, fed in random pieces:
    every valid one comes out in order and checks; nothing mutated passes the check."""
    rng = random.Random(7)
    nonce = bytes(16)
    frames = _signed_frames(rng, signing.Auth(KEY).session("client", nonce))
    stream, want = bytearray(), []
    for f in frames:
        stream += f
        want.append(f)
        junk = bytearray(rng.choice(frames))
        junk[rng.randrange(10, len(junk))] ^= 0xFF
        stream += junk if rng.random() < 0.5 else bytes(rng.randrange(256) for _ in range(5))
    decoder = p.StreamDecoder()
    receiver = signing.Auth(KEY).session("server", nonce)
    got, at = [], 0
    while at < len(stream):
        n = rng.randrange(1, 64)
        got += decoder.feed(bytes(stream[at:at + n]))
        at += n
    accepted = [f for f in got if receiver.check(f) is None]
    assert [f.sig.signed for f in accepted] == [p.decode(w).sig.signed for w in want]
    assert decoder.rejected > 0


# --- keys -----------------------------------------------------------------------------------
def test_keygen_writes_a_0600_key_and_refuses_to_overwrite(tmp_path, capsys):
    path = str(tmp_path / "fleet.key")
    assert cli.main(["keygen", "--out", path]) == 0
    assert stat.S_IMODE(os.stat(path).st_mode) == 0o600
    key = signing.load_key(path)
    assert len(key) == 32
    assert cli.main(["keygen", "--out", path]) == 2
    assert "exists" in capsys.readouterr().err and signing.load_key(path) == key
    os.chmod(path, 0o644)
    assert cli.main(["keygen", "--out", path, "--force"]) == 0
    assert stat.S_IMODE(os.stat(path).st_mode) == 0o600 and signing.load_key(path) != key


@pytest.mark.parametrize("mode", [0o644, 0o640, 0o604, 0o666])
def test_a_key_file_others_can_read_is_refused_naming_it_and_its_mode(tmp_path, mode):
    path = str(tmp_path / "k")
    signing.write_key(path)
    os.chmod(path, mode)
    with pytest.raises(signing.KeyFileError) as err:
        signing.load_key(path)
    assert path in str(err.value) and "{:04o}".format(mode) in str(err.value)


@pytest.mark.parametrize("content", [b"", b"zz" * 32, b"ab" * 31, b"ab" * 33, b"\xff" * 64])
def test_a_key_file_that_is_not_a_key_is_refused(tmp_path, content):
    path = str(tmp_path / "k")
    fd = os.open(path, os.O_WRONLY | os.O_CREAT, 0o600)
    os.write(fd, content)
    os.close(fd)
    with pytest.raises(signing.KeyFileError) as err:
        signing.load_key(path)
    assert path in str(err.value)


def test_the_commands_refuse_a_readable_key_file_with_status_2(tmp_path, capsys):
    path = str(tmp_path / "k")
    signing.write_key(path)
    os.chmod(path, 0o644)
    for argv in (["jetbot", "--listen", "127.0.0.1:0", "--key-file", path],
                 ["drone-link", "--listen", "127.0.0.1:0", "--key-file", path],
                 ["stub", "--scenario", "triangle_top", "--command-port", "0", "--key-file",
                  path]):
        assert cli.main(argv) == 2, argv
        err = capsys.readouterr().err
        assert path in err and "0644" in err, (argv, err)
    assert cli.main(["jetbot", "--listen", "127.0.0.1:0", "--key-file",
                     str(tmp_path / "missing")]) == 2
    assert "missing" in capsys.readouterr().err


def test_a_peer_with_neither_key_nor_insecure_is_refused_naming_both(tmp_path):
    """auth_from, what the peers' command lines and the bridge start with: no key and no
    --insecure is no longer an unsigned start but a refusal; --insecure alone is the
    unsigned end that takes unsigned frames; a key alone refuses them."""
    for key_file in (None, ""):
        with pytest.raises(signing.MissingKeyError) as err:
            signing.auth_from(key_file, False)
        assert str(err.value).startswith("neither --key-file nor --insecure: ")
        assert err.value.exit_status == 2 and isinstance(err.value, signing.KeyFileError)
    with pytest.raises(signing.MissingKeyError) as err:
        signing.auth_from("", False, key_option="~key_file", insecure_option="~insecure")
    assert str(err.value).startswith("neither ~key_file nor ~insecure: ")
    unsigned = signing.auth_from(None, True)
    assert unsigned.key is None and unsigned.insecure and not unsigned.signing
    assert signing.describe(unsigned).startswith("WARNING: no key file, --insecure")
    path = str(tmp_path / "k")
    signing.write_key(path)
    signed = signing.auth_from(path)
    assert signed.key == signing.load_key(path) and not signed.insecure
    assert signing.describe(signed) == "signed link (HMAC-SHA256, unsigned frames refused)"
    both = signing.auth_from(path, True)
    assert both.key == signed.key and both.insecure
    assert signing.describe(both).startswith("WARNING: signed link, but --insecure")
    with pytest.raises(signing.KeyFileError) as err:
        signing.auth_from(str(tmp_path / "missing"), True)
    assert "keygen --out {}".format(tmp_path / "missing") in str(err.value)


def test_the_live_runs_key_is_one_the_peers_take(tmp_path):
    """live/runs.py writes its runs' key itself (the live layer may not import this one):
    the same format and mode as keygen's, a new key each time."""
    from airground_formation.live.runs import links_key
    first = signing.load_key(links_key(str(tmp_path)))
    path = links_key(str(tmp_path))
    assert stat.S_IMODE(os.stat(path).st_mode) == 0o600
    assert len(signing.load_key(path)) == signing.KEY_SIZE and signing.load_key(path) != first


def test_the_timestamp_follows_the_wall_clock_and_never_goes_back():
    t = [1000.0]
    session = signing.Session(signing.Auth(KEY), "client", bytes(16), clock=lambda: t[0])
    first = session.stamp()
    assert first == 100000000
    t[0] = 999.0     # the clock stepped back: the stamps still grow
    assert session.stamp() == first + 1
    t[0] = 2000.0
    assert session.stamp() == 200000000
