#!/usr/bin/env python3
"""rostest node: the stub stops ~body's mocap datagrams in [~start, ~end). Each robot in
~affected stops within ~max_stop s of the pose going stale (last pose + stale_timeout):
a ground robot commands zero velocity, the drone a level attitude; they stay stopped
while the pose is missing, and the formation is reached again after the poses return."""

import sys
import unittest

import rospy
import rostest

from faultcheck import FleetLog


class DropoutTest(unittest.TestCase):
    def test_dropout_stops_and_recovers(self):
        rospy.init_node("check_dropout")
        body = rospy.get_param("~body")
        start, end = float(rospy.get_param("~start")), float(rospy.get_param("~end"))
        affected = list(rospy.get_param("~affected"))
        max_stop = float(rospy.get_param("~max_stop", 0.1))
        stale_timeout = float(rospy.get_param("~stale_timeout", 0.1))
        hold = float(rospy.get_param("~hold", 1.0))
        log = FleetLog()
        ok = log.wait_for(lambda f: f.held_after(end, hold) is not None,
                          float(rospy.get_param("~wall_timeout", 90.0)))
        with log.lock:
            last = log.last_pose_before(body, end)
            self.assertIsNotNone(last, "no pose of {} before the dropout".format(body))
            self.assertLess(last, start + 0.05, "poses of {} kept coming".format(body))
            stale_at = last + stale_timeout
            report = []
            for robot in affected:
                before = log.commands(robot, start - 1.0, start)
                self.assertTrue(any(a or b for _, a, b in before),
                                "{} was not moving before the dropout".format(robot))
                stopped = log.first_zero_command(robot, start)
                self.assertIsNotNone(stopped, "{} never stopped".format(robot))
                latency = stopped - stale_at
                report.append("{} stopped {:.3f} s after the pose went stale".format(
                    robot, latency))
                self.assertLessEqual(latency, max_stop, report[-1])
                # stopped until the poses return (0.1 s of slack for this node's clock)
                during = log.commands(robot, stopped, end - 0.1)
                self.assertTrue(during and all(a == 0.0 and b == 0.0 for _, a, b in during),
                                "{} moved on a stale pose".format(robot))
            again = log.held_after(end, hold)
        rospy.loginfo("check_dropout %s [%.1f, %.1f): last pose %.3f; %s; formation held "
                      "again at %s", body, start, end, last, "; ".join(report), again)
        self.assertTrue(ok and again is not None, "formation not reached again")


if __name__ == "__main__":
    rostest.rosrun("airground_formation", "check_dropout", DropoutTest, sys.argv)
