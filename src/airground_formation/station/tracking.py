"""Pose intake of the ground station, without ROS: stamps, the pose filter, velocity.

What every node that reads poses does with them before it uses them: a sender's clock
moved onto the station's (:class:`StampMapper`), non-finite, out-of-arena and
too-fast poses rejected (:class:`PoseFilter`), a body's last good sample and its velocity
(:class:`TrackedBody`). Time is always passed in (seconds, the clock the node runs on),
so the classes are tested with plain numbers.
"""

import collections
import math
from dataclasses import dataclass
from typing import Deque, NamedTuple, Optional, Tuple

from airground_formation.station.protocol import MAX_STAMP


def yaw_from_quaternion(qx: float, qy: float, qz: float, qw: float) -> float:
    """Heading (rad) about z of a quaternion (REP 103, ZYX)."""
    return math.atan2(2.0 * (qw * qz + qx * qy), 1.0 - 2.0 * (qy * qy + qz * qz))


class Sample(NamedTuple):
    stamp: float
    x: float
    y: float
    z: float
    yaw: float


class StampMapper:
    """Maps a sender's capture stamps to the local clock: local = sender + offset.

    The offset is the smallest (receipt - sender) seen, the transport delay of the
    quickest datagram, so stamps keep the sender's spacing even when datagrams are
    handled in bursts; it follows a changed clock after ``reset_after`` s of larger
    values, and a smaller offset at once, unless it is smaller by more than ``jump`` s,
    which the next datagram must confirm (see :meth:`local`).
    """

    def __init__(self, reset_after: float = 5.0, jump: float = 0.5) -> None:
        self.offset = None  # type: Optional[float]
        self.reset_after = reset_after
        self.jump = jump
        self._since = None  # type: Optional[float]
        self._candidate = None  # type: Optional[float]

    def local(self, sender_stamp: float, receipt: float) -> float:
        """The local stamp; a non-finite sender stamp is returned as NaN (the pose filter
        rejects it) and never moves the offset. A drop of the offset by more than
        ``jump`` s (a sender clock that leapt ahead) is taken only when the next datagram
        confirms it, so that one wild stamp cannot shift every later pose."""
        delay = receipt - sender_stamp
        if not math.isfinite(delay):
            return math.nan
        if self.offset is None:
            self.offset, self._since = delay, receipt
        elif delay < self.offset - self.jump:
            if self._candidate is not None and abs(delay - self._candidate) <= self.jump:
                self.offset, self._since, self._candidate = delay, receipt, None
            else:
                self._candidate = delay
                return receipt  # stamped on receipt; the offset stays
        elif delay < self.offset:
            self.offset, self._since, self._candidate = delay, receipt, None
        elif delay > self.offset + self.jump:
            if self._since is not None and receipt - self._since > self.reset_after:
                self.offset, self._since = delay, receipt
        else:
            self._since, self._candidate = receipt, None
        return sender_stamp + self.offset


