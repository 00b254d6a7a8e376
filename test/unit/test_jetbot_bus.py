"""The JetBot driver with ``--backend jetbot`` over a fake I2C bus: NVIDIA's jetbot package
(its motor.py and robot.py of v0.4.3), Adafruit_MotorHAT and Adafruit_GPIO as a JetBot has
them (not shipped here: installed, or from AIRGROUND_JETBOT_PATH; skipped, saying so,
without them), and in place of Adafruit_PureIO.smbus (which opens /dev/i2c-1) a bus in memory with
the motor HAT's PCA9685 on it, whose writes fail when the test says so
(test/fake_i2c/README.md). The driver's own back end is not replaced: only the bus.

The fake prints each transfer and what the motors get as JSON lines on the driver's
standard output; the test arms a fault with a line on its standard input and waits for
the fake's acknowledgement, so the fault is in force before the command that meets it.
Every wait is on the process's output with a deadline. The only timing verdict is a lower
bound (the driver does not give up before its back-offs add up to give_up_time()).
"""

import json
import math
import os
import signal
import subprocess
import sys
import time

import pytest

from airground_formation.robot import jetbot as driver_module
from airground_formation.robot.backends import EXIT_MOTOR_BUS

from test_jetbot import DEADLINE, KEY_FILE, ROOT, SRC, Driver, connect, inverse_kinematics

pytest.importorskip("traitlets", reason="NVIDIA's jetbot package needs traitlets "
                    "(requirements/*.txt; the node-side venv of scripts/py38.sh has no such pin)")

FAKE_I2C = os.path.join(ROOT, "test", "fake_i2c")
#: Where NVIDIA's jetbot package (its Motor and Robot) and Adafruit_MotorHAT and
#: Adafruit_GPIO come from when they are not installed: AIRGROUND_JETBOT_PATH, folders
#: separated by os.pathsep (test/fake_i2c/README.md). Neither is shipped with this
#: repository, and jetbot is not on PyPI.
JETBOT_PATH = [p for p in os.environ.get("AIRGROUND_JETBOT_PATH", "").split(os.pathsep) if p]
BUS_PATH = [FAKE_I2C] + JETBOT_PATH


def _missing_packages():
    """What of jetbot, Adafruit_MotorHAT and Adafruit_GPIO.I2C does not import over the
    fake bus ('' when all do)."""
    proc = subprocess.run(
        [sys.executable, "-c", "import jetbot, Adafruit_MotorHAT, Adafruit_GPIO.I2C; "
         "jetbot.Robot, jetbot.Motor"], stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
        universal_newlines=True, timeout=DEADLINE,
        env=dict(os.environ, PYTHONPATH=os.pathsep.join(BUS_PATH + [SRC])))
    return "" if proc.returncode == 0 else proc.stdout.strip().splitlines()[-1]


_MISSING = _missing_packages()
if _MISSING:
    pytest.skip("NVIDIA's jetbot package, Adafruit_MotorHAT and Adafruit_GPIO are needed "
                "(installed, or in AIRGROUND_JETBOT_PATH: test/fake_i2c/README.md): "
                + _MISSING, allow_module_level=True)
BUS = "I2C bus 1 (/dev/i2c-1), motor HAT at 0x60"
#: PCA9685 registers of each motor's PWM channels: Adafruit's (PWM, IN1, IN2) and
#: Waveshare's (ina, inb), four registers (ON_L, ON_H, OFF_L, OFF_H) each.
CHANNELS = {"left": (8, 10, 9, 1, 0), "right": (13, 11, 12, 2, 3)}
REGISTERS = {side: {0x06 + 4 * c + k for c in chans for k in range(4)}
             for side, chans in CHANNELS.items()}

A = (0.2, 0.3)     # driving before the fault
B = (0.4, 0.0)     # the command that meets it (faster than A on both wheels)
C = (0.15, 0.1)    # driving after it


def duty(value):
    """What jetbot's motor.py makes of a motor value: int(255 x) of 255, in 16ths of
    the PCA9685's 4096 steps, signed."""
    return int(255.0 * value) * 16 / 4096.0


def expected(twist):
    left, right = inverse_kinematics(*twist)
    return duty(left), duty(right)


