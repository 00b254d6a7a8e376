"""Signed command links (docs/protocol.md, "Signed frames"): keys, signing, checking.

Every frame on a command link (bridge <-> robot, bridge <-> stub) is signed when the two
ends share a 32-byte key: HMAC-SHA256 over

    direction (1 byte: b"C" client to server, b"S" server to client)
    || the connection's nonce (16 bytes)
    || the frame from its magic to its signature-length byte
       (header, payload, link id, 48-bit timestamp, signature length)

keyed with the key, truncated to 48 bits (SIG_SIZE) as MAVLink 2's signature. The nonce is
the server's: it sends it in a signed CHALLENGE frame as soon as it accepts a connection,
and the client signs every frame of that connection with it, its HELLO first. So a frame
recorded on another connection, in this run of the driver or in an earlier one, fails the
check on any new connection (the driver needs no memory across restarts), while a
restarted station simply connects again and is sent a fresh nonce. Within a connection the
receiver takes, per link id, only a timestamp newer than the last it accepted: a frame
sent twice is a replay, an older one a rewound timestamp. The sender stamps in 10 us units
of its wall clock, never less than its last stamp plus one (a clock stepped back does not
make it rewind).

What is refused is counted per reason in :class:`AuthCounters`. Nothing here imports ROS.
"""

import hashlib
import hmac
import logging
import os
import stat
import struct
import time
import zlib
from dataclasses import dataclass, fields
from typing import Callable, Dict, Optional

from airground_formation.errors import AirGroundError
from airground_formation.station import protocol as proto

LOG = logging.getLogger("airground_formation.station.signing")

KEY_SIZE = 32
NONCE_SIZE = 16
#: The link ids this package's ends sign with: the station's (the client) and the robot's.
LINK_STATION = 1
LINK_ROBOT = 2
#: The direction byte signed into each frame.
CLIENT_TO_SERVER = b"C"
SERVER_TO_CLIENT = b"S"
TIMESTAMP_MAX = (1 << 48) - 1

#: The reasons a frame is refused, in the order the status lines print them.
REASONS = ("unsigned", "truncated", "bad_signature", "replay", "rewound", "no_key")
#: What each reason says in a log line.
EXPLAIN = {
    "unsigned": "an unsigned frame: an old peer or one without the key; --insecure accepts them",
    "truncated": "a signature of another length than {} bytes".format(proto.SIG_SIZE),
    "bad_signature": "the signature does not match: another key, or a frame of another "
                     "connection replayed",
    "replay": "a timestamp already accepted on this connection: a replayed frame",
    "rewound": "a timestamp older than the last one accepted on this connection",
    "no_key": "a signed frame, but this end has no key to check it (give it --key-file)",
}


class KeyFileError(AirGroundError):
    """A key file that cannot be used (named, with why)."""


@dataclass
class AuthCounters:
    """Signed frames accepted, and the frames refused for each reason:

    * ``unsigned``: a version-1 frame where a signed one is required (no --insecure);
    * ``truncated``: a signature shorter (or longer) than SIG_SIZE bytes;
    * ``bad_signature``: the signature does not match: another key, another connection's
      nonce (a replay on a new connection, or after a restart), or a forged frame;
    * ``replay``: a timestamp equal to the last one accepted on that link id;
    * ``rewound``: a timestamp older than the last one accepted on that link id;
    * ``no_key``: a signed frame at an end that has no key to check it with.

    ``insecure``: unsigned frames accepted because of --insecure (or no key)."""
    signed: int = 0
    insecure: int = 0
    unsigned: int = 0
    truncated: int = 0
    bad_signature: int = 0
    replay: int = 0
    rewound: int = 0
    no_key: int = 0

    @property
    def refused(self) -> int:
        return sum(getattr(self, r) for r in REASONS)

    def as_dict(self) -> Dict[str, int]:
        return {f.name: getattr(self, f.name) for f in fields(self)}

    def summary(self) -> str:
        """One phrase for the status lines: 'signed 120 accepted, refused 0 (...)'."""
        return "signed {} accepted, {} unsigned accepted, refused {} ({})".format(
            self.signed, self.insecure, self.refused,
            ", ".join("{} {}".format(r.replace("_", " "), getattr(self, r)) for r in REASONS))


