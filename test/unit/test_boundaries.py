"""Bad input at every socket boundary, over real sockets on 127.0.0.1 (port 0).

* the stub's TCP server: malformed, truncated, oversized and slow (one byte at a time)
  frames on one link are counted and dropped while a valid peer on another link keeps
  its robot moving; a link without HELLO is closed after HELLO_TIMEOUT; clients beyond
  MAX_CLIENTS are refused without harming the others; 10 MB of garbage keep the link's
  decoder buffer within its bound;
* the ground station's MocapReceiver: junk datagrams are counted, valid poses still
  delivered, and an endless flood does not hold receive() past its timeout;
* the bridge's RobotLink: a peer that sends garbage is drained and the link stays up; a
  peer that never reads makes send() fail at once (never block), and the link reconnects.

Waits are on conditions with deadlines; the only fixed pauses pace a deliberately slow
sender or the polling loops.
"""

import random
import select
import socket
import struct
import threading
import time
import zlib

from airground_formation.station import protocol as p
from airground_formation.station.links import MocapReceiver, RobotLink
from airground_formation.station.tracking import PoseFilter, PoseLimits
from airground_formation.station.frame_server import HELLO_TIMEOUT, MAX_CLIENTS
from airground_formation.stub.build import StubOptions, build_stub
from airground_formation.stub.world import StubConfig

from waiting import wait_for


WATCHDOG = 0.5  # s: a valid peer's robot is stopped when its commands lapse this long


def _pause(seconds):
    threading.Event().wait(seconds)




def _serve(rate=1.0):
    """(world, server, thread): the stub of _options in a thread, until _shutdown (rate 1:
    its watchdog counts wall time)."""
    stub = build_stub(_options(rate=rate))
    thread = threading.Thread(target=stub.server.run, daemon=True)
    thread.start()
    return stub.world, stub.server, thread


class _SteppedClock:
    """The stub's wall clock, advanced by the test only (see _Driver.step): simulated time
    follows the test's progress, so a starved test thread leaves no gap in its robot's
    commands, whatever the scheduler does."""

    def __init__(self):
        self.now = 0.0
        self.read = threading.Event()

    def __call__(self):
        self.read.set()
        return self.now


def _serve_stepped():
    """(world, server, thread, clock): the stub of _options in a thread on a _SteppedClock,
    rate 1, until _shutdown. These tests are not about idle links: the idle timeout is an
    hour of that clock."""
    clock = _SteppedClock()
    stub = build_stub(_options(rate=1.0, wall_clock=clock, idle_timeout=3600.0))
    thread = threading.Thread(target=stub.server.run, daemon=True)
    thread.start()
    assert clock.read.wait(30.0), "the stub did not start"   # its start: at 0
    return stub.world, stub.server, thread, clock


def _shutdown(server, thread):
    server.stop()
    thread.join(10.0)
    assert not thread.is_alive(), "the stub's loop did not stop"
    server.close()


#: Extra bodies for the links that fill the stub: one link drives a body (a second HELLO
#: for a body closes the older link), so each filler says HELLO for its own body.
FILLERS = ["f{}".format(k) for k in range(MAX_CLIENTS)]


def _options(**options):
    """The stub of these tests: G1, G2 and the fillers, no mocap noise, commands on a free
    port, mocap to the discard port."""
    starts = {"g1": (0.0, 0.0, 0.0), "g2": (1.0, 0.0, 0.0)}
    starts.update({name: (5.0, float(k), 0.0) for k, name in enumerate(FILLERS)})
    return StubOptions(starts, StubConfig(mocap_noise=0.0, watchdog=WATCHDOG), command_port=0,
                       mocap_addr=("127.0.0.1", 9), **options)


def _client(port):
    sock = socket.create_connection(("127.0.0.1", port), timeout=5.0)
    sock.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
    return sock


