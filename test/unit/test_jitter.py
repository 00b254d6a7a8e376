"""The live loop under timing jitter, without ROS (docs/reliability.md, "Timing jitter").

A harness steps the stub's world (:class:`StubWorld`, with its mocap timing faults:
pauses, bursts, jitter of the send times) and the ground station's cores in one process
on the simulated clock: every mocap datagram the world releases goes through the relay's
logic (:class:`RelayCore`, sender stamps as in sim.launch) and, when the relay would
publish it, to the trackers of the controllers that subscribe to that body; the
controllers run at 1/dT = 50 Hz and their commands reach the stub at once. So a pause
or a burst in the pose stream is injected deterministically, and nothing depends on how
fast the machine is.
"""

import math

import numpy as np
import pytest

from airground_formation.core.control import GroundLimits
from airground_formation.station.drone_control import DroneControllerCore
from airground_formation.station.ground_control import GroundControllerCore
from airground_formation.station.relay import RelayCore
from airground_formation.station.tracking import PoseFilter, PoseLimits, TrackedBody
from airground_formation.study.scenario import load_scenario
from airground_formation.stub.world import StubConfig, StubWorld
from airground_formation.synthesis.gains import load_controller_gains

LIMITS = PoseLimits()
Q0 = (0.0, 0.0, 0.0, 1.0)


def periodic(body, pause, period, start, end):
    """Windows (body, t0, t1) of ``pause`` s every ``period`` s from ``start`` to ``end``:
    what a station too busy to take a pose more often than once a ``period`` does."""
    windows, t = [], start
    while t < end - 1e-9:
        windows.append((body, t, t + pause))
        t += period
    return tuple(windows)


class Loop:
    """The stub's world closed by the station's cores (relay, drone, G1 and G2)."""

    def __init__(self, scenario="line_segment", **faults):
        sc = load_scenario(scenario)
        gains = load_controller_gains(sc.gains_path)
        self.world = StubWorld({"drone": sc.drone_start, "g1": sc.g1_start,
                                "g2": sc.g2_start}, StubConfig(**faults))
        self.relay = RelayCore(["drone", "g1", "g2"], LIMITS, 120.0)
        self.drone = DroneControllerCore(gains, sc.target, LIMITS)
        self.g1 = GroundControllerCore("g1", gains, sc.target, GroundLimits(), LIMITS)
        self.g2 = GroundControllerCore("g2", gains, sc.target, GroundLimits(), LIMITS)
        self.subscribers = {"drone": (self.drone.drone, self.g1.reference),
                            "g1": (self.g1.own, self.g2.reference), "g2": (self.g2.own,)}
        self.dt = gains.model.dt
        self._next_tick = 0.0
        self.log = []   # per tick: (t, x, y, vx, vy, vx_est, vy_est, ok)

    def run(self, until):
        world = self.world
        while world.time < until - 1e-9:
            for pose in world.step():
                sample = self.relay.pose(pose, world.time)
                if sample is not None:
                    for track in self.subscribers[pose.name]:
                        track.update(sample.stamp, *pose[2:])
            if world.time + 1e-9 >= self._next_tick:
                self._next_tick += self.dt
                now = world.time
                phi, theta, ok = self.drone.step(now)
                world.drone.command_attitude(phi, theta, now)
                world.unicycles["g1"].command(*self.g1.step(now)[:2], now)
                world.unicycles["g2"].command(*self.g2.step(now)[:2], now)
                d = world.drone
                vx, vy = self.drone.drone.velocity.velocity()
                self.log.append((now, d.pos[0], d.pos[1], d.vel[0], d.vel[1], vx, vy, ok))
        return self

    def arr(self, t0=0.0, t1=math.inf):
        a = np.array(self.log)
        return a[(a[:, 0] >= t0) & (a[:, 0] < t1)]

    def deviation_from(self, other):
        """The largest distance of the drone from where it is in ``other`` (same ticks)."""
        a, b = self.arr(), other.arr()
        n = min(len(a), len(b))
        return float(np.max(np.hypot(a[:n, 1] - b[:n, 1], a[:n, 2] - b[:n, 2])))

    def speed(self, t0=0.0, t1=math.inf):
        a = self.arr(t0, t1)
        return np.hypot(a[:, 3], a[:, 4])

    def velocity_error(self, t0, t1):
        """RMS of (estimated - true) drone velocity over the ticks with a fresh pose."""
        a = self.arr(t0, t1)
        a = a[a[:, 7] > 0]
        return float(np.sqrt(np.mean((a[:, 5] - a[:, 3]) ** 2 + (a[:, 6] - a[:, 4]) ** 2)))


