"""Generated-frame fuzz of every parser of the wire protocol (docs/protocol.md).

Each parser gets at least N = 100 000 generated inputs from a seeded generator (so a
failure is reproducible), and the count is asserted:

* the TCP stream decoder (:class:`StreamDecoder`): valid frames with corrupted,
  truncated, oversized-length and forged frames and random garbage between them, the
  whole stream fed in pieces cut at random points; every valid frame must come out, in
  order, and nothing else; every bad item is counted; the buffer stays bounded;
* the datagram decoder (:func:`decode`): one frame per input, with the exact error
  class a mutation must raise;
* each payload decoder, against an independent oracle written from docs/protocol.md:
  numbers come out finite or the frame is rejected (POSE excepted, as documented: its
  non-finite numbers are returned and the relay's PoseFilter rejects and counts them);
* the MocapReceiver. Its datagram handling is inside ``receive()`` (there is no
  function to call without a socket), so it gets real UDP datagrams on 127.0.0.1, in
  batches small enough for the socket's receive buffer.

Only FrameError subclasses may come out of a decoder; ``StreamDecoder.feed`` and
``MocapReceiver.receive`` must not raise at all.
"""

import math
import random
import socket
import struct
import time
import tracemalloc
import zlib

import pytest

from airground_formation.station import protocol as p
from airground_formation.station.links import MocapReceiver
from airground_formation.station.tracking import PoseFilter, PoseLimits

N = 100000
TYPES = list(p.FrameType)
UNKNOWN_TYPES = [t for t in range(256) if t not in {int(k) for k in TYPES}]
NON_FINITE = (math.nan, math.inf, -math.inf)
PRINTABLE = bytes(range(0x20, 0x7F))
TO_PRINTABLE = bytes(PRINTABLE[i % len(PRINTABLE)] for i in range(256))  # for bytes.translate
#: Versions no frame has (2 is a signed frame's: test_signing.py fuzzes those).
BAD_VERSIONS = [v for v in range(256) if v not in (p.VERSION, p.VERSION_SIGNED)]


def _rand_bytes(rng, n):
    return rng.getrandbits(8 * n).to_bytes(n, "little") if n > 0 else b""


def _forge(ftype, payload, seq, version=p.VERSION, length=None):
    """A frame with a correct CRC over whatever header and payload it is given."""
    body = struct.pack("<BBIH", version, ftype, seq & 0xFFFFFFFF,
                       len(payload) if length is None else length) + payload
    return p.MAGIC + body + struct.pack("<I", zlib.crc32(body) & 0xFFFFFFFF)


def _expected(frame_bytes):
    """The Frame docs/protocol.md says these bytes hold (offsets from the frame table)."""
    (seq,) = struct.unpack_from("<I", frame_bytes, 4)
    return p.Frame(p.FrameType(frame_bytes[3]), seq, bytes(frame_bytes[10:-4]))


def _name(rng):
    if rng.random() < 0.5:
        return rng.choice(p.BODIES)
    return _rand_bytes(rng, rng.randint(1, p.MAX_NAME)).translate(TO_PRINTABLE).decode("ascii")


def _f(rng):
    return -1e4 + 2e4 * rng.random()   # rng.uniform(-1e4, 1e4), without its call


def _valid_frame(rng, seq):
    """A valid frame of any type; one in eight has a random payload (valid framing only)."""
    k = rng.randrange(8)
    if k == 0:
        return p.encode_twist(seq, p.Twist(_f(rng), _f(rng), _f(rng)))
    if k == 1:
        return p.encode_attitude(seq, p.Attitude(_f(rng), _f(rng), _f(rng)))
    if k == 2:
        return p.encode_drone_mode(seq, _f(rng), rng.choice(list(p.DroneMode)))
    if k == 3:
        return p.encode_pose(seq, p.Pose(_name(rng), *[_f(rng) for _ in range(8)]))
    if k == 4:
        return p.encode_clock(seq, rng.uniform(0.0, 1e6))
    if k == 5:
        return p.encode_hello(seq, _name(rng))
    if k == 6:
        return p.encode_status(seq, p.Status(_name(rng), rng.randrange(256), _f(rng)))
    n = rng.choice((0, p.MAX_PAYLOAD, rng.randint(0, p.MAX_PAYLOAD)))
    return _forge(rng.choice(TYPES), _rand_bytes(rng, n), seq)