def _server_link(server, client):
    """The stub's Link object for a client socket (None once the stub closed it)."""
    name = client.getsockname()
    for link in list(server.links.values()):
        if link.peer == name:
            return link
    return None


def _closed_by_peer(sock, timeout):
    """True when the peer closes ``sock`` (EOF or reset) within ``timeout`` s."""
    deadline = time.monotonic() + timeout
    while True:
        left = deadline - time.monotonic()
        if left <= 0:
            return False
        sock.settimeout(left)
        try:
            if sock.recv(4096) == b"":
                return True
        except socket.timeout:
            return False
        except ConnectionResetError:
            return True


def _watch_for_close(socks, deadline):
    """{sock: when the peer closed it} for those it closed before ``deadline``."""
    closed_at = {}
    while len(closed_at) < len(socks) and time.monotonic() < deadline:
        ready, _, _ = select.select([s for s in socks if s not in closed_at], [], [], 0.05)
        for sock in ready:
            try:
                data = sock.recv(4096)
            except ConnectionResetError:
                data = b""
            if data == b"":
                closed_at[sock] = time.monotonic()
    return closed_at


def _still_open(sock):
    sock.setblocking(False)
    try:
        return sock.recv(1) != b""  # the stub never writes: data here would be a surprise
    except BlockingIOError:
        return True
    except OSError:
        return False
    finally:
        sock.settimeout(5.0)


def _forge(ftype, payload, seq, version=p.VERSION):
    body = struct.pack("<BBIH", version, ftype, seq, len(payload)) + payload
    return p.MAGIC + body + struct.pack("<I", zlib.crc32(body) & 0xFFFFFFFF)


def _random_bytes(rng, n):
    return rng.getrandbits(8 * n).to_bytes(n, "little")


def _slowly(sock, data, pause=0.002):
    """One byte per segment, with pauses: a slow or dribbling peer."""
    for i in range(len(data)):
        sock.sendall(data[i:i + 1])
        _pause(pause)


class _RecordingBuffer(bytearray):
    """A decoder buffer that records the largest size it reaches."""

    peak = 0

    def extend(self, data):
        super().extend(data)
        self.peak = max(self.peak, len(self))


class _Driver:
    """A valid bridge link commanding a unicycle from the test thread. With a
    _SteppedClock, each step sends a command, advances the stub's clock by STEP and waits
    until the stub has stepped there: no more than STEP and a physics step of simulated
    time pass between two commands (the stub reads a command before it steps past it)."""

    STEP = 0.005

    def __init__(self, world, body, port, v=0.3, clock=None):
        self.world, self.body, self.v, self.clock = world, body, v, clock
        self.link = RobotLink(body, "127.0.0.1", port, min_backoff=0.05, max_backoff=0.2)

    def step(self):
        if self.link.poll():
            self.link.send_twist(self.world.time, self.v, 0.0)
        if self.clock is not None:
            self.clock.now += self.STEP
            target = self.clock.now - self.world.config.physics_dt - 1e-9
            deadline = time.monotonic() + 30.0
            while self.world.time < target:
                assert time.monotonic() < deadline, "the stub did not step"
                _pause(0.0005)

    @property
    def robot(self):
        return self.world.unicycles[self.body]


def _run_on(driver, seconds):
    """Step a _Driver on a _SteppedClock until ``seconds`` more of simulated time passed."""
    until = driver.world.time + seconds
    wait_for(lambda: driver.world.time >= until, 60.0,
              "{} s more of simulated time".format(seconds), driver.step)


def _run_in_thread(target):
    errors = []

    def wrapped():
        try:
            target()
        except BaseException as exc:  # re-raised in the test thread
            errors.append(exc)
    thread = threading.Thread(target=wrapped, daemon=True)
    thread.start()
    return thread, errors


# --- the stub's TCP server -----------------------------------------------------------------

