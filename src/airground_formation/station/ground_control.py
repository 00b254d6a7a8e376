"""The ground controller node's logic, without ROS (executive_smach style): one unicycle's
law (2), (24) with the APF (26)-(28), and the collision guard after it.

The node (:mod:`airground_formation.ros.ground_controller`) only reads parameters,
converts messages, calls these with the ROS time, and publishes.
"""

import math
from typing import Optional, Sequence, Tuple

import numpy as np

from airground_formation.core import avoidance, control, guard, models
from airground_formation.core.control import FormationTarget, GroundLimits
from airground_formation.station.tracking import PoseLimits, TrackedBody
from airground_formation.synthesis.gains import ControllerGains


#: The live loop's clearance (m) added to every limit: beyond the offline study's
#: (guard.CLEARANCE), the travel of both bodies at v_max = 0.5 m/s over the loop's delay
#: (the pose's age plus the command's way to the robot, about two control periods): a
#: live run with G2 starting early came within 4 mm of the bare limit without it.
LIVE_CLEARANCE = guard.CLEARANCE + 2 * 0.5 * 0.02


#: The margin (m) both robots keep beyond the G1-G2 limit when they can, in the safe mode
#: live (the guard falls back to the bare limit when it cannot): each acts on poses a
#: loop's delay old and may overrun its half of the pair's barrier by about v_max times that
#: delay (seen: 0.254 m in avoid_cones without it). G2 alone keeps the same margin in the
#: paper mode (guard.PRIORITY_MARGIN).
SAFE_LIVE_MARGIN = guard.PRIORITY_MARGIN


class GuardSettings:
    """The collision guard of a controller node (:mod:`airground_formation.core.guard`):
    the safety radius, the radii of the static cones and of a dynamic obstacle (the
    jammer), the barrier's decay rate gamma, the clearance added to every limit, and the
    avoidance mode between the robots (``paper``: G2 yields to G1's worst case; ``safe``:
    the reciprocal guard of :mod:`airground_formation.core.avoidance`)."""

    def __init__(self, d_safe: float = 0.13, cone_radius: float = 0.0,
                 jammer_radius: float = 0.13, gain: float = guard.DEFAULT_GAIN,
                 clearance: float = LIVE_CLEARANCE, avoidance_mode: str = "paper") -> None:
        if avoidance_mode not in avoidance.AVOIDANCE_MODES:
            raise ValueError("avoidance must be one of {}, got {!r}".format(
                ", ".join(avoidance.AVOIDANCE_MODES), avoidance_mode))
        self.avoidance = avoidance_mode
        for name, value in (("d_safe", d_safe), ("cone_radius", cone_radius),
                            ("jammer_radius", jammer_radius), ("gain", gain),
                            ("clearance", clearance)):
            if not (math.isfinite(value) and value >= 0):
                raise ValueError("{} must be finite and >= 0, got {!r}".format(name, value))
        self.d_safe, self.cone_radius, self.jammer_radius = d_safe, cone_radius, jammer_radius
        self.gain, self.clearance = gain, clearance


