"""The controller nodes' logic, without ROS (executive_smach style).

Each class is what one controller node does between its topics: the nodes in
:mod:`airground_formation.ros` only read parameters, convert messages, call these with the
ROS time, and publish.
"""

import math
from typing import Optional, Sequence, Tuple

import numpy as np

from airground_formation.core import control, guard, models
from airground_formation.core.control import FormationTarget, GroundLimits
from airground_formation.station.start import hold_target
from airground_formation.station.tracking import PoseLimits, TrackedBody
from airground_formation.synthesis.gains import ControllerGains


class DroneControllerCore:
    """u_A = K_A z_A (24) from the drone's own pose (hypothesis a); hover when stale.

    With gains that carry a K_I (``gains --integral``), the PI law of the offline study,
    :func:`airground_formation.core.control.drone_attitude_pi`: u_A = K_A z_A + K_I z_I,
    clipped to +-``tilt_limit`` rad (default: the inner loop's 0.35 rad with K_I, no clip
    without), the integrals advanced by dt (the gains' step) at each step the law runs, each
    frozen while its axis's angle saturates (anti-windup) and during a hover;
    :meth:`reset_integral` zeroes them (the gated controller does at each start and stop).

    "Hover" is what a pilot means by it, not a level attitude: a level drone keeps its
    velocity (nothing but drag slows it), so when the pose is stale, or fresh but with no
    velocity estimate yet, the drone is braked to zero velocity from the last velocity
    estimate, with the derivative part of K_A alone and the velocity predicted from the
    commands sent meanwhile (the small-angle model (5)), for at most ``brake_time`` s;
    then, or once the predicted velocity is below ``stop_speed``, it is held level. The
    braking tilt is limited to ``brake_tilt`` rad on each axis. A hover that starts long
    after the last pose (a core not stepped meanwhile), or without a velocity estimate,
    is level at once. :attr:`hold` says which (None while the law runs, "brake" or
    "level").
    """

    def __init__(self, gains: ControllerGains, target: FormationTarget, limits: PoseLimits,
                 brake_time: float = 1.0, brake_tilt: float = 0.35, stop_speed: float = 0.02,
                 gravity: float = 9.81, tilt_limit: Optional[float] = None) -> None:
        if tilt_limit is None:
            tilt_limit = PI_TILT_LIMIT if gains.has_integral else math.inf
        if not (tilt_limit > 0):
            raise ValueError("tilt_limit must be > 0, got {!r}".format(tilt_limit))
        for name, value in (("brake_time", brake_time), ("brake_tilt", brake_tilt),
                            ("stop_speed", stop_speed), ("gravity", gravity)):
            if not (math.isfinite(value) and value >= 0):
                raise ValueError("{} must be finite and >= 0, got {!r}".format(name, value))
        self.feedback = control.drone_feedback_matrix(gains)
        self.integral_feedback = control.drone_integral_matrix(gains)
        self.tilt_limit = float(tilt_limit)
        self.dt = gains.model.dt
        self.integral = (0.0, 0.0)   # (iota_Ax, iota_Ay), m s
        self.target = target
        self.drone = TrackedBody(limits.for_body("drone"))
        self.brake_time = brake_time
        self.brake_tilt = brake_tilt
        self.stop_speed = stop_speed
        self.gravity = gravity
        self.hold = None  # type: Optional[str]
        # [start, last tick, vx, vy, phi, theta, stamp of the pose it started from]
        self._brake = None  # type: Optional[list]

    def step(self, now: float) -> Tuple[float, float, bool]:
        """(phi, theta, ok): the law and ok=True with a fresh pose and velocity; else a
        braking or level attitude and ok=False."""
        track = self.drone
        if not track.stale(now) and track.velocity.known:
            self.hold, self._brake = None, None
            s = track.last
            vx, vy = track.velocity.velocity()
            e_ax, de_ax, e_ay, de_ay = control.drone_errors(s.x, s.y, vx, vy, self.target)
            i_ax, i_ay = self.integral
            phi, theta, sat_phi, sat_theta = control.drone_attitude_pi(
                e_ax, de_ax, e_ay, de_ay, i_ax, i_ay, self.feedback, self.integral_feedback,
                self.tilt_limit)
            i_ax, i_ay = control.drone_integral_step(i_ax, i_ay, e_ax, e_ay, sat_phi, sat_theta,
                                                     self.dt)
            self.integral = (float(i_ax), float(i_ay))
            return float(phi), float(theta), True
        return self._hover(now) + (False,)

    def reset_integral(self) -> None:
        """Zero the integrals of the PI law (a start, an emergency stop)."""
        self.integral = (0.0, 0.0)

    def _hover(self, now: float) -> Tuple[float, float]:
        brake = self._brake
        last_pose = self.drone.last
        key = None if last_pose is None else last_pose.stamp
        if brake is None or brake[6] != key:
            # a hover starts from the newest estimate (again when a pose came since the
            # last one began), if that estimate is recent: the pose went stale just now
            recent = key is not None and now - key <= self.drone.limits.stale_timeout + 0.1
            if not (recent and self.drone.velocity.known):
                self.hold, self._brake = "level", [now, now, 0.0, 0.0, 0.0, 0.0, key]
                return 0.0, 0.0
            vx, vy = self.drone.velocity.velocity()
            brake = self._brake = [now, now, vx, vy, 0.0, 0.0, key]
        elif not 0.0 <= now - brake[1] <= 0.5:
            # not stepped for a while (a node may switch between two cores): what it
            # predicted is out of date, so level
            brake[:6] = [now - self.brake_time, now, 0.0, 0.0, 0.0, 0.0]
        start, last, vx, vy, phi, theta, _ = brake
        if now > last:  # the velocity the previous command has left (model (5))
            ax_f, ay_f = models.drone_acceleration_small_angle(phi, theta, self.gravity)
            ax, ay = models.flair_to_world(ax_f, ay_f)
            vx, vy = vx + float(ax) * (now - last), vy + float(ay) * (now - last)
        if now - start >= self.brake_time or math.hypot(vx, vy) < self.stop_speed:
            self.hold = "level"
            brake[1:6] = [now, 0.0, 0.0, 0.0, 0.0]  # stays level until the law runs again
            return 0.0, 0.0
        vx_f, vy_f = models.world_to_flair(vx, vy)
        phi, theta = control.drone_attitude(0.0, vx_f, 0.0, vy_f, self.feedback)
        lim = self.brake_tilt
        phi, theta = min(max(float(phi), -lim), lim), min(max(float(theta), -lim), lim)
        brake[1:6] = [now, vx, vy, phi, theta]
        self.hold = "brake"
        return phi, theta


