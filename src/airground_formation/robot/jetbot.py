"""The JetBot driver: TWIST frames in, motor commands out, with the stub's safety.

The motors go to zero when no TWIST has arrived for the watchdog period (KEEPALIVEs do
not count: they say the link is alive, not that anyone is driving), when the driving link
closes, after a run of undecodable input on it (link.BAD_RUN items in a row), on
SIGINT/SIGTERM and at exit (the loop's ``finally``).

The motor bus. A motor write that fails (an OSError: errno 121, "Remote I/O error", is
what a JetBot's motor HAT gives on a noisy I2C bus) costs the step, not the driver:

* the motors are zeroed at once, each on its own (the back end's ``stop``, which writes
  the zero whatever jetbot's traitlets hold);
* the bus is then left alone for a back-off: BACKOFF_MIN s after the first failed
  attempt, doubled after each failed attempt in a row, up to BACKOFF_MAX. Commands that
  arrive meanwhile are dropped (counted); a zeroing that failed is tried again after each
  back-off, and no command drives until it has gone through;
* an *attempt* is one visit to the bus: a drive (with the zeroing after it when it
  failed) or a zeroing tried again. The first command written in full ends the run of
  failures and the robot drives again;
* after GIVE_UP_AFTER (10) failed attempts in a row, which the back-offs spread over at
  least :func:`give_up_time` s (2.13 s), the driver gives up: MotorBusError, whose message
  names the bus and the error. The loop's exit zeroes and releases the motors, each on
  its own, and the driver ends with backends.EXIT_MOTOR_BUS (4). An error in that exit is
  said, and does not replace the one that ended the loop.

The failed writes, the stopped steps, the dropped commands and the recoveries are counted
in the status line.
"""

import time
from typing import Callable, List, Optional, TextIO

from airground_formation.robot.backends import MotorBusError, MotorWriteError
from airground_formation.robot.kinematics import DriveGeometry, WheelCommand, wheel_commands
from airground_formation.robot.link import UNICYCLE_COMMANDS, Event, LinkServer
from airground_formation.robot.loop import DriverLoop

ZERO = WheelCommand(0.0, 0.0, 0.0, 0.0, 1.0)

#: s: the back-off after the first failed motor write; doubled after each failure in a
#: row, up to BACKOFF_MAX.
BACKOFF_MIN = 0.01
BACKOFF_MAX = 0.5
#: Failed attempts in a row (drives and zeroings) after which the driver gives up.
GIVE_UP_AFTER = 10


def backoff(failures: int) -> float:
    """s the bus is left alone after ``failures`` failed attempts in a row (>= 1)."""
    return min(BACKOFF_MIN * 2.0 ** (failures - 1), BACKOFF_MAX)


def give_up_time() -> float:
    """The least time the bus has been failing when the driver gives up: the back-offs
    between GIVE_UP_AFTER failed attempts (2.13 s with the defaults)."""
    return sum(backoff(k) for k in range(1, GIVE_UP_AFTER))


def unicycle_server(body: str, host: str, port: int, **kwargs) -> LinkServer:
    if body == "drone":
        raise ValueError("a JetBot drives g1, g2 or the jammer, not the drone")
    return LinkServer(body, UNICYCLE_COMMANDS, host, port, **kwargs)