class VelocityEstimator:
    """Velocity from the capture stamps of the positions: a constant-velocity Kalman
    filter, one per axis (both share the covariance, the stamps being the same).

    The stamps are the poses' capture stamps (the sender's, or the sender's moved onto
    the local clock): however late or bunched the datagrams arrive, the filter integrates
    over the time between captures, so a burst replays the motion as it was and a gap
    only widens the covariance (the next pose then weighs more). The first two samples
    after a reset give the velocity by differencing (exact for a body in uniform motion);
    :attr:`known` is False before that. A gap longer than ``max_gap`` resets the filter
    (a velocity carried across it would be a guess, not a measurement).

    ``accel_noise`` (m^2/s^3) is the spectral density of the white acceleration the
    model allows, ``position_noise`` (m) the mocap's noise: only their ratio matters. The
    defaults were chosen in the closed loop of test_jitter.py (120 Hz, 0.2 mm noise):
    against the former least-squares slope over 0.05 s they give a slightly smaller error
    in a steady stream, a quarter of it under pauses, and a little more delay margin of
    the drone's loop (docs/reliability.md, "Timing jitter"). ``window`` and
    ``max_samples`` are kept for callers of that estimator and ignored.
    """

    def __init__(self, window: float = 0.05, max_samples: int = 16, accel_noise: float = 0.03,
                 position_noise: float = 0.0005, max_gap: float = 0.5) -> None:
        if not (accel_noise > 0 and position_noise > 0 and max_gap > 0):
            raise ValueError("accel_noise, position_noise and max_gap must be positive")
        self.window = window
        self.q = accel_noise
        self.r = position_noise * position_noise
        self.max_gap = max_gap
        self.reset()

    def reset(self) -> None:
        self.count = 0           # samples since the reset
        self.stamp = None  # type: Optional[float]
        self._x = [0.0, 0.0]     # position estimate, x and y
        self._v = [0.0, 0.0]     # velocity estimate
        self._p = (0.0, 0.0, 0.0)  # covariance (pp, pv, vv), the same for both axes

    @property
    def known(self) -> bool:
        """Whether there is an estimate (two samples since the last reset)."""
        return self.count >= 2

    def add(self, stamp: float, x: float, y: float) -> None:
        if not (math.isfinite(stamp) and math.isfinite(x) and math.isfinite(y)):
            return
        if self.stamp is not None and stamp <= self.stamp:
            return  # not newer than the last: nothing to learn
        if self.stamp is not None and stamp - self.stamp > self.max_gap:
            self.reset()
        z = (x, y)
        r = self.r
        if self.count == 0:
            self._x, self._v, self._p = [x, y], [0.0, 0.0], (r, 0.0, 0.0)
        elif self.count == 1:
            dt = stamp - self.stamp
            self._v = [(z[i] - self._x[i]) / dt for i in range(2)]
            self._x = [x, y]
            self._p = (r, r / dt, 2.0 * r / (dt * dt))
        else:
            dt = stamp - self.stamp
            q = self.q
            pp, pv, vv = self._p
            pp = pp + 2.0 * pv * dt + vv * dt * dt + q * dt ** 3 / 3.0
            pv = pv + vv * dt + q * dt * dt / 2.0
            vv = vv + q * dt
            k1, k2 = pp / (pp + r), pv / (pp + r)
            for i in range(2):
                predicted = self._x[i] + self._v[i] * dt
                innovation = z[i] - predicted
                self._x[i] = predicted + k1 * innovation
                self._v[i] = self._v[i] + k2 * innovation
            self._p = ((1.0 - k1) * pp, (1.0 - k1) * pv, vv - k2 * pv)
        self.stamp = stamp
        self.count += 1

    def velocity(self) -> Tuple[float, float]:
        """(vx, vy) at the last sample's capture stamp; (0, 0) when not :attr:`known`."""
        if self.count < 2:
            return 0.0, 0.0
        return self._v[0], self._v[1]


@dataclass(frozen=True)
class PoseLimits:
    """What a plausible mocap pose is: inside the arena, no faster than the body's speed
    limit. A ground robot drives at most 0.5 m/s (Section 4), so its poses may move at most
    1 m/s (``max_speed``); the drone's limit is in ``body_max_speed``."""

    arena_min: Tuple[float, float, float] = (-10.0, -10.0, -0.5)
    arena_max: Tuple[float, float, float] = (10.0, 10.0, 5.0)
    max_speed: float = 1.0      # m/s between consecutive samples, for a body not listed below
    body_max_speed: Tuple[Tuple[str, float], ...] = (("drone", 3.0),)
    stale_timeout: float = 0.1  # s without a valid pose: the body is stale
    restart_jump: float = 1.0   # s: a stamp this much older than the last means a restart
    max_future: float = 1.0     # s: a pose stamped this far ahead of the clock is not fresh


    def __post_init__(self) -> None:
        for name in ("max_speed", "stale_timeout", "restart_jump", "max_future"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0):
                raise ValueError("{} must be positive, got {!r}".format(name, value))
        for body, value in self.body_max_speed:
            if not (math.isfinite(value) and value > 0):
                raise ValueError("body_max_speed/{} must be positive, got {!r}".format(body, value))
        if len(self.arena_min) != 3 or len(self.arena_max) != 3 or not all(
                math.isfinite(lo) and math.isfinite(hi) and lo < hi
                for lo, hi in zip(self.arena_min, self.arena_max)):
            raise ValueError("arena_min must be below arena_max, 3 finite numbers each, got {} "
                             "and {}".format(self.arena_min, self.arena_max))

    def for_body(self, name: str) -> "PoseLimits":
        """These limits with ``max_speed`` set to ``name``'s speed limit."""
        speed = dict(self.body_max_speed).get(name, self.max_speed)
        return PoseLimits(self.arena_min, self.arena_max, speed, self.body_max_speed,
                          self.stale_timeout, self.restart_jump, self.max_future)