def _corrupt(rng, frame, count):
    data = bytearray(frame)
    for pos in rng.sample(range(len(data)), count):
        data[pos] ^= rng.randint(1, 255)  # never 0: the byte really changes
    return bytes(data)


BAD_KINDS = ("garbage", "magics", "corrupt", "truncated", "oversized", "version",
             "unknown_type")


def _bad_item(rng, seq):
    """Bytes that hold no valid frame: what a broken or hostile peer sends."""
    kind = rng.choice(BAD_KINDS)
    if kind == "garbage":
        return _rand_bytes(rng, rng.randint(1, 300))
    if kind == "magics":  # dense fake magics and headers, to stress resynchronisation
        pieces = [rng.choice((b"A", b"AG", b"AG\x01", b"G", bytes([rng.randrange(256)])))
                  for _ in range(rng.randint(1, 40))]
        return b"".join(pieces)
    if kind == "corrupt":
        return _corrupt(rng, _valid_frame(rng, seq), rng.randint(1, 3))
    if kind == "truncated":
        # Cut where the next byte is neither "A" nor 0: what follows in the stream (a valid
        # frame, or the final padding) must not complete the frame again.
        frame = _valid_frame(rng, seq)
        cuts = [k for k in range(1, len(frame)) if frame[k] not in b"A\x00"]
        return frame[:rng.choice(cuts)]
    if kind == "oversized":
        head = p.MAGIC + struct.pack("<BBIH", p.VERSION, rng.choice(TYPES), seq,
                                     rng.randint(p.MAX_PAYLOAD + 1, 0xFFFF))
        return head + _rand_bytes(rng, rng.randint(0, 64))
    if kind == "version":
        return _forge(rng.choice(TYPES), _rand_bytes(rng, rng.randint(0, 40)), seq,
                      version=rng.choice(BAD_VERSIONS))
    return _forge(rng.choice(UNKNOWN_TYPES), _rand_bytes(rng, rng.randint(0, 40)), seq)


class _RecordingBuffer(bytearray):
    """The decoder's buffer, recording the largest size it ever reaches (inside feed too)."""

    peak = 0

    def extend(self, data):
        super().extend(data)
        self.peak = max(self.peak, len(self))


def test_stream_decoder_recovers_every_valid_frame_from_a_hostile_stream():
    rng = random.Random(20240607)
    pieces, expected, bad = [], [], 0
    for i in range(N):
        if rng.random() < 0.6:  # at most one bad item between two valid frames
            pieces.append(_bad_item(rng, rng.getrandbits(32)))
            bad += 1
        frame = _valid_frame(rng, i + 1)
        pieces.append(frame)
        expected.append(_expected(frame))
    pieces.append(_bad_item(rng, 0))
    bad += 1
    stream = b"".join(pieces)
    assert len(expected) >= N and bad >= 0.5 * N

    dec = p.StreamDecoder()
    dec._buf = _RecordingBuffer()
    frames, pos, feeds, last_rejected = [], 0, 0, 0
    while pos < len(stream):
        r = rng.random()
        if r < 0.05:
            n = 1                            # slow peer: one byte at a time
        elif r < 0.6:
            n = rng.randint(2, 64)
        elif r < 0.98:
            n = rng.randint(65, 600)
        else:
            n = rng.randint(601, 20000)      # a burst of many frames at once
        frames.extend(dec.feed(stream[pos:pos + n]))
        pos += n
        feeds += 1
        assert dec.rejected >= last_rejected
        last_rejected = dec.rejected
        assert len(dec._buf) <= dec.max_buffer
    # The stream may end inside a fake header that announces more bytes than follow:
    # bytes without a magic settle it, as the next frame on a live link would.
    frames.extend(dec.feed(bytes(p.MAX_FRAME)))

    assert len(frames) == len(expected)
    assert frames == expected            # every valid frame, in order, and nothing else
    assert dec.rejected >= bad           # every bad item counted at least once
    assert dec._buf.peak <= dec.max_buffer
    assert len(dec.errors) <= 8
    assert feeds > 10000


