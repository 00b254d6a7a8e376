"""The stub process: :class:`~airground_formation.stub.world.StubWorld` behind sockets.

* TCP server (default 127.0.0.1:7410): one link per robot. A client sends HELLO with
  the robot's name (``drone``, ``g1``, ``g2``, ``jammer``) within 2 s, then TWIST frames
  (unicycles) or ATTITUDE and DRONE_MODE frames (drone). Bad frames are counted and
  dropped; a link that says nothing valid is closed; other links are unaffected. A new
  HELLO for a body closes the body's older link (one link drives a body); connections
  beyond MAX_CLIENTS are refused and counted. The listener, its connections and their
  timeouts (HELLO_TIMEOUT, IDLE_TIMEOUT) are :mod:`airground_formation.station.frame_server`'s,
  shared with the robots' own end (:mod:`airground_formation.robot.link`).
* UDP (default to 127.0.0.1:7411): one POSE datagram per body per mocap sample (when no
  NatNet server is given) and CLOCK datagrams with the simulated time, which the relay
  publishes as /clock (always, also with NatNet).
* NatNet (``natnet``, a :class:`~airground_formation.stub.natnet_server.NatNetServer`):
  Motive's command port and one NAT_FRAMEOFDATA per mocap sample instant instead of the
  POSE datagrams.
* Signing (``auth``, :mod:`airground_formation.station.signing`): with a key, every command
  link is signed as a robot's (a CHALLENGE first, then only frames that check); the
  refusals are counted in ``auth.counters``. The UDP datagrams are not signed.

The loop runs the physics at ``rate`` times real time, held back by a
:class:`~airground_formation.stub.pacing.Pacer` when one is given and the station lags
behind (its command stamps). It is a plain process, not a ROS node; docs/protocol.md
describes the frames.
"""

import logging
import signal
import socket
import time
from dataclasses import dataclass
from typing import Callable, Optional, Tuple

from airground_formation.station import protocol as proto
from airground_formation.station.signing import Auth
from airground_formation.station.frame_server import IDLE_TIMEOUT, Connection, FrameServer
from airground_formation.stub.pacing import PACE_TOLERANCE, Pacer
from airground_formation.stub.natnet_server import NatNetServer, group_samples
from airground_formation.stub.world import StubWorld

LOG = logging.getLogger("airground_formation.stub.server")

#: The default ports: commands (TCP) on the stub's host, mocap and CLOCK datagrams (UDP).
COMMAND_PORT = 7410
MOCAP_PORT = 7411


@dataclass
class Link(Connection):
    body: Optional[str] = None
    frames: int = 0
    bad_payloads: int = 0

    @property
    def greeted(self) -> bool:
        return self.body is not None


@dataclass
class ServerCounters:
    links_opened: int = 0
    links_closed: int = 0
    links_refused: int = 0     # connections beyond MAX_CLIENTS, closed at once
    links_superseded: int = 0  # older links of a body closed when a new one said HELLO
    links_idle: int = 0        # links closed after IDLE_TIMEOUT without a valid frame
    frames: int = 0
    frames_rejected: int = 0
    unexpected: int = 0
    outage_closes: int = 0     # links closed or refused by a scheduled link outage


