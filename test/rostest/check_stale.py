#!/usr/bin/env python3
"""rostest node: when the stub stops G1's mocap (a blackout), G1's controller commands zero
velocity within ~stale_timeout + two control periods of the last pose, and G2's too (its
reference is G1); they drive again once poses return."""

import sys
import time
import unittest

import rospy
import rostest
from geometry_msgs.msg import PoseStamped, Twist


class StaleTest(unittest.TestCase):
    def test_stale_input_stops_the_robot(self):
        rospy.init_node("check_stale")
        start = float(rospy.get_param("~blackout_start"))
        end = float(rospy.get_param("~blackout_end"))
        # staleness plus two control periods, plus 0.1 s for a command computed just before
        # and delivered late on a loaded machine (the test stamps commands on receipt)
        allowed = float(rospy.get_param("~stale_timeout", 0.1)) + 0.04 + 0.1
        last_pose = {"t": None}
        cmds = {"g1": [], "g2": []}

        def on_pose(msg):
            last_pose["t"] = msg.header.stamp.to_sec()

        def on_cmd(body):
            def callback(msg):
                cmds[body].append((rospy.get_time(), msg.linear.x, msg.angular.z))
            return callback

        rospy.Subscriber("/vrpn_client_node/g1/pose", PoseStamped, on_pose, queue_size=50)
        rospy.Subscriber("/g1/cmd_vel", Twist, on_cmd("g1"), queue_size=100)
        rospy.Subscriber("/g2/cmd_vel", Twist, on_cmd("g2"), queue_size=100)
        deadline = time.monotonic() + 60.0
        while time.monotonic() < deadline and rospy.get_time() < end + 2.0:
            time.sleep(0.05)
        self.assertGreater(rospy.get_time(), end + 1.0, "the simulation did not get there")
        for body in ("g1", "g2"):
            # commands are stamped on receipt with this node's clock, which may lag the
            # controllers' by a few tens of ms under load: leave 0.2 s before the poses return
            during = [(t, v, w) for t, v, w in cmds[body] if start + allowed <= t < end - 0.2]
            before = [(t, v, w) for t, v, w in cmds[body] if start - 1.0 <= t < start]
            after = [(t, v, w) for t, v, w in cmds[body] if end + 0.5 <= t < end + 1.5]
            self.assertTrue(during and before and after, "{}: no commands".format(body))
            self.assertTrue(any(v != 0.0 or w != 0.0 for _, v, w in before),
                            "{} was not moving before the blackout".format(body))
            self.assertTrue(all(v == 0.0 and w == 0.0 for _, v, w in during),
                            "{} kept moving on a stale pose".format(body))
            self.assertTrue(any(v != 0.0 or w != 0.0 for _, v, w in after),
                            "{} did not resume".format(body))


if __name__ == "__main__":
    rostest.rosrun("airground_formation", "check_stale", StaleTest, sys.argv)
