"""Fuzz of the NatNet decoders (airground_formation.natnet.decode_packet).

For each message type, N = 100 000 datagrams from a seeded generator (a failure is
reproducible): random bytes under the type's header, valid messages with bytes flipped,
counts and byte counts forged, cut or lengthened (with the header's byte count kept
consistent or not), decoded with the right version or another one, and unmodified valid
messages. Only NatNetError subclasses may come out. A datagram that decodes must encode
back to a message that decodes to the same thing (compared by repr, so that NaN equals
NaN), an unmodified one must decode to the message it was made from, and a rigid body
with a non-finite pose is never tracking-valid.
"""

import random
import struct

import pytest

from airground_formation import natnet as nn
from airground_formation.errors import NatNetError
from test_natnet import VERSIONS, hand_frame, hand_modeldef

N = 100000
HEADER = struct.Struct("<HH")
EXTREMES = (0x7FFFFFFF, 0xFFFFFFFF, 0x80000000, 0x0000FFFF, 0x00010000, 1000, 1001, 2001,
            16001, 10001, 257, 65503)


def _rand_bytes(rng, n):
    return rng.getrandbits(8 * n).to_bytes(n, "little") if n > 0 else b""


def _f(rng):
    return struct.unpack("<f", struct.pack("<f", rng.uniform(-100.0, 100.0)))[0]


def _random_frame(rng, v):
    bodies = tuple(nn.RigidBody(rng.randint(-5, 5), (_f(rng), _f(rng), _f(rng)),
                                (_f(rng), _f(rng), _f(rng), _f(rng)), _f(rng),
                                rng.randrange(4)) for _ in range(rng.randrange(5)))
    frame = hand_frame(v)[1] if rng.random() < 0.5 else nn.FrameOfData(
        rng.randrange(1 << 31), rigid_bodies=bodies, timestamp=rng.uniform(0, 1e5),
        params=rng.randrange(4),
        labeled_markers=tuple(nn.LabeledMarker(rng.randrange(1 << 20), (_f(rng), 0.0, 1.0))
                              for _ in range(rng.randrange(3))),
        precision_timestamp_secs=0 if v >= (4, 1) else None,
        precision_timestamp_frac=0 if v >= (4, 1) else None)
    return frame._replace(rigid_bodies=bodies) if rng.random() < 0.5 else frame


def _random_modeldef(rng, v):
    if rng.random() < 0.5:
        return nn.decode_packet(hand_modeldef(v)[0], v)
    descs = []
    for _ in range(rng.randrange(5)):
        name = rng.choice(["drone", "g1", "g2", "jammer", "x" * rng.randrange(1, 40)])
        if rng.random() < 0.3:
            descs.append(nn.markerset_description(name, ["m{}".format(k) for k in range(3)]))
        else:
            markers = tuple(nn.RigidBodyMarkerDescription((_f(rng), _f(rng), _f(rng)),
                                                          rng.randrange(10),
                                                          "m" if v >= (4, 0) else "")
                            for _ in range(rng.randrange(4)))
            descs.append(nn.RigidBodyDescription(name, rng.randrange(100), -1,
                                                 (_f(rng), _f(rng), _f(rng)), markers))
    return nn.ModelDef(tuple(descs))