@pytest.fixture(scope="module")
def setup_gains():
    sc = load_scenario("line_segment")
    return sc, load_controller_gains(sc.gains_path)


@pytest.fixture(scope="module")
def undisturbed():
    return Loop().run(15.0)


# --- the smallest disturbance that made the drone wander ---------------------------------

def test_poses_just_over_stale_timeout_apart_do_not_make_the_drone_wander(undisturbed):
    """2 s of drone poses reaching the station one at a time, 0.1 s apart (a pause of
    0.092 s every 0.1 s: the station takes one pose per 0.1 s, as a busy node with a
    queue of 1 does; 33 ms of wall time at rate 3). Before the fix each pose came after
    a gap longer than stale_timeout, so the velocity estimate was reset to zero at every
    pose: the drone's derivative term (1.244 rad per m/s against 0.077 rad per m) was
    gone, the drone accelerated past 3 m/s, the relay rejected it as jumping, the
    controller held it level, and it coasted away, its poses rejected for good (55 m
    from the undisturbed run at 20 s). 1.7 s of it was the shortest that did this, 0.3 s
    already took the drone 0.1 m off its path (docs/reliability.md, "Timing jitter")."""
    loop = Loop(mocap_pauses=periodic("drone", 0.092, 0.1, 0.5, 2.5)).run(15.0)
    drone = loop.relay.tracks["drone"].filter
    assert drone.rejected.jump == 0 and drone.rejected.out_of_arena == 0
    assert loop.speed().max() < 0.6, loop.speed().max()
    assert loop.deviation_from(undisturbed) < 0.1
    assert not loop.drone.drone.stale(loop.world.time)


# --- each cause on its own ------------------------------------------------------------------

def test_velocity_is_carried_across_gaps_longer_than_stale_timeout():
    """One pose per 0.11 s of a body at 0.5 m/s: each comes after a gap longer than
    stale_timeout (0.1 s). Before the fix the estimate was reset at each of them and read
    (0, 0) at every control tick."""
    track = TrackedBody(LIMITS.for_body("drone"))
    for k in range(10):
        t = 0.11 * k
        track.update(t, 0.5 * t, -1.0, 1.0, *Q0)
        if k >= 1:
            assert track.velocity.velocity() == pytest.approx((0.5, 0.0), abs=1e-9)
            assert track.velocity.known
    # a gap longer than the estimator's max_gap (0.5 s): no velocity carried across it
    track.update(0.99 + 0.6, 0.5 * 1.59, -1.0, 1.0, *Q0)
    assert not track.velocity.known and track.velocity.velocity() == (0.0, 0.0)


def test_a_source_restart_does_not_freeze_the_velocity():
    """A stub restarted with a reset clock: the filter starts afresh (restart_jump), and so
    must the velocity (an estimator ignoring every stamp older than its last would keep
    the old velocity until the new clock caught up)."""
    track = TrackedBody(LIMITS.for_body("drone"))
    for k in range(20):
        track.update(50.0 + k / 120.0, 0.5 * k / 120.0, 0.0, 1.0, *Q0)
    assert track.velocity.velocity()[0] == pytest.approx(0.5)
    track.update(0.0, 0.0, 0.0, 1.0, *Q0)
    assert track.velocity.velocity() == (0.0, 0.0)       # one sample: no velocity yet
    track.update(1 / 120.0, 0.0, -0.2 / 120.0, 1.0, *Q0)
    assert track.velocity.velocity() == pytest.approx((0.0, -0.2))


