"""The physics of the stub that stands in for FL-AIR, the JetBot drivers and Optitrack.

ROS-free and I/O-free: :mod:`airground_formation.stub.server` wraps it in sockets.

* Drone (FL-AIR): an inner attitude loop (first-order lag, tilt limits) tracking the
  commanded roll and pitch (phi, theta) of the paper's convention, the Z-controller (4)
  with r_1 from an altitude PD loop, and the full translational dynamics (3) with the
  AR.Drone 2.0's mass; take-off to a set height, landing, emergency stop (motors off);
  a command watchdog that levels the drone when attitude commands stop. Optionally a
  constant disturbance (beyond the paper): an attitude trim bias (the inner loop flies the
  commanded attitude plus the bias, as a mis-trimmed drone does) and a steady wind's
  acceleration in the world frame.
* Unicycles (JetBot drivers): velocity commands (v, omega) clipped to the limits of
  Section 4, the kinematics (1), and a command watchdog that stops a robot when its
  commands stop.
* Optitrack: poses of every body at the mocap rate with configurable noise, latency,
  random dropouts and scheduled blackouts.
* Faults to inject (docs/reliability.md): scheduled blackouts, bad poses (NaN, inf,
  out of the arena, implausible jumps) in a window, and link outages (the server closes
  and refuses a robot's link in a window).
* The command link's delay (beyond the paper, ``command_latency``): each command a body
  receives (TWIST, ATTITUDE, DRONE_MODE) acts ``latency`` seconds of simulated time after
  its receipt, in the order received, as a link or a driver that late would apply it (the
  watchdog counts from when it acts). 0 (the default) for a body: at once, as before.
* Timing faults of the mocap stream (what a busy machine or network does to it, "Timing
  jitter" in docs/reliability.md): pauses that drop the samples of a window, bursts that
  hold them and send them all at the window's end, and a random delay of each send time
  (jitter). Capture stamps are never changed: only when a datagram leaves.
"""

import heapq
import math
from dataclasses import dataclass
from typing import Dict, List, NamedTuple, Optional, Tuple

import numpy as np

from airground_formation.core import models
from airground_formation.station.protocol import DroneMode, Pose


@dataclass(frozen=True)
class StubConfig:
    """Parameters of the stub (SI units). Defaults follow the paper and the AR.Drone 2.0."""

    physics_dt: float = 0.002          # s, integration step
    mocap_rate: float = 120.0          # Hz
    mocap_noise: float = 0.0002        # m, std of each position coordinate
    mocap_heading_noise: float = 0.001  # rad
    mocap_latency: float = 0.0         # s
    mocap_dropout: float = 0.0         # probability that a sample is lost
    blackouts: Tuple[Tuple[str, float, float], ...] = ()  # (body, start, end) in sim time
    bad_poses: Tuple[Tuple[str, float, float, str], ...] = ()  # (body, start, end, kind)
    link_outages: Tuple[Tuple[str, float, float], ...] = ()  # (body, start, end): no link
    # (body or "all", start, end) in sim time: the samples captured in the window are dropped
    mocap_pauses: Tuple[Tuple[str, float, float], ...] = ()
    # (body or "all", start, end): the samples captured in the window are held and sent at
    # its end, all at once (a stalled sender or network that then catches up)
    mocap_bursts: Tuple[Tuple[str, float, float], ...] = ()
    mocap_jitter: float = 0.0          # s: each send delayed by U(0, jitter), order kept
    # a blacked-out body is streamed with tracking-valid off (as Motive does when it loses
    # a rigid body; the NatNet stream) instead of not at all (the POSE datagrams)
    stream_untracked: bool = False
    clock_rate: float = 50.0           # Hz of CLOCK frames (1/dt of the controllers, or a multiple)
    watchdog: float = 0.25             # s without commands before a robot stops
    v_max: float = 0.5                 # m/s
    omega_max: float = 0.5             # rad/s
    drone_mass: float = 0.42           # kg
    gravity: float = 9.81
    tilt_limit: float = 0.35           # rad
    attitude_tau: float = 0.03         # s, inner-loop time constant
    hover_height: float = 1.0          # m
    altitude_kp: float = 4.0           # 1/s^2, r_1 = m (kp (z_ref - z) - kd dz)
    altitude_kd: float = 3.0           # 1/s
    start_airborne: bool = True        # the study starts with the drone hovering
    drone_bias: Tuple[float, float] = (0.0, 0.0)   # rad, (roll, pitch) added to the attitude flown
    drone_wind: Tuple[float, float] = (0.0, 0.0)   # m/s^2, world frame {I}, while airborne
    # (body, s): the commands of that body act s seconds (sim time) after their receipt;
    # a body not named: at once
    command_latency: Tuple[Tuple[str, float], ...] = ()
    seed: int = 0

    def latency_of(self, body: str) -> float:
        """The command latency of ``body`` (s; 0 when it is not named)."""
        return next((s for b, s in self.command_latency if b == body), 0.0)


