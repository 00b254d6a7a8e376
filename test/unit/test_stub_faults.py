"""The stub's fault injection (docs/reliability.md): bad poses, link outages, the mocap
stream's timing faults (pauses, bursts, jitter), and the command-line checks of their
windows."""

import math
import threading
import time

import pytest

from airground_formation import cli
from airground_formation.station.links import RobotLink
from airground_formation.stub.build import StubOptions, build_stub
from airground_formation.stub.world import StubConfig, StubWorld, corrupt_pose


@pytest.mark.parametrize("argv,message", [
    (["--bad-poses", "g9:1:2:nan"], "--bad-poses: no body 'g9' in scenario triangle_top"),
    (["--link-outage", "g1:3:2"], "--link-outage: need 0 <= START < END"),
    (["--blackout", "drone:-1:2"], "--blackout: need 0 <= START < END"),
    (["--link-outage", "jammer:1:2"], "no body 'jammer'"),
    (["--mocap-pause", "g9:1:0.5"], "--mocap-pause: no body 'g9' in scenario triangle_top"),
    (["--mocap-burst", "all:1:0"], "--mocap-burst: need START >= 0 and DURATION > 0"),
    (["--mocap-pause", "drone:-1:0.5"], "--mocap-pause: need START >= 0 and DURATION > 0"),
    (["--mocap-jitter", "-0.01"], "--mocap-jitter out of range"),
    (["--mocap-jitter", "nan"], "--mocap-jitter out of range"),
])
def test_fault_windows_are_checked(argv, message, capsys):
    assert cli.main(["stub", "--scenario", "triangle_top"] + argv) == 2
    assert message in capsys.readouterr().err


def test_bad_pose_kind_is_checked(capsys):
    with pytest.raises(SystemExit):
        cli.main(["stub", "--scenario", "triangle_top", "--bad-poses", "g1:1:2:wild"])
    assert "KIND must be one of nan, inf, arena, jump" in capsys.readouterr().err


def test_mocap_window_format_is_checked(capsys):
    with pytest.raises(SystemExit):
        cli.main(["stub", "--scenario", "triangle_top", "--mocap-burst", "drone:1"])
    assert "expected BODY|all:START:DURATION, got 'drone:1'" in capsys.readouterr().err


def _released(config, until=1.6, bodies=("g1", "g2")):
    world = StubWorld({b: (float(i), 0.0, 0.0) for i, b in enumerate(bodies)}, config)
    out = []
    while world.time < until:
        out += [(world.time, p) for p in world.step()]
    return world, out


def test_mocap_pause_drops_and_burst_holds_then_sends_at_once():
    """--mocap-pause g1:0.5:0.2 drops G1's samples captured in [0.5, 0.7); --mocap-burst
    all:1.0:0.2 holds every sample captured in [1.0, 1.2) and sends them all at 1.2 s,
    capture stamps unchanged and in order; the other samples are untouched."""
    cfg = StubConfig(mocap_noise=0.0, mocap_pauses=(("g1", 0.5, 0.7),),
                     mocap_bursts=(("all", 1.0, 1.2),))
    world, out = _released(cfg)
    g1 = [p.stamp for _, p in out if p.name == "g1"]
    assert not [t for t in g1 if 0.5 <= t < 0.7] and [t for t in g1 if 0.7 <= t < 0.8]
    assert [p for _, p in out if p.name == "g2" and 0.5 <= p.stamp < 0.7]
    assert world.mocap.paused == 24                      # 0.2 s at 120 Hz
    held = [(t, p) for t, p in out if 1.0 <= p.stamp < 1.2]
    assert len(held) == world.mocap.held == 48           # both bodies, 0.2 s
    assert {round(t, 6) for t, _ in held} == {1.2}       # one burst at the window's end
    assert [p.stamp for _, p in held] == sorted(p.stamp for _, p in held)
    others = [(t, p) for t, p in out if not 1.0 <= p.stamp < 1.2]
    assert all(t - p.stamp < 1e-9 for t, p in others)     # no latency configured


def test_mocap_jitter_delays_each_send_keeps_the_order_and_the_noise():
    world, out = _released(StubConfig(seed=4, mocap_jitter=0.02))
    lags = [t - p.stamp for t, p in out]
    assert min(lags) >= 0.0 and max(lags) <= 0.02 + world.config.physics_dt + 1e-9
    assert max(lags) > 0.01                              # it does delay
    assert [t for t, _ in out] == sorted(t for t, _ in out)
    by_stamp = [p.stamp for _, p in out]
    assert by_stamp == sorted(by_stamp)                  # never overtakes
    # the same poses as without jitter (its own random stream): only the send times move
    _, plain = _released(StubConfig(seed=4))
    assert [p for _, p in plain if p.stamp < 1.5] == [p for _, p in out if p.stamp < 1.5]