#: The tilt limit (rad) the PI law clips at by default: the inner loop's (the stub's
#: StubConfig.tilt_limit), on which the anti-windup acts.
PI_TILT_LIMIT = 0.35


class GatedDroneController:
    """The drone controller node's logic around the start and the emergency stop.

    While ``gate`` (a :class:`airground_formation.station.start.StartGate`) lets the drone
    run, the law of ``core``; otherwise the same law (24) about where the drone was when
    the supervisor's state last changed (its start position before the start; where the
    stop found it after a stop), through a second core sharing the pose stream: a hover
    that brakes. Before any fresh pose, level."""

    def __init__(self, gains: ControllerGains, target: FormationTarget,
                 limits: PoseLimits, tilt_limit: Optional[float] = None) -> None:
        self.target = target
        self.core = DroneControllerCore(gains, target, limits, tilt_limit=tilt_limit)
        self.hold = DroneControllerCore(gains, target, limits, tilt_limit=tilt_limit)
        self.hold.drone = self.core.drone   # one pose stream, two targets
        self._anchored = None  # the gate state the hold target was set for
        self._running = False  # whether the formation law ran at the last step

    @property
    def drone(self) -> TrackedBody:
        return self.core.drone

    def state_changed(self) -> None:
        """The supervisor's state changed: hold where the drone is now (if it must), and
        start the hold's integrals afresh."""
        self._anchored = None
        self.hold.reset_integral()

    def step(self, now: float, gate) -> Tuple[float, float, bool]:
        """(phi, theta, ok) as :meth:`DroneControllerCore.step`, for the gate's state.
        The law's integrals are zeroed at each start, the hold's at each stop."""
        running = gate.running(now)
        if running != self._running:
            (self.core if running else self.hold).reset_integral()
            self._running = running
        if running:
            return self.core.step(now)
        fresh = not self.drone.stale(now)
        if self._anchored != gate.state and fresh:
            last = self.drone.last
            self.hold.target = hold_target(self.target, last.x, last.y)
            self._anchored = gate.state
        if self._anchored is None:
            return 0.0, 0.0, fresh
        return self.hold.step(now)

    def active(self, now: float, gate) -> DroneControllerCore:
        """The core whose command :meth:`step` returns now (for its ``hold`` state)."""
        return self.core if gate.running(now) else self.hold