class Unicycle:
    """A JetBot: (x, y, theta), velocity commands with limits and a watchdog."""

    def __init__(self, x: float, y: float, theta: float, config: StubConfig) -> None:
        self.x, self.y, self.theta = x, y, theta
        self.config = config
        self.v = 0.0
        self.omega = 0.0
        self.last_command = -math.inf
        self.watchdog_stops = 0

    def command(self, v: float, omega: float, now: float) -> None:
        cfg = self.config
        self.v, self.omega = (float(x) for x in models.clip_unicycle_command(
            v, omega, cfg.v_max, cfg.omega_max))
        self.last_command = now

    def step(self, dt: float, now: float) -> None:
        if now - self.last_command > self.config.watchdog and (self.v or self.omega):
            self.v = self.omega = 0.0
            self.watchdog_stops += 1
        self.x, self.y, self.theta = (float(c) for c in models.unicycle_step(
            self.x, self.y, self.theta, self.v, self.omega, dt))

    def pose(self) -> Tuple[float, float, float, float]:
        """(x, y, z, yaw)."""
        return self.x, self.y, 0.0, self.theta


class Drone:
    """The AR.Drone 2.0 under FL-AIR: attitude loop, Z-controller (4), dynamics (3)."""

    def __init__(self, x: float, y: float, config: StubConfig) -> None:
        self.config = config
        airborne = config.start_airborne
        self.pos = np.array([x, y, config.hover_height if airborne else 0.0])
        self.vel = np.zeros(3)
        self.phi = self.theta = 0.0          # actual attitude, paper's convention
        self.phi_cmd = self.theta_cmd = 0.0
        self.mode = "flying" if airborne else "landed"
        self.z_ref = config.hover_height if airborne else 0.0
        self.last_command = -math.inf
        self.watchdog_levels = 0

    def command_attitude(self, phi: float, theta: float, now: float) -> None:
        lim = self.config.tilt_limit
        self.phi_cmd = min(max(float(phi), -lim), lim)
        self.theta_cmd = min(max(float(theta), -lim), lim)
        self.last_command = now

    def command_mode(self, mode: DroneMode) -> None:
        if mode == DroneMode.EMERGENCY:
            self.mode = "emergency"
        elif mode == DroneMode.TAKE_OFF and self.mode in ("landed", "landing"):
            self.mode, self.z_ref = "flying", self.config.hover_height
        elif mode == DroneMode.LAND and self.mode == "flying":
            self.mode, self.z_ref = "landing", 0.0

    def step(self, dt: float, now: float) -> None:
        cfg = self.config
        if now - self.last_command > cfg.watchdog and (self.phi_cmd or self.theta_cmd):
            self.phi_cmd = self.theta_cmd = 0.0   # level and hover
            self.watchdog_levels += 1
        if self.mode in ("landed", "emergency"):
            self.phi = self.theta = 0.0
            if self.mode == "emergency" and self.pos[2] > 0.0:
                self.vel[2] -= cfg.gravity * dt   # motors off
                self.pos = self.pos + dt * self.vel
            if self.pos[2] <= 0.0:
                self.pos[2] = 0.0
                self.vel[:] = 0.0
            return
        a = dt / (cfg.attitude_tau + dt)
        self.phi += a * (self.phi_cmd + cfg.drone_bias[0] - self.phi)
        self.theta += a * (self.theta_cmd + cfg.drone_bias[1] - self.theta)
        r1 = cfg.drone_mass * (cfg.altitude_kp * (self.z_ref - self.pos[2])
                               - cfg.altitude_kd * self.vel[2])
        thrust = models.z_controller_thrust(self.phi, self.theta, r1, cfg.drone_mass, cfg.gravity)
        acc_xf, acc_yf, acc_z = models.drone_acceleration_full(self.phi, self.theta, thrust,
                                                               cfg.drone_mass, cfg.gravity)
        acc_x, acc_y = models.flair_to_world(acc_xf, acc_yf)
        acc_x, acc_y = acc_x + cfg.drone_wind[0], acc_y + cfg.drone_wind[1]
        self.pos = self.pos + dt * self.vel
        self.vel = self.vel + dt * np.array([acc_x, acc_y, acc_z])
        if self.mode == "landing" and self.pos[2] < 0.02:
            self.mode = "landed"
            self.pos[2] = 0.0
            self.vel[:] = 0.0

    def pose(self) -> Tuple[float, float, float, float]:
        return float(self.pos[0]), float(self.pos[1]), float(self.pos[2]), 0.0