# --- keys ---------------------------------------------------------------------------------
def load_key(path: str) -> bytes:
    """The key in ``path``: 64 hex digits (surrounding white space ignored), a file of mode
    0600 (or 0400) owned by the user; anything else raises KeyFileError naming the file."""
    try:
        st = os.stat(path)
    except FileNotFoundError as exc:
        raise KeyFileError("key file {}: {} (write one with 'python -m airground_formation "
                           "keygen --out {}')".format(path, exc.strerror or exc, path)) from None
    except OSError as exc:
        raise KeyFileError("key file {}: {}".format(path, exc.strerror or exc)) from None
    if not stat.S_ISREG(st.st_mode):
        raise KeyFileError("key file {}: not a regular file".format(path))
    mode = stat.S_IMODE(st.st_mode)
    if mode & 0o077:
        raise KeyFileError("key file {} has mode {:04o}: others can read it; it must be 0600 "
                        "(chmod 600 {})".format(path, mode, path))
    try:
        with open(path, "rb") as f:
            text = f.read(4 * KEY_SIZE + 1)
    except OSError as exc:
        raise KeyFileError("key file {}: {}".format(path, exc.strerror or exc)) from None
    try:
        key = bytes.fromhex(text.decode("ascii").strip())
    except (UnicodeDecodeError, ValueError):
        raise KeyFileError("key file {}: not {} hex digits (write one with "
                        "'python -m airground_formation keygen --out FILE')".format(
                            path, 2 * KEY_SIZE)) from None
    if len(key) != KEY_SIZE:
        raise KeyFileError("key file {}: a key of {} bytes, expected {}".format(
            path, len(key), KEY_SIZE))
    return key


def write_key(path: str, force: bool = False) -> None:
    """A new random key into ``path`` (64 hex digits and a newline, mode 0600); an existing
    file is replaced only with ``force``."""
    key = os.urandom(KEY_SIZE)
    flags = os.O_WRONLY | os.O_CREAT | (os.O_TRUNC if force else os.O_EXCL)
    try:
        fd = os.open(path, flags, 0o600)
    except FileExistsError:
        raise KeyFileError("{} exists: not overwritten (--force replaces it)".format(
            path)) from None
    except OSError as exc:
        raise KeyFileError("cannot write {}: {}".format(path, exc.strerror or exc)) from None
    try:
        os.fchmod(fd, 0o600)   # an existing file replaced with --force keeps no wider mode
        os.write(fd, (key.hex() + "\n").encode("ascii"))
    finally:
        os.close(fd)


# --- signing ------------------------------------------------------------------------------
def now_stamp(clock: Callable[[], float] = time.time) -> int:
    """The wall clock in 10 us units, as a 48-bit timestamp (MAVLink 2's unit)."""
    return int(clock() * 100000) & TIMESTAMP_MAX


def mac(key: bytes, direction: bytes, nonce: bytes, signed: bytes,
        size: int = proto.SIG_SIZE) -> bytes:
    return hmac.new(key, direction + nonce + signed, hashlib.sha256).digest()[:size]


def sign_frame(frame: bytes, key: bytes, direction: bytes, nonce: bytes, link_id: int,
               timestamp: int, sig_size: int = proto.SIG_SIZE) -> bytes:
    """The signed (version 2) form of an unsigned frame ``frame`` (as the encode_*
    functions of :mod:`.protocol` return it)."""
    length = struct.unpack_from("<H", frame, 8)[0]
    end = proto.HEADER.size + length
    head = (proto.MAGIC + bytes([proto.VERSION_SIGNED]) + frame[3:end]
            + bytes([link_id & 0xFF]) + (timestamp & TIMESTAMP_MAX).to_bytes(6, "little")
            + bytes([sig_size]))
    body = head + mac(key, direction, nonce, head, sig_size)
    return body + proto.CRC.pack(zlib.crc32(body[2:]) & 0xFFFFFFFF)


@dataclass
class Auth:
    """What one end of a link holds: the key (None: no key) and whether unsigned frames are
    taken (--insecure; implied without a key, for the library's in-process ends: a peer
    started from the command line or the bridge gets its Auth from :func:`auth_from`, which
    refuses a start with neither a key nor --insecure). Shared by the connections of one
    end, which count into :attr:`counters`."""
    key: Optional[bytes] = None
    insecure: bool = False

    def __post_init__(self) -> None:
        if self.key is not None and len(self.key) != KEY_SIZE:
            raise ValueError("a key has {} bytes, got {}".format(KEY_SIZE, len(self.key)))
        if self.key is None:
            self.insecure = True
        self.counters = AuthCounters()
        self._warned = set()

    @property
    def signing(self) -> bool:
        return self.key is not None

    def warn_once(self, what: str, text: str, *args) -> None:
        if what not in self._warned:
            self._warned.add(what)
            LOG.warning(text, *args)

    def session(self, role: str, nonce: bytes) -> "Session":
        """The state of one connection: ``role`` 'server' or 'client'."""
        return Session(self, role, nonce)