#: The live loop's clearance (m) added to every limit: beyond the offline study's
#: (guard.CLEARANCE), the travel of both bodies at v_max = 0.5 m/s over the loop's delay
#: (the pose's age plus the command's way to the robot, about two control periods): a
#: live run with G2 starting early came within 4 mm of the bare limit without it.
LIVE_CLEARANCE = guard.CLEARANCE + 2 * 0.5 * 0.02


class GuardSettings:
    """The collision guard of a controller node (:mod:`airground_formation.core.guard`):
    the safety radius, the radii of the static cones and of a dynamic obstacle (the
    jammer), the barrier's decay rate gamma, and the clearance added to every limit."""

    def __init__(self, d_safe: float = 0.13, cone_radius: float = 0.0,
                 jammer_radius: float = 0.13, gain: float = guard.DEFAULT_GAIN,
                 clearance: float = LIVE_CLEARANCE) -> None:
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
        if self.guard is not None:
            v, w = self._guarded(me, float(v), float(w), now)
        return float(v), float(w), True

    def _guarded(self, me, v: float, w: float, now: float) -> Tuple[float, float]:
        """The guard's command for the paper's (v, w): the bodies in the order of
        :func:`airground_formation.core.guard.guard_limits`."""
        g = self.guard
        n_static = self.static_obstacles.shape[0]
        fresh_dyn = now - self.dynamic_stamp <= self.obstacle_timeout
        dyn = self.dynamic_obstacles if fresh_dyn else np.zeros((0, 2))
        dyn_v = self._dynamic_velocity if fresh_dyn else np.zeros((0, 2))
        other = self.other.last   # the last known pose, even when stale: it is still there
        rows = []                 # (x, y, vx, vy, heading, speed)
        if other is not None:
            ovx, ovy = self.other.velocity.velocity() if self.other.velocity.known else (0.0,
                                                                                         0.0)
            speed = self.limits.v_max if self.role == "g2" else 0.0
            rows.append((other.x, other.y, ovx, ovy, other.yaw, speed))
        rows += [(x, y, 0.0, 0.0, 0.0, 0.0) for x, y in self.static_obstacles]
        rows += [(x, y, vx, vy, 0.0, 0.0) for (x, y), (vx, vy) in zip(dyn, dyn_v)]
        limit = []
        margin = []
        if rows:
            lim, mar = guard.guard_limits(self.role, n_static, g.d_safe, g.cone_radius,
                                          jammer_radius=g.jammer_radius,
                                          clearance=g.clearance)
            # one jammer radius for every dynamic obstacle; no other robot: drop its entry
            lim = np.concatenate([lim[:1 + n_static], np.full(dyn.shape[0], lim[-1])])
            mar = np.concatenate([mar[:1 + n_static], np.zeros(dyn.shape[0])])
            if other is None:
                lim, mar = lim[1:], mar[1:]
            limit, margin = lim, mar
        arr = np.asarray(rows, dtype=float).reshape(-1, 6)
        col = [np.ascontiguousarray(arr[:, i]) for i in range(6)]
        gv, gw, active, feasible = guard.guard_command(
            me.x, me.y, me.yaw, v, w, col[0], col[1], col[2], col[3], col[4], col[5],
            np.ascontiguousarray(limit, dtype=float), np.ascontiguousarray(margin, dtype=float),
            self.limits.v_max, self.limits.omega_max, self.dt, g.gain, 0.0,
            self.limits.r ** 2)
        self.guard_active, self.guard_feasible = bool(active), bool(feasible)
        return float(gv), float(gw)


