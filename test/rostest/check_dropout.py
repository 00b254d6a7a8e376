#!/usr/bin/env python3
"""rostest node: the stub stops ~body's mocap datagrams in each window of ~windows (one
while the fleet moves, one after the formation is held). In each, every robot in
~affected stops within ~max_stop s of the pose going stale (last pose + stale_timeout):
a ground robot commands zero velocity (at its controller's steps: ControlStep times) and
stays stopped while the pose is missing (every command from ~max_stop after the pose went
stale until the poses return is all-zero); the drone hovers: from then on every attitude it is commanded
(AttitudeCommand stamps, taken by the controller) accelerates it against the velocity it
had (braking) or is level, and it crosses the window no faster than it entered it. The
formation is reached after the first window, was held before the last, and is held again
after it."""

import sys
import unittest

import rospy
import rostest

from faultcheck import FleetLog

class DropoutTest(unittest.TestCase):
    def test_dropout_stops_and_recovers(self):
        rospy.init_node("check_dropout")
        body = rospy.get_param("~body")
        windows = [(float(a), float(b)) for a, b in rospy.get_param("~windows")]
        affected = list(rospy.get_param("~affected"))
        max_stop = float(rospy.get_param("~max_stop", 0.1))
        stale_timeout = float(rospy.get_param("~stale_timeout", 0.1))
        hold = float(rospy.get_param("~hold", 1.0))
        last_end = windows[-1][1]
        log = FleetLog(steps=True)   # ground commands at their steps' times
        ok = log.wait_for(lambda f: f.held_after(last_end + hold, hold) is not None,
                          float(rospy.get_param("~wall_timeout", 90.0)))
        report = []
        with log.lock:
            for k, (start, end) in enumerate(windows):
                last = log.last_pose_before(body, end)
                self.assertIsNotNone(last, "no pose of {} before the dropout".format(body))
                self.assertLess(last, start + 0.05, "poses of {} kept coming".format(body))
                stale_at = last + stale_timeout
                for robot in affected:
                    if robot == "drone":
                        ok, text = log.drone_hovered(start, end, stale_at + max_stop)
                        report.append(text)
                        self.assertTrue(ok, text)
                        continue
                    before = log.commands(robot, start - 1.0, start)
                    self.assertTrue(any(a or b for _, a, b in before),
                                    "{} was not commanded before dropout {}".format(robot, k))
                    # stopped from some step on until the poses return (the steps' own
                    # times, whenever this node hears of them); judged on every step of the
                    # window, so that a zero command the guard sent while the pose was
                    # still fresh neither counts as the stop nor hides a later move
                    stopped = log.stopped_since(robot, start - 0.5, end - 0.1)
                    self.assertIsNotNone(stopped, "{} moved on a stale pose (its last "
                                         "command before the poses returned was not zero, "
                                         "or it had none)".format(robot))
                    latency = stopped - stale_at
                    report.append("{} stopped {:.3f} s after the pose went stale in "
                                  "[{}, {})".format(robot, latency, start, end))
                    self.assertLessEqual(latency, max_stop, report[-1] + " (it moved on a "
                                         "stale pose, or stopped late)")
            first = log.held_after(windows[0][1], hold)
            before_last = [h for s, h, _ in log.errors if windows[-1][0] - 0.2 <= s
                           < windows[-1][0]]
            again = log.held_after(last_end + hold, hold)
        rospy.loginfo("check_dropout %s %s: %s; formation held after the first at %s, held "
                      "%s s just before the last, held again at %s", body, windows,
                      "; ".join(report), first, max(before_last, default=None), again)
        self.assertIsNotNone(first, "formation not reached after the first dropout")
        self.assertTrue(before_last and max(before_last) >= hold,
                        "the formation was not held before the last dropout")
        self.assertTrue(ok and again is not None, "formation not held after the last dropout")


if __name__ == "__main__":
    rostest.rosrun("airground_formation", "check_dropout", DropoutTest, sys.argv)
