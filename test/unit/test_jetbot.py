"""The JetBot driver as a real process with the fake back end, driven from the bridge's
own link core (station.links.RobotLink) over TCP on 127.0.0.1.

Each driver is started with ``--listen 127.0.0.1:0``: the system picks a free port and
the driver's first line on standard error says which (``listening on 127.0.0.1:PORT``).
Every wait is on the process's own output (a JSON line on stdout, a line on stderr) with
a deadline; nothing sleeps in place of synchronisation. Timing verdicts are lower bounds
only (a stop cannot come before its watchdog period), and where a test is about another
cause of a stop the watchdog is set to 30 s, so a slow machine cannot stop the robot
through the watchdog first and pass the test for the wrong reason.
"""

import json
import math
import os
import queue
import re
import signal
import socket
import struct
import subprocess
import sys
import tempfile
import threading
import time

import pytest

from airground_formation.station import protocol as proto
from airground_formation.station import signing
from airground_formation.station.links import RobotLink

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
SRC = os.path.join(ROOT, "src")

#: s: generous deadlines (a 2-core machine running other suites); waits end as soon as
#: the awaited line arrives.
DEADLINE = 20.0

#: The fleet's key the drivers are started with (a driver refuses to start without one or
#: --insecure) and the links sign with: a fresh one, in a folder removed at exit.
_KEYS = tempfile.TemporaryDirectory(prefix="airground-test-key-")
KEY_FILE = os.path.join(_KEYS.name, "fleet.key")
signing.write_key(KEY_FILE)
KEY = signing.load_key(KEY_FILE)

# The defaults the driver cites (NVIDIA JetBot), restated here on purpose.
SEPARATION, RADIUS, WHEEL_SPEED = 0.1016, 0.030, 200.0 * 2.0 * math.pi / 60.0


def inverse_kinematics(v, omega, separation=SEPARATION, radius=RADIUS, speed=WHEEL_SPEED,
                       trim_left=1.0, trim_right=1.0):
    """The motor commands of (v, omega) before any saturation, computed independently."""
    rim = radius * speed
    return (trim_left * (v - omega * separation / 2.0) / rim,
            trim_right * (v + omega * separation / 2.0) / rim)