#: The triggers a controller node's step may have (its ``~trigger``).
TRIGGERS = ("timer", "pose")


class StepSchedule:
    """When a controller node steps its law.

    ``timer`` (the default, the paper's loop): at every tick of the node's timer of period
    ``dt``; the pose it uses is the newest one, which waits for the tick (up to one mocap
    period, or more when the two clocks beat).

    ``pose`` (event-driven): on the first accepted own pose whose capture stamp is at or
    after the next period boundary k dt, so the law still runs once per period on average
    and its dt (the gains' discretisation step) stays honest: with 120 Hz mocap and
    dt = 0.02 s the steps are 16.7 or 25 ms apart, 20 ms on average, never two in a
    period. A node with more than one input (G1, G2: own and reference pose) passes the
    older of their stamps, so it steps once both come from a frame past the boundary. The
    timer stays as the watchdog: a tick steps only when no step has come for ``watchdog``
    periods of ROS time (default 3: under /use_sim_time the ROS clock moves in steps of
    the stub's 50 Hz CLOCK, so two pose steps 25 ms apart can read 45 ms apart; poses that
    stop are stale after 0.1 s, and the watchdog's steps then stop the robot, as in timer
    mode). A stamp that goes back by more than three periods (the source restarted)
    restarts the boundaries from it.
    """

    def __init__(self, dt: float, trigger: str = "timer", watchdog: float = 3.0) -> None:
        if trigger not in TRIGGERS:
            raise ValueError("trigger must be one of {}, got {!r}".format(", ".join(TRIGGERS),
                                                                       trigger))
        if not (math.isfinite(dt) and dt > 0 and math.isfinite(watchdog) and watchdog >= 1):
            raise ValueError("need dt > 0 and watchdog >= 1, got {!r}, {!r}".format(dt, watchdog))
        self.dt, self.trigger, self.watchdog = dt, trigger, watchdog
        self._next = -math.inf    # the next period boundary (capture stamps)
        self._last = None         # ROS time of the last step

    def on_pose(self, stamp: float, now: float) -> bool:
        """An own pose of capture ``stamp`` was accepted at ROS time ``now``: step now?"""
        if self.trigger != "pose":
            return False
        # 1 µs of slack: ROS stamps are whole ns, a frame on a boundary may read just before it
        if stamp >= self._next - 1e-6 or stamp < self._next - 3 * self.dt:
            self._next = (math.floor(stamp / self.dt + 1e-6) + 1) * self.dt
            self._last = now
            return True
        return False

    def on_tick(self, now: float) -> Optional[str]:
        """The timer ticked at ROS time ``now``: None (no step), or what steps ("timer",
        or "watchdog" when the pose trigger has not stepped for ``watchdog`` periods)."""
        if self.trigger == "timer":
            return "timer"
        last = self._last
        if last is None or now < last or now - last >= self.watchdog * self.dt - 1e-9:
            self._last = now
            return "watchdog"
        return None