def test_stub_counts_hostile_frames_and_keeps_serving_a_valid_peer():
    """One link sends, after a slow HELLO, every kind of bad frame, each followed by a valid
    CLOCK frame (unexpected from a client: counted apart, and proof that the decoder found
    its way back), then a slow valid TWIST; G2's link keeps commanding G2 meanwhile."""
    rng = random.Random(3)
    world, server, thread, clock = _serve_stepped()
    driver = _Driver(world, "g2", server.port, clock=clock)
    hostile = _client(server.port)
    seqs = iter(range(1, 1000))
    twist = p.encode_twist(1000, p.Twist(0.0, 0.5, 0.0))
    corrupt = bytearray(twist)
    corrupt[20] ^= 0x10
    hello = p.encode_hello(next(seqs), "g1")
    bad_items = [  # (bytes, sent one byte at a time)
        (_random_bytes(rng, 500), False),
        (bytes(corrupt), False),
        (bytes(corrupt), True),
        (twist[:20], False),                                               # truncated
        (p.MAGIC + struct.pack("<BBIH", 1, 2, next(seqs), 0xFFFF) + bytes(50), False),
        (p.MAGIC + struct.pack("<BBIH", 1, 2, next(seqs), 0xFFFF), True),  # oversized
        (_forge(2, bytes(24), next(seqs), version=9), False),             # bad version
        (_forge(99, bytes(24), next(seqs)), False),                       # unknown type
        (b"AGAGA" * 40, False),
        (_random_bytes(rng, 65536), False),
    ]
    plan = []
    for item in bad_items:
        plan += [item, (p.encode_clock(next(seqs), 1.0), False)]
    # a valid CRC, but NaN in the payload: decoded, and refused by the stub
    nan_twist = _forge(p.FrameType.TWIST, struct.pack("<3d", 0.0, float("nan"), 0.0), next(seqs))
    plan += [(nan_twist, False), (p.encode_clock(next(seqs), 1.0), False)]
    separators = len(bad_items) + 1
    last_twist = p.encode_twist(next(seqs), p.Twist(0.0, 0.2, 0.0))

    def attack():
        for data, slow in plan:
            if slow:
                _slowly(hostile, data)
            else:
                hostile.sendall(data)

    try:
        wait_for(lambda: driver.link.connected, 30.0, "G2's link", driver.step)
        # the slow HELLO while the stub's clock stands still (it serves its sockets all the
        # same): HELLO_TIMEOUT cannot run out however slowly this thread sends it
        _slowly(hostile, hello)
        wait_for(lambda: getattr(_server_link(server, hostile), "body", None) == "g1", 30.0,
                  "the hostile client's HELLO")
        x0 = driver.robot.x
        attacker, errors = _run_in_thread(attack)
        wait_for(lambda: not attacker.is_alive(), 60.0, "the hostile client", driver.step)
        assert not errors, errors
        wait_for(lambda: server.counters.unexpected == separators, 30.0,
                  "every separator frame after the bad ones", driver.step)
        # a watchdog period and more after the last bad frame: a stall of G2's link in the
        # attack would stop G2 by now
        _run_on(driver, WATCHDOG + 0.1)
        x1 = driver.robot.x
        link = _server_link(server, hostile)
        assert link is not None and link.body == "g1"
        assert world.unicycles["g1"].x == 0.0 and world.unicycles["g1"].v == 0.0
        g2_stops_under_attack = driver.robot.watchdog_stops
        # and a valid command, one byte at a time, still moves G1
        _slowly(hostile, last_twist)
        wait_for(lambda: world.unicycles["g1"].x > 0.0, 30.0, "G1 to move", driver.step)
    finally:
        hostile.close()
        driver.link.close()
        _shutdown(server, thread)
    assert link.frames == 2                      # the HELLO and the last TWIST
    assert link.bad_payloads == 1                # the NaN TWIST
    assert link.decoder.rejected >= len(bad_items)
    assert server.counters.frames_rejected >= len(bad_items) + 1
    assert server.counters.unexpected == separators
    assert g2_stops_under_attack == 0            # G2's commands never lapsed
    assert x1 > x0
    assert server.counters.links_opened == 2