class Driver:
    """A driver process whose output lines are collected by two reader threads."""

    def __init__(self, *options, command="jetbot", path=(), extra_env=None, stdin=None):
        """``path``: directories put before src/ on PYTHONPATH (test/fake_i2c: NVIDIA's
        jetbot package over a fake I2C bus); ``extra_env``: more environment; ``stdin``:
        subprocess.PIPE to write to the process. Signed with KEY_FILE unless ``options``
        say --key-file or --insecure."""
        self.key = None
        if "--key-file" not in options and "--insecure" not in options:
            options, self.key = ("--key-file", KEY_FILE) + tuple(options), KEY
        env = dict(os.environ, PYTHONPATH=os.pathsep.join(list(path) + [SRC]) + os.pathsep
                   + os.environ.get("PYTHONPATH", ""), PYTHONUNBUFFERED="1")
        env.update(extra_env or {})
        self.proc = subprocess.Popen(
            [sys.executable, "-m", "airground_formation", command, "--listen", "127.0.0.1:0"]
            + list(options), stdout=subprocess.PIPE, stderr=subprocess.PIPE, env=env,
            universal_newlines=True, stdin=stdin)
        self.out, self.err = [], []
        self._cond = threading.Condition()
        self._threads = [threading.Thread(target=self._reader, args=(s, dest), daemon=True)
                         for s, dest in ((self.proc.stdout, self.out),
                                         (self.proc.stderr, self.err))]
        for thread in self._threads:
            thread.start()
        line = self.wait_err(r"listening on 127\.0\.0\.1:(\d+)")
        self.port = int(re.search(r"listening on 127\.0\.0\.1:(\d+)", line).group(1))

    def _reader(self, stream, dest):
        for line in stream:
            with self._cond:
                dest.append(line.rstrip("\n"))
                self._cond.notify_all()
        with self._cond:
            dest.append(None)   # end of stream
            self._cond.notify_all()

    def _wait(self, dest, test, start, timeout, what):
        deadline = time.monotonic() + timeout
        index = start
        with self._cond:
            while True:
                while index < len(dest):
                    line = dest[index]
                    if line is None:
                        raise AssertionError("stream ended waiting for {}\nstderr:\n{}".format(
                            what, "\n".join(l for l in self.err if l)))
                    got = test(line)
                    if got is not None:
                        return index, got
                    index += 1
                left = deadline - time.monotonic()
                if left <= 0:
                    raise AssertionError("no {} within {} s\nstderr:\n{}".format(
                        what, timeout, "\n".join(l for l in self.err[-20:] if l)))
                self._cond.wait(left)

    def wait_err(self, pattern, start=0, timeout=DEADLINE):
        return self._wait(self.err, lambda l: l if re.search(pattern, l) else None, start,
                          timeout, "stderr line matching {!r}".format(pattern))[1]

    def wait_motor(self, start, test=lambda m: True, timeout=DEADLINE):
        """(index, command) of the first JSON line at or after ``start`` that passes."""
        def parse(line):
            msg = json.loads(line)
            return msg if test(msg) else None
        return self._wait(self.out, parse, start, timeout, "motor command")

    def lines(self):
        with self._cond:
            return [json.loads(l) for l in self.out if l is not None]

    def count(self):
        with self._cond:
            return len([l for l in self.out if l is not None])

    def err_count(self):
        with self._cond:
            return len(self.err)

    def terminate(self, sig=signal.SIGTERM):
        self.proc.send_signal(sig)
        rc = self.proc.wait(timeout=DEADLINE)
        for thread in self._threads:
            thread.join(timeout=DEADLINE)
        return rc

    def kill(self):
        if self.proc.poll() is None:
            self.proc.kill()
            self.proc.wait(timeout=DEADLINE)
        for stream in (self.proc.stdin, self.proc.stdout, self.proc.stderr):
            if stream is not None:
                try:
                    stream.close()
                except OSError:
                    pass   # stdin: the process is gone (a broken pipe)


@pytest.fixture
def start_driver():
    started = []

    def start(*options, command="jetbot"):
        driver = Driver(*options, command=command)
        started.append(driver)
        return driver
    yield start
    for driver in started:
        driver.kill()


def connect(driver, body="g1", keepalive=1.0, wait_up=True):
    """A RobotLink (the bridge's core) to the driver, up, its HELLO seen by the driver."""
    mark = driver.err_count()
    link = RobotLink(body, "127.0.0.1", driver.port, keepalive=keepalive,
                     auth=signing.Auth(driver.key))
    deadline = time.monotonic() + DEADLINE
    while not link.poll():
        assert time.monotonic() < deadline, "the link did not come up"
        time.sleep(0.005)   # RobotLink connects without blocking: poll it as its timer does
    if wait_up:
        driver.wait_err(r"{} HELLO from ".format(body), start=mark)
    return link


def hard_close(sock):
    """Close as a killed process's kernel does for an unread socket: RST, no FIN wait."""
    sock.setsockopt(socket.SOL_SOCKET, socket.SO_LINGER, struct.pack("ii", 1, 0))
    sock.close()


def drive(driver, link, v, omega):
    """Send one TWIST; return its motor command line."""
    start = driver.count()
    assert link.send_twist(time.monotonic(), v, omega)
    return driver.wait_motor(start)[1]


def test_wheel_commands_are_the_inverse_kinematics_with_the_cited_defaults(start_driver):
    driver = start_driver("--body", "g1", "--watchdog", "30")
    link = connect(driver)
    for v, omega in [(0.1, 0.0), (0.0, 0.4), (0.3, -0.2), (-0.25, 0.1), (0.5, 0.5),
                     (0.123456789, -0.3333333), (0.0, 0.0)]:
        got = drive(driver, link, v, omega)
        left, right = inverse_kinematics(v, omega)
        assert got["left"] == pytest.approx(left, rel=1e-12, abs=1e-15), (v, omega)
        assert got["right"] == pytest.approx(right, rel=1e-12, abs=1e-15), (v, omega)
        assert max(abs(got["left"]), abs(got["right"])) <= 1.0
    link.close()