def test_corrupt_pose_kinds():
    assert math.isnan(corrupt_pose("nan", 1.0, 2.0, 0.0)[0])
    assert corrupt_pose("inf", 1.0, 2.0, 0.0)[1] == math.inf
    assert corrupt_pose("arena", 1.0, 2.0, 0.0) == (51.0, 2.0, 0.0)
    assert corrupt_pose("jump", 1.0, 2.0, 0.0) == (3.0, 2.0, 0.0)
    with pytest.raises(ValueError):
        corrupt_pose("other", 0.0, 0.0, 0.0)


def test_bad_poses_are_sent_in_their_window_only():
    world = StubWorld({"g1": (0.0, 0.0, 0.0)},
                      StubConfig(mocap_noise=0.0, mocap_heading_noise=0.0,
                                 bad_poses=(("g1", 0.5, 1.0, "arena"),)))
    xs = []
    while world.time < 1.5:
        xs += [(p.stamp, p.x) for p in world.step()]
    inside = [x for t, x in xs if 0.5 <= t < 1.0]
    outside = [x for t, x in xs if not 0.5 - 1e-9 <= t < 1.0]
    assert inside and all(x == 50.0 for x in inside)
    assert outside and all(x == 0.0 for x in outside)
    assert world.mocap.corrupted == len(inside) == 60


def test_link_outage_closes_and_refuses_the_link_then_lets_it_back():
    """Real TCP: G1's link is cut at 0.3 s and refused until 0.8 s; the stub's watchdog
    stops G1; the link comes back after the outage and G1 drives again.

    The stub and the link share a wall clock that the test advances by 5 ms per poll and
    the stub then catches up with: simulated time follows the test thread's progress,
    so a starved test thread cannot let the outage pass without a reconnection attempt in
    it. G1's speed is recorded at every physics step by the world's own thread."""
    cfg = StubConfig(mocap_noise=0.0, link_outages=(("g1", 0.3, 0.8),))
    wall, stub_reads = [0.0], []

    def stub_clock():
        if not stub_reads:
            stub_reads.append(wall[0])
        return wall[0]
    stub = build_stub(StubOptions({"g1": (0.0, 0.0, 0.0)}, cfg, command_port=0,
                                  mocap_addr=("127.0.0.1", 9), rate=1.0, wall_clock=stub_clock))
    world, server = stub.world, stub.server
    g1 = world.unicycles["g1"]
    speeds = []
    step = g1.step

    def recording(dt, now):
        step(dt, now)
        speeds.append((now, g1.v))
    g1.step = recording
    thread = threading.Thread(target=server.run, kwargs={"duration": 1.6})
    thread.start()
    link = RobotLink("g1", "127.0.0.1", server.port, min_backoff=0.05, max_backoff=0.1,
                     clock=lambda: wall[0])
    deadline = time.monotonic() + 60.0
    try:
        while not stub_reads:   # the stub's start read the clock: at 0
            assert time.monotonic() < deadline, "the stub did not start"
            threading.Event().wait(0.001)
        while thread.is_alive():
            assert time.monotonic() < deadline, "the stub did not reach 1.6 s"
            if link.poll():
                link.send_twist(world.time, 0.2, 0.0)
            wall[0] += 0.005
            target = min(wall[0], 1.6) - cfg.physics_dt   # as far as the stub steps
            while world.time < target - 1e-9 and thread.is_alive():
                assert time.monotonic() < deadline, "the stub did not step"
                threading.Event().wait(0.001)
    finally:
        link.close()
        thread.join()
        server.close()
    assert server.counters.outage_closes >= 2          # the cut, then refusals
    assert g1.watchdog_stops >= 1
    assert all(v == 0.0 for t, v in speeds if 0.6 <= t < 0.8)   # stopped in the outage
    assert any(v == 0.2 for t, v in speeds if t >= 1.0)         # and driving again after
    assert link.counters.connects >= 3


def test_an_unresolvable_mocap_destination_is_retried_not_fatal(monkeypatch):
    """In docker compose the station's name may not resolve before its container starts:
    the stub keeps simulating and looks the name up once a second, not per datagram
    (about 360 datagrams a second here)."""
    import socket as socket_module
    from airground_formation.stub import server as stub_module
    lookups = []

    def failing_lookup(*args, **kwargs):
        lookups.append(args[0])
        raise socket_module.gaierror(-2, "Name or service not known")

    monkeypatch.setattr(stub_module.socket, "getaddrinfo", failing_lookup)
    stub = build_stub(StubOptions({"g1": (0.0, 0.0, 0.0)}, command_port=0,
                                  mocap_addr=("station", 7411), rate=2.0))
    world, server = stub.world, stub.server
    try:
        server.run(duration=4.0)   # 2 s of wall time
    finally:
        server.close()
    assert world.time >= 3.99 and world.mocap.sent > 400
    assert 2 <= len(lookups) <= 3 and set(lookups) == {"station"}


def test_a_rate_beyond_the_measured_faithful_one_is_warned_about():
    from airground_formation.cli.stub import MAX_FAITHFUL_RATE, rate_warning
    assert rate_warning(MAX_FAITHFUL_RATE) == "" and rate_warning(1.0) == ""
    text = rate_warning(MAX_FAITHFUL_RATE + 1)
    assert "--rate 4" in text and "collide" in text
