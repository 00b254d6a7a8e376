"""The TCP server end of the command link (docs/protocol.md), shared by the stub and the
robots' own program.

:class:`FrameServer` is one non-blocking listener (SO_REUSEADDR: a restarted server binds
again at once, past TIME_WAIT) and its connections, served by one selector: it accepts
every pending connection (up to ``max_clients``; more are refused), reads each connection
in bounded chunks (READ_SIZE bytes) into its own :class:`~.protocol.StreamDecoder`, hands
every valid frame to :meth:`FrameServer._handle`, closes a connection that said no HELLO
within ``hello_timeout`` and one that said HELLO and then no valid frame for
``idle_timeout``, and closes them all on :meth:`FrameServer.close`.

What a frame does, what a connection holds, what is counted and logged are the
subclass's: :class:`airground_formation.stub.server.StubServer` (the world behind the
link) and :class:`airground_formation.robot.link.LinkServer` (one robot's motors).
Nothing here blocks longer than the timeout given to :meth:`FrameServer._serve`.

Signing (:mod:`~.signing`, docs/protocol.md "Signed frames"): with an ``auth`` that holds a
key, the server sends each new connection a signed CHALLENGE (a fresh nonce) and hands
:meth:`FrameServer._handle` only frames whose signature, nonce and timestamp check; any
frame refused by the check is counted (in ``auth.counters``, by reason, and as rejected
input in :meth:`FrameServer._rejected`) and closes its connection: a CRC-valid frame with a
bad signature is never noise, and one try per connection bounds a guesser.
"""

import logging
import selectors
import socket
import time
from dataclasses import dataclass, field
from typing import Callable, Dict, Optional, Tuple

from airground_formation.station import protocol as proto
from airground_formation.station import signing

LOG = logging.getLogger("airground_formation.station.frame_server")

#: s of wall time a new connection has to say HELLO.
HELLO_TIMEOUT = 2.0
#: s of wall time without a valid frame after which a link that said HELLO is closed as
#: dead or idle (the bridge sends a KEEPALIVE every second when it has nothing to say).
IDLE_TIMEOUT = 5.0
#: Connections served at once; more are refused (closed at once) and counted.
MAX_CLIENTS = 16
#: Bytes read from a connection at a time.
READ_SIZE = 4096


@dataclass
class Connection:
    """One accepted connection: its socket, its peer, when it opened (the server's
    clock), its stream decoder and sequence check, and the time of its last valid frame."""
    sock: socket.socket
    peer: Tuple[str, int]
    opened: float
    decoder: proto.StreamDecoder = field(default_factory=proto.StreamDecoder)
    seq: proto.SequenceTracker = field(default_factory=proto.SequenceTracker)
    last_frame: float = 0.0   # the server's clock at the last valid frame
    closed: bool = False
    session: Optional[signing.Session] = None   # the connection's signing state

    @property
    def greeted(self) -> bool:
        """Whether the connection has said a HELLO the server took."""
        raise NotImplementedError

    @property
    def name(self) -> str:
        return "{}:{}".format(*self.peer)


