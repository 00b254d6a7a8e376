"""The stub's pacing (stub/pacing.py): the simulated clock held back while the station's
command stamps lag, released when a body's stamps stop advancing (a fault) or its link
closes. The server tests run the real StubServer in a thread, commanded over TCP on
127.0.0.1 by the bridge's own link core (RobotLink) with chosen stamps; every verdict is
a bound the pacing guarantees or a condition awaited with a deadline, never a speed."""

import math
import threading
import time

import pytest

from airground_formation.station.links import RobotLink
from airground_formation.stub.pacing import DEFAULT_MAX_LAG, Pacer
from airground_formation.stub.build import StubOptions, build_stub
from airground_formation.stub.server import IDLE_TIMEOUT
from airground_formation.stub.world import StubConfig

from waiting import wait_for

DT = StubConfig().physics_dt


def test_no_commands_no_hold():
    assert Pacer().limit(0.0) == math.inf


def test_the_oldest_newest_stamp_of_the_paced_bodies_plus_the_lag():
    pacer = Pacer(max_lag=0.04, timeout=0.25)
    pacer.command("g1", 1.00, wall=10.0)
    pacer.command("g2", 0.90, wall=10.0)
    pacer.command("drone", 1.20, wall=10.0)
    pacer.command("jammer", 0.10, wall=10.0)      # teleop is not waited for
    assert pacer.limit(10.1) == pytest.approx(0.94)
    pacer.command("g2", 0.80, wall=10.1)          # an older stamp changes nothing
    assert pacer.limit(10.1) == pytest.approx(0.94)
    pacer.command("g2", 1.10, wall=10.1)
    assert pacer.limit(10.1) == pytest.approx(1.04)


def test_a_body_whose_stamps_stop_advancing_is_not_waited_for():
    pacer = Pacer(max_lag=0.04, timeout=0.25)
    pacer.command("g1", 1.0, wall=10.0)
    pacer.command("g2", 5.0, wall=10.0)
    for k in range(10):                           # g1 repeats its stamp (a stuck clock)
        pacer.command("g1", 1.0, wall=10.0 + 0.05 * k)
        pacer.command("g2", 5.0 + k, wall=10.0 + 0.05 * k)
    assert pacer.limit(10.2) == pytest.approx(1.04)
    assert pacer.limit(10.3) == pytest.approx(14.04)   # g1 silent for 0.3 s > timeout
    pacer.forget("g2")
    assert pacer.limit(10.3) == math.inf


def test_a_station_that_stalls_as_a_whole_is_waited_for_up_to_the_stall_limit():
    """Every body's stamps stop within one period (the bridge, which sends them all,
    descheduled): the world waits for the ones that went quiet last, up to stall_limit s
    of wall time after they timed out, then runs free (the station is gone). One body
    quiet while the others go on is a fault of its own, not waited for."""
    pacer = Pacer(max_lag=0.04, timeout=0.25, stall_limit=2.0)
    for k in range(10):
        pacer.command("drone", 1.0 + 0.02 * k, wall=10.0 + 0.02 * k)
        pacer.command("g1", 0.99 + 0.02 * k, wall=10.0 + 0.02 * k)
        pacer.command("g2", 1.0 + 0.02 * k, wall=10.01 + 0.02 * k)
    assert pacer.limit(10.3) == pytest.approx(1.17 + 0.04)    # live: the oldest newest
    assert pacer.limit(11.0) == pytest.approx(1.17 + 0.04)    # all quiet: still held
    assert pacer.limit(10.19 + 0.25 + 2.0 - 0.01) == pytest.approx(1.21)
    assert pacer.limit(10.19 + 0.25 + 2.0 + 0.01) == math.inf  # gone
    pacer.command("g1", 1.5, wall=13.0)                         # back: paced again
    assert pacer.limit(13.0) == pytest.approx(1.54)
    # g1 quiet for good while the others go on: not waited for, nor when they stop
    for k in range(30):
        pacer.command("drone", 2.0 + 0.02 * k, wall=13.02 + 0.02 * k)
        pacer.command("g2", 2.0 + 0.02 * k, wall=13.02 + 0.02 * k)
    assert pacer.limit(13.6) == pytest.approx(2.58 + 0.04)
    pacer.forget("drone")
    pacer.forget("g2")
    assert pacer.limit(13.7) == math.inf


