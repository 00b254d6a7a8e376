#!/usr/bin/env python3
"""rostest node: the keyboard teleop driven through a pseudo-terminal, and the joystick
teleop driven by Joy messages, publish the Twist users expect."""

import os
import pty
import subprocess
import sys
import termios
import time
import unittest

import rospy
import rostest
from geometry_msgs.msg import Twist
from sensor_msgs.msg import Joy


class Recorder:
    def __init__(self, topic):
        self.msgs = []
        self.sub = rospy.Subscriber(topic, Twist, self.cb, queue_size=100)

    def cb(self, msg):
        self.msgs.append((time.monotonic(), msg.linear.x, msg.angular.z))

    def wait_for(self, pred, timeout=3.0):
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            for m in list(self.msgs):
                if pred(m):
                    return m
            time.sleep(0.01)
        return None


class TeleopTest(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        rospy.init_node("check_teleop")

    def test_keyboard_through_a_pty(self):
        master, slave = pty.openpty()
        before = termios.tcgetattr(slave)
        rec = Recorder("/kb/cmd_vel")
        from roslib.packages import find_node
        exe = find_node("airground_formation", "teleop_keyboard")
        self.assertTrue(exe, "teleop_keyboard not found")
        proc = subprocess.Popen([exe[0], "__name:=teleop_kb", "_topic:=/kb/cmd_vel",
                                 "_key_timeout:=0.5", "_repeat_rate:=20", "_speed:=0.3",
                                 "_turn:=0.5"], stdin=slave, stdout=slave, stderr=slave)
        try:
            self.assertIsNotNone(rec.wait_for(lambda m: True, 15.0), "no Twist published")
            t_key = time.monotonic()
            os.write(master, b"i")
            hit = rec.wait_for(lambda m: m[0] > t_key and m[1] == 0.3 and m[2] == 0.0)
            self.assertIsNotNone(hit, "'i' did not drive forward")
            stop = rec.wait_for(lambda m: m[0] > hit[0] + 0.4 and m == (m[0], 0.0, 0.0), 3.0)
            self.assertIsNotNone(stop, "no stop after the key timeout")
            self.assertGreater(stop[0] - t_key, 0.45)  # not before the timeout
            t_key = time.monotonic()
            os.write(master, b"j")
            self.assertIsNotNone(rec.wait_for(lambda m: m[0] > t_key and m[1:] == (0.0, 0.5)))
            t_key = time.monotonic()
            os.write(master, b"w")
            os.write(master, b",")
            got = rec.wait_for(lambda m: m[0] > t_key and abs(m[1] + 0.33) < 1e-9 and m[2] == 0.0)
            self.assertIsNotNone(got, "after w and ',': {}".format(
                sorted(set(m[1:] for m in rec.msgs if m[0] > t_key))))
            os.write(master, b"\x03")  # CTRL-C
            proc.wait(timeout=10)
        finally:
            if proc.poll() is None:
                proc.kill()
        after = termios.tcgetattr(slave)
        self.assertEqual(before[3] & termios.ECHO, after[3] & termios.ECHO, "terminal not restored")
        self.assertEqual(before[3] & termios.ICANON, after[3] & termios.ICANON)
        os.close(master)
        os.close(slave)

    def test_joystick_mapping_and_dead_man(self):
        rec = Recorder("/jammer/cmd_vel")
        pub = rospy.Publisher("/joy", Joy, queue_size=10)
        deadline = time.monotonic() + 15
        while (pub.get_num_connections() == 0 or rec.sub.get_num_connections() == 0) and \
                time.monotonic() < deadline:
            time.sleep(0.05)
        self.assertGreater(pub.get_num_connections(), 0)

        def send(axes, buttons):
            msg = Joy()
            msg.axes, msg.buttons = axes, buttons
            pub.publish(msg)

        t0 = time.monotonic()
        hit = None
        while hit is None and time.monotonic() < t0 + 10:  # a joy driver repeats its messages
            send([0.2, 0.8], [1, 0])   # enable held: axis 1 linear x 0.5, axis 0 angular x 0.5
            hit = rec.wait_for(lambda m: abs(m[1] - 0.4) < 1e-6 and abs(m[2] - 0.1) < 1e-6, 0.2)
        self.assertIsNotNone(hit)
        send([0.2, 3.0], [1, 0])   # out of range is clamped
        self.assertIsNotNone(rec.wait_for(lambda m: abs(m[1] - 0.5) < 1e-6))
        t1 = time.monotonic()
        send([0.2, 0.8], [0, 0])   # released: one zero
        self.assertIsNotNone(rec.wait_for(lambda m: m[0] > t1 and m[1:] == (0.0, 0.0)))
        time.sleep(0.3)
        count = len(rec.msgs)
        send([0.5, 0.5], [0, 1])   # still released: nothing
        time.sleep(0.5)
        self.assertEqual(len(rec.msgs), count)


if __name__ == "__main__":
    rostest.rosrun("airground_formation", "check_teleop", TeleopTest, sys.argv)