def _datagram_case(rng, i):
    """(datagram, expected Frame or the FrameError subclass it must raise)."""
    kind = i % 10
    seq = rng.getrandbits(32)
    if kind in (0, 1):
        frame = _valid_frame(rng, seq)
        return frame, _expected(frame)
    if kind == 2:
        return _rand_bytes(rng, rng.randint(0, 200)), p.FrameError
    if kind == 3:
        frame = _valid_frame(rng, seq)
        return frame[:rng.randint(0, len(frame) - 1)], p.BadLength
    if kind == 4:
        frame = _valid_frame(rng, seq)
        extra = _valid_frame(rng, seq + 1) if rng.random() < 0.3 else \
            _rand_bytes(rng, rng.randint(1, 100))
        return frame + extra, p.BadLength
    if kind == 5:  # one byte changed: the error the validation order of the docs names
        frame = _valid_frame(rng, seq)
        pos = rng.randrange(len(frame))
        data = bytearray(frame)
        data[pos] ^= rng.randint(1, 255)
        if pos == 2 and data[2] == p.VERSION_SIGNED:
            data[2] = rng.choice(BAD_VERSIONS)   # not a signed frame's version (2) either
        if pos < 2:
            error = p.BadMagic
        elif pos == 2:
            error = p.BadVersion
        elif pos in (8, 9):
            (length,) = struct.unpack_from("<H", data, 8)
            too_long = length > p.MAX_PAYLOAD or p.HEADER.size + length + 4 > len(data)
            error = p.BadLength if too_long else p.BadChecksum
        else:
            error = p.BadChecksum
        return bytes(data), error
    if kind == 6:
        return _forge(rng.choice(TYPES), _rand_bytes(rng, rng.randint(0, 40)), seq,
                      version=rng.choice(BAD_VERSIONS)), p.BadVersion
    if kind == 7:
        n = rng.randint(p.MAX_PAYLOAD + 1, 300)
        return _forge(rng.choice(TYPES), _rand_bytes(rng, n), seq), p.BadLength
    if kind == 8:
        return _forge(rng.choice(UNKNOWN_TYPES), _rand_bytes(rng, rng.randint(0, 64)),
                      seq), p.UnknownType
    return _valid_frame(rng, seq) + _rand_bytes(rng, rng.randint(p.MAX_FRAME, 3000)), p.BadLength


def test_datagram_decoder_accepts_valid_frames_and_names_every_bad_one():
    rng = random.Random(77)
    accepted = rejected = 0
    by_error = {}
    for i in range(N):
        data, want = _datagram_case(rng, i)
        try:
            got = p.decode(data)
        except p.FrameError as exc:
            assert isinstance(want, type) and isinstance(exc, want), (data, want, exc)
            rejected += 1
            by_error[type(exc).__name__] = by_error.get(type(exc).__name__, 0) + 1
            continue
        assert got == want, (data, want)
        accepted += 1
    assert accepted + rejected == N
    assert accepted == N // 5 and rejected == N - N // 5
    assert set(by_error) == {"BadMagic", "BadVersion", "BadLength", "BadChecksum",
                             "UnknownType"}


# --- payload decoders against an oracle -------------------------------------------------

def _oracle_name(payload):
    """(name, bytes used) by the rule of docs/protocol.md, or None."""
    if not payload:
        return None
    n = payload[0]
    if n == 0 or n > p.MAX_NAME or len(payload) < 1 + n:
        return None
    raw = payload[1:1 + n]
    if raw.translate(None, PRINTABLE):  # a byte outside 0x20..0x7E
        return None
    return raw.decode("ascii"), 1 + n


def _finite(values):
    return all(map(math.isfinite, values))


def _oracle_fixed(fmt, check=lambda values: True):
    layout = struct.Struct(fmt)

    def oracle(payload):
        if len(payload) != layout.size:
            return None
        values = layout.unpack(payload)
        floats = [v for v in values if isinstance(v, float)]
        return values if _finite(floats) and check(values) else None
    return oracle


def _oracle_hello(payload):
    named = _oracle_name(payload)
    return (named[0],) if named is not None and named[1] == len(payload) else None


def _oracle_pose(payload):
    named = _oracle_name(payload)
    if named is None or len(payload) - named[1] != 64:
        return None
    return (named[0],) + struct.unpack_from("<8d", payload, named[1])  # not finite-checked