def test_links_without_a_valid_hello_are_closed_after_the_hello_timeout():
    world, server, thread = _serve(rate=4.0)
    try:
        good = _client(server.port)
        good.sendall(p.encode_hello(1, "g1"))
        t0 = time.monotonic()
        silent = _client(server.port)
        garbage = _client(server.port)
        garbage.sendall(bytes(range(256)).replace(b"A", b"") * 4)
        unknown = _client(server.port)
        unknown.sendall(p.encode_hello(1, "nobody"))
        early = _client(server.port)
        early.sendall(p.encode_twist(1, p.Twist(0.0, 0.5, 0.0)))
        bad = [silent, garbage, unknown, early]
        wait_for(lambda: all(_server_link(server, s) is not None for s in bad + [good]), 2.0,
                  "the stub to accept five links")
        closed_at = _watch_for_close(bad, t0 + HELLO_TIMEOUT + 3.0)
        link = _server_link(server, good)
        assert link is not None and link.body == "g1" and _still_open(good)
    finally:
        for sock in [good] + bad:
            sock.close()
        _shutdown(server, thread)
    assert len(closed_at) == len(bad), "a link without HELLO stayed open"
    after = [closed_at[sock] - t0 for sock in bad]
    assert min(after) > HELLO_TIMEOUT and max(after) < HELLO_TIMEOUT + 1.5, after
    assert server.counters.links_closed >= 4
    assert server.counters.frames_rejected >= 3  # garbage, the unknown body, the early TWIST
    assert world.unicycles["g1"].x == 0.0


def _fill_to_max_clients(server, driver):
    """MAX_CLIENTS - 1 more links, each with a HELLO for its own body, one at a time."""
    others = []
    for k in range(MAX_CLIENTS - 1):
        sock = _client(server.port)
        sock.sendall(p.encode_hello(1, FILLERS[k]))
        others.append(sock)
        wait_for(lambda: len(server.links) == k + 2, 30.0, "the stub to accept", driver.step)
    wait_for(lambda: len(server.links) == MAX_CLIENTS and
              all(link.body is not None for link in list(server.links.values())), 30.0,
              "{} links with a HELLO".format(MAX_CLIENTS), driver.step)
    return others


def test_clients_beyond_max_clients_are_refused_without_harm():
    """The stub's clock is stepped by G1's driver (_Driver.step): G1's commands never lapse
    in simulated time, so a watchdog stop is harm done by the crowd, not the scheduler."""
    world, server, thread, clock = _serve_stepped()
    driver = _Driver(world, "g1", server.port, clock=clock)
    others, extra = [], []
    try:
        wait_for(lambda: driver.link.connected, 30.0, "G1's link", driver.step)
        others = _fill_to_max_clients(server, driver)
        x0 = driver.robot.x
        for _ in range(3):
            t0 = clock.now
            sock = _client(server.port)
            extra.append(sock)
            sock.sendall(p.encode_hello(1, "g2"))  # accepted, it would never be closed
            closed, deadline = False, time.monotonic() + 30.0
            # at once: within 1 s of the stub's clock (a pass or two; each step is one)
            while not closed and clock.now - t0 < 1.0:
                assert time.monotonic() < deadline, "the stub did not step"
                driver.step()
                closed = _closed_by_peer(sock, 0.01)
            assert closed, "a client beyond MAX_CLIENTS was not refused at once"
        # G1 keeps moving for more than its watchdog period after the refusals: its commands
        # still arrive (a stall of its link would stop it by then)
        _run_on(driver, WATCHDOG + 0.1)
        assert driver.robot.x > x0 + 0.05
        assert len(server.links) == MAX_CLIENTS
        assert all(_still_open(sock) for sock in others)
        assert driver.link.connected and driver.link.counters.connects == 1
        assert driver.robot.watchdog_stops == 0
        assert server.counters.links_opened == MAX_CLIENTS
        assert server.counters.links_closed == 0
        assert server.counters.links_refused == 3
        # a freed slot is available again
        others.pop().close()
        wait_for(lambda: len(server.links) == MAX_CLIENTS - 1, 30.0, "the closed link to go",
                  driver.step)
        late = _client(server.port)
        extra.append(late)
        late.sendall(p.encode_hello(1, "g2"))
        wait_for(lambda: _server_link(server, late) is not None, 30.0, "the late client",
                  driver.step)
    finally:
        for sock in others + extra:
            sock.close()
        driver.link.close()
        _shutdown(server, thread)


