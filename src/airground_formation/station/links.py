"""Socket ends of the ground station, without ROS: the mocap receiver (UDP) used by
the relay, and the robot links (TCP) used by the bridge."""

import errno
import math
import os
import select
import socket
import time
from dataclasses import dataclass
from typing import Callable, List, Optional, Union

from airground_formation.station import protocol as proto
from airground_formation.station import signing


@dataclass
class ReceiverCounters:
    datagrams: int = 0
    rejected: int = 0
    unexpected: int = 0


class MocapReceiver:
    """Receives POSE and CLOCK datagrams; bad datagrams are counted, never returned."""

    def __init__(self, host: str = "127.0.0.1", port: int = 7411,
                 clock_only: bool = False) -> None:
        # No SO_REUSEADDR: a second relay on the same port must fail, not share the poses.
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sock.bind((host, port))
        self.port = self.sock.getsockname()[1]
        self.counters = ReceiverCounters()
        self.last_error = ""
        self.clock_only = clock_only   # POSE datagrams are unexpected (poses come by NatNet)

    def receive(self, timeout: float) -> List[Union[proto.Pose, float]]:
        """Everything that arrived within ``timeout`` s: Pose tuples and clock times (floats).

        Returns once the socket is drained, or after ``timeout`` s even if datagrams keep
        coming (a flood must not hold the caller; the rest waits for the next call)."""
        self.sock.settimeout(timeout)
        deadline = time.monotonic() + timeout
        out = []  # type: List[Union[proto.Pose, float]]
        while True:
            try:
                data = self.sock.recv(proto.MAX_FRAME + 1)
            except socket.timeout:
                break
            except OSError:
                break
            self.counters.datagrams += 1
            try:
                frame = proto.decode(data)
                if frame.type == proto.FrameType.POSE and not self.clock_only:
                    out.append(proto.decode_pose(frame))
                elif frame.type == proto.FrameType.CLOCK:
                    out.append(proto.decode_clock(frame))
                else:
                    self.counters.unexpected += 1
            except proto.FrameError as exc:
                self.counters.rejected += 1
                self.last_error = str(exc)
            if time.monotonic() >= deadline:
                break
            self.sock.settimeout(0.0)
        return out

    def close(self) -> None:
        self.sock.close()


#: s: an idle link sends a KEEPALIVE this often (the stub closes a link silent for
#: IDLE_TIMEOUT, 5 s).
KEEPALIVE_PERIOD = 1.0


@dataclass
class LinkCounters:
    connects: int = 0
    frames_sent: int = 0
    send_failures: int = 0
    lookup_failures: int = 0   # connection attempts whose address did not resolve
    keepalives: int = 0        # KEEPALIVE frames sent on idle links
    no_challenge: int = 0      # signed links whose robot sent no CHALLENGE in time
    refused: int = 0           # handshakes refused: the robot's frames failed the check