def _oracle_status(payload):
    named = _oracle_name(payload)
    if named is None or len(payload) - named[1] != 9:
        return None
    state, stamp = struct.unpack_from("<Bd", payload, named[1])
    return (named[0], state, stamp) if math.isfinite(stamp) else None


def _name_bytes(rng):
    raw = _name(rng).encode("ascii")
    return bytes([len(raw)]) + raw


def _bad_name_bytes(rng):
    k = rng.randrange(5)
    if k == 0:
        return b"\x00"                                        # empty name
    if k == 1:
        n = rng.randint(p.MAX_NAME + 1, 255)                  # too long
        return bytes([n]) + _rand_bytes(rng, min(n, 60)).translate(TO_PRINTABLE)
    if k == 2:
        n = rng.randint(2, p.MAX_NAME)                        # shorter than announced
        return bytes([n]) + b"g" * (n - 1)
    raw = bytearray(_name(rng).encode("ascii"))
    raw[rng.randrange(len(raw))] = rng.choice((0x00, 0x0A, 0x7F, 0x80, 0xC3, 0xFF))
    return bytes([len(raw)]) + bytes(raw)                     # non-ASCII or unprintable


def _floats_with_non_finite(rng, count):
    values = [_f(rng) for _ in range(count)]
    values[rng.randrange(count)] = rng.choice(NON_FINITE)
    return values


def _wrong_size(rng, right, limit=p.MAX_PAYLOAD):
    n = rng.randint(0, limit - 1)
    return n if n != right else limit


def _gen_fixed(size, valid, bad_domain=None):
    """Payloads for a fixed layout: valid, random bits (NaN and infinities among them),
    a non-finite value injected, a wrong size, and (optionally) an out-of-domain value."""
    def gen(rng, k):
        if k == 0:
            return valid(rng)
        if k == 1:
            return _rand_bytes(rng, size)
        if k == 2:
            return valid(rng, non_finite=True)
        if k == 3:
            return _rand_bytes(rng, _wrong_size(rng, size))
        return bad_domain(rng) if bad_domain is not None else valid(rng, non_finite=True)
    return gen


def _valid_f3(rng, non_finite=False):
    return struct.pack("<3d", *(_floats_with_non_finite(rng, 3) if non_finite else
                                [_f(rng) for _ in range(3)]))


def _valid_mode(rng, non_finite=False):
    return struct.pack("<dB", rng.choice(NON_FINITE) if non_finite else _f(rng), rng.randrange(3))


def _valid_clock(rng, non_finite=False):
    return struct.pack("<d", rng.choice(NON_FINITE) if non_finite else rng.uniform(0, 1e6))


def _gen_hello(rng, k):
    if k in (0, 2):
        return _name_bytes(rng)
    if k == 1:
        return _rand_bytes(rng, rng.randint(0, 40))
    if k == 3:
        return _name_bytes(rng) + _rand_bytes(rng, rng.randint(1, 20))
    return _bad_name_bytes(rng)


def _gen_pose(rng, k):
    if k == 0:
        return _name_bytes(rng) + struct.pack("<8d", *[_f(rng) for _ in range(8)])
    if k == 1:
        return _name_bytes(rng) + _rand_bytes(rng, 64) if rng.random() < 0.7 else \
            _rand_bytes(rng, rng.randint(0, p.MAX_PAYLOAD))
    if k == 2:
        return _name_bytes(rng) + struct.pack("<8d", *_floats_with_non_finite(rng, 8))
    if k == 3:
        return _name_bytes(rng) + _rand_bytes(rng, _wrong_size(rng, 64, 90))
    return _bad_name_bytes(rng) + struct.pack("<8d", *[_f(rng) for _ in range(8)])


def _gen_status(rng, k):
    if k == 0:
        return _name_bytes(rng) + struct.pack("<Bd", rng.randrange(256), _f(rng))
    if k == 1:
        return _name_bytes(rng) + _rand_bytes(rng, 9)
    if k == 2:
        return _name_bytes(rng) + struct.pack("<Bd", rng.randrange(256), rng.choice(NON_FINITE))
    if k == 3:
        return _name_bytes(rng) + _rand_bytes(rng, _wrong_size(rng, 9, 90))
    return _bad_name_bytes(rng) + struct.pack("<Bd", 0, 1.0)