def quaternion(roll: float, pitch: float, yaw: float) -> Tuple[float, float, float, float]:
    """(x, y, z, w) of ZYX Euler angles (REP 103)."""
    cr, sr = math.cos(0.5 * roll), math.sin(0.5 * roll)
    cp, sp = math.cos(0.5 * pitch), math.sin(0.5 * pitch)
    cy, sy = math.cos(0.5 * yaw), math.sin(0.5 * yaw)
    return (sr * cp * cy - cr * sp * sy, cr * sp * cy + sr * cp * sy,
            cr * cp * sy - sr * sp * cy, cr * cp * cy + sr * sp * sy)


#: Kinds of bad pose the stub can send (``--bad-poses BODY:START:END:KIND``).
BAD_POSE_KINDS = ("nan", "inf", "arena", "jump")


def corrupt_pose(kind: str, x: float, y: float, z: float) -> Tuple[float, float, float]:
    """The position a faulty mocap would report: NaN, infinite, 50 m out of the arena, or
    jumped by 2 m (an implausible speed between two samples)."""
    if kind == "nan":
        return math.nan, y, z
    if kind == "inf":
        return x, math.inf, z
    if kind == "arena":
        return x + 50.0, y, z
    if kind == "jump":
        return x + 2.0, y, z
    raise ValueError("bad pose kind must be one of {}, got {!r}".format(
        ", ".join(BAD_POSE_KINDS), kind))


def in_window(windows, name: str, t: float):
    """The first (name, start, end, ...) window that holds ``t`` for ``name``, or None."""
    return next((w for w in windows if w[0] == name and w[1] <= t < w[2]), None)


#: The body name of a mocap timing fault (``--mocap-pause``/``--mocap-burst``) that
#: concerns every body: the whole stream.
ALL_BODIES = "all"


def in_stream_window(windows, name: str, t: float):
    """As :func:`in_window`, a window named ``all`` holding every body."""
    return next((w for w in windows if w[0] in (name, ALL_BODIES) and w[1] <= t < w[2]), None)


class MocapSample(NamedTuple):
    """One body in one mocap frame: its pose (world frame, capture stamp), the frame's
    number (one per sample instant, from 0) and whether the mocap tracks it (False: a
    blacked-out body, streamed with tracking-valid off, its true pose without noise)."""

    pose: Pose
    frame: int
    tracked: bool = True