@pytest.mark.parametrize("kwargs", [{"max_lag": 0.0}, {"max_lag": -1.0},
                                    {"max_lag": math.nan}, {"timeout": 0.0},
                                    {"timeout": math.inf}, {"stall_limit": -1.0},
                                    {"stall_limit": math.inf}])
def test_bad_parameters_are_refused(kwargs):
    with pytest.raises(ValueError):
        Pacer(**kwargs)


def test_non_finite_stamps_are_ignored():
    pacer = Pacer()
    pacer.command("g1", math.nan, wall=0.0)
    pacer.command("g1", math.inf, wall=0.0)
    assert pacer.limit(0.0) == math.inf




class Served:
    def __init__(self, pacer, rate=4.0, idle_timeout=IDLE_TIMEOUT):
        starts = {"g1": (0.0, 0.0, 0.0), "g2": (1.0, 0.0, 0.0)}
        stub = build_stub(StubOptions(starts, StubConfig(mocap_noise=0.0, watchdog=10.0),
                                      command_port=0, mocap_addr=("127.0.0.1", 9), rate=rate,
                                      pacer=pacer, idle_timeout=idle_timeout))
        self.world, self.server = stub.world, stub.server
        self.thread = threading.Thread(target=self.server.run, daemon=True)
        self.thread.start()
        self.link = RobotLink("g1", "127.0.0.1", self.server.port, min_backoff=0.05,
                              max_backoff=0.2)
        wait_for(self.link.poll, 10.0, "the link")

    def close(self):
        self.link.close()
        self.server.stop()
        self.thread.join(10.0)
        assert not self.thread.is_alive()
        self.server.close()


def lagging(s):
    """(stamps, send): each send a command whose stamp advances by 1 us from 0, a station
    clock far behind the world's."""
    stamp = [0.0]

    def command():
        stamp[0] += 1e-6
        s.link.send_twist(stamp[0], 0.1, 0.0)
    return stamp, command


@pytest.fixture
def served():
    made = []

    def make(pacer, rate=4.0, **kwargs):
        made.append(Served(pacer, rate, **kwargs))
        return made[-1]
    yield make
    for s in made:
        s.close()


def test_the_world_waits_for_a_station_that_lags(served):
    # a body is waited for while its stamps advance within the pacer's timeout of wall time;
    # the default (0.25 s) would let a test thread starved that long between two commands
    # set the world free: a generous one here (the timeout has a test of its own)
    pacer = Pacer(max_lag=DEFAULT_MAX_LAG, timeout=60.0)
    s = served(pacer)
    # commands whose stamps advance, but stay near 0: the station's clock lags
    stamp, command = lagging(s)

    wait_for(lambda: pacer.holds > 20, 20.0, "the pacing to hold the world", step=command)
    # (the world ran free until the first command arrived: it is held where it was then)
    held_at = s.world.time
    highest = 0.0
    for _ in range(200):                          # 200 more commands, every 2 ms or later
        command()
        highest = max(highest, s.world.time)
        threading.Event().wait(0.002)
    assert highest <= max(held_at, stamp[0] + DEFAULT_MAX_LAG) + DT + 1e-9, (highest, held_at)
    # the station catches up: stamps at the world's time let it run on
    t_held = s.world.time
    wait_for(lambda: s.world.time > t_held + 0.5, 20.0, "the world to run on",
              step=lambda: s.link.send_twist(s.world.time, 0.1, 0.0))


def test_a_station_that_stops_commanding_is_not_waited_for(served):
    """Held while commands come (every 2 ms or later: the timeout, 2 s, is generous for a
    starved test thread), free again after 2 s of silence and the stall limit (the one
    body is the whole station: a stall is waited for that long), and not before."""
    timeout, stall = 2.0, 0.5
    pacer = Pacer(max_lag=DEFAULT_MAX_LAG, timeout=timeout, stall_limit=stall)
    s = served(pacer, idle_timeout=60.0)   # the silent link is not closed meanwhile
    stamp, command = lagging(s)

    wait_for(lambda: pacer.holds > 20, 20.0, "the pacing to hold the world", step=command)
    held_at = s.world.time
    for _ in range(20):
        last_sent = time.monotonic()   # before the stub can have received it
        command()
        threading.Event().wait(0.002)
    assert s.world.time <= held_at + DT + 1e-9
    # silence (a controller killed): after the timeout the world runs free, as without
    # pacing, and the robot's watchdog acts in simulated time
    wait_for(lambda: s.world.time > held_at + 0.5, 20.0, "the world to run free")
    assert time.monotonic() - last_sent >= timeout + stall   # not before