def test_ten_megabytes_of_garbage_on_a_link_keep_its_buffer_bounded():
    """Over TCP: 10 MB of garbage after a HELLO; the link's decoder buffer never exceeds
    max_buffer (the stub reads 4096 bytes at a time, more than max_buffer), G2's link is
    served meanwhile, and a valid command after the garbage moves G1."""
    rng = random.Random(11)
    garbage = rng.getrandbits(8 * 10000000).to_bytes(10000000, "little")
    world, server, thread = _serve()
    driver = _Driver(world, "g2", server.port)
    flood = _client(server.port)
    flood.settimeout(60.0)
    try:
        wait_for(lambda: driver.link.connected, 5.0, "G2's link", driver.step)
        flood.sendall(p.encode_hello(1, "g1"))
        wait_for(lambda: getattr(_server_link(server, flood), "body", None) == "g1", 5.0,
                  "G1's HELLO", driver.step)
        link = _server_link(server, flood)
        link.decoder._buf = _RecordingBuffer(link.decoder._buf)  # the stub waits for data now
        x_before = driver.robot.x
        sender, errors = _run_in_thread(lambda: flood.sendall(garbage))
        wait_for(lambda: not sender.is_alive(), 60.0, "10 MB to be sent", driver.step)
        assert not errors, errors
        stops, x_after = driver.robot.watchdog_stops, driver.robot.x
        flood.sendall(bytes(p.MAX_FRAME) + p.encode_twist(2, p.Twist(0.0, 0.2, 0.0)))
        wait_for(lambda: world.unicycles["g1"].x > 0.0, 10.0, "G1 to move", driver.step)
    finally:
        flood.close()
        driver.link.close()
        _shutdown(server, thread)
    assert link.decoder._buf.peak <= link.decoder.max_buffer
    assert link.decoder.rejected > 100
    assert stops == 0 and x_after > x_before


# --- the ground station's MocapReceiver -------------------------------------------------

