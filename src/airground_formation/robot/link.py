"""The robot's end of the command link (docs/protocol.md), served as the stub serves it.

One TCP listener (127.0.0.1 unless told otherwise). A connection must say HELLO with this
robot's body within HELLO_TIMEOUT; a HELLO for another body, commands before HELLO and
command types that do not fit the body are counted and dropped. A new HELLO for the body
closes the older link (the bridge reconnecting while the old connection is half-open):
one link drives the body. A link that has said HELLO and then sends no valid frame for
IDLE_TIMEOUT is closed as dead. At most MAX_CLIENTS connections; more are refused. Input
is bounded: 4 kB per read, the :class:`StreamDecoder`'s buffer of 16 frames. The listener,
the connections and those timeouts are :mod:`airground_formation.station.frame_server`'s,
shared with the stub. With a key (``auth``) the link is signed: only frames whose
signature, connection nonce and timestamp check reach :meth:`LinkServer._handle`; the
others are counted by reason in ``auth.counters`` and close their connection
(docs/protocol.md, "Signed frames").

:meth:`LinkServer.poll` does the I/O for at most ``timeout`` seconds and returns what
happened to the *driving* link as :class:`Event` tuples; the driver decides what the
motors do (nothing here blocks or touches them).
"""

import logging
import time
from dataclasses import dataclass
from typing import Callable, Dict, List, NamedTuple, Optional, Tuple

from airground_formation.errors import AirGroundError
from airground_formation.station import protocol as proto
from airground_formation.station.frame_server import (HELLO_TIMEOUT, IDLE_TIMEOUT, Connection,
                                                      FrameServer)
from airground_formation.station.signing import Auth

LOG = logging.getLogger("airground_formation.robot.link")

#: Undecodable items (garbage runs, bad frames, bad payloads) in a row on the driving
#: link, with no valid frame between them, after which the driver stops the robot.
BAD_RUN = 3

#: Command frames each kind of body takes, and how to decode them.
UNICYCLE_COMMANDS = {proto.FrameType.TWIST: proto.decode_twist}
DRONE_COMMANDS = {proto.FrameType.ATTITUDE: proto.decode_attitude,
                  proto.FrameType.DRONE_MODE: proto.decode_drone_mode}


class Event(NamedTuple):
    """``kind``: 'up' (a link said HELLO; ``detail`` its peer), 'down' (the driving link
    closed; ``detail`` why), 'command' (``frame_type``, ``msg`` decoded), 'bad_input'
    (BAD_RUN undecodable items in a row on the driving link)."""
    kind: str
    detail: str = ""
    frame_type: Optional[proto.FrameType] = None
    msg: object = None


@dataclass
class Conn(Connection):
    hello: bool = False
    bad_run: int = 0

    @property
    def greeted(self) -> bool:
        return self.hello


@dataclass
class LinkCounters:
    opened: int = 0
    closed: int = 0
    refused: int = 0        # connections beyond MAX_CLIENTS
    superseded: int = 0     # driving links replaced by a newer HELLO
    hello_timeouts: int = 0
    idle: int = 0           # links closed after IDLE_TIMEOUT without a valid frame
    frames: int = 0         # valid frames used (HELLO, commands, keepalives)
    commands: int = 0       # command frames handed to the driver
    rejected: int = 0       # undecodable input (garbage runs, bad frames, bad payloads)
    unexpected: int = 0     # valid frames that do not fit (before HELLO, wrong body or type)
    stale: int = 0          # commands older than the last one (sequence numbers)
    bad_runs: int = 0


def parse_listen(text: str) -> Tuple[str, int]:
    """HOST:PORT (port 0: any free port) for ``--listen``."""
    host, sep, port = text.rpartition(":")
    if not sep or not host:
        raise AirGroundError("--listen: expected HOST:PORT, got {!r}".format(text))
    try:
        number = int(port)
    except ValueError:
        raise AirGroundError("--listen: port {!r} is not a number".format(port)) from None
    if not 0 <= number <= 65535:
        raise AirGroundError("--listen: port {} outside 0..65535".format(number))
    return host, number