def test_geometry_trim_and_limits_from_the_options(start_driver):
    driver = start_driver("--wheel-separation", "0.15", "--wheel-radius", "0.0325",
                          "--wheel-speed", "15", "--trim-left", "0.9", "--trim-right", "1.05",
                          "--v-max", "0.2", "--omega-max", "0.3", "--watchdog", "30")
    link = connect(driver)
    geometry = dict(separation=0.15, radius=0.0325, speed=15.0, trim_left=0.9, trim_right=1.05)
    for v, omega, v_used, omega_used in [(0.15, 0.2, 0.15, 0.2), (0.4, 0.0, 0.2, 0.0),
                                         (-0.1, -0.9, -0.1, -0.3)]:
        got = drive(driver, link, v, omega)   # limits clip each of v and omega on its own
        left, right = inverse_kinematics(v_used, omega_used, **geometry)
        assert (got["left"], got["right"]) == pytest.approx((left, right), rel=1e-12, abs=1e-15)
    link.close()


@pytest.mark.parametrize("v,omega", [(1.5, 0.0), (1.0, 6.0), (-0.8, 9.0), (0.05, -15.0),
                                     (0.0, 20.0), (-2.0, -1.0)])
def test_saturation_scales_both_wheels_and_keeps_the_curvature(start_driver, v, omega):
    driver = start_driver("--v-max", "3", "--omega-max", "30", "--trim-left", "0.95",
                          "--watchdog", "30")
    link = connect(driver)
    got = drive(driver, link, v, omega)
    left, right = inverse_kinematics(v, omega, trim_left=0.95)
    assert max(abs(left), abs(right)) > 1.0   # the case saturates
    scale = 1.0 / max(abs(left), abs(right))
    assert max(abs(got["left"]), abs(got["right"])) == 1.0
    assert (got["left"], got["right"]) == pytest.approx((left * scale, right * scale), rel=1e-12,
                                                        abs=1e-15)
    # the arc: (v, omega) driven by the wheels, undoing the trim, is the command scaled
    w_left, w_right = got["left"] / 0.95 * RADIUS * WHEEL_SPEED, got["right"] * RADIUS * WHEEL_SPEED
    v_got, omega_got = (w_left + w_right) / 2.0, (w_right - w_left) / SEPARATION
    assert v_got * omega == pytest.approx(omega_got * v, rel=1e-12, abs=1e-12)  # v/omega kept
    assert v_got * v >= 0 and omega_got * omega >= 0   # the same arc, not its mirror
    link.close()


def test_watchdog_stops_the_motors_and_keepalives_do_not_feed_it(start_driver):
    driver = start_driver("--watchdog", "0.25")
    link = connect(driver, keepalive=0.02)   # the link stays busy with KEEPALIVEs
    index = driver.count()
    assert link.send_twist(time.monotonic(), 0.3, 0.2)
    index, moving = driver.wait_motor(index)
    assert moving["left"] != 0.0
    mark = driver.err_count()
    deadline = time.monotonic() + DEADLINE
    stop = None
    while stop is None:   # keep the bridge's timer going: keepalives, no commands
        link.poll()
        assert time.monotonic() < deadline, "no watchdog stop"
        if driver.count() > index + 1:
            stop = driver.lines()[index + 1]
        time.sleep(0.01)
    assert stop["left"] == stop["right"] == 0.0
    assert stop["t"] - moving["t"] >= 0.25 - 1e-3   # not before the watchdog's period
    assert link.counters.keepalives >= 1 and link.connected
    driver.wait_err(r"watchdog stops 1,", start=mark)
    # the link is still up: a new command drives again
    got = drive(driver, link, 0.1, 0.0)
    assert got["left"] == pytest.approx(inverse_kinematics(0.1, 0.0)[0], rel=1e-12)
    link.close()