PAYLOAD_CASES = {
    # name: (decoder, frame type, payload generator, oracle)
    "twist": (p.decode_twist, p.FrameType.TWIST, _gen_fixed(24, _valid_f3), _oracle_fixed("<3d")),
    "attitude": (p.decode_attitude, p.FrameType.ATTITUDE, _gen_fixed(24, _valid_f3),
                 _oracle_fixed("<3d")),
    "drone_mode": (p.decode_drone_mode, p.FrameType.DRONE_MODE,
                   _gen_fixed(9, _valid_mode, lambda rng: struct.pack(
                       "<dB", _f(rng), rng.randint(3, 255))),
                   _oracle_fixed("<dB", lambda v: v[1] <= 2)),
    "clock": (p.decode_clock, p.FrameType.CLOCK,
              _gen_fixed(8, _valid_clock, lambda rng: struct.pack("<d", -rng.uniform(1e-9, 1e6))),
              _oracle_fixed("<d", lambda v: 0 <= v[0] < p.MAX_STAMP)),
    "keepalive": (p.decode_keepalive, p.FrameType.KEEPALIVE, _gen_fixed(8, _valid_clock),
                  _oracle_fixed("<d")),
    "hello": (p.decode_hello, p.FrameType.HELLO, _gen_hello, _oracle_hello),
    "pose": (p.decode_pose, p.FrameType.POSE, _gen_pose, _oracle_pose),
    "status": (p.decode_status, p.FrameType.STATUS, _gen_status, _oracle_status),
}


def _as_tuple(value):
    if isinstance(value, tuple):
        return tuple(value)
    return (value,)


def _same(a, b):
    """Tuples equal, NaN equal to NaN (a POSE may carry one)."""
    return a == b or len(a) == len(b) and all(
        x == y or (isinstance(x, float) and isinstance(y, float) and math.isnan(x)
                   and math.isnan(y)) for x, y in zip(a, b))


@pytest.mark.parametrize("name", sorted(PAYLOAD_CASES))
def test_payload_decoder_agrees_with_the_spec(name):
    decoder, ftype, gen, oracle = PAYLOAD_CASES[name]
    rng = random.Random("payload-" + name)
    accepted = rejected = flagged = 0
    pose_filter = PoseFilter(PoseLimits())
    for i in range(N):
        payload = gen(rng, i % 5)
        assert len(payload) <= p.MAX_PAYLOAD
        frame = p.Frame(ftype, i, payload)
        want = oracle(payload)
        try:
            got = decoder(frame)
        except p.FrameError as exc:
            assert isinstance(exc, p.BadPayload), exc
            assert want is None, (payload, want, exc)
            rejected += 1
            continue
        assert want is not None, (payload, got)
        got = _as_tuple(got)
        assert _same(got, want), (payload, got, want)
        numbers = [v for v in got if isinstance(v, float)]
        if name == "pose":
            if not _finite(numbers):  # returned as documented: the relay must reject it
                before = pose_filter.rejected.non_finite
                assert pose_filter.accept(*got[1:]) is None
                assert pose_filter.rejected.non_finite == before + 1
                flagged += 1
        else:
            assert _finite(numbers), (payload, got)
        accepted += 1
    assert accepted + rejected == N
    assert rejected >= 0.3 * N and accepted >= 0.1 * N, (accepted, rejected)
    if name == "pose":
        assert flagged >= N // 5
        assert pose_filter.rejected.non_finite == flagged


# --- MocapReceiver over real UDP --------------------------------------------------------