@dataclass
class RejectCounters:
    non_finite: int = 0
    out_of_arena: int = 0
    jump: int = 0
    bad_quaternion: int = 0
    old: int = 0
    bad_stamp: int = 0      # negative, or beyond what a ROS stamp holds

    @property
    def total(self) -> int:
        return (self.non_finite + self.out_of_arena + self.jump + self.bad_quaternion + self.old
                + self.bad_stamp)


class PoseFilter:
    """Accepts or rejects (and counts) the poses of one body.

    A pose is plausible when the body could have reached it from the last accepted pose
    in the time between their capture stamps, at its speed limit (``max_speed``): the
    reachable set is a disc that grows with the time since the last accepted pose, so a
    body lost for a while may be found where it could have driven meanwhile, and a
    teleporting (ghost) pose is rejected until that much time has passed.

    Re-acquisition: a body that went faster than its limit (a drone flung, or left to
    coast) would be rejected for as long as it keeps ahead of the disc, which a coasting
    body does for ever. So the rejected poses are kept as a candidate track; once the last
    accepted pose is stale (``stale_timeout``) and at least ``REACQUIRE_POSES`` consecutive
    rejected poses over ``REACQUIRE_SPAN`` s lie (within ``REACQUIRE_TOLERANCE``) on the
    straight path from the last accepted pose to the newest one, travelled at a steady
    speed (the body's own motion, continued), and no pose off that track came between,
    the body is re-acquired on that track and ``reacquired`` counts it (the pose that
    completes the track is accepted; ``reacquired_from`` is the track's first pose). A
    ghost, a pose offset from the body (a mislabelled marker set), does not lie on such a
    path from where the body was, and stays rejected until the body could have got there.
    """

    REACQUIRE_POSES = 3
    REACQUIRE_SPAN = 0.02          # s
    REACQUIRE_TOLERANCE = 0.05     # m
    REACQUIRE_MAX_FACTOR = 3.0     # a track faster than this times max_speed is no body's
    _RUN_KEEP = 32

    def __init__(self, limits: PoseLimits) -> None:
        self.limits = limits
        self.last = None  # type: Optional[Sample]
        self.rejected = RejectCounters()
        self.accepted = 0
        self.reacquired = 0
        self.reacquired_from = None  # type: Optional[Sample]  # first pose of that track
        self._run_first = None  # type: Optional[Sample]
        self._run = collections.deque(maxlen=self._RUN_KEEP)  # type: Deque[Sample]
        self._run_whole = True  # the run holds every jump since the last accepted pose

    def accept(self, stamp, x, y, z, qx, qy, qz, qw) -> Optional[Sample]:
        """The pose as a Sample, or None when it must not be used."""
        values = (stamp, x, y, z, qx, qy, qz, qw)
        if not all(math.isfinite(v) for v in values):
            self.rejected.non_finite += 1
            return None
        if not 0.0 <= stamp < MAX_STAMP:
            self.rejected.bad_stamp += 1
            return None
        lo, hi = self.limits.arena_min, self.limits.arena_max
        if not (lo[0] <= x <= hi[0] and lo[1] <= y <= hi[1] and lo[2] <= z <= hi[2]):
            self.rejected.out_of_arena += 1
            return None
        norm = math.sqrt(qx * qx + qy * qy + qz * qz + qw * qw)
        if abs(norm - 1.0) > 0.05:
            self.rejected.bad_quaternion += 1
            return None
        last = self.last
        if last is not None and stamp < last.stamp - self.limits.restart_jump:
            last = None  # the source restarted (its clock went back): start afresh
            self._clear_run()
        sample = Sample(stamp, x, y, z, yaw_from_quaternion(qx, qy, qz, qw))
        if last is not None:
            dt = stamp - last.stamp
            if dt <= 0.0:
                self.rejected.old += 1
                return None
            # the speed the pose implies since the last accepted one, however long ago:
            # a body lost for a while may be found where it could have driven meanwhile
            if math.hypot(x - last.x, y - last.y) / max(dt, 1e-3) > self.limits.max_speed:
                if not self._reacquires(sample, last):
                    self.rejected.jump += 1
                    return None
        self._clear_run()
        self.last = sample
        self.accepted += 1
        return sample

    def _clear_run(self) -> None:
        self._run_first = None
        self._run.clear()
        self._run_whole = True

    def _reacquires(self, sample: Sample, last: Sample) -> bool:
        """Whether ``sample``, rejected as a jump from ``last``, completes a candidate track
        that re-acquires the body (see the class docstring); it joins the track if not."""
        run, limits = self._run, self.limits
        cap = self.REACQUIRE_MAX_FACTOR * limits.max_speed
        if run:
            prev = run[-1]
            dt = sample.stamp - prev.stamp
            if dt <= 0.0 or math.hypot(sample.x - prev.x, sample.y - prev.y) > (
                    cap * dt + self.REACQUIRE_TOLERANCE):
                self._clear_run()   # not the same track: it starts again here, and no
                self._run_whole = False  # longer tells where the body went from `last`
        if not run:
            self._run_first = sample
        run.append(sample)
        first = self._run_first
        span = sample.stamp - first.stamp
        since = sample.stamp - last.stamp
        if (not self._run_whole or since <= limits.stale_timeout
                or len(run) < self.REACQUIRE_POSES or span < self.REACQUIRE_SPAN):
            return False
        # the chord from the last accepted pose to this one: the rejected poses must lie on
        # it (one body moving on, slowing down a little at most), not beside it (a ghost)
        vx, vy = (sample.x - last.x) / since, (sample.y - last.y) / since
        if math.hypot(vx, vy) > cap:
            return False
        tol = self.REACQUIRE_TOLERANCE

        def off(s: Sample) -> float:
            t = s.stamp - last.stamp
            return math.hypot(s.x - (last.x + vx * t), s.y - (last.y + vy * t))

        if off(first) > tol or any(off(s) > tol for s in run):
            return False
        self.reacquired += 1
        self.reacquired_from = first
        return True


