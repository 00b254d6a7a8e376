"""The wire protocol between the ground station and the robots (or the stub).

Every message is one *frame* (docs/protocol.md)::

    offset  size  field
    0       2     magic b"AG"
    2       1     version (1)
    3       1     type (FrameType)
    4       4     sequence number, uint32, little-endian
    8       2     payload length N, uint16, at most MAX_PAYLOAD
    10      N     payload (fixed layout per type, little-endian)
    10+N    4     CRC-32 (zlib) of bytes 2 .. 10+N (version to the end of the payload)

A *signed* frame (version 2, the command links; :mod:`.signing`) has a signature block
between the payload and the CRC::

    10+N    1     link id
    11+N    6     timestamp, uint48 little-endian, 10 us units (the sender's wall clock)
    17+N    1     signature length L (SIG_SIZE, 6; at most MAX_SIG)
    18+N    L     signature: HMAC-SHA256 truncated to L bytes
    18+N+L  4     CRC-32 of bytes 2 .. 18+N+L

This module only splits and checks the structure (the CRC covers the block too);
:mod:`.signing` checks the signature.

UDP carries exactly one frame per datagram (mocap poses, the clock); TCP carries
a stream of frames (robot commands), which :class:`StreamDecoder` splits,
resynchronising on the next magic after a bad frame. Both ends validate every
frame: a bad one raises a :class:`FrameError` subclass naming what is wrong and
is counted and dropped by the caller, never used. Nothing is ever unpickled or
evaluated; frame sizes are bounded.
"""

import enum
import math
import struct
import zlib
from typing import List, NamedTuple, Optional, Tuple

MAGIC = b"AG"
VERSION = 1
#: The version byte of a signed frame (docs/protocol.md, "Signed frames").
VERSION_SIGNED = 2
HEADER = struct.Struct("<2sBBIH")  # magic, version, type, seq, length
CRC = struct.Struct("<I")
MAX_PAYLOAD = 128
#: The signature block before its signature: link id, 48-bit timestamp, signature length.
SIG_HEAD = 8
#: Bytes of signature a signed frame carries (48 bits, as MAVLink 2), and the most a
#: frame may declare (a longer one is split and then refused by the signature check).
SIG_SIZE = 6
MAX_SIG = 32
MAX_FRAME = HEADER.size + MAX_PAYLOAD + SIG_HEAD + MAX_SIG + CRC.size
MAX_NAME = 32

#: Bodies the testbed knows (the mocap names and the robot links).
BODIES = ("drone", "g1", "g2", "jammer")


class FrameType(enum.IntEnum):
    HELLO = 1        # client -> robot: u8 name length + name (which robot this link drives)
    TWIST = 2        # ground station -> unicycle: f64 stamp, f64 v (m/s), f64 omega (rad/s)
    ATTITUDE = 3     # ground station -> drone: f64 stamp, f64 roll phi, f64 pitch theta (rad)
    DRONE_MODE = 4   # ground station -> drone: f64 stamp, u8 mode (DroneMode)
    KEEPALIVE = 5    # ground station -> robot: f64 stamp (sender's monotonic clock); idle links
    CHALLENGE = 6    # robot -> ground station, first on a signed link: 16-byte nonce (signing)
    POSE = 16        # mocap -> relay: u8 name length + name, f64 stamp, x, y, z, qx, qy, qz, qw
    CLOCK = 17       # stub -> relay: f64 simulated time (s)
    STATUS = 32      # robot -> ground station: u8 name length + name, u8 state, f64 stamp


class DroneMode(enum.IntEnum):
    LAND = 0
    TAKE_OFF = 1
    EMERGENCY = 2


class FrameError(ValueError):
    """A frame that must not be used; subclasses say why."""


class BadMagic(FrameError):
    pass


class BadVersion(FrameError):
    pass


class BadLength(FrameError):
    pass


class BadChecksum(FrameError):
    pass


class UnknownType(FrameError):
    pass


class BadPayload(FrameError):
    pass