def _mutate(rng, data, kind):
    """A changed copy of a valid datagram; the header's byte count is made to agree with
    the new payload unless ``kind`` says otherwise."""
    mid = HEADER.unpack_from(data)[0]
    payload = bytearray(data[4:])
    keep_header = False
    if kind == 0 and payload:                         # flip 1..4 bytes
        for _ in range(rng.randint(1, 4)):
            payload[rng.randrange(len(payload))] ^= rng.randint(1, 255)
    elif kind == 1 and len(payload) >= 4:             # forge a count or byte count
        at = rng.randrange(0, len(payload) - 3)
        value = rng.choice(EXTREMES) if rng.random() < 0.7 else rng.getrandbits(32)
        struct.pack_into("<I", payload, at, value & 0xFFFFFFFF)
    elif kind == 2:                                   # cut
        payload = payload[:rng.randrange(len(payload) + 1)]
    elif kind == 3:                                   # lengthen
        payload += _rand_bytes(rng, rng.randint(1, 40))
    elif kind == 4:                                   # header disagrees with the datagram
        keep_header = True
        payload = payload[:rng.randrange(len(payload) + 1)] if rng.random() < 0.5 else \
            payload + _rand_bytes(rng, rng.randint(1, 8))
    elif kind == 5:                                   # insert or delete a run of bytes
        at = rng.randrange(len(payload) + 1)
        if rng.random() < 0.5:
            payload[at:at] = _rand_bytes(rng, rng.randint(1, 12))
        else:
            del payload[at:at + rng.randint(1, 12)]
    declared = HEADER.unpack_from(data)[1] if keep_header else len(payload)
    return HEADER.pack(mid, min(declared, 0xFFFF)) + bytes(payload)


def _check_decoded(msg, version, data):
    """Encoding gives the datagram back (but a NaN's bits, or a sender's bytes after the
    fields, or a flag byte's value: then the re-encoded message decodes the same)."""
    encoded = nn.encode_packet(msg, version)
    if encoded != data:
        assert repr(nn.decode_packet(encoded, version)) == repr(msg)
    if isinstance(msg, nn.FrameOfData):
        bodies = list(msg.rigid_bodies) + [b for s in msg.skeletons for b in s.rigid_bodies]
        for b in bodies:
            assert not b.tracking_valid or b.pose_finite


POOL = 64   # valid datagrams per version, made once: the loop mutates copies of them


