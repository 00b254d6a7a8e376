#!/usr/bin/env python3
"""rostest node: the stub sends bad poses (NaN, inf, out of the arena, 2 m jumps) in the
windows of ~windows. The relay rejects and counts each (/mocap_relay/<body>/status), no
published pose is non-finite, outside the arena or an implausible jump, the robots whose
input it is stop during the window (the drone hovers: it brakes, then levels), every command stays finite, and the formation is
reached after the last window."""

import math
import sys
import threading
import unittest

import rospy
import rostest

from airground_formation.msg import FormationState, MocapStatus
from faultcheck import FleetLog

FIELD = {"nan": "rejected_non_finite", "inf": "rejected_non_finite",
         "arena": "rejected_out_of_arena", "jump": "rejected_jump"}
#: the robots that stop when a body's pose is missing: itself, and whoever uses it
USERS = {"drone": ("drone", "g1"), "g1": ("g1", "g2"), "g2": ("g2",)}


class BadPosesTest(unittest.TestCase):
    def test_bad_poses_rejected_counted_never_used(self):
        rospy.init_node("check_bad_poses")
        windows = [(str(b), float(t0), float(t1), str(k))
                   for b, t0, t1, k in rospy.get_param("~windows")]
        mocap_rate = float(rospy.get_param("~mocap_rate", 120.0))
        hold = float(rospy.get_param("~hold", 1.0))
        lock = threading.Lock()
        status = {}

        def on_status(msg):
            with lock:
                status[msg.body] = msg

        for body in USERS:
            rospy.Subscriber("/mocap_relay/{}/status".format(body), MocapStatus, on_status,
                             queue_size=10)
        log = FleetLog(steps=True)   # ground commands at their steps' times
        started = []
        rospy.Subscriber("/formation/state", FormationState, lambda m: started.append(
            m.start_time.to_sec()) if m.state == FormationState.RUNNING else None)
        last_end = max(t1 for _, _, t1, _ in windows)
        done = log.wait_for(lambda f: f.held_after(last_end + 0.5, hold) is not None,
                            float(rospy.get_param("~wall_timeout", 100.0)))
        first = min(t0 for _, t0, _, _ in windows)
        self.assertTrue(started, "the run never started")
        self.assertLess(started[0], first - 0.5, "the run started at {:.2f} s, too late for "
                        "the first fault window at {} s: it would test the waiting fleet"
                        .format(started[0], first))
        with lock:
            final = dict(status)
        expected = {}
        for body, t0, t1, kind in windows:
            key = (body, FIELD[kind])
            expected[key] = expected.get(key, 0) + (t1 - t0) * mocap_rate
        report = []
        for (body, field), n in sorted(expected.items()):
            self.assertIn(body, final, "no status of {}".format(body))
            got = getattr(final[body], field)
            report.append("{} {} {} (sent about {:.0f})".format(body, field, got, n))
            self.assertGreaterEqual(got, 0.8 * n, report[-1])
        with log.lock:
            for body, poses in log.poses.items():
                for (s0, x0, y0), (s1, x1, y1) in zip(poses, poses[1:]):
                    self.assertTrue(math.isfinite(x1) and math.isfinite(y1) and abs(x1) < 10
                                    and abs(y1) < 10, "{} published a bad pose".format(body))
                    # the relay's limits: 3 m/s for the drone, 1 m/s for a ground robot
                    limit = 3.0 if body == "drone" else 1.0
                    speed = math.hypot(x1 - x0, y1 - y0) / max(s1 - s0, 1e-3)
                    self.assertLessEqual(speed, limit + 1e-6, "{} published a jump at {:.2f}"
                                         .format(body, s1))
            for body, cmds in log.cmds.items():
                self.assertTrue(cmds and all(math.isfinite(a) and math.isfinite(b)
                                             for _, a, b in cmds), body)
            for body, t0, t1, kind in windows:
                for robot in USERS[body]:
                    if robot == "drone":   # a hover: braking, then level
                        ok, text = log.drone_hovered(t0, t1, t0 + 0.2)
                        report.append(text)
                        self.assertTrue(ok, text)
                        continue
                    # stale 0.1 s after the last good pose (before t0), stopped at the next
                    # step (0.02 s), every step until the good poses are back at t1: the
                    # steps' own simulated times, however late this node hears of them
                    during = log.commands(robot, t0 + 0.15, t1)
                    self.assertTrue(during and all(a == 0.0 and b == 0.0 for _, a, b in during),
                                    "{} moved during the {} poses of {}".format(robot, kind,
                                                                               body))
            again = log.held_after(last_end + 0.5, hold)
        rospy.loginfo("check_bad_poses: %s; formation held again at %s", "; ".join(report),
                      again)
        self.assertTrue(done and again is not None, "formation not reached after the faults")


if __name__ == "__main__":
    rostest.rosrun("airground_formation", "check_bad_poses", BadPosesTest, sys.argv)