def test_without_a_pacer_the_world_runs_ahead_of_a_lagging_station(served):
    s = served(None)
    stamp, command = lagging(s)

    wait_for(lambda: s.world.time > 0.5, 20.0, "the world to run", step=command)
    assert s.world.time > stamp[0] + DEFAULT_MAX_LAG


def test_a_closed_link_is_not_waited_for(served):
    pacer = Pacer(max_lag=DEFAULT_MAX_LAG, timeout=60.0)
    s = served(pacer)
    stamp, command = lagging(s)

    wait_for(lambda: pacer.holds > 20, 20.0, "the pacing to hold the world", step=command)
    s.link.close()
    wait_for(lambda: s.world.time > 1.0, 20.0, "the world to run on after the link closed")


def _truncated_like_genpy(t):
    """What rospy.Time.from_sec(t).to_sec() gives: whole nanoseconds, truncated."""
    secs = int(t)
    return secs + int((t - secs) * 1e9) / 1e9


def test_a_lock_step_station_on_truncated_stamps_never_stalls_the_world():
    """A station that answers each CLOCK with a command stamped one tick behind (the
    bridge's own /clock lags the controllers' by a tick now and then: two subscriptions),
    as a ROS time (nanoseconds, truncated as genpy's from_sec does), keeps the world going.
    Its limit is then exactly the next tick, the one the station waits for. Before the
    world counted its steps and the limit had a nanosecond's tolerance, the world stopped
    a step before a tick whose stamp came back a nanosecond short (or whose summed time
    overshot it) and waited for the pacer's timeout (here 60 s), until the silent link was closed."""
    import socket
    from airground_formation.station import protocol as proto
    clock_sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    clock_sock.bind(("127.0.0.1", 0))
    clock_sock.settimeout(0.05)
    pacer = Pacer(max_lag=DEFAULT_MAX_LAG, timeout=60.0, bodies=("g1",))
    stub = build_stub(StubOptions({"g1": (0.0, 0.0, 0.0)},
                                  StubConfig(mocap_noise=0.0, watchdog=10.0), command_port=0,
                                  mocap_addr=clock_sock.getsockname(), rate=4.0, pacer=pacer))
    world, server = stub.world, stub.server
    thread = threading.Thread(target=server.run, daemon=True)
    thread.start()
    link = RobotLink("g1", "127.0.0.1", server.port, min_backoff=0.05, max_backoff=0.2)
    try:
        wait_for(link.poll, 10.0, "the link")
        link.send_twist(0.0, 0.0, 0.0)
        ticks, short = [], 0
        deadline = time.monotonic() + 120.0
        while (not ticks or ticks[-1] < 3.0) and time.monotonic() < deadline:
            try:
                data = clock_sock.recv(4096)
            except socket.timeout:
                continue
            frame = proto.decode(data)
            if frame.type != proto.FrameType.CLOCK:
                continue
            t = proto.decode_clock(frame)
            ticks.append(t)
            stamp = _truncated_like_genpy(ticks[-2] if len(ticks) > 1 else 0.0)
            short += stamp < ticks[-2] if len(ticks) > 1 else 0
            link.send_twist(stamp, 0.0, 0.0)
        assert ticks and ticks[-1] >= 3.0, "the world stalled at {}".format(
            ticks[-1] if ticks else None)
        # a stall ends only when the link, silent for the stub's IDLE_TIMEOUT, is closed
        # and no longer waited for: it must never have come to that
        assert server.counters.links_idle == 0, "the world stalled until the link was dropped"
        # the hazard was there: many ticks came back a nanosecond short
        assert short > 10, short
        # and the ticks stayed on the 50 Hz grid (steps counted, not summed); the first,
        # due at 0, goes out after the first step
        for k, t in enumerate(ticks[1:], start=1):
            assert abs(t - k / world.config.clock_rate) < 1e-12, (k, t)
    finally:
        link.close()
        server.stop()
        thread.join(10.0)
        server.close()
        clock_sock.close()