def test_mocap_receiver_counts_junk_datagrams_and_delivers_valid_poses():
    receiver = MocapReceiver("127.0.0.1", 0)
    tx = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    q = (0.0, 0.0, 0.0, 1.0)
    a = p.Pose("g1", 1.00, 0.00, 0.0, 0.0, *q)
    b = p.Pose("g1", 1.01, 0.01, 0.0, 0.0, *q)
    c = p.Pose("g1", 1.03, 0.02, 0.0, 0.0, *q)
    nan_pose = p.Pose("g1", 1.02, float("nan"), 0.0, 0.0, *q)
    inf_pose = p.Pose("g1", 1.02, 0.0, float("inf"), 0.0, *q)
    frame = p.encode_pose(5, a)
    wrong_magic = b"XG" + frame[2:]
    bad_crc = frame[:-1] + bytes([frame[-1] ^ 1])
    sequence = [
        (p.encode_pose(1, a), "a"), (wrong_magic, "rejected"), (p.encode_pose(2, b), "b"),
        (bad_crc, "rejected"), (frame[:17], "rejected"), (b"", "rejected"),
        (frame + bytes(1000), "rejected"), (bytes(60000), "rejected"),
        (frame + frame, "rejected"),
        (p.encode_pose(3, nan_pose), "nan"), (p.encode_pose(4, inf_pose), "inf"),
        (_forge(p.FrameType.CLOCK, struct.pack("<d", float("nan")), 6), "rejected"),
        (_forge(p.FrameType.CLOCK, struct.pack("<d", -1.0), 7), "rejected"),
        (p.encode_twist(8, p.Twist(0.0, 1.0, 0.0)), "unexpected"),
        (p.encode_clock(9, 2.5), "clock"), (p.encode_pose(10, c), "c"),
    ]
    try:
        for data, _ in sequence:
            tx.sendto(data, ("127.0.0.1", receiver.port))
        items = []
        wait_for(lambda: receiver.counters.datagrams == len(sequence), 5.0, "every datagram",
                  lambda: items.extend(receiver.receive(0.05)))
    finally:
        tx.close()
        receiver.close()
    rejected = sum(1 for _, what in sequence if what == "rejected")
    assert receiver.counters.rejected == rejected == 9
    assert receiver.counters.unexpected == 1
    poses = [i for i in items if isinstance(i, p.Pose)]
    assert [i for i in items if not isinstance(i, p.Pose)] == [2.5]
    assert [x.stamp for x in poses] == [1.00, 1.01, 1.02, 1.02, 1.03]
    assert poses[0] == a and poses[1] == b and poses[4] == c
    # NaN and infinite poses are the relay's to reject (docs/protocol.md): its filter counts them
    f = PoseFilter(PoseLimits())
    accepted = [f.accept(*x[1:]) is not None for x in poses]
    assert accepted == [True, True, False, False, True]
    assert f.rejected.non_finite == 2 and f.rejected.total == 2


class _Flooded:
    """The receiver's real UDP socket, with one more junk datagram sent to it before every
    read while the flood lasts: its queue never drains, as under a sender faster than the
    receiver."""

    def __init__(self, sock, duration):
        self.sock = sock
        self.tx = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.addr = sock.getsockname()
        self.until = time.monotonic() + duration
        self.sent = 0

    def flooding(self):
        return time.monotonic() < self.until

    def settimeout(self, timeout):
        self.sock.settimeout(timeout)

    def recv(self, size):
        if self.flooding():
            self.tx.sendto(b"AG junk", self.addr)
            self.sent += 1
        return self.sock.recv(size)

    def close(self):
        self.tx.close()
        self.sock.close()


def test_a_datagram_flood_does_not_hold_receive_past_its_timeout():
    receiver = MocapReceiver("127.0.0.1", 0)
    flooded = _Flooded(receiver.sock, 5.0)
    receiver.sock = flooded
    tx = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    try:
        flooded.tx.sendto(b"first junk", flooded.addr)
        t0 = time.monotonic()
        receiver.receive(0.05)
        took = time.monotonic() - t0
        assert took < 1.0, "receive(0.05) took {:.2f} s under a flood".format(took)
        assert receiver.counters.rejected > 10  # it did read the flood
        # a valid pose sent during the flood comes out of a later call
        pose = p.Pose("g2", 3.0, 1.0, 1.0, 0.0, 0.0, 0.0, 0.0, 1.0)
        tx.sendto(p.encode_pose(1, pose), flooded.addr)
        items = []
        wait_for(lambda: pose in items, 2.0, "the valid pose",
                  lambda: items.extend(receiver.receive(0.05)))
        assert flooded.flooding()
    finally:
        tx.close()
        receiver.close()


# --- the bridge's RobotLink -------------------------------------------------------------

def _listener(rcvbuf=None):
    sock = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
    if rcvbuf is not None:
        sock.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, rcvbuf)  # inherited by accept()
    sock.bind(("127.0.0.1", 0))
    sock.listen(4)
    sock.settimeout(5.0)
    return sock