class Session:
    """One connection's signing: the nonce, the sender's last stamp, the receiver's last
    accepted stamp per link id."""

    def __init__(self, auth: Auth, role: str, nonce: bytes,
                 clock: Callable[[], float] = time.time) -> None:
        if role not in ("server", "client"):
            raise ValueError("role is server or client, got {!r}".format(role))
        self.auth = auth
        self.nonce = nonce
        self.clock = clock
        self.send_direction = SERVER_TO_CLIENT if role == "server" else CLIENT_TO_SERVER
        self.recv_direction = CLIENT_TO_SERVER if role == "server" else SERVER_TO_CLIENT
        self.link_id = LINK_ROBOT if role == "server" else LINK_STATION
        self._last_sent = -1
        self._last_seen = {}  # type: Dict[int, int]

    def stamp(self) -> int:
        """The next timestamp: the wall clock, and never less than the last one plus 1."""
        self._last_sent = max(now_stamp(self.clock), self._last_sent + 1) & TIMESTAMP_MAX
        return self._last_sent

    def sign(self, frame: bytes) -> bytes:
        """``frame`` signed when this end has a key, else as it is (unsigned)."""
        if self.auth.key is None:
            return frame
        return sign_frame(frame, self.auth.key, self.send_direction, self.nonce,
                          self.link_id, self.stamp())

    def check(self, frame: proto.Frame) -> Optional[str]:
        """None when ``frame`` may be used, else the reason it is refused (counted)."""
        auth, c = self.auth, self.auth.counters
        sig = frame.sig
        if sig is None:
            if auth.insecure:
                c.insecure += 1
                if auth.key is not None:   # a keyless end warned at its start (describe)
                    auth.warn_once("insecure", "accepting unsigned frames (--insecure): "
                                   "anyone who reaches this port can send commands")
                return None
            c.unsigned += 1
            return "unsigned"
        if auth.key is None:
            c.no_key += 1
            return "no_key"
        if len(sig.mac) != proto.SIG_SIZE:
            c.truncated += 1
            return "truncated"
        expected = mac(auth.key, self.recv_direction, self.nonce, sig.signed)
        if not hmac.compare_digest(expected, sig.mac):
            c.bad_signature += 1
            return "bad_signature"
        last = self._last_seen.get(sig.link_id)
        if last is not None and sig.timestamp <= last:
            if sig.timestamp == last:
                c.replay += 1
                return "replay"
            c.rewound += 1
            return "rewound"
        self._last_seen[sig.link_id] = sig.timestamp
        c.signed += 1
        return None


def new_nonce() -> bytes:
    return os.urandom(NONCE_SIZE)


# --- the CHALLENGE frame -------------------------------------------------------------------
def encode_challenge(seq: int, nonce: bytes) -> bytes:
    """The server's first frame on a connection (unsigned form; the session signs it)."""
    if len(nonce) != NONCE_SIZE:
        raise ValueError("a nonce has {} bytes".format(NONCE_SIZE))
    return proto.encode(proto.FrameType.CHALLENGE, seq, nonce)


def decode_challenge(frame: proto.Frame) -> bytes:
    if len(frame.payload) != NONCE_SIZE:
        raise proto.BadPayload("CHALLENGE payload of {} bytes, expected {}".format(
            len(frame.payload), NONCE_SIZE))
    return frame.payload


class MissingKeyError(KeyFileError):
    """A peer started with neither a key file nor --insecure: it refuses to start (the
    command-line tools' exit status 2, a bad option; the bridge ends as on a bad
    parameter)."""
    exit_status = 2


def auth_from(key_file: Optional[str], insecure: bool = False,
              key_option: str = "--key-file", insecure_option: str = "--insecure") -> Auth:
    """The :class:`Auth` of a ``--key-file`` (None or '': no key) and ``--insecure``. A
    peer given neither refuses to start: MissingKeyError names the two options
    (``key_option``, ``insecure_option``: the bridge's are ~key_file and ~insecure).
    A key file that cannot be used raises KeyFileError naming it."""
    if not key_file and not insecure:
        raise MissingKeyError(
            "neither {key} nor {insecure}: the command links are signed, and a peer "
            "without a key refuses to start. Give {key} FILE (the fleet's key; write one "
            "with 'python -m airground_formation keygen --out FILE', mode 0600), or "
            "{insecure} to run unsigned and accept unsigned frames (old peers; anyone who "
            "reaches the port can then send commands). docs/protocol.md, 'Signed "
            "frames'".format(key=key_option, insecure=insecure_option))
    key = load_key(key_file) if key_file else None
    return Auth(key, insecure=insecure)


def describe(auth: Auth) -> str:
    """What a start-up line says about signing (a warning when frames go unchecked)."""
    if auth.key is None:
        return ("WARNING: no key file, --insecure: the command link is unsigned, anyone who "
                "reaches the port can drive the robot (docs/protocol.md, 'Signed frames')")
    if auth.insecure:
        return ("WARNING: signed link, but --insecure: unsigned frames (old peers) are "
                "accepted too")
    return "signed link (HMAC-SHA256, unsigned frames refused)"