def test_a_killed_bridge_stops_the_robot_and_a_new_link_drives_it(start_driver):
    driver = start_driver("--watchdog", "30", "--body", "g2")
    link = connect(driver, body="g2")
    assert drive(driver, link, 0.3, -0.4)["right"] != 0.0
    index, mark = driver.count(), driver.err_count()
    hard_close(link.sock)
    _, stop = driver.wait_motor(index)
    assert stop["left"] == stop["right"] == 0.0
    driver.wait_err(r"g2 link down", start=mark)
    driver.wait_err(r"link-loss stops 1,", start=mark)
    again = connect(driver, body="g2")
    got = drive(driver, again, -0.2, 0.3)
    assert (got["left"], got["right"]) == pytest.approx(inverse_kinematics(-0.2, 0.3), rel=1e-12)
    again.close()


def test_a_new_hello_supersedes_the_old_link(start_driver):
    driver = start_driver("--watchdog", "30")
    old = connect(driver)
    assert drive(driver, old, 0.2, 0.0)["left"] != 0.0
    index = driver.count()
    new = connect(driver)   # the bridge reconnecting while the old connection lingers
    _, stop = driver.wait_motor(index)
    assert stop["left"] == stop["right"] == 0.0
    got = drive(driver, new, 0.0, 0.5)
    assert (got["left"], got["right"]) == pytest.approx(inverse_kinematics(0.0, 0.5), rel=1e-12)
    deadline = time.monotonic() + DEADLINE
    while old.poll():   # the driver closed the old link: the bridge's end notices
        assert time.monotonic() < deadline, "the old link was not closed"
        time.sleep(0.01)
    new.close()


def test_a_hello_for_another_body_drives_nothing(start_driver):
    driver = start_driver("--body", "g1", "--watchdog", "30")
    wrong = connect(driver, body="g2", wait_up=False)
    assert wrong.send_twist(time.monotonic(), 0.4, 0.0)
    right = connect(driver, body="g1")
    got = drive(driver, right, 0.1, 0.2)   # the first motor line is g1's command
    assert driver.count() == 1
    assert (got["left"], got["right"]) == pytest.approx(inverse_kinematics(0.1, 0.2), rel=1e-12)
    wrong.close()
    right.close()


def oversized_header(seq=1):
    """A header that announces a payload of 65535 bytes (the protocol's limit is 128)."""
    return proto.MAGIC + struct.pack("<BBIH", proto.VERSION, int(proto.FrameType.TWIST), seq,
                                     0xFFFF)


def test_garbage_and_oversized_connections_do_not_stop_it_and_it_still_accepts(start_driver):
    driver = start_driver("--watchdog", "30")
    # before any link: connections that send garbage, oversized headers, a flood
    for payload in (b"\x00\xff" * 3000, oversized_header() * 50 + b"\x01" * 5000,
                    b"GET / HTTP/1.1\r\nHost: jetbot\r\n\r\n", b"\x55" * (1 << 20)):
        raw = socket.create_connection(("127.0.0.1", driver.port), timeout=DEADLINE)
        try:
            raw.sendall(payload)
        except OSError:
            pass   # the driver may close a garbage connection; it must not die
        hard_close(raw)
    link = connect(driver)
    assert drive(driver, link, 0.25, 0.1)["left"] != 0.0
    # while it drives: another connection floods it; the driving link is unaffected
    index = driver.count()
    raw = socket.create_connection(("127.0.0.1", driver.port), timeout=DEADLINE)
    try:
        raw.sendall(oversized_header() * 20 + b"\x00" * (1 << 20))
    except OSError:
        pass   # closed by the driver after its HELLO timeout (a slow machine)
    got = drive(driver, link, 0.2, -0.1)
    assert driver.count() == index + 1   # no stop came between the two commands
    assert (got["left"], got["right"]) == pytest.approx(inverse_kinematics(0.2, -0.1), rel=1e-12)
    hard_close(raw)
    assert driver.proc.poll() is None
    link.close()


