#!/usr/bin/env python3
"""rostest node: the drone's mocap stream stalls as a busy machine or WiFi makes it: in
[~start, ~end) only one pose in every ~period s gets through (the stub's
--mocap-pause windows), just longer than stale_timeout, so every pose comes in stale.
Before the timing-jitter fixes this made the drone lose its damping, run past the relay's
3 m/s, and be rejected as a jump for good (docs/reliability.md, "Timing jitter").

Now: the drone never goes faster than ~max_speed (its poses, the stub's clock), the relay
rejects none of its poses as jumps, G1 and G2 never collide, and the formation is reached
after the stall."""

import math
import sys
import unittest

import rospy
import rostest

from faultcheck import FleetLog

from airground_formation.msg import MocapStatus


class PauseTest(unittest.TestCase):
    def test_stalled_stream_does_not_make_the_drone_wander(self):
        rospy.init_node("check_pause")
        start = float(rospy.get_param("~start"))
        end = float(rospy.get_param("~end"))
        max_speed = float(rospy.get_param("~max_speed", 1.0))
        hold = float(rospy.get_param("~hold", 2.0))
        log = FleetLog()
        status = {}
        rospy.Subscriber("/mocap_relay/drone/status", MocapStatus,
                         lambda m: status.update(jump=m.rejected_jump), queue_size=5)
        ok = log.wait_for(lambda lg: lg.held_after(end, hold) is not None,
                          float(rospy.get_param("~wall_timeout", 150.0)))
        with log.lock:
            poses = [p for p in log.poses["drone"] if start - 1.0 <= p[0] < end + 5.0]
            speeds = [math.hypot(x1 - x0, y1 - y0) / (s1 - s0)
                      for (s0, x0, y0), (s1, x1, y1) in zip(poses, poses[1:]) if s1 > s0 + 1e-6]
            during = [p for p in poses if start <= p[0] < end]
            d12, when = log.min_distance("g1", "g2")
            held = log.held_after(end, hold)
        fastest = max(speeds) if speeds else math.nan
        rospy.loginfo("check_pause: %d drone poses in the stall [%.1f, %.1f), fastest %.3f m/s "
                      "around it, %s jump rejections, min G1-G2 %.3f m, formation held at %s",
                      len(during), start, end, fastest, status.get("jump"), d12, held)
        self.assertTrue(during, "no drone pose came through the stall: the test is void")
        self.assertLess(len(during), (end - start) * 20, "the stub did not stall the stream")
        self.assertLessEqual(fastest, max_speed, "the drone ran off")
        self.assertEqual(status.get("jump"), 0, "drone poses rejected as jumps")
        self.assertGreater(d12, 0.26, "G1 and G2 collided")
        self.assertTrue(ok and held is not None, "formation not reached after the stall")


if __name__ == "__main__":
    rostest.rosrun("airground_formation", "check_pause", PauseTest, sys.argv)