def drives(state, twist):
    """The motors get the twist's commands, on either board."""
    left, right = expected(twist)
    return (state["left"] == pytest.approx(left, abs=1e-12)
            and state["right"] == pytest.approx(right, abs=1e-12)
            and state["hat_left"] == pytest.approx(left, abs=1e-12)
            and state["hat_right"] == pytest.approx(right, abs=1e-12))


def zeroed(state):
    return (state["left"] == state["right"] == 0.0
            and state["hat_left"] == state["hat_right"] == 0.0)


class BusDriver(Driver):
    """A jetbot driver process over the fake bus, its faults armed on standard input."""

    def __init__(self, *options, devices=None):
        extra = {"FAKE_I2C_CONTROL": "stdin"}
        if devices is not None:
            extra["FAKE_I2C_DEVICES"] = devices
        super().__init__("--backend", "jetbot", "--watchdog", "30", *options, path=BUS_PATH,
                         extra_env=extra, stdin=subprocess.PIPE)

    def events(self, kind, start=0):
        with self._cond:
            lines = [l for l in self.out[start:] if l is not None]
        return [e for e in map(json.loads, lines) if e.get("i2c") == kind]

    def arm(self, **rule):
        """Put a fault rule in force; returns the index of the fake's acknowledgement."""
        mark = self.count()
        self.proc.stdin.write(json.dumps(rule) + "\n")
        self.proc.stdin.flush()
        index, _ = self.wait_motor(mark, lambda e: e.get("i2c") == "armed")
        return index

    def wait_state(self, start, test, timeout=DEADLINE):
        """(index, state) of the first motors line at or after ``start`` that passes."""
        return self.wait_motor(start, lambda e: e.get("i2c") == "motors" and test(e),
                               timeout=timeout)

    def state(self):
        return self.events("motors")[-1]

    def wait_exit(self, timeout=DEADLINE):
        rc = self.proc.wait(timeout=timeout)
        for thread in self._threads:
            thread.join(timeout=DEADLINE)
        return rc

    def stderr(self):
        with self._cond:
            return [l for l in self.err if l is not None]


@pytest.fixture
def start_bus_driver():
    started = []

    def start(*options, **kwargs):
        driver = BusDriver(*options, **kwargs)
        started.append(driver)
        return driver
    yield start
    for driver in started:
        driver.kill()


def drive_until(driver, link, twist, test, start=None, period=0.02):
    """Send ``twist`` every ``period`` s (the station's 50 Hz) until a motors line passes
    ``test``; returns (index, state)."""
    start = driver.count() if start is None else start
    deadline = time.monotonic() + DEADLINE
    while True:
        assert link.send_twist(time.monotonic(), *twist)
        link.poll()
        for index, event in enumerate(driver.lines()[start:], start):
            if event.get("i2c") == "motors" and test(event):
                return index, event
        assert time.monotonic() < deadline, "the motors never got {}; stderr:\n{}".format(
            twist, "\n".join(driver.stderr()[-15:]))
        assert driver.proc.poll() is None, "\n".join(driver.stderr()[-15:])
        time.sleep(period)


def drive_until_exit(driver, link, twist, period=0.02):
    deadline = time.monotonic() + 60.0
    while driver.proc.poll() is None:
        assert time.monotonic() < deadline, "the driver did not give up"
        link.send_twist(time.monotonic(), *twist)   # False once the driver has gone
        link.poll()
        time.sleep(period)
    return driver.wait_exit()


def failed_writes(driver, start=0):
    return [e for e in driver.events("write", start) if not e["ok"]]


def test_the_real_jetbot_package_drives_the_fake_motor_hat(start_bus_driver):
    driver = start_bus_driver()
    assert driver.events("opened")[0]["bus"] == 1   # Robot() opened I2C bus 1
    link = connect(driver)
    _, state = drive_until(driver, link, A, lambda s: drives(s, A))
    assert not state["released_left"] and not state["released_right"]
    assert driver.terminate() == 0
    last = driver.state()
    assert zeroed(last) and last["released_left"] and last["released_right"]
    assert any("motors zeroed and released on " + BUS in l for l in driver.stderr())
    assert not failed_writes(driver)
    link.close()


