"""The drone controller node's logic, without ROS (executive_smach style): the law (24)
(or its PI form with K_I) with a braking hover, and the gated controller around the start
and the emergency stop.

The node (:mod:`airground_formation.ros.drone_controller`) only reads parameters,
converts messages, calls these with the ROS time, and publishes.
"""

import math
from dataclasses import dataclass
from typing import Optional, Tuple

from airground_formation.core import control, models
from airground_formation.core.control import FormationTarget
from airground_formation.station.start import hold_target
from airground_formation.station.tracking import PoseLimits, TrackedBody
from airground_formation.synthesis.gains import ControllerGains


@dataclass
class BrakeState:
    """A braking hover of :class:`DroneControllerCore`, kept from one step to the next."""

    start: float                  #: when the braking began (s, the node's clock)
    last: float                   #: the step it was last advanced at (s)
    vx: float                     #: the predicted velocity, world frame (m/s)
    vy: float
    phi: float                    #: the attitude last commanded (rad)
    theta: float
    pose_stamp: Optional[float]   #: stamp of the pose it started from (None: no pose)

    def advance(self, now: float, vx: float, vy: float, phi: float, theta: float) -> None:
        """The state after the step at ``now``: its velocity and command."""
        self.last, self.vx, self.vy, self.phi, self.theta = now, vx, vy, phi, theta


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
        self._brake = None  # type: Optional[BrakeState]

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
        if brake is None or brake.pose_stamp != key:
            # a hover starts from the newest estimate (again when a pose came since the
            # last one began), if that estimate is recent: the pose went stale just now
            recent = key is not None and now - key <= self.drone.limits.stale_timeout + 0.1
            if not (recent and self.drone.velocity.known):
                self.hold, self._brake = "level", BrakeState(now, now, 0.0, 0.0, 0.0, 0.0, key)
                return 0.0, 0.0
            vx, vy = self.drone.velocity.velocity()
            brake = self._brake = BrakeState(now, now, vx, vy, 0.0, 0.0, key)
        elif not 0.0 <= now - brake.last <= 0.5:
            # not stepped for a while (a node may switch between two cores): what it
            # predicted is out of date, so level
            brake.start = now - self.brake_time
            brake.advance(now, 0.0, 0.0, 0.0, 0.0)
        start, last = brake.start, brake.last
        vx, vy, phi, theta = brake.vx, brake.vy, brake.phi, brake.theta
        if now > last:  # the velocity the previous command has left (model (5))
            ax_f, ay_f = models.drone_acceleration_small_angle(phi, theta, self.gravity)
            ax, ay = models.flair_to_world(ax_f, ay_f)
            vx, vy = vx + float(ax) * (now - last), vy + float(ay) * (now - last)
        if now - start >= self.brake_time or math.hypot(vx, vy) < self.stop_speed:
            self.hold = "level"
            brake.advance(now, 0.0, 0.0, 0.0, 0.0)  # stays level until the law runs again
            return 0.0, 0.0
        vx_f, vy_f = models.world_to_flair(vx, vy)
        phi, theta = control.drone_attitude(0.0, vx_f, 0.0, vy_f, self.feedback)
        lim = self.brake_tilt
        phi, theta = min(max(float(phi), -lim), lim), min(max(float(theta), -lim), lim)
        brake.advance(now, vx, vy, phi, theta)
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
