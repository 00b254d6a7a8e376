"""Where a JetBot driver's motor commands go: ``fake``, ``jetbot`` or ``ros``.

Every back end has ``drive(command)`` (a :class:`~.kinematics.WheelCommand`) and
``close()``, which leaves the motors at zero. Only the chosen one is imported:

* ``fake``: a simulated unicycle; each motor command is one JSON line on standard output,
  ``{"t": seconds since start, "left": value, "right": value}``, flushed at once.
* ``jetbot``: NVIDIA's ``jetbot`` package, ``Robot().set_motors(left, right)``.
* ``ros``: a geometry_msgs/Twist on a local topic (``/cmd_vel``) for a driver that takes
  cmd_vel (Waveshare's jetbot_pro). rospy belongs to the ros layer, so the back end lives
  in :mod:`airground_formation.ros.jetbot_backend` and is loaded here by name
  (``importlib``), only when chosen: the robot layer never imports rospy itself, and the
  fake and jetbot back ends run without ROS.

A back end may also have ``stop()``, which zeroes each motor on its own whatever the last
write did and returns the :class:`MotorWriteError` of each motor it could not zero, and
``bus``, the name of its motor bus. ``drive`` raises :class:`MotorWriteError` (or
``OSError``) when a motor write fails; the driver (:mod:`airground_formation.robot.jetbot`)
decides what follows.
"""

import atexit
import importlib
import json
import math
import sys
import time
from typing import Callable, List, Optional, TextIO

from airground_formation.errors import AirGroundError
from airground_formation.robot.kinematics import DriveGeometry, WheelCommand, body_velocity

BACKENDS = ("fake", "jetbot", "ros")

#: The driver's exit status when its motor bus failed: at start, persistently while it
#: runs (robot.jetbot.GIVE_UP_AFTER failed attempts in a row) or when the motors could not
#: be zeroed at exit. Not 2, which is for bad options; systemd's Restart=on-failure
#: restarts the driver after it.
EXIT_MOTOR_BUS = 4


class MotorBusError(AirGroundError):
    """The motor bus failed for good: the driver ends with :data:`EXIT_MOTOR_BUS`."""

    exit_status = EXIT_MOTOR_BUS

    def __init__(self, message: str, failures: Optional[List["MotorWriteError"]] = None) -> None:
        super().__init__(message)
        self.failures = list(failures or [])


class MotorWriteError(Exception):
    """One motor's write failed on the bus: ``motor`` ('left', 'right' or 'motors' when
    the back end does not say), ``error`` the OSError (errno 121, EREMOTEIO, "Remote I/O
    error", is what a JetBot's motor HAT gives)."""

    def __init__(self, motor: str, error: BaseException, action: str = "") -> None:
        super().__init__("{} motor{}: {}".format(motor, " ({})".format(action) if action else "",
                                                 error))
        self.motor = motor
        self.error = error
        self.action = action

JETBOT_INSTALL = (
    "the jetbot back end needs NVIDIA's 'jetbot' Python package, which is not importable "
    "here ({}). On the JetBot: git clone https://github.com/NVIDIA-AI-IOT/jetbot && cd jetbot "
    "&& sudo python3 setup.py install (the JetBot SD-card image has it already; see "
    "https://jetbot.org). Or choose --backend ros (a cmd_vel driver such as Waveshare's "
    "jetbot_pro) or --backend fake (no motors)")


class JsonLines:
    """One JSON object per line on ``stream``, flushed each time; a reader that went away
    (a closed pipe) silences it rather than stopping the driver."""

    def __init__(self, stream: Optional[TextIO] = None,
                 clock: Callable[[], float] = time.monotonic) -> None:
        self.stream = stream if stream is not None else sys.stdout
        self.clock = clock
        self.t0 = clock()
        self.broken = False

    def write(self, **fields) -> None:
        if self.broken:
            return
        line = json.dumps(dict([("t", self.clock() - self.t0)] + list(fields.items())))
        try:
            self.stream.write(line + "\n")
            self.stream.flush()
        except (OSError, ValueError):
            self.broken = True


class FakeBackend:
    """A simulated unicycle driven by the motor commands, which it prints."""

    name = "fake"

    def __init__(self, geometry: DriveGeometry, out: Optional[JsonLines] = None,
                 clock: Callable[[], float] = time.monotonic) -> None:
        self.geometry = geometry
        self.clock = clock
        self.out = out if out is not None else JsonLines(clock=clock)
        self.x = self.y = self.theta = 0.0
        self.v = self.omega = 0.0
        self.left = self.right = 0.0
        self._t = clock()

    def _advance(self) -> None:
        now = self.clock()
        dt, self._t = now - self._t, now
        if self.omega:
            # exact arc: the unicycle (1) with constant inputs over dt
            turn = self.omega * dt
            self.x += self.v / self.omega * (math.sin(self.theta + turn) - math.sin(self.theta))
            self.y -= self.v / self.omega * (math.cos(self.theta + turn) - math.cos(self.theta))
            self.theta = math.atan2(math.sin(self.theta + turn), math.cos(self.theta + turn))
        else:
            self.x += self.v * dt * math.cos(self.theta)
            self.y += self.v * dt * math.sin(self.theta)

    def drive(self, command: WheelCommand) -> None:
        self._advance()
        self.left, self.right = command.left, command.right
        self.v, self.omega = body_velocity(command.left, command.right, self.geometry)
        self.out.write(left=command.left, right=command.right)

    def pose(self):
        self._advance()
        return self.x, self.y, self.theta

    def close(self) -> None:
        self.drive(WheelCommand(0.0, 0.0, 0.0, 0.0, 1.0))