def test_the_drone_law_never_runs_on_a_velocity_it_does_not_have(setup_gains):
    """The first pose after a gap longer than the estimator's max_gap gives a position but
    no velocity. Before the fix the law ran with (0, 0) for it: a drone flying at 0.4 m/s
    got no damping at all. Now it keeps braking until a second pose gives the velocity."""
    sc, gains = setup_gains
    core = DroneControllerCore(gains, sc.target, LIMITS)
    for k in range(6):
        core.drone.update(k / 120.0, -2.0 + 0.4 * k / 120.0, -2.0, 1.0, *Q0)
    assert core.step(0.05)[2]
    core.drone.update(0.7, -1.75, -2.0, 1.0, *Q0)       # after 0.66 s without poses
    phi, theta, ok = core.step(0.7)
    assert not ok and core.hold in ("brake", "level")
    core.drone.update(0.7 + 1 / 120.0, -1.75 + 0.4 / 120.0, -2.0, 1.0, *Q0)
    assert core.step(0.71)[2] and core.hold is None


def test_braking_starts_only_from_a_recent_estimate(setup_gains):
    """A core first stepped long after its pose went stale (a node switching between two
    cores that share the pose stream) must not brake against a velocity that is long
    gone: it holds level at once."""
    sc, gains = setup_gains
    core = DroneControllerCore(gains, sc.target, LIMITS)
    for k in range(6):
        core.drone.update(k / 120.0, -2.0 + 0.4 * k / 120.0, -2.0, 1.0, *Q0)
    assert core.step(2.0) == (0.0, 0.0, False) and core.hold == "level"
    assert core.step(2.02) == (0.0, 0.0, False) and core.hold == "level"


def test_a_body_faster_than_its_limit_is_reacquired_on_its_track_and_a_ghost_is_not():
    """A drone flung to 3.5 m/s (limit 3 m/s) and left to coast: before the fix its poses
    were rejected for as long as it kept ahead of the 3 m/s disc, that is for ever. Now,
    once the last accepted pose is stale, the rejected poses, on one straight track
    through the last accepted pose, re-acquire it. A 2 m offset (a ghost) appearing when
    the body went quiet is still rejected until the body could have got there."""
    f = PoseFilter(LIMITS.for_body("drone"))
    t, x = 0.0, 0.0
    assert f.accept(t, x, 0.0, 1.0, *Q0) is not None
    used = []
    for k in range(1, 121):   # 1 s at 120 Hz
        t, x = k / 120.0, 3.5 * k / 120.0
        if f.accept(t, x, 0.0, 1.0, *Q0) is not None:
            used.append(t)
    assert used and used[0] <= LIMITS.stale_timeout + 0.05
    assert f.reacquired >= 1
    for k in range(1, 61):    # slowing down to 2.9 m/s for 0.5 s
        t, x = t + 1 / 120.0, x + 2.9 / 120.0
        if f.accept(t, x, 0.0, 1.0, *Q0) is not None:
            used.append(t)
    # re-acquired again whenever it was faster than its limit: never a gap of much more
    # than stale_timeout between the poses used; below its limit, every pose is used
    assert max(b - a for a, b in zip(used, used[1:])) <= LIMITS.stale_timeout + 0.05
    assert used[-30:] == pytest.approx([t - k / 120.0 for k in range(29, -1, -1)])

    ghost = PoseFilter(LIMITS.for_body("g2"))
    assert ghost.accept(0.0, 0.0, 0.0, 0.0, *Q0) is not None
    for k in range(1, 169):   # 2 m off, from 0.5 s after the body's last pose, for 1.4 s
        assert ghost.accept(0.5 + k / 120.0, 2.0, 0.0, 0.0, *Q0) is None
    assert ghost.reacquired == 0 and ghost.rejected.jump == 168


