"""The ground station's node logic, without ROS (executive_smach style).

Each class is what one node does between its topics: the nodes in ``nodes/`` only
read parameters, convert messages, call these with the ROS time, and publish. Time is
always passed in (seconds, the clock the node runs on), so the classes are tested
with plain numbers.
"""

import collections
import math
from dataclasses import dataclass
from typing import Deque, NamedTuple, Optional, Sequence, Tuple

import numpy as np

from airground_formation import apf, control, models
from airground_formation.control import FormationTarget, GroundLimits
from airground_formation.gains import ControllerGains
from airground_formation.protocol import MAX_STAMP
from airground_formation.settling import SettledStretch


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


class DroneControllerCore:
    """u_A = K_A z_A (24) from the drone's own pose (hypothesis a); level when stale."""

    def __init__(self, gains: ControllerGains, target: FormationTarget, limits: PoseLimits) -> None:
        self.feedback = control.drone_feedback_matrix(gains)
        self.target = target
        self.drone = TrackedBody(limits.for_body("drone"))

    def step(self, now: float) -> Tuple[float, float, bool]:
        """(phi, theta, ok): a level attitude (0, 0) and ok=False when the pose is stale."""
        if self.drone.stale(now):
            return 0.0, 0.0, False
        s = self.drone.last
        vx, vy = self.drone.velocity.velocity()
        phi, theta = control.drone_attitude(*control.drone_errors(s.x, s.y, vx, vy, self.target),
                                            self.feedback)
        return float(phi), float(theta), True


class GroundControllerCore:
    """One unicycle's command (24), (28), FL inverse and clipping, from local measurements.

    ``role`` g1: the reference is the drone's position (hypothesis b), only obstacles
    push it. ``role`` g2: the reference is G1's pose, whose point R it keeps at Delta_12^d
    (hypothesis c), pushed by G1 and the obstacles. Zero velocity when an input is stale.
    """

    def __init__(self, role: str, gains: ControllerGains, target: FormationTarget,
                 limits: GroundLimits, pose_limits: PoseLimits, apf_enabled: bool = True,
                 obstacle_timeout: float = 0.5) -> None:
        if role not in ("g1", "g2"):
            raise ValueError("role must be g1 or g2, got {!r}".format(role))
        self.role = role
        self.k = np.ascontiguousarray(gains.k_1 if role == "g1" else gains.k_2)
        self.dt = gains.model.dt
        self.target = target
        self.limits = limits
        self.apf_enabled = apf_enabled
        self.own = TrackedBody(pose_limits.for_body(role), track_velocity=False)
        self.reference = TrackedBody(pose_limits.for_body("drone" if role == "g1" else "g1"),
                                     track_velocity=False)
        self.static_obstacles = np.zeros((0, 2))
        self.dynamic_obstacles = np.zeros((0, 2))
        self.dynamic_stamp = -math.inf
        self.obstacle_timeout = obstacle_timeout
        self.halted = False  # set by a supervisor (no_apf: a collision halts the robots)

    def set_obstacles(self, positions: Sequence[Sequence[float]], stamp: float,
                      static: bool) -> None:
        arr = np.asarray(positions, dtype=float).reshape(-1, 2)
        arr = arr[np.all(np.isfinite(arr), axis=1)]
        if static:
            self.static_obstacles = arr
        else:
            self.dynamic_obstacles, self.dynamic_stamp = arr, stamp

    def obstacles(self, now: float) -> np.ndarray:
        dyn = self.dynamic_obstacles if now - self.dynamic_stamp <= self.obstacle_timeout \
            else np.zeros((0, 2))
        return np.vstack([self.static_obstacles, dyn])

    def step(self, now: float) -> Tuple[float, float, bool]:
        """(v, omega, ok): zero and ok=False when its own or the reference pose is stale,
        or when halted."""
        if self.halted or self.own.stale(now) or self.reference.stale(now):
            return 0.0, 0.0, False
        me, ref = self.own.last, self.reference.last
        r = self.limits.r
        rx, ry = models.point_ahead(me.x, me.y, me.yaw, r)
        obs = self.obstacles(now)
        obs_x, obs_y = np.ascontiguousarray(obs[:, 0]), np.ascontiguousarray(obs[:, 1])
        if self.role == "g1":
            v, w, _, _ = control.g1_command(me.yaw, rx, ry, ref.x, ref.y, self.target, self.k,
                                            obs_x, obs_y, self.limits, self.dt, self.apf_enabled,
                                            0.0, 0.0)
        else:
            r1x, r1y = models.point_ahead(ref.x, ref.y, ref.yaw, r)
            v, w, _, _ = control.g2_command(me.yaw, rx, ry, r1x, r1y, self.target, self.k,
                                            obs_x, obs_y, self.limits, self.dt, self.apf_enabled,
                                            0.0, 0.0)
        return float(v), float(w), True


@dataclass
class FormationSample:
    stamp: float
    errors: Tuple[float, float, float, float, float, float]
    center_distance_12: float
    collision: bool
    t_bar: Optional[float]        # time after which the errors have stayed below eps, so far
    held_for: float               # how long the formation has held (0 when broken)
    centres: Tuple[Tuple[str, float, float], ...] = ()  # (name, x, y) of G1, G2 used