class GroundControllerCore:
    """One unicycle's command (24), (28), FL inverse and clipping, from local measurements.

    ``role`` g1: the reference is the drone's position (hypothesis b), only obstacles
    push it. ``role`` g2: the reference is G1's pose, whose point R it keeps at Delta_12^d
    (hypothesis c), pushed by G1 and the obstacles. Zero velocity when an input is stale.

    With ``guard_settings`` the paper's command then passes the collision guard, beyond
    the paper, with the same rule as the offline study's kernel: the other robot's centre
    (``other``: G2 for G1, G1 for G2, tracked with its velocity), the cones and the jammer
    are kept at their limits; G2 takes G1 at its worst case (any |v| <= v_max along G1's
    heading) and keeps the priority margin, G1 takes G2 at its estimated velocity (it
    yields only when G2 cannot). :attr:`guard_active` and :attr:`guard_feasible` say what
    the guard did at the last step.
    """

    def __init__(self, role: str, gains: ControllerGains, target: FormationTarget,
                 limits: GroundLimits, pose_limits: PoseLimits, apf_enabled: bool = True,
                 obstacle_timeout: float = 0.5,
                 guard_settings: "Optional[GuardSettings]" = None) -> None:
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
        self.guard = guard_settings
        self.other = TrackedBody(pose_limits.for_body("g2" if role == "g1" else "g1"))
        self.guard_active = False
        self.guard_feasible = True
        self._dynamic_velocity = np.zeros((0, 2))

    def set_obstacles(self, positions: Sequence[Sequence[float]], stamp: float,
                      static: bool) -> None:
        arr = np.asarray(positions, dtype=float).reshape(-1, 2)
        arr = arr[np.all(np.isfinite(arr), axis=1)]
        if static:
            self.static_obstacles = arr
        else:
            # the guard's velocity estimate of each dynamic obstacle: the difference of two
            # messages (no credit for a retreat is the guard's own rule)
            dt = stamp - self.dynamic_stamp
            same = arr.shape == self.dynamic_obstacles.shape and 0.0 < dt <= 0.5
            self._dynamic_velocity = ((arr - self.dynamic_obstacles) / dt if same
                                      else np.zeros_like(arr))
            self.dynamic_obstacles, self.dynamic_stamp = arr, stamp

    def obstacles(self, now: float) -> np.ndarray:
        dyn = self.dynamic_obstacles if now - self.dynamic_stamp <= self.obstacle_timeout \
            else np.zeros((0, 2))
        return np.vstack([self.static_obstacles, dyn])

    def inputs_ready(self, now: float) -> bool:
        """What this robot reports to the start (the supervisor's readiness): its own and
        its reference pose fresh and, with the guard, the other robot's pose fresh too. A
        guard that has never seen the other robot keeps no distance to it (its entry is
        dropped), so the run must not start before it has."""
        fresh = not self.own.stale(now) and not self.reference.stale(now)
        return fresh and (self.guard is None or not self.other.stale(now))

    def step(self, now: float) -> Tuple[float, float, bool]:
        """(v, omega, ok): zero and ok=False when its own or the reference pose is stale,
        when halted, or, with the guard, before the other robot's first pose."""
        if self.halted or self.own.stale(now) or self.reference.stale(now):
            return 0.0, 0.0, False
        if self.guard is not None and self.other.last is None:
            # a guard that has never seen the other robot would keep no distance to it (a
            # controller respawned in the middle of a run, before the first pose comes)
            return 0.0, 0.0, False
        me, ref = self.own.last, self.reference.last
        r = self.limits.r
        rx, ry = models.point_ahead(me.x, me.y, me.yaw, r)
        obs = self.obstacles(now)
        obs_x, obs_y = np.ascontiguousarray(obs[:, 0]), np.ascontiguousarray(obs[:, 1])
        if self.guard is not None and self.guard.avoidance == "safe":
            v, w = self._safe_command(me, ref, rx, ry, obs_x, obs_y)
        elif self.role == "g1":
            v, w, _, _ = control.g1_command(me.yaw, rx, ry, ref.x, ref.y, self.target, self.k,
                                            obs_x, obs_y, self.limits, self.dt, self.apf_enabled,
                                            0.0, 0.0)
        else:
            r1x, r1y = models.point_ahead(ref.x, ref.y, ref.yaw, r)
            v, w, _, _ = control.g2_command(me.yaw, rx, ry, r1x, r1y, self.target, self.k,
                                            obs_x, obs_y, self.limits, self.dt, self.apf_enabled,
                                            0.0, 0.0)
        if self.guard is not None:
            v, w = self._guarded(me, float(v), float(w), now)
        return float(v), float(w), True

    def _safe_command(self, me, ref, rx, ry, obs_x, obs_y) -> Tuple[float, float]:
        """The safe mode's law before the guard (core/control.safe_ground_command)."""
        r = self.limits.r
        if self.role == "g1":
            zx, zy = control.g1_errors(rx, ry, ref.x, ref.y, self.target)
        else:
            r1x, r1y = models.point_ahead(ref.x, ref.y, ref.yaw, r)
            zx, zy = control.g2_errors(rx, ry, r1x, r1y, self.target)
        other = self.other.last   # seen: step() waits for its first pose
        ox, oy = other.x, other.y
        # the circulation turns at the distance the guard keeps when it can: the limit and
        # the live margin (below)
        g = self.guard
        limit = 2.0 * g.d_safe + g.clearance + SAFE_LIVE_MARGIN
        # the room each obstacle leaves beside the other robot: this limit and its own (the
        # cones first, then the dynamic obstacles, as self.obstacles(now) stacks them)
        n_dynamic = obs_x.shape[0] - self.static_obstacles.shape[0]
        room = limit + self._guard_limits(n_dynamic)[0][1:]
        v, w, _, _ = control.safe_ground_command(
            me.yaw, me.x, me.y, rx, ry, zx, zy, self.k, obs_x, obs_y, room, ox, oy,
            self.limits, self.dt, self.apf_enabled, 0.0, 0.0, limit,
            avoidance.CIRCULATION_BAND)
        return v, w

    def _guard_limits(self, n_dynamic: int) -> Tuple[np.ndarray, np.ndarray]:
        """(limits, margins) of :func:`airground_formation.core.guard.guard_limits` for the
        other robot, the cones and ``n_dynamic`` dynamic obstacles (one jammer radius for
        every one), in that order."""
        g = self.guard
        n_static = self.static_obstacles.shape[0]
        lim, mar = guard.guard_limits(self.role, n_static, g.d_safe, g.cone_radius,
                                      jammer_radius=g.jammer_radius, clearance=g.clearance)
        return (np.concatenate([lim[:1 + n_static], np.full(n_dynamic, lim[-1])]),
                np.concatenate([mar[:1 + n_static], np.zeros(n_dynamic)]))

    def _guarded(self, me, v: float, w: float, now: float) -> Tuple[float, float]:
        """The guard's command for the paper's (v, w): the bodies in the order of
        :func:`airground_formation.core.guard.guard_limits`."""
        g = self.guard
        fresh_dyn = now - self.dynamic_stamp <= self.obstacle_timeout
        dyn = self.dynamic_obstacles if fresh_dyn else np.zeros((0, 2))
        dyn_v = self._dynamic_velocity if fresh_dyn else np.zeros((0, 2))
        other = self.other.last   # the last known pose, even when stale: it is still there
        rows = []                 # (x, y, vx, vy, heading, speed)
        safe = g.avoidance == "safe"
        if other is not None:
            ovx, ovy = self.other.velocity.velocity() if self.other.velocity.known else (0.0,
                                                                                         0.0)
            # paper: G2 takes G1 at its worst case; safe: the reciprocal guard (the share)
            speed = self.limits.v_max if self.role == "g2" and not safe else 0.0
            rows.append((other.x, other.y, ovx, ovy, other.yaw, speed))
        rows += [(x, y, 0.0, 0.0, 0.0, 0.0) for x, y in self.static_obstacles]
        rows += [(x, y, vx, vy, 0.0, 0.0) for (x, y), (vx, vy) in zip(dyn, dyn_v)]
        limit = []
        margin = []
        if rows:
            lim, mar = self._guard_limits(dyn.shape[0])
            if safe:
                mar[0] = SAFE_LIVE_MARGIN
            if other is None:
                lim, mar = lim[1:], mar[1:]
            limit, margin = lim, mar
        arr = np.asarray(rows, dtype=float).reshape(-1, 6)
        col = [np.ascontiguousarray(arr[:, i]) for i in range(6)]
        share = np.ones(arr.shape[0])
        if safe and other is not None:
            share[0] = avoidance.RECIPROCAL_SHARE
        gv, gw, active, feasible = avoidance.guarded_command(
            safe, me.x, me.y, me.yaw, v, w, col[0], col[1], col[2], col[3], col[4], col[5],
            np.ascontiguousarray(limit, dtype=float), np.ascontiguousarray(margin, dtype=float),
            share, self.limits.v_max, self.limits.omega_max, self.dt, g.gain, 0.0,
            self.limits.r ** 2)
        self.guard_active, self.guard_feasible = bool(active), bool(feasible)
        return float(gv), float(gw)