@pytest.mark.parametrize("body", ["drone", "g1", "g2"])
def test_a_window_of_2m_jumps_stays_rejected_in_the_loop(body):
    """As fault_bad_poses.test, without ROS: 0.5 s of poses 2 m off the moving body. A ghost
    is not on a track from where the body was: every one rejected, none re-acquired."""
    loop = Loop(bad_poses=((body, 3.0, 3.5, "jump"),)).run(4.0)
    f = loop.relay.tracks[body].filter
    assert loop.world.mocap.corrupted == f.rejected.jump == 60 and f.reacquired == 0


def test_a_pause_while_flying_brakes_instead_of_coasting():
    """1 s without drone poses while it flies at 0.24 m/s. Before the fix the controller
    held it level and it coasted on (0.25 m flown blind, still 0.25 m/s when the poses
    came back); now it is braked to a stop from its last velocity estimate."""
    loop = Loop(mocap_pauses=(("drone", 0.5, 1.5),)).run(1.46)
    hold = getattr(loop.drone, "hold", None)
    a = loop.run(1.52).arr(0.5, 1.52)
    assert math.hypot(a[0, 3], a[0, 4]) > 0.2                # flying when the poses stop
    assert np.all(a[(a[:, 0] > 0.5 + LIMITS.stale_timeout + 0.02) & (a[:, 0] < 1.5), 7] == 0)
    moved = math.hypot(a[-1, 1] - a[0, 1], a[-1, 2] - a[0, 2])
    assert moved < 0.1 and math.hypot(a[-1, 3], a[-1, 4]) < 0.08, moved
    assert hold == "level"                                   # braking ended: then level


def test_a_drone_pushed_past_its_speed_limit_comes_back(undisturbed):
    """A gust takes the drone to 3.5 m/s above its speed at 5 s. Before the fixes the
    relay rejected it from then on as jumping, the controller held it level, and it
    coasted out of the arena (23 m away at 12 s). Now it is re-acquired within about
    stale_timeout, braked, and flown back."""
    loop = Loop().run(5.0)
    loop.world.drone.vel[0] += 3.5
    loop.run(15.0)
    f = loop.relay.tracks["drone"].filter
    a = loop.arr(5.0)
    assert np.max(np.hypot(a[:, 1], a[:, 2])) < 4.0 and f.rejected.out_of_arena == 0
    assert loop.speed(12.0).max() < 0.5
    assert not loop.drone.drone.stale(loop.world.time)
    assert f.reacquired >= 1


# --- the velocity estimate under jitter -----------------------------------------------------

@pytest.mark.parametrize("faults,bound", [
    ({}, 0.012),
    ({"mocap_jitter": 0.05}, 0.012),
    ({"mocap_bursts": periodic("all", 0.1, 0.3, 2.0, 15.0)}, 0.012),
    ({"mocap_pauses": periodic("all", 0.15, 0.2, 2.0, 15.0)}, 0.03),
], ids=["steady", "jitter-50ms", "bursts", "pauses"])
def test_velocity_estimate_error_in_the_loop(faults, bound, undisturbed):
    """RMS of (estimated - true) drone velocity at the control ticks with a fresh pose,
    2-15 s of line_segment. Former least-squares estimator, reset at every gap longer
    than stale_timeout: 0.0076, 0.0080, 0.0090 and 0.062 m/s. Without faults the loop is
    the module's undisturbed run (Loop().run(15.0): the same deterministic run, made once)."""
    loop = Loop(**faults).run(15.0) if faults else undisturbed
    assert loop.velocity_error(2.0, 15.0) < bound