def test_a_transient_i2c_error_costs_a_stopped_step_and_the_driver_drives_again(
        start_bus_driver):
    driver = start_bus_driver()
    link = connect(driver)
    drive_until(driver, link, A, lambda s: drives(s, A))
    # two writes fail: B's first write (the left motor: set_motors would never reach the
    # right one) and the first write of the left motor's zeroing, after which traitlets
    # holds 0.0 for the left motor while the HAT still drives it at A
    mark = driver.arm(fail=2)
    assert link.send_twist(time.monotonic(), *B)
    _, state = driver.wait_state(mark, zeroed)
    driver.wait_err(r"motors at zero")
    failures = failed_writes(driver, mark)
    assert [(f["errno"], f["reg"] in REGISTERS["left"]) for f in failures] == [(121, True)] * 2
    states = driver.events("motors", mark)
    left_a, right_a = expected(A)
    # the right motor was zeroed while the left one, whose zeroing had failed, still ran
    assert any(s["right"] == 0.0 and s["hat_right"] == 0.0 and s["left"] == left_a
               for s in states), states
    # the left motor's zero was written again although traitlets already held 0.0
    second = failures[-1]["n"]
    assert any(w["reg"] in REGISTERS["left"] and w["n"] > second
               for w in driver.events("write", mark) if w["ok"])
    assert zeroed(states[-1]) or drives(states[-1], C)
    err = "\n".join(driver.stderr())
    assert "motor bus {}: left motor: [Errno 121] Remote I/O error: motors to zero, each on " \
           "its own; zeroing failed: left motor: [Errno 121] Remote I/O error".format(BUS) in err
    # the driver goes on: the station's next commands drive it again
    drive_until(driver, link, C, lambda s: drives(s, C))
    driver.wait_err(r"working again")
    mark_err = driver.err_count()
    line = driver.wait_err(r"commands/s", start=mark_err)
    assert "bus errors 2 (stops 1, " in line and "recoveries 1" in line, line
    assert "failing" not in line
    assert driver.proc.poll() is None
    assert driver.terminate() == 0
    assert zeroed(driver.state()) and driver.state()["released_left"]
    link.close()


def test_isolated_errors_are_counted_and_never_add_up_to_giving_up(start_bus_driver):
    driver = start_bus_driver()
    link = connect(driver)
    twists = [A, C]
    rounds = driver_module.GIVE_UP_AFTER + 2
    for k in range(rounds):
        mark = driver.arm(fail=1)
        twist = twists[k % 2]
        drive_until(driver, link, twist, lambda s, t=twist: drives(s, t), start=mark)
        assert len(failed_writes(driver, mark)) == 1
    mark_err = driver.err_count()
    line = driver.wait_err(r"commands/s", start=mark_err)
    assert "bus errors {} (stops {}, ".format(rounds, rounds) in line, line
    assert "recoveries {}".format(rounds) in line, line
    assert driver.proc.poll() is None
    assert driver.terminate() == 0
    link.close()


def test_a_bus_that_keeps_failing_ends_the_driver_with_its_status_motors_released(
        start_bus_driver):
    driver = start_bus_driver()
    link = connect(driver)
    drive_until(driver, link, A, lambda s: drives(s, A))
    # from now on every write that would raise a motor's power fails: the motors can be
    # stopped and released, never driven
    mark = driver.arm(fail="all", when="power_up")
    rc = drive_until_exit(driver, link, B)
    assert rc == EXIT_MOTOR_BUS == 4
    err = driver.stderr()
    last = err[-1]
    assert last.startswith("error: the motor bus failed: " + BUS), last
    assert "[Errno 121] Remote I/O error" in last
    assert "{} failed attempts in a row".format(driver_module.GIVE_UP_AFTER) in last
    assert "giving up (exit status 4)" in last
    assert "motors zeroed and released on " + BUS in "\n".join(err)
    final = driver.state()
    assert zeroed(final) and final["released_left"] and final["released_right"]
    status = [l for l in err if "commands/s" in l][-1]
    assert "bus errors {} (stops {}, ".format(driver_module.GIVE_UP_AFTER,
                                               driver_module.GIVE_UP_AFTER) in status, status
    # it gave up only after the back-offs: the bus had failed for give_up_time() at least
    failures = failed_writes(driver, mark)
    assert len(failures) == driver_module.GIVE_UP_AFTER
    assert failures[-1]["t"] - failures[0]["t"] >= driver_module.give_up_time() - 1e-9
    assert driver_module.give_up_time() == pytest.approx(2.13)
    assert "Traceback" not in "\n".join(err)
    link.close()