@dataclass
class MocapCounters:
    sent: int = 0
    dropped: int = 0
    blacked_out: int = 0
    corrupted: int = 0
    paused: int = 0      # dropped by a --mocap-pause window
    held: int = 0        # held by a --mocap-burst window and sent at its end


class StubWorld:
    """All bodies, stepped together; mocap samples queued with their release time."""

    def __init__(self, starts: Dict[str, Tuple[float, ...]], config: StubConfig) -> None:
        self.config = config
        self.time = 0.0
        # time is steps * dt, never a running sum: summed, 0.002 s steps drift off the
        # 0.02 s grid of the controllers' ticks by more than the 1e-12 s tolerances below
        # within seconds, and a CLOCK tick (or a pacing limit) then lands a step late
        self._steps = 0
        self.drone = None  # type: Optional[Drone]
        self.unicycles = {}  # type: Dict[str, Unicycle]
        for name, start in starts.items():
            if name == "drone":
                self.drone = Drone(start[0], start[1], config)
            else:
                self.unicycles[name] = Unicycle(start[0], start[1], start[2], config)
        self._rng = np.random.default_rng(config.seed)
        self._mocap_samples = 0   # the next sample is due at _mocap_samples / mocap_rate
        # (release time, sequence, pose), a heap: a burst's held samples go out after
        # samples of other bodies captured later
        self._pending = []  # type: List[Tuple[float, int, MocapSample]]
        self._frame = -1  # the number of the last mocap frame sampled
        self._pending_seq = 0
        self._last_release = -math.inf  # jitter delays sends but keeps their order
        # its own stream, so that turning jitter on changes no pose's noise
        self._jitter_rng = np.random.default_rng([config.seed, 1])
        self.mocap = MocapCounters()
        # commands in flight on a link with a latency: (due time, sequence, body, kind, args)
        self._commands = []  # type: List[Tuple[float, int, str, str, Tuple]]
        self._command_seq = 0
        self.commands_delayed = 0   # commands that acted after their link's latency

    @property
    def bodies(self) -> List[str]:
        return (["drone"] if self.drone is not None else []) + sorted(self.unicycles)

    def step(self) -> List[Pose]:
        """Advance one physics step; return the mocap poses released at the new time."""
        return [s.pose for s in self.step_samples() if s.tracked]

    # --- commands ------------------------------------------------------------------------
    def command_twist(self, body: str, v: float, omega: float) -> None:
        """A TWIST for unicycle ``body``, received now: it acts after the body's latency."""
        self._command(body, "twist", (v, omega))

    def command_attitude(self, roll: float, pitch: float) -> None:
        """An ATTITUDE for the drone, received now."""
        self._command("drone", "attitude", (roll, pitch))

    def command_drone_mode(self, mode: DroneMode) -> None:
        """A DRONE_MODE for the drone, received now."""
        self._command("drone", "mode", (mode,))

    @property
    def commands_in_flight(self) -> int:
        """Commands received and not yet acting (their latency not yet over)."""
        return len(self._commands)

    def _command(self, body: str, kind: str, args: Tuple) -> None:
        latency = self.config.latency_of(body)
        if latency <= 0.0:
            self._apply(body, kind, args)
            return
        heapq.heappush(self._commands, (self.time + latency, self._command_seq, body, kind,
                                        args))
        self._command_seq += 1

    def _apply(self, body: str, kind: str, args: Tuple) -> None:
        if kind == "twist":
            self.unicycles[body].command(args[0], args[1], self.time)
        elif kind == "attitude":
            self.drone.command_attitude(args[0], args[1], self.time)
        else:
            self.drone.command_mode(args[0])

    def _release_commands(self) -> None:
        """The delayed commands whose time has come act, in the order received."""
        while self._commands and self._commands[0][0] <= self.time + 1e-12:
            _, _, body, kind, args = heapq.heappop(self._commands)
            self._apply(body, kind, args)
            self.commands_delayed += 1

    def step_samples(self) -> List[MocapSample]:
        """Advance one physics step; return the mocap samples released at the new time
        (with ``stream_untracked``, blacked-out bodies too, ``tracked`` False)."""
        dt = self.config.physics_dt
        if self.drone is not None:
            self.drone.step(dt, self.time)
        for robot in self.unicycles.values():
            robot.step(dt, self.time)
        self._steps += 1
        self.time = self._steps * dt
        if self._commands:
            self._release_commands()   # those due now act from now on
        if self.time + 1e-12 >= self._mocap_samples / self.config.mocap_rate:
            self._sample_mocap()
            self._mocap_samples += 1
        out = []
        while self._pending and self._pending[0][0] <= self.time + 1e-12:
            out.append(heapq.heappop(self._pending)[2])
        return out

    def _blacked_out(self, name: str) -> bool:
        return in_window(self.config.blackouts, name, self.time) is not None

    def link_outage(self, name: str) -> bool:
        """Whether ``name``'s command link must be down now (a scheduled outage)."""
        return in_window(self.config.link_outages, name, self.time) is not None

    def _sample_mocap(self) -> None:
        cfg = self.config
        self._frame += 1
        for name in self.bodies:
            if self._blacked_out(name):
                self.mocap.blacked_out += 1
                if cfg.stream_untracked:
                    x, y, z, yaw = self._true_pose(name)[:4]
                    q = quaternion(0.0, 0.0, yaw)
                    self._queue(MocapSample(Pose(name, self.time, x, y, z, *q), self._frame,
                                            False), name)
                continue
            if in_stream_window(cfg.mocap_pauses, name, self.time) is not None:
                self.mocap.paused += 1
                continue
            if cfg.mocap_dropout > 0 and self._rng.random() < cfg.mocap_dropout:
                self.mocap.dropped += 1
                continue
            x, y, z, yaw, roll, pitch = self._true_pose(name)
            nx, ny, nz = self._rng.normal(0.0, cfg.mocap_noise, 3) if cfg.mocap_noise else (0, 0, 0)
            nyaw = self._rng.normal(0.0, cfg.mocap_heading_noise) if cfg.mocap_heading_noise else 0
            q = quaternion(roll, pitch, yaw + nyaw)
            x, y, z = x + nx, y + ny, z + nz
            bad = in_window(cfg.bad_poses, name, self.time)
            if bad is not None:
                x, y, z = corrupt_pose(bad[3], x, y, z)
                self.mocap.corrupted += 1
            pose = Pose(name, self.time, x, y, z, q[0], q[1], q[2], q[3])
            self._queue(MocapSample(pose, self._frame), name)
            self.mocap.sent += 1

    def _true_pose(self, name: str) -> Tuple[float, float, float, float, float, float]:
        """(x, y, z, yaw, roll, pitch) of a body, REP 103."""
        if name == "drone":
            x, y, z, yaw = self.drone.pose()
            # The drone's tilt in REP 103 terms: pitched by phi, rolled by theta (study/bags.py).
            return x, y, z, yaw, self.drone.theta, self.drone.phi
        x, y, z, yaw = self.unicycles[name].pose()
        return x, y, z, yaw, 0.0, 0.0

    def _queue(self, sample: MocapSample, name: str) -> None:
        """Queue a sample for its release: latency, jitter and a burst window."""
        cfg = self.config
        release = self.time + cfg.mocap_latency
        if cfg.mocap_jitter > 0:
            release = max(release + self._jitter_rng.uniform(0.0, cfg.mocap_jitter),
                          self._last_release)
            self._last_release = release
        burst = in_stream_window(cfg.mocap_bursts, name, self.time)
        if burst is not None:
            release = max(release, burst[2])
            if sample.tracked:
                self.mocap.held += 1
        heapq.heappush(self._pending, (release, self._pending_seq, sample))
        self._pending_seq += 1