class Signature(NamedTuple):
    """The signature block of a signed frame: ``signed`` is the frame's bytes that the
    signature covers (magic to the signature length byte)."""
    link_id: int
    timestamp: int
    mac: bytes
    signed: bytes


class Frame(NamedTuple):
    type: FrameType
    seq: int
    payload: bytes
    sig: Optional[Signature] = None   # None: an unsigned (version 1) frame


class Pose(NamedTuple):
    name: str
    stamp: float
    x: float
    y: float
    z: float
    qx: float
    qy: float
    qz: float
    qw: float


class Twist(NamedTuple):
    stamp: float
    v: float
    omega: float


class Attitude(NamedTuple):
    stamp: float
    roll: float
    pitch: float


class Status(NamedTuple):
    name: str
    state: int
    stamp: float


_F3 = struct.Struct("<3d")
_F1 = struct.Struct("<d")
_MODE = struct.Struct("<dB")
_POSE = struct.Struct("<8d")
_STATUS = struct.Struct("<Bd")


def encode(frame_type: FrameType, seq: int, payload: bytes) -> bytes:
    """One frame; raises BadLength for a payload over MAX_PAYLOAD."""
    if len(payload) > MAX_PAYLOAD:
        raise BadLength("payload of {} bytes exceeds {}".format(len(payload), MAX_PAYLOAD))
    head = HEADER.pack(MAGIC, VERSION, int(frame_type), seq & 0xFFFFFFFF, len(payload))
    body = head[2:] + payload
    return MAGIC + body + CRC.pack(zlib.crc32(body) & 0xFFFFFFFF)


def decode(data: bytes) -> Frame:
    """Exactly one frame from ``data`` (a datagram); raises a FrameError subclass."""
    frame, used = _decode_prefix(data)
    if used != len(data):
        raise BadLength("{} trailing bytes after the frame".format(len(data) - used))
    return frame


def frame_size(data) -> Optional[int]:
    """The size of the frame that starts ``data`` (its header read), None while too few
    bytes are there to tell; raises BadVersion or BadLength for a header that cannot be."""
    if len(data) < HEADER.size:
        return None
    version = data[2]
    length = struct.unpack_from("<H", data, 8)[0]
    if version not in (VERSION, VERSION_SIGNED):
        raise BadVersion("version {} is not {} or {}".format(version, VERSION, VERSION_SIGNED))
    if length > MAX_PAYLOAD:
        raise BadLength("payload length {} exceeds {}".format(length, MAX_PAYLOAD))
    end = HEADER.size + length
    if version == VERSION:
        return end + CRC.size
    if len(data) < end + SIG_HEAD:
        return None
    sig_len = data[end + SIG_HEAD - 1]
    if sig_len > MAX_SIG:
        raise BadLength("signature length {} exceeds {}".format(sig_len, MAX_SIG))
    return end + SIG_HEAD + sig_len + CRC.size


def _decode_prefix(data: bytes) -> Tuple[Frame, int]:
    if len(data) < HEADER.size + CRC.size:
        raise BadLength("{} bytes, shorter than a header and checksum".format(len(data)))
    magic, version, ftype, seq, length = HEADER.unpack_from(data, 0)
    if magic != MAGIC:
        raise BadMagic("magic {!r} is not {!r}".format(magic, MAGIC))
    size = frame_size(data)
    if size is None or len(data) < size:
        raise BadLength("frame of {} bytes truncated to {}".format(
            size if size is not None else HEADER.size + length + SIG_HEAD, len(data)))
    end = size - CRC.size
    (crc,) = CRC.unpack_from(data, end)
    if zlib.crc32(data[2:end]) & 0xFFFFFFFF != crc:
        raise BadChecksum("CRC mismatch")
    try:
        kind = FrameType(ftype)
    except ValueError:
        raise UnknownType("frame type {}".format(ftype)) from None
    payload_end = HEADER.size + length
    sig = None
    if version == VERSION_SIGNED:
        block = data[payload_end:payload_end + SIG_HEAD - 1]
        sig = Signature(block[0], int.from_bytes(block[1:7], "little"),
                        bytes(data[payload_end + SIG_HEAD:end]),
                        bytes(data[:payload_end + SIG_HEAD]))
    return Frame(kind, seq, bytes(data[HEADER.size:payload_end]), sig), size