class FrameServer:
    """A listener on ``host:port`` (0: any free port; :attr:`address` says which) and its
    connections, kept in :attr:`links` by file number.

    Subclasses set :attr:`connection_class` and define :meth:`_handle`; the other hooks
    (:meth:`_opened`, :meth:`_refused`, :meth:`_closed`, :meth:`_rejected`,
    :meth:`_timed_out`, :meth:`_dropped`) count and log, and do nothing here. A bind that
    fails closes the listener and raises the error (OSError, or OverflowError for a port
    out of range)."""

    connection_class = Connection
    #: s between two warnings of a failing accept() (EMFILE and the like), 0: each time.
    accept_warning_interval = 0.0
    log = LOG

    def __init__(self, host: str, port: int, clock: Callable[[], float] = time.monotonic,
                 hello_timeout: float = HELLO_TIMEOUT, idle_timeout: float = IDLE_TIMEOUT,
                 max_clients: int = MAX_CLIENTS, auth: Optional[signing.Auth] = None) -> None:
        self.clock = clock
        #: The key and the --insecure choice of this end; None: unsigned, as before signing.
        self.auth = auth if auth is not None else signing.Auth()
        self.hello_timeout = hello_timeout
        self.idle_timeout = idle_timeout
        self.max_clients = max_clients
        self.links = {}  # type: Dict[int, Connection]
        self._accept_warned = -float("inf")
        self.listener = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
        try:
            self.listener.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
            self.listener.bind((host, port))
            self.listener.listen(max_clients)
        except (OSError, OverflowError):
            self.listener.close()
            raise
        self.listener.setblocking(False)
        self.address = self.listener.getsockname()[:2]
        self.port = self.address[1]
        self.selector = selectors.DefaultSelector()
        self.selector.register(self.listener, selectors.EVENT_READ, None)

    def watch(self, sock: socket.socket, ready: Callable[[], None]) -> None:
        """Serve another socket in the same wait: ``ready()`` is called when it is readable."""
        self.selector.register(sock, selectors.EVENT_READ, ready)

    # --- hooks ---------------------------------------------------------------------------
    def _handle(self, conn: Connection, frame: proto.Frame) -> None:
        """What one valid frame from ``conn`` does (it may close ``conn``)."""
        raise NotImplementedError

    def _opened(self, conn: Connection) -> None:
        """``conn`` was accepted."""

    def _refused(self) -> None:
        """A connection beyond ``max_clients`` was closed at once."""

    def _closed(self, conn: Connection, why: str) -> None:
        """``conn`` is about to be closed (it has left :attr:`links` already)."""

    def _rejected(self, conn: Connection, count: int) -> None:
        """``count`` (>= 0) undecodable items in the chunk just read from ``conn``, counted
        after that chunk's frames were handled (``conn`` may be closed by then)."""

    def _timed_out(self, conn: Connection, kind: str) -> None:
        """``conn`` is closed for its timeout: ``kind`` 'hello' or 'idle'."""

    def _dropped(self, conn: Connection) -> bool:
        """Close a link that said HELLO for a reason of the subclass's, before its idle
        timeout is checked; True when it was closed."""
        return False

    # --- connections ---------------------------------------------------------------------
    def _accept(self) -> None:
        """Accept every pending connection (one pass would leave a burst in the backlog)."""
        while True:
            try:
                sock, peer = self.listener.accept()
            except (BlockingIOError, InterruptedError):
                return
            except OSError as exc:  # EMFILE and the like: try again on the next pass
                now = self.clock()
                if now - self._accept_warned >= self.accept_warning_interval:
                    self._accept_warned = now
                    self.log.warning("accept failed: %s", exc)
                return
            if len(self.links) >= self.max_clients:
                self._refused()
                sock.close()
                continue
            sock.setblocking(False)
            sock.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
            conn = self.connection_class(sock, peer[:2], self.clock())
            conn.session = self.auth.session("server", signing.new_nonce())
            self.links[sock.fileno()] = conn
            self.selector.register(sock, selectors.EVENT_READ, sock.fileno())
            self._opened(conn)
            if self.auth.signing:
                try:   # a few dozen bytes on a fresh socket: its buffer is empty
                    conn.sock.send(conn.session.sign(signing.encode_challenge(
                        0, conn.session.nonce)))
                except OSError as exc:
                    self._close(conn, "cannot send the CHALLENGE: {}".format(exc))

    def _close(self, conn: Connection, why: str) -> None:
        if conn.closed:
            return
        try:
            self.selector.unregister(conn.sock)
        except (KeyError, ValueError):
            pass
        self.links.pop(conn.sock.fileno(), None)
        self._closed(conn, why)
        conn.sock.close()
        conn.closed = True

    def _read(self, conn: Connection) -> None:
        try:
            data = conn.sock.recv(READ_SIZE)
        except (BlockingIOError, InterruptedError):
            return
        except OSError as exc:
            self._close(conn, str(exc))
            return
        if not data:
            self._close(conn, "peer closed")
            return
        before = conn.decoder.rejected
        refused = 0
        for frame in conn.decoder.feed(data):
            if conn.closed:  # closed by one of these frames (a refused HELLO)
                break
            reason = conn.session.check(frame)
            if reason is not None:
                refused += 1
                self.auth.warn_once(reason, "refusing a frame from %s: %s (%s); the "
                                    "connection is closed; further refusals are counted, "
                                    "not logged", conn.name, reason.replace("_", " "),
                                    signing.EXPLAIN[reason])
                self.log.debug("refused a frame from %s: %s", conn.name, reason)
                self._close(conn, "frame refused: {}".format(reason.replace("_", " ")))
                break
            self._handle(conn, frame)
        self._rejected(conn, conn.decoder.rejected - before + refused)

    def _expire(self) -> None:
        """Close the links past their HELLO or idle timeout (see :meth:`_dropped`)."""
        now = self.clock()
        for conn in list(self.links.values()):
            if not conn.greeted:
                if now - conn.opened > self.hello_timeout:
                    self._timed_out(conn, "hello")
                    self._close(conn, "no HELLO within {} s".format(self.hello_timeout))
            elif not self._dropped(conn) and now - conn.last_frame > self.idle_timeout:
                self._timed_out(conn, "idle")
                self._close(conn, "no valid frame for {} s".format(self.idle_timeout))

    def _serve(self, timeout: float) -> None:
        """Wait up to ``timeout`` s for the sockets, and serve those that are ready."""
        for key, _ in self.selector.select(timeout=max(0.0, timeout)):
            if key.data is None:
                self._accept()
            elif callable(key.data):
                key.data()
            else:
                conn = self.links.get(key.data)
                if conn is not None:
                    self._read(conn)

    def close(self) -> None:
        """Close every link ('shutdown'), the selector and the listener."""
        for conn in list(self.links.values()):
            self._close(conn, "shutdown")
        self.selector.close()
        self.listener.close()
