"""The formation monitor's logic, without ROS: the errors of (33), distances, t-bar."""

import math
from dataclasses import dataclass
from typing import NamedTuple, Optional, Sequence, Tuple

import numpy as np

from airground_formation.core import apf
from airground_formation.core.control import FormationTarget
from airground_formation.core.formation import MAX_POSE_AGE, DroneJoin, formation_errors
from airground_formation.core.settling import SettledStretch
from airground_formation.station.tracking import PoseLimits, TrackedBody


@dataclass
class FormationSample:
    stamp: float
    errors: Tuple[float, float, float, float, float, float]
    center_distance_12: float
    collision: bool
    t_bar: Optional[float]        # time after which the errors have stayed below eps, so far
    held_for: float               # how long the formation has held (0 when broken)
    centres: Tuple[Tuple[str, float, float], ...] = ()  # (name, x, y) of G1, G2 used


#: s of samples the monitor keeps before the start, for a start message that comes late.
BACKLOG = 5.0
#: s a drone sample waits for G1's and G2's poses to reach it (then a missing one is NaN).
HORIZON = 2.0


class _JoinedBody(TrackedBody):
    """A tracked body whose accepted poses also go to the monitor's join."""

    def __init__(self, name: str, limits: PoseLimits, on_pose) -> None:
        super().__init__(limits, track_velocity=False)
        self.name = name
        self._on_pose = on_pose

    def update(self, stamp, x, y, z, qx, qy, qz, qw):
        sample = super().update(stamp, x, y, z, qx, qy, qz, qw)
        if sample is not None:
            self._on_pose(self.name, sample)
        return sample


class FormationMonitorCore:
    """The six errors of (33), the G1-G2 distance, collisions and t-bar as it evolves.

    The errors are formed as the bag analysis forms them (:mod:`..core.formation`): at
    every drone pose, from the newest poses of G1 and G2 stamped at or before it, once
    both have reached it, and t-bar is timed by the poses' stamps. So the monitor's t-bar
    is `analyze`'s on the same poses, whenever the ticks look at them and however late a
    pose is delivered; a tick only reports what the samples since the last one showed."""

    def __init__(self, target: FormationTarget, r: float, epsilon: float, d_safe: float = 0.13,
                 pose_limits: PoseLimits = PoseLimits(), max_gap: float = MAX_POSE_AGE,
                 wait_for_start: bool = False) -> None:
        self.target = target
        self.wait_for_start = wait_for_start
        self.max_gap = max_gap
        self.r = r
        self.epsilon = epsilon
        self.collision_distance = 2.0 * d_safe
        self.bodies = {name: _JoinedBody(name, pose_limits.for_body(name), self._on_pose)
                       for name in ("drone", "g1", "g2")}
        self.join = DroneJoin(("g1", "g2"), ("g1", "g2"), max_age=max_gap, horizon=HORIZON)
        self.start = None  # type: Optional[float]
        self._first_stamp = math.inf   # the earliest pose seen: t = 0 without a start
        self._engaged = False
        self.stretch = SettledStretch(epsilon)
        self.collisions = 0
        self._in_collision = False
        self._newest = None  # type: Optional[Tuple[float, Tuple[float, ...], float]]
        self._backlog = []  # type: list  # (t, errors, breaks) batches before the start

    def _on_pose(self, name: str, sample) -> None:
        self._first_stamp = min(self._first_stamp, sample.stamp)
        if name == "drone":
            self.join.add_drone(np.array([[sample.stamp, sample.x, sample.y]]))
        else:
            self.join.add(name, np.array([[sample.stamp, sample.x, sample.y, sample.yaw]]))

    def engage(self, start: float) -> None:
        """Mark the start of the run (t = 0 of t-bar): the supervisor's start time.

        No agent moves before it. With ``wait_for_start`` the errors are reported but
        t-bar is not counted until ``start``; without it and without a call, the earliest
        pose's stamp is the start (as `analyze` counts from a bag's first pose). Only the
        first call counts (a resume after an emergency stop keeps t = 0)."""
        if self.start is None or (self.wait_for_start and not self._engaged):
            self.start = start
        self._engaged = True

    def _advance(self) -> Tuple[bool, float]:
        """Join the drone samples every body has reached; (any collision among them,
        their smallest G1-G2 distance)."""
        batch = self.join.ready()
        t = batch.t
        if not len(t):
            return False, math.inf
        errors, d12 = formation_errors(batch.drone[:, 0], batch.drone[:, 1],
                                       batch.bodies["g1"], batch.bodies["g2"], self.target,
                                       self.r)
        touching = d12 <= self.collision_distance
        for now_in in touching:
            if now_in and not self._in_collision:
                self.collisions += 1
            self._in_collision = bool(now_in)
        if not self.wait_for_start and self.start is None:
            self.start = self._first_stamp
        breaks = batch.breaks
        if self.wait_for_start and not self._engaged:
            # no start yet: keep the last BACKLOG s, in case the start, when it comes,
            # is earlier than these samples (its message came late)
            self._backlog.append((t, errors, breaks))
            while self._backlog and self._backlog[0][0][-1] < t[-1] - BACKLOG:
                self._backlog.pop(0)
        else:
            if self._backlog:
                t_all = np.concatenate([b[0] for b in self._backlog] + [t])
                e_all = np.vstack([b[1] for b in self._backlog] + [errors])
                b_all = np.concatenate([b[2] for b in self._backlog] + [breaks])
                self._backlog = []
            else:
                t_all, e_all, b_all = t, errors, breaks
            counted = t_all >= self.start
            if np.any(counted):
                self.stretch.add(t_all[counted], e_all[counted], b_all[counted])
        self._newest = (float(t[-1]), tuple(float(e) for e in errors[-1]), float(d12[-1]))
        return bool(np.any(touching)), float(np.nanmin(d12)) if np.any(np.isfinite(d12)) \
            else math.nan

    def sample(self, now: float) -> Optional[FormationSample]:
        """The formation at ``now`` from the samples since the last call: the newest
        errors, the smallest G1-G2 distance among them and whether any collided; None
        until every body has a pose, or when one is stale at ``now``."""
        collided, least = self._advance()
        if any(b.stale(now) for b in self.bodies.values()) or self._newest is None:
            return None
        t, errors, d12 = self._newest
        if least != math.inf:    # new samples this time: their smallest distance
            d12 = least
        g1, g2 = self.bodies["g1"].last, self.bodies["g2"].last
        centres = (("g1", g1.x, g1.y), ("g2", g2.x, g2.y))
        since = self.stretch.since
        if since is None or self.start is None:
            return FormationSample(now, errors, d12, collided, None, 0.0, centres)
        return FormationSample(now, errors, d12, collided, since - self.start, t - since,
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