class StubServer(FrameServer):
    """Sockets and pacing around a StubWorld (the command links are a
    :class:`~airground_formation.station.frame_server.FrameServer`)."""

    connection_class = Link
    accept_warning_interval = 5.0
    log = LOG

    def __init__(self, world: StubWorld, host: str = "127.0.0.1",
                 command_port: int = COMMAND_PORT,
                 mocap_addr: Tuple[str, int] = ("127.0.0.1", MOCAP_PORT), rate: float = 1.0,
                 wall_clock: Callable[[], float] = time.monotonic,
                 idle_timeout: float = IDLE_TIMEOUT,
                 natnet: Optional[NatNetServer] = None, pacer: Optional[Pacer] = None,
                 auth: Optional[Auth] = None) -> None:
        if not rate > 0:
            raise ValueError("rate must be positive, got {!r}".format(rate))
        super().__init__(host, command_port, wall_clock, idle_timeout=idle_timeout, auth=auth)
        self.world = world
        self.rate = rate
        self.pacer = pacer
        self.mocap_addr = mocap_addr
        self.natnet = natnet
        if natnet is not None:
            self.watch(natnet.command, natnet.poll)
        self.udp = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.counters = ServerCounters()
        self._seq = 0
        self._clock_ticks = 0   # CLOCK datagrams sent; the next is due at ticks / clock_rate
        self._last_pass = 0.0
        self._stop = False
        self._mocap_resolved = None  # type: Optional[Tuple[str, int]]
        self._next_resolve = -1e9

    def stop(self, *_args) -> None:
        self._stop = True

    # --- links (FrameServer's hooks) -------------------------------------------------------
    def _opened(self, link: Link) -> None:
        self.counters.links_opened += 1
        LOG.info("link from %s:%d", *link.peer)

    def _refused(self) -> None:
        self.counters.links_refused += 1

    def _closed(self, link: Link, why: str) -> None:
        LOG.info("closing link %s (%s): %s", link.peer, link.body, why)
        if self.pacer is not None and link.body is not None and not any(
                o.body == link.body for o in self.links.values()):
            self.pacer.forget(link.body)
        self.counters.links_closed += 1

    def _rejected(self, link: Link, count: int) -> None:
        self.counters.frames_rejected += count

    def _timed_out(self, link: Link, kind: str) -> None:
        if kind == "idle":
            self.counters.links_idle += 1

    def _dropped(self, link: Link) -> bool:
        if not self.world.link_outage(link.body):
            return False
        self.counters.outage_closes += 1
        self._close(link, "link outage of {}".format(link.body))
        return True

    def _handle(self, link: Link, frame: proto.Frame) -> None:
        world = self.world
        try:
            if frame.type == proto.FrameType.HELLO:
                name = proto.decode_hello(frame)
                if name not in world.bodies:
                    raise proto.BadPayload("unknown body {!r}".format(name))
                if world.link_outage(name):
                    self.counters.outage_closes += 1
                    self._close(link, "link outage of {}".format(name))
                    return
                # One link drives a body: a newer HELLO (the bridge reconnecting while the
                # old connection is half-open) replaces the older link.
                for other in [o for o in self.links.values() if o is not link and o.body == name]:
                    self.counters.links_superseded += 1
                    self._close(other, "superseded by a new link of {}".format(name))
                link.body = name
            elif link.body is None:
                raise proto.BadPayload("command before HELLO")
            elif not link.seq.accept(frame.seq):
                return
            elif frame.type == proto.FrameType.TWIST and link.body in world.unicycles:
                msg = proto.decode_twist(frame)
                world.command_twist(link.body, msg.v, msg.omega)   # after its latency
                if self.pacer is not None:
                    self.pacer.command(link.body, msg.stamp, self.clock())
            elif frame.type == proto.FrameType.ATTITUDE and link.body == "drone":
                msg = proto.decode_attitude(frame)
                world.command_attitude(msg.roll, msg.pitch)
                if self.pacer is not None:
                    self.pacer.command(link.body, msg.stamp, self.clock())
            elif frame.type == proto.FrameType.DRONE_MODE and link.body == "drone":
                world.command_drone_mode(proto.decode_drone_mode(frame)[1])
            elif frame.type == proto.FrameType.KEEPALIVE:
                proto.decode_keepalive(frame)
            else:
                self.counters.unexpected += 1
                return
        except proto.FrameError as exc:
            link.bad_payloads += 1
            self.counters.frames_rejected += 1
            LOG.debug("rejected frame on %s: %s", link.peer, exc)
            return
        link.frames += 1
        link.last_frame = self.clock()
        self.counters.frames += 1

    def _mocap_target(self) -> Optional[Tuple[str, int]]:
        """The mocap destination as an address, resolved once (a host name such as a
        compose service's may not resolve yet: retried once a second, not per datagram)."""
        if self._mocap_resolved is None and self.clock() >= self._next_resolve:
            self._next_resolve = self.clock() + 1.0
            try:
                info = socket.getaddrinfo(self.mocap_addr[0], self.mocap_addr[1],
                                          socket.AF_INET, socket.SOCK_DGRAM)
                self._mocap_resolved = info[0][4][:2]
            except (OSError, UnicodeError) as exc:
                LOG.warning("mocap destination %s:%d: %s", self.mocap_addr[0],
                            self.mocap_addr[1], exc)
        return self._mocap_resolved

    def _send(self, frame: bytes) -> None:
        target = self._mocap_target()
        if target is None:
            return
        try:
            self.udp.sendto(frame, target)
        except OSError:
            pass  # nobody listening yet: datagrams are fire and forget

    def _next_seq(self) -> int:
        self._seq = (self._seq + 1) & 0xFFFFFFFF
        return self._seq

    # --- loop ----------------------------------------------------------------------------
    def run(self, duration: Optional[float] = None) -> None:
        """Run until ``duration`` simulated seconds have passed, or stop() / a signal."""
        world = self.world
        start = self.clock()
        sim0 = world.time
        dt = world.config.physics_dt
        pace_sim, pace_wall = sim0, start   # the pair that simulated time follows
        while not self._stop and (duration is None or world.time - sim0 < duration - 0.5 * dt):
            # Simulated time follows the wall clock times the rate; I/O is served between
            # batches of physics steps, at least every 2 ms of wall time.
            wall = self.clock()
            target = pace_sim + (wall - pace_wall) * self.rate
            if duration is not None:
                target = min(target, sim0 + duration + 0.5 * dt)
            if self.pacer is not None:
                # the stamps come back through ROS times (whole nanoseconds): a limit may
                # fall a nanosecond short of the grid point it stands for
                limit = self.pacer.limit(wall) + PACE_TOLERANCE
                if target > limit:
                    # held back: the station lags; from here time follows the wall clock
                    # again (no burst to catch up once it has answered)
                    self.pacer.holds += 1
                    if world.time + dt > limit + 1e-12:
                        self.pacer.held_wall += min(0.002, max(0.0, wall - self._last_pass))
                    target = max(limit, world.time)
                    pace_sim, pace_wall = target, wall
            self._last_pass = wall
            wait = (world.time + dt - target) / self.rate
            self._serve(min(max(0.0, wait), 0.002))
            if self.natnet is not None:
                self.natnet.expire()
            self._expire()
            steps = 0
            while world.time + dt <= target + 1e-12 and steps < 50:
                steps += 1
                if self.natnet is None:
                    for pose in world.step():
                        self._send(proto.encode_pose(self._next_seq(), pose))
                else:
                    for number, stamp, bodies in group_samples(world.step_samples()):
                        self.natnet.send(self.natnet.frame(number, stamp, bodies))
                if world.time + 1e-12 >= self._clock_ticks / world.config.clock_rate:
                    self._send(proto.encode_clock(self._next_seq(), world.time))
                    self._clock_ticks += 1

    def close(self) -> None:
        super().close()
        self.udp.close()
        if self.natnet is not None:
            self.natnet.close()


def install_signal_handlers(server: StubServer) -> None:
    signal.signal(signal.SIGINT, server.stop)
    signal.signal(signal.SIGTERM, server.stop)