class FormationMonitorCore:
    """The six errors of (33), the G1-G2 distance, collisions and t-bar as it evolves."""

    def __init__(self, target: FormationTarget, r: float, epsilon: float, d_safe: float = 0.13,
                 pose_limits: PoseLimits = PoseLimits(), max_gap: float = 0.5) -> None:
        self.target = target
        self.max_gap = max_gap
        self._stale_since = None  # type: Optional[float]
        self.r = r
        self.epsilon = epsilon
        self.collision_distance = 2.0 * d_safe
        self.bodies = {name: TrackedBody(pose_limits.for_body(name), track_velocity=False)
                       for name in ("drone", "g1", "g2")}
        self.start = None  # type: Optional[float]
        self.stretch = SettledStretch(epsilon)
        self.collisions = 0
        self._in_collision = False

    def engage(self, now: float) -> None:
        """Mark the start of the run (t = 0 of t-bar): the first command of a controller.

        The robots stand still until commanded, so this is when the formation starts to
        move; without a call, the first complete set of poses is the start."""
        if self.start is None:
            self.start = now

    def sample(self, now: float) -> Optional[FormationSample]:
        """The formation at ``now``; None until every body has a pose, or when one is stale.

        Poses missing for longer than ``max_gap`` s also end the settled stretch: the
        formation is not known to hold meanwhile, so t-bar restarts once the poses are back.
        A shorter gap (a late datagram, a busy machine) leaves it alone."""
        if any(b.stale(now) for b in self.bodies.values()):
            if self._stale_since is None:
                self._stale_since = now
            if now - self._stale_since > self.max_gap:
                self.stretch.interrupt()
            return None
        self._stale_since = None
        a, g1, g2 = (self.bodies[n].last for n in ("drone", "g1", "g2"))
        if self.start is None:
            self.start = now
        r1x, r1y = models.point_ahead(g1.x, g1.y, g1.yaw, self.r)
        r2x, r2y = models.point_ahead(g2.x, g2.y, g2.yaw, self.r)
        e_ax, _, e_ay, _ = control.drone_errors(a.x, a.y, 0.0, 0.0, self.target)
        e1 = control.g1_errors(r1x, r1y, a.x, a.y, self.target)
        e2 = control.g2_errors(r2x, r2y, r1x, r1y, self.target)
        errors = tuple(float(e) for e in (e_ax, e_ay, e1[0], e1[1], e2[0], e2[1]))
        d12 = math.hypot(g2.x - g1.x, g2.y - g1.y)
        collision = d12 <= self.collision_distance
        if collision and not self._in_collision:
            self.collisions += 1
        self._in_collision = collision
        since = self.stretch.update(now, errors)
        centres = (("g1", g1.x, g1.y), ("g2", g2.x, g2.y))
        if since is None:
            return FormationSample(now, errors, d12, collision, None, 0.0, centres)
        return FormationSample(now, errors, d12, collision, since - self.start, now - since,
                               centres)


class ObstacleDistances(NamedTuple):
    """Each ground robot's distance to each obstacle, and the smallest clearance."""

    robots: Tuple[str, ...]
    distances: Tuple[Tuple[float, ...], ...]   # [robot][obstacle], centre to centre (m)
    min_clearance: float                         # min(distance - radius - d_Safe); inf if none


def obstacle_distances(robots: Sequence[Tuple[str, float, float]],
                       obstacles: Sequence[Tuple[float, float, float]],
                       d_safe: float) -> ObstacleDistances:
    """Distances from the centres of rotation ``(name, x, y)`` to the obstacles
    ``(x, y, radius)``; the clearance of a pair is what is left of the distance once the
    obstacle's radius and the robot's safety radius d_Safe are taken off (< 0: too close)."""
    table = tuple(tuple(math.hypot(x - ox, y - oy) for ox, oy, _ in obstacles)
                  for _, x, y in robots)
    least = min((apf.clearance(d, o[2], d_safe) for row in table
                 for d, o in zip(row, obstacles)), default=math.inf)
    return ObstacleDistances(tuple(name for name, _, _ in robots), table, least)


class RelayCore:
    """What the mocap relay does with each received item, without ROS: a pose of a known
    body is re-stamped (the sender's stamp, or moved onto the local clock), filtered
    (:class:`PoseFilter`), thinned to one per 1/update_frequency slot and returned for
    publishing; anything else is counted and dropped. Never raises on data."""

    def __init__(self, bodies: Sequence[str], limits: PoseLimits, frequency: float,
                 use_sender_stamp: bool = True) -> None:
        if not (math.isfinite(frequency) and frequency > 0):
            raise ValueError("update_frequency must be positive, got {!r}".format(frequency))
        self.tracks = {b: TrackedBody(limits.for_body(b)) for b in bodies}
        self.mappers = {b: StampMapper() for b in bodies}
        self.frequency = frequency
        self.use_sender_stamp = use_sender_stamp
        self.unknown = set()  # type: set
        self.unknown_count = 0
        self._slot = {}  # type: dict

    def pose(self, pose, now: float) -> Optional[Sample]:
        """The sample to publish (its stamp is the message's) for a protocol Pose received
        at ``now``, or None."""
        track = self.tracks.get(pose.name)
        if track is None:
            self.unknown_count += 1
            if len(self.unknown) < 64:
                self.unknown.add(pose.name)
            return None
        stamp = pose.stamp if self.use_sender_stamp else self.mappers[pose.name].local(
            pose.stamp, now)
        sample = track.update(stamp, pose.x, pose.y, pose.z, pose.qx, pose.qy, pose.qz, pose.qw)
        if sample is None:
            return None
        slot = math.floor(sample.stamp * self.frequency)
        if slot == self._slot.get(pose.name):
            return None  # one pose per 1/update_frequency slot
        self._slot[pose.name] = slot
        return sample