def _read_available(sock, decoder, frames):
    while select.select([sock], [], [], 0.0)[0]:
        data = sock.recv(65536)
        if not data:
            return False
        frames.extend(decoder.feed(data))
    return True


def test_robot_link_discards_what_a_garbage_peer_sends_and_stays_up():
    listener = _listener()
    link = RobotLink("g1", "127.0.0.1", listener.getsockname()[1], min_backoff=0.05)
    conn = None
    try:
        wait_for(link.poll, 5.0, "the link to connect")
        conn, _ = listener.accept()
        conn.settimeout(30.0)
        rng = random.Random(4)
        garbage = (b"AG" + rng.getrandbits(8 * 4094).to_bytes(4094, "little")) * 256  # 1 MB
        sender, errors = _run_in_thread(lambda: conn.sendall(garbage))
        dec, frames, worst = p.StreamDecoder(), [], 0.0

        def step():
            nonlocal worst
            t0 = time.monotonic()
            link.poll()
            link.send_twist(1.0, 0.1, 0.0)
            worst = max(worst, time.monotonic() - t0)
            _read_available(conn, dec, frames)
        wait_for(lambda: not sender.is_alive(), 30.0, "the peer's garbage to be drained", step)
        assert not errors, errors
        for _ in range(10):
            step()
        wait_for(lambda: len(frames) == 1 + link.counters.frames_sent, 5.0,
                  "every frame sent", lambda: _read_available(conn, dec, frames))
        assert link.connected
    finally:
        if conn is not None:
            conn.close()
        link.close()
        listener.close()
    assert link.counters.connects == 1 and link.counters.send_failures == 0
    assert link.counters.frames_sent > 10
    assert p.decode_hello(frames[0]) == "g1"
    assert all(p.decode_twist(f) == (1.0, 0.1, 0.0) for f in frames[1:])
    assert dec.rejected == 0
    assert worst < 1.0, "poll/send took {:.3f} s".format(worst)


def test_robot_link_to_a_peer_that_never_reads_fails_fast_and_reconnects():
    """send() on a link whose peer never reads fails once the buffers are full (it never
    blocks, and never queues), the link is dropped and made again after the back-off; the
    dropped link holds every frame reported sent, then at most a partial one."""
    listener = _listener(rcvbuf=4096)
    link = RobotLink("g2", "127.0.0.1", listener.getsockname()[1], min_backoff=0.05,
                     max_backoff=0.1)
    first = second = None
    result = {"sent": 0, "worst": 0.0}

    def flood():
        while True:
            t0 = time.monotonic()
            ok = link.send_twist(float(result["sent"]), 0.1, 0.0)
            result["worst"] = max(result["worst"], time.monotonic() - t0)
            if not ok:
                return
            result["sent"] += 1

    try:
        wait_for(link.poll, 5.0, "the link to connect")
        first, _ = listener.accept()  # never read
        sender, errors = _run_in_thread(flood)
        sender.join(30.0)
        assert not sender.is_alive(), "send() blocked, or the buffers never filled"
        assert not errors, errors
        sent = result["sent"]
        assert result["worst"] < 1.0, "a send() took {:.3f} s".format(result["worst"])
        assert link.counters.send_failures == 1 and link.counters.frames_sent == sent
        assert not link.connected
        assert not link.send_twist(0.0, 0.1, 0.0)  # down: dropped, not queued
        assert link.counters.send_failures == 1
        wait_for(link.poll, 5.0, "the link to reconnect")
        second, _ = listener.accept()
        assert link.send_twist(99.0, 0.2, 0.0)
        dec, frames = p.StreamDecoder(), []
        wait_for(lambda: len(frames) == 2, 5.0, "HELLO and TWIST on the new link",
                  lambda: _read_available(second, dec, frames))
        old, old_frames = p.StreamDecoder(), []
        wait_for(lambda: not _read_available(first, old, old_frames), 30.0,
                  "the old link's end")
    finally:
        for sock in (first, second):
            if sock is not None:
                sock.close()
        link.close()
        listener.close()
    assert link.counters.connects == 2
    assert p.decode_hello(frames[0]) == "g2" and p.decode_twist(frames[1]) == (99.0, 0.2, 0.0)
    assert sent > 100
    assert p.decode_hello(old_frames[0]) == "g2"
    assert [p.decode_twist(f).stamp for f in old_frames[1:]] == [float(k) for k in range(sent)]
    assert old.rejected == 0 and len(old._buf) < len(p.encode_twist(0, p.Twist(0, 0, 0)))