def test_undecodable_input_on_the_driving_link_stops_the_motors(start_driver):
    driver = start_driver("--watchdog", "30")
    link = connect(driver)
    assert drive(driver, link, 0.3, 0.0)["left"] != 0.0
    index, mark = driver.count(), driver.err_count()
    bad_crc = bytearray(proto.encode_twist(99, proto.Twist(0.0, 0.5, 0.0)))
    bad_crc[-1] ^= 0xFF
    link.sock.sendall(oversized_header(50) * 2 + bytes(bad_crc) + b"\x00" * 300)
    _, stop = driver.wait_motor(index)
    assert stop["left"] == stop["right"] == 0.0
    driver.wait_err(r"bad-input stops 1;", start=mark)
    got = drive(driver, link, 0.1, 0.1)   # a valid TWIST after the garbage drives again
    assert (got["left"], got["right"]) == pytest.approx(inverse_kinematics(0.1, 0.1), rel=1e-12)
    link.close()


@pytest.mark.parametrize("sig", [signal.SIGTERM, signal.SIGINT])
def test_a_signal_leaves_a_last_motor_command_of_zero(start_driver, sig):
    driver = start_driver("--watchdog", "30")
    link = connect(driver)
    assert drive(driver, link, 0.4, 0.3)["right"] != 0.0
    assert driver.terminate(sig) == 0
    last = driver.lines()[-1]
    assert last["left"] == 0.0 and last["right"] == 0.0
    assert any("stopped on {}".format(sig.name) in l for l in driver.err if l)
    link.close()


def test_it_listens_on_loopback_by_default_and_reports_a_status_line(start_driver):
    from airground_formation.cli import build_parser
    args = build_parser().parse_args(["jetbot"])
    assert args.listen == "127.0.0.1:7410" and args.backend == "fake" and args.watchdog == 0.25
    assert (args.wheel_separation, args.wheel_radius) == (SEPARATION, RADIUS)
    assert args.wheel_speed == pytest.approx(WHEEL_SPEED, rel=1e-15)
    driver = start_driver()
    line = driver.wait_err(r"commands/s")
    assert "no link" in line and "watchdog stops 0" in line


def test_help_cites_the_sources_of_the_defaults():
    proc = subprocess.run([sys.executable, "-m", "airground_formation", "jetbot", "--help"],
                          stdout=subprocess.PIPE, universal_newlines=True,
                          env=dict(os.environ, PYTHONPATH=SRC), timeout=DEADLINE)
    assert proc.returncode == 0
    for source in ("dusty-nv/jetbot_ros", "NVIDIA-AI-IOT/jetbot", "bill_of_materials",
                   "Adafruit 3777", "Section 4"):
        assert source in proc.stdout


def test_the_jetbot_backend_without_its_package_says_how_to_install_it():
    proc = subprocess.run([sys.executable, "-m", "airground_formation", "jetbot", "--listen",
                           "127.0.0.1:0", "--backend", "jetbot", "--key-file", KEY_FILE],
                          stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                          universal_newlines=True, env=dict(os.environ, PYTHONPATH=SRC),
                          timeout=DEADLINE)
    try:
        import jetbot  # noqa: F401
        pytest.skip("NVIDIA's jetbot package is installed here")
    except ImportError:
        pass
    assert proc.returncode == 2
    assert "jetbot" in proc.stderr and "NVIDIA-AI-IOT/jetbot" in proc.stderr
    assert "setup.py install" in proc.stderr


@pytest.mark.parametrize("options,message", [
    (["--listen", "127.0.0.1"], "HOST:PORT"),
    (["--listen", "127.0.0.1:70000"], "outside"),
    (["--trim-left", "3"], "(0, 2]"),
])
def test_bad_options_are_user_errors(options, message):
    proc = subprocess.run([sys.executable, "-m", "airground_formation", "jetbot"] + options,
                          stdout=subprocess.PIPE, stderr=subprocess.PIPE, universal_newlines=True,
                          env=dict(os.environ, PYTHONPATH=SRC), timeout=DEADLINE)
    assert proc.returncode == 2 and message in proc.stderr, proc.stderr
