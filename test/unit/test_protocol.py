"""The wire protocol: round trips, every kind of bad frame, and a generated-frame fuzz."""

import random
import struct
import zlib

import pytest

from airground_formation.station import protocol as p


def test_round_trips():
    assert p.decode_twist(p.decode(p.encode_twist(7, p.Twist(1.5, 0.2, -0.3)))) == (1.5, 0.2, -0.3)
    att = p.decode_attitude(p.decode(p.encode_attitude(8, p.Attitude(2.0, 0.01, -0.02))))
    assert att == (2.0, 0.01, -0.02)
    pose = p.Pose("jammer", 3.0, 1.0, 2.0, 0.0, 0.0, 0.0, 0.0, 1.0)
    assert p.decode_pose(p.decode(p.encode_pose(9, pose))) == pose
    assert p.decode_hello(p.decode(p.encode_hello(1, "g2"))) == "g2"
    assert p.decode_clock(p.decode(p.encode_clock(2, 12.5))) == 12.5
    stamp, mode = p.decode_drone_mode(p.decode(p.encode_drone_mode(3, 1.0, p.DroneMode.LAND)))
    assert mode == p.DroneMode.LAND
    frame = p.decode(p.encode_twist(0xFFFFFFFF, p.Twist(0, 0, 0)))
    assert frame.seq == 0xFFFFFFFF and frame.type == p.FrameType.TWIST


def _good():
    return bytearray(p.encode_twist(5, p.Twist(1.0, 0.1, 0.0)))


@pytest.mark.parametrize("mutate,error", [
    (lambda b: b.__setitem__(0, ord("X")), p.BadMagic),
    (lambda b: b.__setitem__(2, 9), p.BadVersion),
    (lambda b: b.__setitem__(len(b) - 1, b[-1] ^ 0xFF), p.BadChecksum),
    (lambda b: b.__setitem__(12, b[12] ^ 0x01), p.BadChecksum),
    (lambda b: b.__delitem__(slice(len(b) - 3, len(b))), p.BadLength),
    (lambda b: b.extend(b"\x00"), p.BadLength),
    (lambda b: b.__delitem__(slice(5, len(b))), p.BadLength),
])
def test_bad_frames_are_named(mutate, error):
    frame = _good()
    mutate(frame)
    with pytest.raises(error):
        p.decode(bytes(frame))


def _forge(ftype, payload, seq=1):
    body = struct.pack("<BBIH", p.VERSION, ftype, seq, len(payload)) + payload
    return p.MAGIC + body + struct.pack("<I", zlib.crc32(body) & 0xFFFFFFFF)


def test_valid_crc_but_bad_content():
    with pytest.raises(p.UnknownType):
        p.decode(_forge(99, b""))
    with pytest.raises(p.BadLength):
        p.decode(_forge(2, b"\x00" * (p.MAX_PAYLOAD + 1)))
    with pytest.raises(p.BadPayload, match="non-finite"):
        p.decode_twist(p.decode(_forge(2, struct.pack("<3d", 0.0, float("nan"), 0.0))))
    with pytest.raises(p.BadPayload):
        p.decode_twist(p.decode(_forge(2, b"\x00" * 16)))
    with pytest.raises(p.BadPayload):
        p.decode_hello(p.decode(_forge(1, b"\x05ab")))
    with pytest.raises(p.BadPayload):
        p.decode_hello(p.decode(_forge(1, b"\x02\xff\xfe")))
    with pytest.raises(p.BadPayload):
        p.decode_drone_mode(p.decode(_forge(4, struct.pack("<dB", 0.0, 7))))
    with pytest.raises(p.BadPayload):
        p.decode_clock(p.decode(_forge(17, struct.pack("<d", -1.0))))
    with pytest.raises(p.BadLength):
        p.encode(p.FrameType.TWIST, 1, b"\x00" * (p.MAX_PAYLOAD + 1))


def test_stream_decoder_resynchronises_and_counts():
    good = [p.encode_twist(i, p.Twist(float(i), 0.1, 0.0)) for i in range(1, 6)]
    corrupt = bytearray(good[2])
    corrupt[15] ^= 0xFF
    stream = b"junk" + good[0] + good[1] + bytes(corrupt) + b"AG" + good[3] + good[4]
    dec = p.StreamDecoder()
    frames = []
    for i in range(0, len(stream), 3):  # slow arrival: three bytes at a time
        frames.extend(dec.feed(stream[i:i + 3]))
    assert [f.seq for f in frames] == [1, 2, 4, 5]
    assert dec.rejected >= 2


def test_stream_decoder_bounds_its_buffer():
    dec = p.StreamDecoder()
    # a header that announces a huge payload, then garbage without a magic
    dec.feed(b"AG" + struct.pack("<BBIH", 1, 2, 1, 60000))
    dec.feed(bytes(200000))
    assert len(dec._buf) <= dec.max_buffer
    assert dec.feed(p.encode_clock(3, 1.0))[0].seq == 3


def test_sequence_tracker():
    tr = p.SequenceTracker()
    assert tr.accept(10) and tr.accept(13) and not tr.accept(12) and not tr.accept(13)
    assert tr.lost == 2 and tr.out_of_order == 2
    tr2 = p.SequenceTracker()
    assert tr2.accept(0xFFFFFFFE) and tr2.accept(1)  # wrap-around
    assert tr2.lost == 2


DECODERS = (p.decode_twist, p.decode_attitude, p.decode_pose, p.decode_hello, p.decode_clock,
            p.decode_drone_mode, p.decode_status)


def test_fuzz_no_exception_escapes():
    """Generated frames (random bytes, mutated valid frames, forged valid-CRC frames)
    through both decoders: only FrameError may come out."""
    rng = random.Random(1234)
    seeds = [p.encode_twist(1, p.Twist(1, 2, 3)), p.encode_clock(2, 3.0),
             p.encode_pose(3, p.Pose("g1", 1, 2, 3, 4, 0, 0, 0, 1)), p.encode_hello(4, "drone")]
    stream = p.StreamDecoder()
    for i in range(20000):
        kind = i % 3
        if kind == 0:
            data = bytes(rng.getrandbits(8) for _ in range(rng.randrange(0, 60)))
        elif kind == 1:
            data = bytearray(rng.choice(seeds))
            for _ in range(rng.randrange(1, 4)):
                data[rng.randrange(len(data))] = rng.getrandbits(8)
            data = bytes(data)
        else:
            data = _forge(rng.choice(list(p.FrameType)), bytes(rng.getrandbits(8) for _ in
                                                              range(rng.randrange(0, 80))))
        try:
            frame = p.decode(data)
            for dec in DECODERS:
                try:
                    dec(frame)
                except p.FrameError:
                    pass
        except p.FrameError:
            pass
        for frame in stream.feed(data):
            assert isinstance(frame, p.Frame)
