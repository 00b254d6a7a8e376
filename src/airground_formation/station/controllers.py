"""The controller nodes' logic, without ROS (executive_smach style).

Each class is what one controller node does between its topics: the nodes in
:mod:`airground_formation.ros` only read parameters, convert messages, call these with the
ROS time, and publish.
"""

import math
from typing import Sequence, Tuple

import numpy as np

from airground_formation.core import control, models
from airground_formation.core.control import FormationTarget, GroundLimits
from airground_formation.station.tracking import PoseLimits, TrackedBody
from airground_formation.synthesis.gains import ControllerGains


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