class StreamDecoder:
    """Splits a TCP byte stream into frames, skipping (and counting) bad bytes and frames."""

    def __init__(self, max_buffer: int = 16 * MAX_FRAME) -> None:
        self._buf = bytearray()
        self.max_buffer = max_buffer
        self.rejected = 0       # frames (or runs of garbage) dropped
        self.errors = []        # type: List[str]  # the last few reasons, for logs

    def _reject(self, reason: str) -> None:
        self.rejected += 1
        self.errors = (self.errors + [reason])[-8:]

    def feed(self, data: bytes) -> List[Frame]:
        """Add bytes; return the complete valid frames now available.

        ``data`` is taken in slices, so the buffer stays within ``max_buffer`` bytes
        however much is passed in one call."""
        frames = []  # type: List[Frame]
        view = memoryview(data)
        step = max(1, self.max_buffer - MAX_FRAME)
        for start in range(0, len(view), step):
            frames.extend(self._feed(view[start:start + step]))
        return frames

    def _feed(self, data: memoryview) -> List[Frame]:
        self._buf.extend(data)
        frames = []
        while True:
            start = self._buf.find(MAGIC)
            if start < 0:
                if len(self._buf) > 1:
                    self._reject("garbage without a magic")
                    del self._buf[:-1]  # keep a byte that may start the magic
                break
            if start > 0:
                self._reject("{} bytes of garbage".format(start))
                del self._buf[:start]
            try:
                need = frame_size(self._buf)
            except FrameError as exc:
                self._reject(str(exc))
                del self._buf[:2]
                continue
            if need is None or len(self._buf) < need:
                break
            try:
                frame, used = _decode_prefix(bytes(self._buf[:need]))
            except FrameError as exc:
                self._reject(str(exc))
                del self._buf[:2]  # resynchronise on the next magic
                continue
            del self._buf[:used]
            frames.append(frame)
        if len(self._buf) > self.max_buffer:
            self._reject("buffer overflow")
            del self._buf[:]
        return frames


def _finite(values, what: str) -> None:
    for v in values:
        if not math.isfinite(v):
            raise BadPayload("{}: non-finite value {!r}".format(what, v))


def _name_prefix(payload: bytes) -> Tuple[str, int]:
    if not payload:
        raise BadPayload("empty payload, expected a name")
    n = payload[0]
    if n == 0 or n > MAX_NAME or len(payload) < 1 + n:
        raise BadPayload("bad name length {}".format(n))
    try:
        name = payload[1:1 + n].decode("ascii")
    except UnicodeDecodeError:
        raise BadPayload("name is not ASCII") from None
    if not name.isprintable():
        raise BadPayload("name is not printable")
    return name, 1 + n


def _name_bytes(name: str) -> bytes:
    raw = name.encode("ascii")
    if not 0 < len(raw) <= MAX_NAME:
        raise ValueError("a name has 1 to {} ASCII characters, got {!r}".format(MAX_NAME, name))
    return bytes([len(raw)]) + raw


def encode_hello(seq: int, name: str) -> bytes:
    return encode(FrameType.HELLO, seq, _name_bytes(name))


def decode_hello(frame: Frame) -> str:
    name, used = _name_prefix(frame.payload)
    if used != len(frame.payload):
        raise BadPayload("HELLO: {} extra bytes".format(len(frame.payload) - used))
    return name


def _unpack_fixed(frame: Frame, layout: struct.Struct, what: str, offset: int = 0) -> tuple:
    """Unpack a fixed-size payload (after ``offset`` bytes) and check it is finite."""
    if len(frame.payload) - offset != layout.size:
        raise BadPayload("{} payload of {} bytes, expected {}".format(
            what, len(frame.payload) - offset, layout.size))
    values = layout.unpack_from(frame.payload, offset)
    _finite([v for v in values if isinstance(v, float)], what)
    return values