def test_a_new_link_for_a_body_supersedes_the_old_one():
    """One link drives a body: when the bridge reconnects while its old connection is
    still open at the stub (half-open after a network blip), the new HELLO closes the old
    link, and only the new one commands the robot."""
    world, server, thread = _serve()
    old = _client(server.port)
    new = None
    try:
        old.sendall(p.encode_hello(1, "g1") + p.encode_twist(2, p.Twist(0.0, 0.3, 0.0)))
        wait_for(lambda: world.unicycles["g1"].v == 0.3, 5.0, "the old link to drive G1")
        new = _client(server.port)
        new.sendall(p.encode_hello(1, "g1") + p.encode_twist(2, p.Twist(0.0, 0.1, 0.0)))
        assert _closed_by_peer(old, 2.0), "the old link of G1 was not closed"
        wait_for(lambda: world.unicycles["g1"].v == 0.1, 5.0, "the new link to drive G1")
        assert _still_open(new)
        assert [link.body for link in list(server.links.values())] == ["g1"]
    finally:
        old.close()
        if new is not None:
            new.close()
        _shutdown(server, thread)
    assert server.counters.links_superseded == 1


def test_silent_links_are_closed_but_a_bridge_link_with_nothing_to_say_stays():
    """Links that said HELLO and then fell silent hold no slot for ever: they are closed
    after the idle timeout, freeing the stub for valid peers; a RobotLink with no command
    to send keeps its link alive with KEEPALIVE frames (which do not move the robot)."""
    stub = build_stub(_options(rate=1.0, idle_timeout=0.6))
    world, server = stub.world, stub.server
    thread = threading.Thread(target=server.run, daemon=True)
    thread.start()
    silent = []
    quiet = RobotLink("g2", "127.0.0.1", server.port, min_backoff=0.05, max_backoff=0.2,
                      keepalive=0.2)
    stop = threading.Event()

    def bridge():   # the bridge's poll timer, at 100 Hz
        while not stop.is_set():
            quiet.poll()
            stop.wait(0.01)

    poller = threading.Thread(target=bridge, daemon=True)
    poller.start()
    try:
        wait_for(lambda: quiet.connected, 5.0, "the quiet link")
        for k in range(MAX_CLIENTS - 1):
            sock = _client(server.port)
            sock.sendall(p.encode_hello(1, FILLERS[k]))
            silent.append(sock)
        assert all(_closed_by_peer(sock, 3.0) for sock in silent), "silent links kept"
        _pause(1.5)   # more than twice the idle timeout, with nothing but keepalives
        assert quiet.connected and quiet.counters.connects == 1
        assert quiet.counters.keepalives >= 5 and quiet.counters.frames_sent == 0
        assert server.counters.links_idle == MAX_CLIENTS - 1
        assert world.unicycles["g2"].x == 1.0   # keepalives never moved G2
        # the freed slots serve new peers
        for k in range(MAX_CLIENTS - 1):
            sock = _client(server.port)
            sock.sendall(p.encode_hello(1, FILLERS[k]))
            silent.append(sock)
        wait_for(lambda: len(server.links) == MAX_CLIENTS, 5.0, "the new peers")
        assert server.counters.links_refused == 0
    finally:
        stop.set()
        poller.join()
        for sock in silent:
            sock.close()
        quiet.close()
        _shutdown(server, thread)
