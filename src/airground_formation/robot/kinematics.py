"""From a unicycle command (v, omega) to the JetBot's two motor commands.

Differential drive: the wheels sit ``wheel_separation`` apart on one axle, the robot's
pivot (the point Optitrack tracks, docs/lab.md, "The JetBot driver") midway between them. A wheel whose
rim moves at w m/s turns at w / wheel_radius rad/s; the motor turns it at
``wheel_speed`` rad/s at motor command 1.0 (no load, full battery), proportionally below,
so the motor command of a wheel is ``trim * w / (wheel_radius * wheel_speed)``. The trim
corrects a motor that runs faster than its twin (JetBot's own ``left_motor_alpha``).

Limits: (v, omega) are first clipped each on its own to ``v_max`` and ``omega_max``, the
rule of Section 4 that the controllers and the stub apply (so a controller's command
passes unchanged). A wheel that would still exceed the motor range [-1, 1] is not clipped
on its own, which would change the path: both commands are divided by the same factor,
so the ratio of the wheel speeds, hence the curvature omega / v, is kept and the robot
follows the commanded arc, more slowly.
"""

import math
from dataclasses import dataclass
from typing import NamedTuple

from airground_formation.errors import AirGroundError

# The JetBot's figures (defaults of ``jetbot --help``, which cites them):
#: m, between the wheels' contact points: 4 in, dusty-nv/jetbot_ros, jetbot_ros/motors.py
#: (``wheel_separation`` of its JetBot motor controller).
WHEEL_SEPARATION = 0.1016
#: m: the 60 mm wheel of NVIDIA's JetBot bill of materials (NVIDIA-AI-IOT/jetbot,
#: docs/bill_of_materials.md, "Wheels", option 1, Adafruit 3757; jetbot_ros uses 2 3/8 in,
#: 60.3 mm). Set 0.0325 for the 65 mm option (Adafruit 3763, Waveshare's kit).
WHEEL_RADIUS = 0.030
#: rad/s of a wheel at motor command 1.0: the 200 rpm of the "TT" gear motor the BOM
#: lists (Adafruit 3777, "DC Gearbox Motor - TT Motor - 200RPM"), the ``max_rpm`` of
#: jetbot_ros/motors.py. About 0.63 m/s at the rim with the 60 mm wheel; measure it.
WHEEL_SPEED = 200.0 * 2.0 * math.pi / 60.0
#: m/s and rad/s: the command limits of Section 4 (as the stub and the controllers).
V_MAX = 0.5
OMEGA_MAX = 0.5


@dataclass(frozen=True)
class DriveGeometry:
    """A differential-drive robot's geometry and calibration (SI units)."""

    wheel_separation: float = WHEEL_SEPARATION
    wheel_radius: float = WHEEL_RADIUS
    wheel_speed: float = WHEEL_SPEED   # rad/s of a wheel at motor command 1.0
    trim_left: float = 1.0             # motor command multiplier of each side
    trim_right: float = 1.0
    v_max: float = V_MAX
    omega_max: float = OMEGA_MAX

    def __post_init__(self) -> None:
        for name in ("wheel_separation", "wheel_radius", "wheel_speed", "trim_left",
                     "trim_right", "v_max", "omega_max"):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, (int, float)) \
                    or not math.isfinite(value) or value <= 0:
                raise AirGroundError("--{}: must be a positive number, got {!r}".format(
                    name.replace("_", "-"), value))
        for name in ("trim_left", "trim_right"):
            if getattr(self, name) > 2.0:
                raise AirGroundError("--{}: a trim is a factor in (0, 2], got {!r}".format(
                    name.replace("_", "-"), getattr(self, name)))

    @property
    def rim_speed(self) -> float:
        """m/s at a wheel's rim at motor command 1.0 (trim 1)."""
        return self.wheel_radius * self.wheel_speed


class WheelCommand(NamedTuple):
    left: float    # motor commands in [-1, 1]
    right: float
    v: float       # the (v, omega) these commands drive (after the limits and scaling)
    omega: float
    scale: float   # 1, or the factor (< 1) both wheels were divided by


def clip_command(v: float, omega: float, geometry: DriveGeometry):
    """(v, omega) each clipped to its limit (Section 4); NaN becomes 0."""
    v = 0.0 if math.isnan(v) else min(max(v, -geometry.v_max), geometry.v_max)
    omega = 0.0 if math.isnan(omega) else min(max(omega, -geometry.omega_max),
                                              geometry.omega_max)
    return v, omega


def wheel_commands(v: float, omega: float, geometry: DriveGeometry) -> WheelCommand:
    """The motor commands that drive (v, omega), within [-1, 1], curvature kept."""
    v, omega = clip_command(float(v), float(omega), geometry)
    half = 0.5 * geometry.wheel_separation
    rim = geometry.rim_speed
    left = geometry.trim_left * (v - omega * half) / rim
    right = geometry.trim_right * (v + omega * half) / rim
    peak = max(abs(left), abs(right))
    scale = 1.0 if peak <= 1.0 else 1.0 / peak
    if scale < 1.0:
        left, right = left * scale, right * scale
        # the larger one is exactly +-1, not 1 - 1 ulp
        if abs(left) >= abs(right):
            left = math.copysign(1.0, left)
        else:
            right = math.copysign(1.0, right)
    return WheelCommand(left, right, v * scale, omega * scale, scale)


def body_velocity(left: float, right: float, geometry: DriveGeometry):
    """(v, omega) that motor commands (left, right) drive: the forward kinematics."""
    rim = geometry.rim_speed
    w_left = left / geometry.trim_left * rim
    w_right = right / geometry.trim_right * rim
    return 0.5 * (w_left + w_right), (w_right - w_left) / geometry.wheel_separation