#: Attempts per motor at exit (zero, then release), and the s between them.
EXIT_TRIES = 3
EXIT_RETRY_WAIT = 0.02


def _i2c_bus_of(robot_class, robot=None) -> str:
    """'I2C bus 1 (/dev/i2c-1), motor HAT at 0x60' for jetbot's Robot (or its class)."""
    bus = getattr(robot, "i2c_bus", None) if robot is not None else None
    if bus is None:
        bus = getattr(getattr(robot_class, "i2c_bus", None), "default_value", 1)
    try:
        address = robot.motor_driver._pwm.i2c._address   # Adafruit_GPIO.I2C.Device
    except AttributeError:
        address = 0x60                                    # Adafruit_MotorHAT's default
    return "I2C bus {0} (/dev/i2c-{0}), motor HAT at 0x{1:02x}".format(bus, address)


class JetbotBackend:
    """NVIDIA's JetBot motors through ``jetbot.Robot``, each motor written on its own.

    jetbot's ``Motor.value`` is a traitlets attribute whose observer writes the motor over
    I2C. Traitlets stores a new value before it calls the observer, so a write that failed
    leaves the value stored, and setting the same value again writes nothing. A motor
    whose last write did not go through is therefore written through traitlets'
    ``notify_change`` (the observer, called as traitlets calls it) whatever its stored
    value. ``Robot.set_motors`` writes the left motor, then the right, and never reaches
    the right one when the left fails: ``stop`` and ``close`` try each motor on its own.
    """

    name = "jetbot"

    def __init__(self) -> None:
        try:
            from jetbot import Robot  # only when chosen: the package exists on a JetBot
        except ImportError as exc:
            raise AirGroundError(JETBOT_INSTALL.format(exc)) from None
        self.bus = _i2c_bus_of(Robot)
        try:
            self.robot = Robot()
        except OSError as exc:
            raise MotorBusError("cannot start the motors on the motor bus, {}: {}".format(
                self.bus, exc)) from None
        self.bus = _i2c_bus_of(Robot, self.robot)
        self.motors = (("left", self.robot.left_motor), ("right", self.robot.right_motor))
        self._known = {"left": True, "right": True}   # the motor has its stored value

    def _write(self, side: str, motor, value: float) -> None:
        if self._known[side] and motor.value == value:
            return   # as set_motors: the motor has it already
        self._known[side] = False
        old = motor.value
        try:
            if old != value:
                motor.value = value   # the observer writes it; stored even if that fails
            else:   # traitlets would not notify: notify it (a dict; traitlets casts it)
                motor.notify_change(dict(name="value", old=old, new=value, owner=motor,
                                         type="change"))
        except OSError as exc:
            raise MotorWriteError(side, exc) from exc
        self._known[side] = True

    def drive(self, command: WheelCommand) -> None:
        """Left, then right (as set_motors); the first failure is raised at once."""
        self._write("left", self.motors[0][1], command.left)
        self._write("right", self.motors[1][1], command.right)

    def stop(self) -> List[MotorWriteError]:
        """Zero each motor on its own, written whatever traitlets holds."""
        failures = []
        for side, motor in self.motors:
            self._known[side] = False
            try:
                self._write(side, motor, 0.0)
            except MotorWriteError as exc:
                failures.append(exc)
        return failures

    def close(self) -> None:
        """Zero and release each motor on its own (jetbot's ``Motor._release``, which
        jetbot registers with atexit: that hook is removed once this has run, so that it
        does not write again, nor print a traceback, after the driver's last word). A few
        tries each; a motor that still fails raises :class:`MotorBusError`."""
        failures = []
        for side, motor in self.motors:
            release = getattr(motor, "_release", None)
            steps = [("zero", lambda side=side, motor=motor: self._write(side, motor, 0.0))]
            if release is not None:
                steps.append(("release", release))
            for action, step in steps:
                error = None
                for attempt in range(EXIT_TRIES):
                    if attempt:
                        time.sleep(EXIT_RETRY_WAIT)
                    self._known[side] = False
                    try:
                        step()
                        error = None
                        break
                    except MotorWriteError as exc:
                        error = MotorWriteError(side, exc.error, action)
                    except OSError as exc:
                        error = MotorWriteError(side, exc, action)
                if error is not None:
                    failures.append(error)
            if release is not None:
                atexit.unregister(release)
        if failures:
            raise MotorBusError("could not zero and release the motors at exit on the motor "
                                "bus, {}: {}; they may still be powered".format(
                                    self.bus, "; ".join(str(f) for f in failures)), failures)


def load_backend(name: str, geometry: DriveGeometry, body: str, topic: str = "/cmd_vel",
                 clock: Callable[[], float] = time.monotonic):
    """The back end ``name``, constructed (the motors at rest)."""
    if name == "fake":
        return FakeBackend(geometry, clock=clock)
    if name == "jetbot":
        return JetbotBackend()
    if name == "ros":
        try:
            module = importlib.import_module("airground_formation.ros.jetbot_backend")
        except ImportError as exc:
            raise AirGroundError("the ros back end needs rospy and geometry_msgs (a sourced "
                                 "ROS 1 environment): {}".format(exc)) from None
        return module.RosTwistBackend(topic=topic, node_name="airground_jetbot_" + body)
    raise AirGroundError("--backend must be one of {}, got {!r}".format(", ".join(BACKENDS), name))