def test_a_dead_bus_the_error_at_exit_does_not_hide_the_one_that_ended_it(start_bus_driver):
    driver = start_bus_driver()
    link = connect(driver)
    drive_until(driver, link, A, lambda s: drives(s, A))
    mark = driver.arm(fail="all")   # nothing goes through any more, not even a zero
    assert link.send_twist(time.monotonic(), *B)
    rc = driver.wait_exit(timeout=60.0)
    assert rc == EXIT_MOTOR_BUS
    err = driver.stderr()
    last = err[-1]
    # the error that ended the loop, not the exit's: the bus, the error, the rule
    assert last.startswith("error: the motor bus failed: " + BUS), last
    assert "[Errno 121] Remote I/O error" in last and "in a row" in last
    # the exit's zeroing and release were tried, each motor on its own, and said
    exit_line = [l for l in err if l.startswith("jetbot: at exit, after MotorBusError: ")]
    assert len(exit_line) == 1, err
    for part in ("could not zero and release the motors at exit", "left motor (zero)",
                 "left motor (release)", "right motor (zero)", "right motor (release)",
                 "they may still be powered"):
        assert part in exit_line[0], exit_line
    # each zeroing round tried the right motor although the left one had failed
    failures = failed_writes(driver, mark)
    assert any(f["reg"] in REGISTERS["right"] for f in failures)
    assert all(f["errno"] == 121 for f in failures)
    # the HAT holds what it last got: the driver says so rather than claim a stop
    assert drives(driver.state(), A)
    assert "Traceback" not in "\n".join(err)   # jetbot's atexit release removed
    link.close()


def test_a_failing_zero_at_a_clean_stop_is_an_error_not_a_silent_exit_0(start_bus_driver):
    driver = start_bus_driver()
    link = connect(driver)
    drive_until(driver, link, A, lambda s: drives(s, A))
    driver.arm(fail="all")
    driver.proc.send_signal(signal.SIGTERM)
    assert driver.wait_exit() == EXIT_MOTOR_BUS
    last = driver.stderr()[-1]
    assert last.startswith("error: could not zero and release the motors at exit on the "
                           "motor bus, " + BUS), last
    assert "[Errno 121] Remote I/O error" in last
    link.close()


def test_no_motor_hat_on_the_bus_fails_at_start_with_the_bus_status():
    env = dict(os.environ, PYTHONPATH=os.pathsep.join(BUS_PATH + [SRC]), FAKE_I2C_DEVICES="")
    proc = subprocess.run([sys.executable, "-m", "airground_formation", "jetbot", "--listen",
                           "127.0.0.1:0", "--backend", "jetbot", "--key-file", KEY_FILE],
                          stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                          universal_newlines=True, env=env, timeout=DEADLINE)
    assert proc.returncode == EXIT_MOTOR_BUS, proc.stderr
    assert ("error: cannot start the motors on the motor bus, " + BUS
            + ": [Errno 121] Remote I/O error") in proc.stderr


def test_the_back_off_is_bounded_and_the_help_states_the_rule():
    delays = [driver_module.backoff(k) for k in range(1, 40)]
    assert delays[0] == driver_module.BACKOFF_MIN
    assert max(delays) == driver_module.BACKOFF_MAX and delays == sorted(delays)
    assert math.isclose(driver_module.give_up_time(), sum(delays[:driver_module.GIVE_UP_AFTER - 1]))
    proc = subprocess.run([sys.executable, "-m", "airground_formation", "jetbot", "--help"],
                          stdout=subprocess.PIPE, universal_newlines=True,
                          env=dict(os.environ, PYTHONPATH=SRC), timeout=DEADLINE)
    text = " ".join(proc.stdout.split())
    for part in ("4 when the motor bus failed", "After 10 failed attempts in a row",
                 "at least 2.13 s", "0.01 s", "up to 0.5 s", "2 on a bad option"):
        assert part in text, part