class RobotLink:
    """One TCP link to a robot: HELLO, then command frames; reconnects with back-off.

    Nothing here blocks. :meth:`poll` (called from a timer) starts a non-blocking
    connection once the back-off has passed and completes it when the socket is
    writable; :meth:`send` only writes on an established link and otherwise drops the
    frame (a stale command is worse than none: the robot's watchdog stops it). The
    back-off doubles from ``min_backoff`` to ``max_backoff`` after each failure and is
    reset only once a link has stayed up for ``stable_after`` seconds, so a peer that
    accepts and then closes at once is not hammered.

    With ``auth`` holding a key (:mod:`.signing`), a new connection first waits (up to
    ``challenge_timeout`` s) for the robot's signed CHALLENGE, checks it, and then signs
    every frame with its nonce, the HELLO first; a robot whose CHALLENGE fails the check
    (another key) or never comes (no key, an old driver) is counted and retried with the
    back-off. Without a key frames go unsigned, as before signing.
    """

    def __init__(self, body: str, host: str, port: int, min_backoff: float = 0.1,
                 max_backoff: float = 2.0, stable_after: float = 1.0,
                 clock: Callable[[], float] = time.monotonic,
                 keepalive: float = KEEPALIVE_PERIOD, auth: Optional[signing.Auth] = None,
                 challenge_timeout: float = 2.0) -> None:
        if isinstance(port, bool) or not isinstance(port, int) or not 0 < port <= 65535:
            raise ValueError("port must be 1..65535, got {!r}".format(port))
        if not 0 < min_backoff <= max_backoff:
            raise ValueError("need 0 < min_backoff <= max_backoff, got {!r} and {!r}".format(
                min_backoff, max_backoff))
        self.body = body
        self.addr = (host, port)
        self.keepalive = keepalive
        self._last_sent = -math.inf
        self.min_backoff = min_backoff
        self.max_backoff = max_backoff
        self.stable_after = stable_after
        self.backoff = min_backoff
        self.clock = clock
        self.sock = None  # type: Optional[socket.socket]
        self._pending = None  # type: Optional[socket.socket]
        self._attempt_started = 0.0
        self.connected_since = None  # type: Optional[float]
        self.next_attempt = 0.0
        self.seq = 0
        self.counters = LinkCounters()
        self.closed = False
        self.auth = auth if auth is not None else signing.Auth()
        self.challenge_timeout = challenge_timeout
        self.session = None  # type: Optional[signing.Session]
        self._greeting = None  # type: Optional[socket.socket]  # awaiting the CHALLENGE
        self._decoder = proto.StreamDecoder()
        self.last_refusal = ""

    @property
    def connected(self) -> bool:
        return self.sock is not None

    def _next_seq(self) -> int:
        self.seq = (self.seq + 1) & 0xFFFFFFFF
        return self.seq

    def _failed(self, sock: Optional[socket.socket]) -> None:
        if sock is not None:
            sock.close()
        self.next_attempt = self.clock() + self.backoff
        self.backoff = min(self.max_backoff, 2.0 * self.backoff)

    def poll(self) -> bool:
        """Advance the connection; True when the link is up. A closed link stays down."""
        if self.closed:
            return False
        now = self.clock()
        if self.sock is not None:
            if self.connected_since is not None and now - self.connected_since >= self.stable_after:
                self.backoff = self.min_backoff
            try:
                self._check_closed()
            except OSError:
                self._drop()
                return False
            if now - self._last_sent >= self.keepalive:
                # an idle link (no commands for a while: the jammer nobody drives) says it
                # is alive, so that the robot's side does not close it as dead
                if self.send(proto.encode_keepalive(self._next_seq(), now), keepalive=True):
                    self.counters.keepalives += 1
            return self.sock is not None
        if self._greeting is not None:
            return self._await_challenge(now)
        if self._pending is None:
            if now < self.next_attempt:
                return False
            sock = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
            sock.setblocking(False)
            try:
                err = sock.connect_ex(self.addr)
            except (OSError, OverflowError) as exc:  # a name that does not resolve (yet)
                err = getattr(exc, "errno", None) or errno.EHOSTUNREACH
                self.counters.lookup_failures += 1
            if err not in (0, errno.EINPROGRESS, errno.EWOULDBLOCK, errno.EALREADY):
                self._failed(sock)
                return False
            self._pending, self._attempt_started = sock, now
        sock = self._pending
        _, writable, _ = select.select([], [sock], [], 0.0)
        if not writable:
            if now - self._attempt_started > 2.0:  # connection attempt timed out
                self._pending = None
                self._failed(sock)
            return False
        self._pending = None
        err = sock.getsockopt(socket.SOL_SOCKET, socket.SO_ERROR)
        try:
            if err:
                raise OSError(err, os.strerror(err))
            sock.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
        except OSError:
            self._failed(sock)
            return False
        self._decoder = proto.StreamDecoder()
        if self.auth.signing:
            self._greeting, self._attempt_started = sock, now
            return self._await_challenge(now)
        return self._greet(sock, self.auth.session("client", b""), now)

    def _greet(self, sock: socket.socket, session: signing.Session, now: float) -> bool:
        """Say HELLO (signed with the session's nonce when there is a key): the link is up."""
        try:
            sock.send(session.sign(proto.encode_hello(self._next_seq(), self.body)))
        except OSError:
            self._failed(sock)
            return False
        self.session = session
        self.sock = sock
        self.connected_since = now
        self._last_sent = now
        self.counters.connects += 1
        return True

    def _refuse(self, sock: socket.socket, why: str, counted: bool = False) -> bool:
        self._greeting = None
        if not counted:
            self.counters.refused += 1
        self.last_refusal = why
        self.auth.warn_once(why, "link of %s to %s:%d: %s", self.body, self.addr[0],
                            self.addr[1], why)
        self._failed(sock)
        return False

    def _await_challenge(self, now: float) -> bool:
        """Read the robot's CHALLENGE; check it and say HELLO, or give up after the timeout."""
        sock = self._greeting
        try:
            data = sock.recv(4096)
        except (BlockingIOError, InterruptedError):
            data = None
        except OSError:
            self._greeting = None
            self._failed(sock)
            return False
        if data == b"":
            self._greeting = None
            self._failed(sock)
            return False
        for frame in self._decoder.feed(data or b""):
            if frame.type != proto.FrameType.CHALLENGE:
                return self._refuse(sock, "the robot's first frame is not a CHALLENGE")
            try:
                nonce = signing.decode_challenge(frame)
            except proto.FrameError as exc:
                return self._refuse(sock, "a bad CHALLENGE: {}".format(exc))
            session = self.auth.session("client", nonce)
            reason = session.check(frame)
            if reason is not None:
                return self._refuse(sock, "the robot's CHALLENGE is refused: {} ({})".format(
                    reason.replace("_", " "), signing.EXPLAIN[reason]))
            self._greeting = None
            return self._greet(sock, session, now)
        if now - self._attempt_started > self.challenge_timeout:
            self.counters.no_challenge += 1
            return self._refuse(sock, "no CHALLENGE within {:g} s: the robot signs nothing "
                                "(no --key-file, or a driver older than signing)".format(
                                    self.challenge_timeout), counted=True)
        return False

    def _drop(self) -> None:
        sock, self.sock, self.connected_since = self.sock, None, None
        self.session = None
        self._failed(sock)

    def send(self, frame: bytes, keepalive: bool = False) -> bool:
        """Send one frame; False (and the link dropped) when it cannot go whole. Commands
        count in ``frames_sent``, keepalives in ``keepalives``."""
        if self.sock is None:
            return False
        try:
            frame = self.session.sign(frame)
            sent = self.sock.send(frame)
            if sent != len(frame):
                raise OSError(errno.EAGAIN, "partial send")
        except OSError:
            self.counters.send_failures += 1
            self._drop()
            return False
        if not keepalive:
            self.counters.frames_sent += 1
        self._last_sent = self.clock()
        return True

    def _check_closed(self) -> None:
        """Notice a peer that closed the link (a read of 0 bytes); what it sent is checked
        (and counted) and otherwise unused: the robots send nothing after the CHALLENGE."""
        try:
            data = self.sock.recv(4096)
        except (BlockingIOError, InterruptedError):
            return
        if data == b"":
            raise OSError(errno.ECONNRESET, "peer closed")
        for frame in self._decoder.feed(data):
            reason = self.session.check(frame)
            if reason is not None:
                self.auth.warn_once("peer-" + reason, "link of %s to %s:%d: refusing the "
                                    "robot's frames: %s", self.body, self.addr[0],
                                    self.addr[1], signing.EXPLAIN[reason])

    def send_twist(self, stamp: float, v: float, omega: float) -> bool:
        return self.send(proto.encode_twist(self._next_seq(), proto.Twist(stamp, v, omega)))

    def send_attitude(self, stamp: float, roll: float, pitch: float) -> bool:
        return self.send(proto.encode_attitude(self._next_seq(), proto.Attitude(stamp, roll, pitch)))

    def send_mode(self, stamp: float, mode: proto.DroneMode) -> bool:
        return self.send(proto.encode_drone_mode(self._next_seq(), stamp, mode))

    def close(self) -> None:
        """Close for good: a later poll() does not reconnect (a node shutting down)."""
        self.closed = True
        for sock in (self.sock, self._pending, self._greeting):
            if sock is not None:
                sock.close()
        self.sock = self._pending = self._greeting = None

