"""Socket ends of the ground station, without ROS: the mocap receiver (UDP) used by
the relay, and the robot links (TCP) used by the bridge."""

import errno
import socket
import time
from dataclasses import dataclass
from typing import Callable, List, Optional, Union

from airground_formation import protocol as proto


@dataclass
class ReceiverCounters:
    datagrams: int = 0
    rejected: int = 0
    unexpected: int = 0


class MocapReceiver:
    """Receives POSE and CLOCK datagrams; bad datagrams are counted, never returned."""

    def __init__(self, host: str = "127.0.0.1", port: int = 7411) -> None:
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sock.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        self.sock.bind((host, port))
        self.port = self.sock.getsockname()[1]
        self.counters = ReceiverCounters()
        self.last_error = ""

    def receive(self, timeout: float) -> List[Union[proto.Pose, float]]:
        """Everything that arrived within ``timeout`` s: Pose tuples and clock times (floats)."""
        self.sock.settimeout(timeout)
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
                if frame.type == proto.FrameType.POSE:
                    out.append(proto.decode_pose(frame))
                elif frame.type == proto.FrameType.CLOCK:
                    out.append(proto.decode_clock(frame))
                else:
                    self.counters.unexpected += 1
            except proto.FrameError as exc:
                self.counters.rejected += 1
                self.last_error = str(exc)
            self.sock.settimeout(0.0)
        return out

    def close(self) -> None:
        self.sock.close()


@dataclass
class LinkCounters:
    connects: int = 0
    frames_sent: int = 0
    send_failures: int = 0


class RobotLink:
    """One TCP link to a robot: HELLO, then command frames; reconnects with back-off.

    ``send`` never blocks: when the link is down the frame is dropped (a stale command
    is worse than none: the robot's watchdog stops it) and a reconnection is tried once
    the back-off has passed, doubling from ``min_backoff`` to ``max_backoff``.
    """

    def __init__(self, body: str, host: str, port: int, min_backoff: float = 0.1,
                 max_backoff: float = 2.0, clock: Callable[[], float] = time.monotonic) -> None:
        self.body = body
        self.addr = (host, port)
        self.min_backoff = min_backoff
        self.max_backoff = max_backoff
        self.backoff = min_backoff
        self.clock = clock
        self.sock = None  # type: Optional[socket.socket]
        self.next_attempt = 0.0
        self.seq = 0
        self.counters = LinkCounters()

    @property
    def connected(self) -> bool:
        return self.sock is not None

    def _next_seq(self) -> int:
        self.seq = (self.seq + 1) & 0xFFFFFFFF
        return self.seq

    def poll(self) -> bool:
        """Connect if down and the back-off has passed; True when connected."""
        if self.sock is not None:
            return True
        now = self.clock()
        if now < self.next_attempt:
            return False
        try:
            sock = socket.create_connection(self.addr, timeout=0.2)
            sock.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
            sock.setblocking(False)
            sock.sendall(proto.encode_hello(self._next_seq(), self.body))
        except OSError:
            self.next_attempt = now + self.backoff
            self.backoff = min(self.max_backoff, 2.0 * self.backoff)
            return False
        self.sock = sock
        self.backoff = self.min_backoff
        self.counters.connects += 1
        return True

    def _drop(self) -> None:
        if self.sock is not None:
            self.sock.close()
        self.sock = None
        self.next_attempt = self.clock() + self.backoff
        self.backoff = min(self.max_backoff, 2.0 * self.backoff)

    def send(self, frame: bytes) -> bool:
        if not self.poll():
            return False
        try:
            sent = self.sock.send(frame)
            if sent != len(frame):
                raise OSError(errno.EAGAIN, "partial send")
            self._check_closed()
        except OSError:
            self.counters.send_failures += 1
            self._drop()
            return False
        self.counters.frames_sent += 1
        return True

    def _check_closed(self) -> None:
        """Notice a peer that closed the link (a read of 0 bytes)."""
        try:
            data = self.sock.recv(4096)
        except (BlockingIOError, InterruptedError):
            return
        if data == b"":
            raise OSError(errno.ECONNRESET, "peer closed")

    def send_twist(self, stamp: float, v: float, omega: float) -> bool:
        return self.send(proto.encode_twist(self._next_seq(), proto.Twist(stamp, v, omega)))

    def send_attitude(self, stamp: float, roll: float, pitch: float) -> bool:
        return self.send(proto.encode_attitude(self._next_seq(), proto.Attitude(stamp, roll, pitch)))

    def send_mode(self, stamp: float, mode: proto.DroneMode) -> bool:
        return self.send(proto.encode_drone_mode(self._next_seq(), stamp, mode))

    def close(self) -> None:
        if self.sock is not None:
            self.sock.close()
            self.sock = None