class LinkServer(FrameServer):
    """The listener and its connections for one body (the socket work is
    :class:`~airground_formation.station.frame_server.FrameServer`'s)."""

    connection_class = Conn
    log = LOG

    def __init__(self, body: str, commands: Dict[proto.FrameType, Callable],
                 host: str = "127.0.0.1", port: int = 7410,
                 clock: Callable[[], float] = time.monotonic,
                 hello_timeout: float = HELLO_TIMEOUT, idle_timeout: float = IDLE_TIMEOUT,
                 auth: Optional[Auth] = None) -> None:
        if body not in proto.BODIES:
            raise AirGroundError("body must be one of {}, got {!r}".format(
                ", ".join(proto.BODIES), body))
        self.body = body
        self.commands = dict(commands)
        self.counters = LinkCounters()
        self.active = None  # type: Optional[Conn]
        self._events = []  # type: List[Event]
        self._wrong_body_warned = set()
        try:
            super().__init__(host, port, clock, hello_timeout, idle_timeout, auth=auth)
        except (OSError, OverflowError) as exc:
            raise AirGroundError("cannot listen on {}:{}: {}".format(host, port, exc)) from None

    @property
    def peer(self) -> str:
        """The driving link's peer, or '' when there is none."""
        return self.active.name if self.active is not None else ""

    # --- connections (FrameServer's hooks) ------------------------------------------------
    def _opened(self, conn: Conn) -> None:
        self.counters.opened += 1
        LOG.info("connection from %s", conn.name)

    def _refused(self) -> None:
        self.counters.refused += 1

    def _closed(self, conn: Conn, why: str) -> None:
        LOG.info("closing %s: %s", conn.name, why)
        self.counters.closed += 1
        if conn is self.active:
            self.active = None
            self._events.append(Event("down", why))

    def _rejected(self, conn: Conn, count: int) -> None:
        # The decoder does not say where in the chunk its rejections were: counted after
        # the chunk's frames, so that garbage after a command can stop the robot (the
        # safe side) and garbage before it cannot undo it.
        if not conn.closed:
            self._bad(conn, count)
        else:
            self.counters.rejected += count

    def _timed_out(self, conn: Conn, kind: str) -> None:
        if kind == "hello":
            self.counters.hello_timeouts += 1
        else:
            self.counters.idle += 1

    def _bad(self, conn: Conn, count: int) -> None:
        if count <= 0:
            return
        self.counters.rejected += count
        if conn is not self.active:
            return
        was = conn.bad_run
        conn.bad_run += count
        if was < BAD_RUN <= conn.bad_run:
            self.counters.bad_runs += 1
            self._events.append(Event("bad_input", "{} undecodable in a row".format(
                conn.bad_run)))

    def _handle(self, conn: Conn, frame: proto.Frame) -> None:
        try:
            if frame.type == proto.FrameType.HELLO:
                name = proto.decode_hello(frame)
                if name != self.body:
                    if name not in self._wrong_body_warned:
                        self._wrong_body_warned.add(name)
                        LOG.warning("HELLO for %r from %s, but this driver drives %r",
                                    name, conn.name, self.body)
                    self.counters.unexpected += 1
                    return
                if self.active is not None and self.active is not conn:
                    self.counters.superseded += 1
                    self._close(self.active, "superseded by a new link from {}".format(
                        conn.name))
                conn.hello = True
                if self.active is not conn:
                    self.active = conn
                    self._events.append(Event("up", conn.name))
            elif not conn.hello:
                self.counters.unexpected += 1   # command before HELLO
                return
            elif frame.type == proto.FrameType.KEEPALIVE:
                proto.decode_keepalive(frame)
            elif frame.type in self.commands:
                msg = self.commands[frame.type](frame)   # decoded before the sequence check
                if not conn.seq.accept(frame.seq):
                    self.counters.stale += 1
                    return
                self.counters.commands += 1
                self._events.append(Event("command", frame_type=frame.type, msg=msg))
            else:
                self.counters.unexpected += 1
                return
        except proto.FrameError as exc:
            LOG.debug("rejected frame from %s: %s", conn.name, exc)
            self._bad(conn, 1)
            return
        conn.bad_run = 0
        conn.last_frame = self.clock()
        self.counters.frames += 1

    # --- the loop's step ----------------------------------------------------------------
    def poll(self, timeout: float) -> List[Event]:
        """Serve the sockets for up to ``timeout`` s (less when something arrives)."""
        self._serve(timeout)
        self._expire()
        events, self._events = self._events, []
        return events

    def close(self) -> List[Event]:
        super().close()
        events, self._events = self._events, []
        return events