def _mocap_case(rng, i):
    """(datagram, what receive() must deliver: a Pose, a float, "rejected" or "unexpected")."""
    kind = i % 12
    seq = i + 1
    if kind in (0, 1, 2):
        pose = p.Pose(rng.choice(p.BODIES), rng.uniform(0, 1e3),
                      *[rng.uniform(-5.0, 5.0) for _ in range(3)], 0.0, 0.0, 0.0, 1.0)
        return p.encode_pose(seq, pose), pose
    if kind == 3:
        t = rng.uniform(0, 1e4)
        return p.encode_clock(seq, t), t
    if kind == 4:  # a pose with NaN or an infinity: delivered, for the relay's filter
        values = _floats_with_non_finite(rng, 8)
        pose = p.Pose(rng.choice(p.BODIES), *values)
        return p.encode_pose(seq, pose), pose
    if kind == 5:
        return _forge(p.FrameType.CLOCK, struct.pack("<d", rng.choice(NON_FINITE)), seq), "rejected"
    if kind == 6:
        return _forge(rng.choice((p.FrameType.TWIST, p.FrameType.HELLO, p.FrameType.STATUS)),
                      _rand_bytes(rng, 24), seq), "unexpected"
    if kind == 7:  # wrong magic
        frame = bytearray(_valid_frame(rng, seq))
        frame[rng.randrange(2)] ^= rng.randint(1, 255)
        return bytes(frame), "rejected"
    if kind == 8:  # bad CRC
        frame = bytearray(_valid_frame(rng, seq))
        frame[rng.randrange(3, len(frame))] ^= rng.randint(1, 255)
        return bytes(frame), "rejected"
    if kind == 9:  # truncated, down to an empty datagram
        frame = _valid_frame(rng, seq)
        return frame[:rng.randint(0, len(frame) - 1)], "rejected"
    if kind == 10:  # oversized: two frames, or a frame and up to 1.3 kB of junk
        frame = _valid_frame(rng, seq)
        if rng.random() < 0.5:
            return frame + _valid_frame(rng, seq), "rejected"
        return frame + _rand_bytes(rng, rng.randint(1, 1300)), "rejected"
    if kind == 11 and rng.random() < 0.5:  # a POSE with a bad name
        return _forge(p.FrameType.POSE, _bad_name_bytes(rng) + bytes(64), seq), "rejected"
    if kind == 11:  # a POSE of the wrong size
        return _forge(p.FrameType.POSE, _name_bytes(rng) + bytes(60), seq), "rejected"
    raise AssertionError(kind)


def _key(item):
    if isinstance(item, float):
        return struct.pack("<d", item)
    return item.name.encode() + struct.pack("<8d", *item[1:])


def test_mocap_receiver_over_udp_counts_junk_and_delivers_every_valid_item():
    rng = random.Random(5)
    receiver = MocapReceiver("127.0.0.1", 0)
    tx = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    addr = ("127.0.0.1", receiver.port)
    want, got = [], []
    rejected = unexpected = 0
    batch = 32  # the receive buffer holds a batch of (at most 1.5 kB) datagrams
    try:
        for start in range(0, N, batch):
            for i in range(start, min(N, start + batch)):
                data, outcome = _mocap_case(rng, i)
                assert len(data) < 1500
                tx.sendto(data, addr)
                if outcome == "rejected":
                    rejected += 1
                elif outcome == "unexpected":
                    unexpected += 1
                else:
                    want.append(outcome)
            sent = min(N, start + batch)
            deadline = time.monotonic() + 5.0
            while receiver.counters.datagrams < sent and time.monotonic() < deadline:
                got.extend(receiver.receive(0.5))
            assert receiver.counters.datagrams == sent
    finally:
        tx.close()
        receiver.close()
    c = receiver.counters
    assert c.datagrams == N
    assert c.rejected == rejected and c.unexpected == unexpected
    assert rejected >= 0.45 * N
    assert [_key(x) for x in got] == [_key(x) for x in want]
    # NaN and infinite poses come out of the receiver; the relay's filter rejects and counts them
    filters = {b: PoseFilter(PoseLimits()) for b in p.BODIES}
    bad_poses = 0
    for item in got:
        if isinstance(item, p.Pose) and not _finite(item[1:]):
            bad_poses += 1
            assert filters[item.name].accept(*item[1:]) is None
        elif isinstance(item, float):
            assert math.isfinite(item) and item >= 0
    assert bad_poses == len(range(4, N, 12))
    assert sum(f.rejected.non_finite for f in filters.values()) == bad_poses


# --- frame sizes are bounded -------------------------------------------------------------

