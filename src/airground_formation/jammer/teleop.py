"""Teleoperation of the jammer robot, without ROS: the keyboard layout of
teleop_twist_keyboard and the dead-man joystick mapping of teleop_twist_joy.

The nodes ``teleop_keyboard`` and ``teleop_joy`` feed keys or Joy messages in and
publish the Twist these classes give on /jammer/cmd_vel. Time is passed in (s).
"""

import math
from typing import Optional, Sequence, Tuple

#: teleop_twist_keyboard's move keys: key -> (linear sign, angular sign).
MOVE_BINDINGS = {
    "i": (1, 0), "o": (1, -1), "j": (0, 1), "l": (0, -1), "u": (1, 1),
    ",": (-1, 0), ".": (-1, 1), "m": (-1, -1),
}
#: key -> (linear factor, angular factor).
SPEED_BINDINGS = {
    "q": (1.1, 1.1), "z": (0.9, 0.9), "w": (1.1, 1.0), "x": (0.9, 1.0),
    "e": (1.0, 1.1), "c": (1.0, 0.9),
}
STOP_KEYS = ("k", " ")
#: The emergency stop of the whole fleet (/formation/stop), not only of the jammer.
FLEET_STOP_KEY = "s"

HELP = """\
Driving the jammer (/jammer/cmd_vel), as teleop_twist_keyboard:
   u    i    o
   j    k    l
   m    ,    .
q/z: all speeds +/-10 %   w/x: linear +/-10 %   e/c: angular +/-10 %
k or space: stop          a released key stops the robot after the key timeout
s: EMERGENCY STOP of the whole fleet (/formation/stop; /formation/start resumes)
CTRL-C: quit"""


class KeyboardTeleop:
    """Keys to (v, omega): a move key sets the direction, the speed keys scale; the
    command lapses to zero ``key_timeout`` s after the last key (a released key)."""

    def __init__(self, speed: float = 0.3, turn: float = 0.5, max_speed: float = 0.5,
                 max_turn: float = 0.5, key_timeout: float = 0.5) -> None:
        for name, value in (("speed", speed), ("turn", turn), ("max_speed", max_speed),
                            ("max_turn", max_turn), ("key_timeout", key_timeout)):
            if not (math.isfinite(value) and value > 0):
                raise ValueError("{} must be positive, got {!r}".format(name, value))
        self.speed = min(speed, max_speed)
        self.turn = min(turn, max_turn)
        self.max_speed, self.max_turn = max_speed, max_turn
        self.key_timeout = key_timeout
        self.direction = (0, 0)
        self.last_key = -math.inf
        self.fleet_stop = False   # set by FLEET_STOP_KEY; the node calls /formation/stop

    def key(self, key: str, now: float) -> Optional[str]:
        """Handle one key; returns a status line when the speeds change."""
        if key in MOVE_BINDINGS:
            self.direction = MOVE_BINDINGS[key]
            self.last_key = now
        elif key in SPEED_BINDINGS:
            fv, fw = SPEED_BINDINGS[key]
            self.speed = min(self.max_speed, self.speed * fv)
            self.turn = min(self.max_turn, self.turn * fw)
            return "speed {:.2f} m/s, turn {:.2f} rad/s".format(self.speed, self.turn)
        elif key in STOP_KEYS:
            self.direction = (0, 0)
            self.last_key = now
        elif key == FLEET_STOP_KEY:
            self.direction = (0, 0)
            self.last_key = now
            self.fleet_stop = True
            return "emergency stop of the fleet requested"
        return None

    def command(self, now: float) -> Tuple[float, float]:
        if now - self.last_key > self.key_timeout:
            self.direction = (0, 0)
        lin, ang = self.direction
        return lin * self.speed, ang * self.turn


class JoyTeleop:
    """Joy axes and buttons to (v, omega), only while the enable (dead-man) button is held;
    a zero command once when it is released, then nothing (teleop_twist_joy)."""

    def __init__(self, enable_button: int = 0, axis_linear: int = 1, axis_angular: int = 0,
                 scale_linear: float = 0.5, scale_angular: float = 0.5,
                 stop_button: int = 1) -> None:
        for name, index in (("enable_button", enable_button), ("axis_linear", axis_linear),
                            ("axis_angular", axis_angular), ("stop_button", stop_button)):
            if index < 0:
                raise ValueError("{} must be >= 0, got {}".format(name, index))
        self.enable_button = enable_button
        self.axis_linear, self.axis_angular = axis_linear, axis_angular
        self.scale_linear, self.scale_angular = scale_linear, scale_angular
        self.stop_button = stop_button
        self.enabled = False
        self.fleet_stop = False     # a press of stop_button: the node calls /formation/stop
        self._stop_held = False

    def joy(self, axes: Sequence[float], buttons: Sequence[int]) -> Optional[Tuple[float, float]]:
        """The command for one Joy message, or None when nothing is to be sent. A press of
        the stop button (dead-man or not) requests the fleet's emergency stop."""
        stop = self.stop_button < len(buttons) and bool(buttons[self.stop_button])
        if stop and not self._stop_held:
            self.fleet_stop = True
        self._stop_held = stop
        held = self.enable_button < len(buttons) and bool(buttons[self.enable_button])
        if not held:
            if self.enabled:
                self.enabled = False
                return 0.0, 0.0
            return None
        self.enabled = True

        def axis(i):
            value = axes[i] if i < len(axes) else 0.0
            return value if math.isfinite(value) else 0.0
        return (self.scale_linear * max(-1.0, min(1.0, axis(self.axis_linear))),
                self.scale_angular * max(-1.0, min(1.0, axis(self.axis_angular))))