class JetbotDriver(DriverLoop):
    program = "jetbot"

    def __init__(self, server: LinkServer, backend, geometry: DriveGeometry,
                 watchdog: float = 0.25, clock: Callable[[], float] = time.monotonic,
                 status_stream: Optional[TextIO] = None) -> None:
        super().__init__(server, watchdog, clock, status_stream)
        self.backend = backend
        self.geometry = geometry
        self.current = ZERO
        self.saturated = 0   # commands scaled down to keep a wheel within [-1, 1]
        self.bus = getattr(backend, "bus", "the motors ({} back end)".format(
            getattr(backend, "name", "?")))
        # the motor bus's health
        self.bus_errors = 0       # motor writes that failed (each motor, each try)
        self.bus_stops = 0        # steps stopped by a failed write
        self.bus_dropped = 0      # commands dropped during a back-off
        self.recoveries = 0       # runs of failures that ended
        self.failing = 0          # failed attempts in a row
        self.unsafe = False       # the last zeroing failed: the motors' state is unknown
        self.retry_at = -float("inf")
        self._run_start = 0.0
        self._first_error = None  # type: Optional[MotorWriteError]
        self._gave_up = False

    # --- the motor bus ------------------------------------------------------------------
    def _stop_motors(self) -> List[MotorWriteError]:
        """Zero each motor on its own; the writes that failed."""
        stop = getattr(self.backend, "stop", None)
        try:
            if stop is not None:
                return list(stop())
            self.backend.drive(ZERO)
            return []
        except MotorWriteError as exc:
            return [exc]
        except OSError as exc:
            return [MotorWriteError("motors", exc)]

    def _attempt_failed(self, errors: List[MotorWriteError], what: str) -> None:
        """One failed attempt on the bus (a drive and the zeroing after it, or a zeroing
        tried again), whose failed writes are ``errors``. The back-off counts from now,
        after the attempt's last write: attempts are never closer than it."""
        now = self.clock()
        self.bus_errors += len(errors)
        if self.failing == 0:
            self._run_start, self._first_error = now, errors[0]
        self.failing += 1
        if self.failing >= GIVE_UP_AFTER:
            self._gave_up = True
            self.say("motor bus {}: {}; failed attempts in a row {}: giving up".format(
                self.bus, what, self.failing))
            raise MotorBusError(
                "the motor bus failed: {}: {} ({} failed attempts in a row over {:.2f} s, the "
                "first: {}; bus errors {} in all); giving up (exit status {})".format(
                    self.bus, errors[-1], self.failing, now - self._run_start,
                    self._first_error, self.bus_errors, MotorBusError.exit_status), errors)
        self.retry_at = now + backoff(self.failing)
        self.say("motor bus {}: {}; failed attempts in a row {}, bus errors {}; the bus is "
                 "left alone for {:.2f} s".format(self.bus, what, self.failing, self.bus_errors,
                                                  backoff(self.failing)))

    def _drive(self, command: WheelCommand, now: Optional[float] = None) -> None:
        now = self.clock() if now is None else now
        if self._gave_up:
            return
        if self.unsafe or (self.failing and now < self.retry_at):
            self.bus_dropped += 1   # the bus is left alone; the motors are (being) zeroed
            return
        try:
            self.backend.drive(command)
        except (MotorWriteError, OSError) as exc:
            error = exc if isinstance(exc, MotorWriteError) else MotorWriteError("motors", exc)
            if self.moving or command.left != 0.0 or command.right != 0.0:
                self.bus_stops += 1
            zeroing = self._stop_motors()   # at once, each motor on its own
            self.current = ZERO
            self.unsafe = bool(zeroing)
            what = "{}: motors to zero, each on its own".format(error)
            if zeroing:
                what += "; zeroing failed: " + "; ".join(str(e) for e in zeroing)
            self._attempt_failed([error] + zeroing, what)
            return
        self.current = command
        if self.failing:
            self._recovered(now, "a command written in full")

    def _recovered(self, now: float, how: str) -> None:
        self.recoveries += 1
        self.say("motor bus {}: working again ({}) after {} failed attempts in a row over "
                 "{:.2f} s".format(self.bus, how, self.failing, now - self._run_start))
        self.failing = 0
        self.unsafe = False
        self.retry_at = -float("inf")

    @property
    def moving(self) -> bool:
        return self.current.left != 0.0 or self.current.right != 0.0

    def on_command(self, event: Event, now: float) -> bool:
        msg = event.msg
        command = wheel_commands(msg.v, msg.omega, self.geometry)
        if command.scale < 1.0:
            self.saturated += 1
        self._drive(command, now)
        return True

    def on_link_down(self, why: str, now: float) -> None:
        self.say("{} link down ({}): motors to zero".format(self.server.body, why))
        if self.moving:
            self.link_stops += 1
        self._drive(ZERO, now)

    def on_bad_input(self, now: float) -> None:
        if self.moving:
            self.bad_input_stops += 1
        self.say("undecodable input on the link: motors to zero")
        self._drive(ZERO, now)
        self.last_command = -float("inf")   # a new valid TWIST drives again

    def on_tick(self, now: float) -> None:
        if self.unsafe and not self._gave_up:
            if now >= self.retry_at:   # the zeroing that failed, again
                errors = self._stop_motors()
                if errors:
                    self._attempt_failed(errors, "zeroing failed again: " + "; ".join(
                        str(e) for e in errors))
                else:
                    self.unsafe = False
                    self.retry_at = now   # the next command drives
                    self.say("motor bus {}: motors at zero".format(self.bus))
        elif self.moving and now - self.last_command > self.watchdog:
            self.watchdog_stops += 1
            self._drive(ZERO, now)

    def on_exit(self) -> None:
        try:
            self.backend.close()   # writes / sends the zero command, always
        except MotorBusError as exc:
            self.bus_errors += len(exc.failures)
            raise
        finally:
            self.current = ZERO
        if hasattr(self.backend, "bus"):
            self.say("motors zeroed and released on {}".format(self.bus))

    def status_extra(self) -> str:
        extra = ", motors L {:+.3f} R {:+.3f}, saturated {}".format(
            self.current.left, self.current.right, self.saturated)
        extra += ", bus errors {} (stops {}, dropped {}, recoveries {}{})".format(
            self.bus_errors, self.bus_stops, self.bus_dropped, self.recoveries,
            ", failing {} in a row".format(self.failing) if self.failing else "")
        pose = getattr(self.backend, "pose", None)
        if pose is not None:
            extra += ", pose x {:+.3f} y {:+.3f} theta {:+.3f}".format(*pose())
        return extra
