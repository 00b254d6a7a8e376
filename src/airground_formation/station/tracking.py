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

import numpy as np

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
    """Velocity from recent positions: least-squares slope over a short time window."""

    def __init__(self, window: float = 0.05, max_samples: int = 16) -> None:
        self.window = window
        self._samples = collections.deque(maxlen=max_samples)  # type: Deque[Tuple[float, float, float]]

    def add(self, stamp: float, x: float, y: float) -> None:
        if self._samples and stamp <= self._samples[-1][0]:
            return
        self._samples.append((stamp, x, y))
        while len(self._samples) > 2 and stamp - self._samples[0][0] > self.window:
            self._samples.popleft()

    def velocity(self) -> Tuple[float, float]:
        if len(self._samples) < 2:
            return 0.0, 0.0
        arr = np.array(self._samples)
        t = arr[:, 0] - arr[:, 0].mean()
        den = float(np.dot(t, t))
        if den <= 0.0:
            return 0.0, 0.0
        return float(np.dot(t, arr[:, 1]) / den), float(np.dot(t, arr[:, 2]) / den)

    def reset(self) -> None:
        self._samples.clear()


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
    """Accepts or rejects (and counts) the poses of one body."""

    def __init__(self, limits: PoseLimits) -> None:
        self.limits = limits
        self.last = None  # type: Optional[Sample]
        self.rejected = RejectCounters()
        self.accepted = 0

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
        if last is not None:
            dt = stamp - last.stamp
            if dt <= 0.0:
                self.rejected.old += 1
                return None
            # the speed the pose implies since the last accepted one, however long ago:
            # a body lost for a while may be found where it could have driven meanwhile
            if math.hypot(x - last.x, y - last.y) / max(dt, 1e-3) > self.limits.max_speed:
                self.rejected.jump += 1
                return None
        sample = Sample(stamp, x, y, z, yaw_from_quaternion(qx, qy, qz, qw))
        self.last = sample
        self.accepted += 1
        return sample


class TrackedBody:
    """The newest valid pose of a body, its velocity, and whether it is stale."""

    def __init__(self, limits: PoseLimits, track_velocity: bool = True) -> None:
        self.filter = PoseFilter(limits)
        self.velocity = VelocityEstimator()
        self.limits = limits
        self.track_velocity = track_velocity

    def update(self, stamp, x, y, z, qx, qy, qz, qw) -> Optional[Sample]:
        previous = self.filter.last
        sample = self.filter.accept(stamp, x, y, z, qx, qy, qz, qw)
        if sample is not None and self.track_velocity:
            if previous is None or sample.stamp - previous.stamp > self.limits.stale_timeout:
                self.velocity.reset()  # no velocity across a gap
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