def encode_twist(seq: int, msg: Twist) -> bytes:
    return encode(FrameType.TWIST, seq, _F3.pack(*msg))


def decode_twist(frame: Frame) -> Twist:
    return Twist(*_unpack_fixed(frame, _F3, "TWIST"))


def encode_attitude(seq: int, msg: Attitude) -> bytes:
    return encode(FrameType.ATTITUDE, seq, _F3.pack(*msg))


def decode_attitude(frame: Frame) -> Attitude:
    return Attitude(*_unpack_fixed(frame, _F3, "ATTITUDE"))


def encode_drone_mode(seq: int, stamp: float, mode: DroneMode) -> bytes:
    return encode(FrameType.DRONE_MODE, seq, _MODE.pack(stamp, int(mode)))


def decode_drone_mode(frame: Frame) -> Tuple[float, DroneMode]:
    stamp, mode = _unpack_fixed(frame, _MODE, "DRONE_MODE")
    try:
        return stamp, DroneMode(mode)
    except ValueError:
        raise BadPayload("DRONE_MODE: unknown mode {}".format(mode)) from None


def encode_keepalive(seq: int, stamp: float) -> bytes:
    return encode(FrameType.KEEPALIVE, seq, _F1.pack(stamp))


def decode_keepalive(frame: Frame) -> float:
    (stamp,) = _unpack_fixed(frame, _F1, "KEEPALIVE")
    return stamp


def encode_pose(seq: int, pose: Pose) -> bytes:
    return encode(FrameType.POSE, seq, _name_bytes(pose.name) + _POSE.pack(*pose[1:]))


def decode_pose(frame: Frame) -> Pose:
    """A pose; its numbers are *not* checked for finiteness here: the relay counts
    and rejects NaN and implausible poses itself, as a mocap system can send them."""
    name, used = _name_prefix(frame.payload)
    if len(frame.payload) - used != _POSE.size:
        raise BadPayload("POSE payload of {} bytes after the name, expected {}".format(
            len(frame.payload) - used, _POSE.size))
    return Pose(name, *_POSE.unpack_from(frame.payload, used))


def encode_clock(seq: int, t: float) -> bytes:
    return encode(FrameType.CLOCK, seq, _F1.pack(t))


#: The largest time a ROS 1 stamp can hold (uint32 seconds).
MAX_STAMP = 4294967295.0


def decode_clock(frame: Frame) -> float:
    (t,) = _unpack_fixed(frame, _F1, "CLOCK")
    if not 0 <= t < MAX_STAMP:  # NaN and inf fail too (checked when unpacked)
        raise BadPayload("CLOCK: time {!r} outside [0, {:.0f})".format(t, MAX_STAMP))
    return t


def encode_status(seq: int, msg: Status) -> bytes:
    return encode(FrameType.STATUS, seq, _name_bytes(msg.name) + _STATUS.pack(msg.state, msg.stamp))


def decode_status(frame: Frame) -> Status:
    name, used = _name_prefix(frame.payload)
    state, stamp = _unpack_fixed(frame, _STATUS, "STATUS", used)
    return Status(name, state, stamp)


class SequenceTracker:
    """Counts frames lost or reordered on a link from their sequence numbers."""

    def __init__(self) -> None:
        self.last = None  # type: Optional[int]
        self.lost = 0
        self.out_of_order = 0

    def accept(self, seq: int) -> bool:
        """True when the frame is newer than the last one (older frames are dropped)."""
        if self.last is None:
            self.last = seq
            return True
        delta = (seq - self.last) & 0xFFFFFFFF
        if delta == 0 or delta > 0x7FFFFFFF:
            self.out_of_order += 1
            return False
        self.lost += delta - 1
        self.last = seq
        return True
