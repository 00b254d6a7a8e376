#!/usr/bin/env python3
"""rostest node: the JetBot driver with ``--backend ros`` publishes, for each TWIST frame the
bridge's link core sends it, the geometry_msgs/Twist of its wheel commands on a local topic;
a zero Twist after its watchdog, and a last zero Twist after SIGTERM.

The driver is a real process started here (``--listen 127.0.0.1:0``: it prints the port it
bound on standard error). Waits are on messages and output lines, with deadlines."""

import math
import os
import re
import signal
import subprocess
import sys
import tempfile
import threading
import time
import unittest

import rospy
import rostest
from geometry_msgs.msg import Twist

from airground_formation.station import signing
from airground_formation.station.links import RobotLink

TOPIC = "/jetbot_test/cmd_vel"
DEADLINE = 30.0
# the driver's defaults (NVIDIA JetBot): wheels 0.1016 m apart, radius 0.030 m, 200 rpm
SEPARATION, RIM = 0.1016, 0.030 * 200.0 * 2.0 * math.pi / 60.0


class Recorder:
    def __init__(self, topic):
        self.msgs = []
        self.lock = threading.Lock()
        self.sub = rospy.Subscriber(topic, Twist, self.cb, queue_size=100)

    def cb(self, msg):
        with self.lock:
            self.msgs.append((time.monotonic(), msg.linear.x, msg.angular.z,
                              msg.linear.y, msg.linear.z, msg.angular.x, msg.angular.y))

    def wait_for(self, pred, after=0.0, timeout=DEADLINE, tick=None):
        """The first message received after ``after`` that passes; ``tick`` is called
        between looks (to keep sending commands)."""
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            with self.lock:
                hit = next((m for m in self.msgs if m[0] > after and pred(m)), None)
            if hit is not None:
                return hit
            if tick is not None:
                tick()
            time.sleep(0.02)
        return None


class Driver:
    def __init__(self, *options):
        # the link signed with a key of the test's own (the driver refuses to start keyless)
        self.keys = tempfile.TemporaryDirectory(prefix="check_jetbot_ros_")
        key_file = os.path.join(self.keys.name, "fleet.key")
        signing.write_key(key_file)
        self.key = signing.load_key(key_file)
        self.proc = subprocess.Popen(
            [sys.executable, "-m", "airground_formation", "jetbot", "--backend", "ros",
             "--topic", TOPIC, "--listen", "127.0.0.1:0", "--body", "g1",
             "--key-file", key_file] + list(options),
            stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, universal_newlines=True)
        self.err = []
        self.cond = threading.Condition()
        threading.Thread(target=self._read, daemon=True).start()
        line = self.wait_err(r"listening on 127\.0\.0\.1:(\d+)")
        self.port = int(re.search(r"listening on 127\.0\.0\.1:(\d+)", line).group(1))

    def _read(self):
        for line in self.proc.stderr:
            with self.cond:
                self.err.append(line.rstrip("\n"))
                self.cond.notify_all()

    def wait_err(self, pattern, start=0, timeout=DEADLINE):
        deadline = time.monotonic() + timeout
        with self.cond:
            while True:
                for line in self.err[start:]:
                    if re.search(pattern, line):
                        return line
                left = deadline - time.monotonic()
                if left <= 0 or self.proc.poll() is not None:
                    raise AssertionError("no line matching {!r}:\n{}".format(
                        pattern, "\n".join(self.err[-20:])))
                self.cond.wait(min(left, 0.5))


class JetbotRosBackendTest(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        rospy.init_node("check_jetbot_ros")

    def test_twist_from_wheel_commands_watchdog_and_sigterm(self):
        rec = Recorder(TOPIC)
        driver = Driver("--v-max", "2", "--omega-max", "10", "--watchdog", "0.25")
        link = None
        try:
            deadline = time.monotonic() + DEADLINE
            while rec.sub.get_num_connections() == 0:
                self.assertLess(time.monotonic(), deadline, "the driver's publisher never "
                                "connected to the subscriber")
                time.sleep(0.05)
            mark = len(driver.err)
            link = RobotLink("g1", "127.0.0.1", driver.port, auth=signing.Auth(driver.key))
            while not link.poll():
                self.assertLess(time.monotonic(), deadline, "the link did not come up")
                time.sleep(0.01)
            driver.wait_err(r"g1 HELLO from ", start=mark)

            def sender(v, omega):
                return lambda: link.send_twist(time.monotonic(), v, omega)

            # within the wheels' range: the command itself
            t0 = time.monotonic()
            hit = rec.wait_for(lambda m: abs(m[1] - 0.2) < 1e-9 and abs(m[2] - 0.3) < 1e-9,
                               after=t0, tick=sender(0.2, 0.3))
            self.assertIsNotNone(hit, "no Twist for TWIST (0.2, 0.3): {}".format(rec.msgs[-5:]))
            self.assertEqual(hit[3:], (0.0, 0.0, 0.0, 0.0))
            # beyond the wheels' range: both scaled, the curvature kept, the faster wheel at 1
            t1 = time.monotonic()
            hit = rec.wait_for(lambda m: m[1] > 0 and abs(m[2] / m[1] - 4.0) < 1e-9, after=t1,
                               tick=sender(1.0, 4.0))
            self.assertIsNotNone(hit, "no scaled Twist for (1.0, 4.0)")
            self.assertAlmostEqual((hit[1] + hit[2] * SEPARATION / 2.0) / RIM, 1.0, places=9)
            # no more commands: the watchdog's zero, not before its period
            t2 = time.monotonic()
            link.send_twist(time.monotonic(), 0.1, 0.0)
            moving = rec.wait_for(lambda m: abs(m[1] - 0.1) < 1e-9, after=t2)
            self.assertIsNotNone(moving)
            stop = rec.wait_for(lambda m: m[1:3] == (0.0, 0.0), after=moving[0])
            self.assertIsNotNone(stop, "no zero Twist after the watchdog")
            self.assertGreaterEqual(stop[0] - t2, 0.25 - 1e-3)
            # SIGTERM: the last Twist is zero
            t3 = time.monotonic()
            moving = rec.wait_for(lambda m: abs(m[1] + 0.15) < 1e-9, after=t3,
                                  tick=sender(-0.15, 0.0))
            self.assertIsNotNone(moving)
            driver.proc.send_signal(signal.SIGTERM)
            self.assertEqual(driver.proc.wait(timeout=DEADLINE), 0)
            stop = rec.wait_for(lambda m: m[1:3] == (0.0, 0.0), after=moving[0], timeout=5.0)
            self.assertIsNotNone(stop, "no zero Twist at exit")
            with rec.lock:
                self.assertEqual(rec.msgs[-1][1:3], (0.0, 0.0))
        finally:
            if link is not None:
                link.close()
            if driver.proc.poll() is None:
                driver.proc.kill()


if __name__ == "__main__":
    rostest.rosrun("airground_formation", "check_jetbot_ros", JetbotRosBackendTest, sys.argv)