def test_ten_megabytes_of_garbage_never_grow_the_buffer():
    """A length field above MAX_PAYLOAD is dropped at once (nothing is waited for), and
    10 MB of garbage, in one call or in recv-sized pieces, keep the buffer (and the memory
    allocated while decoding) within max_buffer."""
    rng = random.Random(10)
    garbage = _rand_bytes(rng, 10 * 1000 * 1000)
    huge = p.MAGIC + struct.pack("<BBIH", p.VERSION, int(p.FrameType.TWIST), 1, 0xFFFF)
    tail = p.encode_clock(7, 1.0)
    for chunk in (None, 4096):
        dec = p.StreamDecoder()
        dec._buf = _RecordingBuffer()
        assert dec.feed(huge) == [] and dec.rejected >= 1 and len(dec._buf) <= 1
        tracemalloc.start()
        try:
            if chunk is None:
                assert dec.feed(garbage) == []
            else:
                for i in range(0, len(garbage), chunk):
                    assert dec.feed(garbage[i:i + chunk]) == []
            _, peak = tracemalloc.get_traced_memory()
        finally:
            tracemalloc.stop()
        assert dec._buf.peak <= dec.max_buffer, chunk
        assert peak < 64 * 1024, (chunk, peak)
        assert dec.rejected > 100
        frames = dec.feed(bytes(p.MAX_FRAME) + tail)
        assert [f.seq for f in frames] == [7]


def test_a_stream_of_oversized_headers_is_dropped_two_bytes_at_a_time():
    dec = p.StreamDecoder()
    dec._buf = _RecordingBuffer()
    header = p.MAGIC + struct.pack("<BBIH", p.VERSION, 2, 1, p.MAX_PAYLOAD + 1)
    count = 100000
    assert dec.feed(header * count + p.encode_clock(9, 2.0))[-1].seq == 9
    assert dec.rejected >= count
    assert dec._buf.peak <= dec.max_buffer


@pytest.mark.parametrize("sender_stamp", [True, False], ids=["sender", "receipt"])
def test_relay_core_never_raises_and_publishes_only_sane_poses(sender_stamp):
    """100 000 decoded POSE items with wild content (unknown names, NaN, inf, negative and
    huge stamps, jumps, out-of-arena positions, bad quaternions) through the relay's logic:
    nothing raises, and every pose it would publish is finite, inside the arena, stamped
    within what a ROS time holds, and no faster than the body's limit."""
    from airground_formation.station.relay import RelayCore
    limits = PoseLimits()
    core = RelayCore(["drone", "g1", "g2"], limits, 120.0, use_sender_stamp=sender_stamp)
    rng = random.Random("relay-{}".format(sender_stamp))
    wild = [math.nan, math.inf, -math.inf, -5.0, 5e9, 1e300, -1e300]
    published = {}
    t = 0.0
    count = 0
    for i in range(N):
        t += 1.0 / 360
        name = rng.choice(["drone", "g1", "g2", "g3", "jammer", "x" * 20])
        stamp, x, y = t, 0.3 * math.sin(t), 0.3 * math.cos(t)
        kind = rng.random()
        if kind < 0.1:
            stamp = rng.choice(wild)
        elif kind < 0.2:
            x = rng.choice(wild)
        elif kind < 0.3:
            x += rng.uniform(-30.0, 30.0)
        q = (0.0, 0.0, 0.0, 1.0) if rng.random() < 0.9 else (rng.uniform(-2, 2), 0.0, 0.0,
                                                               rng.choice(wild + [0.5]))
        pose = p.Pose(name, stamp, x, y, 0.5, q[0], q[1], q[2], q[3])
        out = core.pose(pose, t + 100.0)
        if out is None:
            continue
        count += 1
        assert name in ("drone", "g1", "g2")
        values = (out.stamp, out.x, out.y, out.z, out.yaw)
        assert all(math.isfinite(v) for v in values), values
        assert 0.0 <= out.stamp < p.MAX_STAMP
        assert all(lo <= v <= hi for v, lo, hi in zip((out.x, out.y, out.z), limits.arena_min,
                                                       limits.arena_max))
        last = published.get(name)
        if last is not None and out.stamp > last.stamp:
            speed = math.hypot(out.x - last.x, out.y - last.y) / (out.stamp - last.stamp)
            assert speed <= limits.for_body(name).max_speed + 1e-9, (name, speed)
        published[name] = out
    assert count > 5000 and core.unknown_count > 0
    assert {"g3", "jammer"} <= core.unknown