def _fuzz(make_valid, mid, seed, versioned=True):
    """N datagrams for message id ``mid``, made from a pool of valid ones (each pooled
    datagram round trips when it is made); returns (accepted, rejected, errors by class)."""
    rng = random.Random(seed)
    pools = {v: [] for v in VERSIONS}
    for v in VERSIONS:
        for _ in range(POOL):
            data = make_valid(rng, v)
            pools[v].append((data, nn.decode_packet(data, v)))
    accepted = rejected = 0
    errors = {}
    # Kinds 6 to 8 draw a pooled datagram as it is (320 of them, 30 000 draws): decode_packet
    # is a pure function of (bytes, version), so each pair is decoded and checked on its
    # first draw and its outcome (accepted, or the error class) counted for every draw.
    outcomes = {}
    for i in range(N):
        v = VERSIONS[(i // 10) % len(VERSIONS)]   # every kind below in every version
        kind = i % 10
        valid, original = pools[v][rng.randrange(POOL)]
        decode_as = v
        if kind == 9:                                  # random bytes under the header
            payload = _rand_bytes(rng, rng.choice((0, 1, 4, 8, 16, rng.randint(0, 400))))
            data = HEADER.pack(mid, len(payload)) + payload
        elif kind == 8 and versioned:                  # the right bytes, the wrong version
            data = valid
            decode_as = rng.choice([w for w in VERSIONS if w != v])
        elif kind in (6, 7):                           # unmodified
            data = valid
        else:
            data = _mutate(rng, valid, kind)
        pooled = (data, decode_as) if data is valid else None
        if pooled in outcomes:
            name = outcomes[pooled]
            if name is None:
                accepted += 1
            else:
                rejected += 1
                errors[name] = errors.get(name, 0) + 1
            continue
        try:
            msg = nn.decode_packet(data, decode_as)
        except NatNetError as exc:
            rejected += 1
            errors[type(exc).__name__] = errors.get(type(exc).__name__, 0) + 1
            if pooled is not None:
                outcomes[pooled] = type(exc).__name__
            continue
        except Exception as exc:  # pragma: no cover - the failure this test looks for
            pytest.fail("{}: {} on {!r} (NatNet {})".format(type(exc).__name__, exc, data,
                                                            decode_as))
        accepted += 1
        if kind in (6, 7):
            assert msg == original or repr(msg) == repr(original)
        else:
            _check_decoded(msg, decode_as, data)
        if pooled is not None:
            outcomes[pooled] = None
    assert accepted + rejected == N
    return accepted, rejected, errors


def test_fuzz_frames_of_data():
    def valid(rng, v):
        return nn.encode_packet(_random_frame(rng, v), v)
    accepted, rejected, errors = _fuzz(valid, nn.NAT_FRAMEOFDATA, 7001)
    assert accepted >= N // 5 and rejected >= N // 2
    assert {"Truncated", "BadCount", "BadLength", "BadSectionSize", "BadString"} <= set(errors)


def test_fuzz_model_definitions():
    def valid(rng, v):
        return nn.encode_packet(_random_modeldef(rng, v), v)
    accepted, rejected, errors = _fuzz(valid, nn.NAT_MODELDEF, 7002)
    assert accepted >= N // 5 and rejected >= N // 3
    assert {"Truncated", "BadCount", "BadLength", "BadSectionSize", "BadString",
            "BadValue"} <= set(errors)


def _name(rng):
    return rng.choice(["Motive", "PacketClient", "Ping", "", "é" * rng.randrange(1, 100)])


def _v4(rng):
    return tuple(rng.randrange(256) for _ in range(4))


COMMANDS = {
    "connect": (nn.NAT_CONNECT, lambda rng, v: nn.encode_packet(
        nn.Connect() if rng.random() < 0.2 else
        nn.Connect(nn.Sender(_name(rng), _v4(rng), _v4(rng)), rng.random() < 0.5, _v4(rng)))),
    "server_info": (nn.NAT_SERVERINFO, lambda rng, v: nn.encode_packet(
        nn.ServerInfo(_name(rng), _v4(rng), (v.major, v.minor, 0, 0)) if rng.random() < 0.3
        else nn.ServerInfo(_name(rng), _v4(rng), (v.major, v.minor, 0, 0),
                           rng.getrandbits(64), rng.randrange(65536), rng.random() < 0.5,
                           _v4(rng)))),
    "request_modeldef": (nn.NAT_REQUEST_MODELDEF, lambda rng, v: nn.encode_packet(
        nn.RequestModelDef(rng.choice((None, 3, rng.getrandbits(32)))))),
    "keepalive": (nn.NAT_KEEPALIVE, lambda rng, v: nn.encode_packet(nn.KeepAlive())),
    "echo_request": (nn.NAT_ECHOREQUEST, lambda rng, v: nn.encode_packet(
        nn.EchoRequest(rng.getrandbits(64)))),
    "echo_response": (nn.NAT_ECHORESPONSE, lambda rng, v: nn.encode_packet(
        nn.EchoResponse(rng.getrandbits(64), rng.getrandbits(64)))),
    "unrecognized_request": (nn.NAT_UNRECOGNIZED_REQUEST, lambda rng, v: nn.encode_packet(
        nn.UnrecognizedRequest(_rand_bytes(rng, rng.randrange(20))))),
}


@pytest.mark.parametrize("name", sorted(COMMANDS))
def test_fuzz_command_channel_messages(name):
    mid, valid = COMMANDS[name]
    accepted, rejected, errors = _fuzz(valid, mid, "natnet-" + name, versioned=False)
    assert accepted >= N // 5
    if name != "unrecognized_request":      # any payload is an unrecognized request's
        assert rejected >= N // 10 and "BadLength" in errors


def test_fuzz_any_datagram():
    """Fully random datagrams (any id, any byte count): N of them, and the SDK's
    one-NUL tolerance only for requests."""
    rng = random.Random(7003)
    accepted = 0
    for i in range(N):
        n = rng.choice((0, 1, 2, 3, 4, 5, 8, rng.randint(0, 300)))
        data = bytearray(_rand_bytes(rng, n))
        if n >= 4 and i % 2:
            struct.pack_into("<HH", data, 0, rng.choice((0, 1, 4, 5, 7, 10, 12, 13, 100,
                                                         rng.randrange(65536))), n - 4)
        try:
            nn.decode_packet(bytes(data), rng.choice(VERSIONS))
            accepted += 1
        except NatNetError:
            pass
    assert 0 < accepted < N // 2