class TrackedBody:
    """The newest valid pose of a body, its velocity, and whether it is stale."""

    def __init__(self, limits: PoseLimits, track_velocity: bool = True) -> None:
        self.filter = PoseFilter(limits)
        self.velocity = VelocityEstimator()
        self.limits = limits
        self.track_velocity = track_velocity

    def update(self, stamp, x, y, z, qx, qy, qz, qw) -> Optional[Sample]:
        reacquired = self.filter.reacquired
        sample = self.filter.accept(stamp, x, y, z, qx, qy, qz, qw)
        if sample is not None and self.track_velocity:
            # the velocity is carried across short gaps (the estimator works on capture
            # stamps and resets itself after a long one): resetting it at every gap longer
            # than stale_timeout left a drone that got one pose per 0.1 s without velocity,
            # so without its derivative term (docs/reliability.md, "Timing jitter")
            if self.velocity.stamp is not None and sample.stamp <= self.velocity.stamp:
                self.velocity.reset()   # the source restarted (the filter started afresh)
            if self.filter.reacquired != reacquired:
                self.velocity.reset()   # a new track: its velocity from its own poses
                first = self.filter.reacquired_from
                self.velocity.add(first.stamp, first.x, first.y)
            self.velocity.add(sample.stamp, sample.x, sample.y)
        return sample

    @property
    def last(self) -> Optional[Sample]:
        return self.filter.last

    def stale(self, now: float) -> bool:
        """No pose, a pose older than stale_timeout, or one stamped more than max_future
        ahead of ``now`` (a sender clock that jumped: not a fresh pose)."""
        last = self.filter.last
        return (last is None or now - last.stamp > self.limits.stale_timeout
                or last.stamp - now > self.limits.max_future)
