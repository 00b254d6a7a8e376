#!/usr/bin/env python3
"""rostest node: the stub closes ~body's command link at ~start and refuses it until
~end (a robot off the network). The robot stops within its watchdog time (from the
mocap poses), the bridge reports the link down, reconnects with back-off once the robot
is back, the robot drives again, the other links are untouched and the formation is
reached."""

import sys
import threading
import unittest

import rospy
import rostest

from airground_formation.msg import LinkStatus
from faultcheck import FleetLog


class LinkLossTest(unittest.TestCase):
    def test_link_loss_stops_robot_and_bridge_reconnects(self):
        rospy.init_node("check_link_loss")
        body = rospy.get_param("~body")
        start, end = float(rospy.get_param("~start")), float(rospy.get_param("~end"))
        watchdog = float(rospy.get_param("~watchdog", 0.25))
        hold = float(rospy.get_param("~hold", 1.0))
        lock = threading.Lock()
        status = {"g1": [], "g2": [], "drone": []}

        def on_status(msg):
            with lock:
                status[msg.body].append((msg.header.stamp.to_sec(), msg.connected,
                                         msg.reconnects, msg.backoff))

        for name in status:
            rospy.Subscriber("/bridge/{}/status".format(name), LinkStatus, on_status,
                             queue_size=20)
        log = FleetLog()
        ok = log.wait_for(lambda f: f.held_after(end + 1.0, hold) is not None,
                          float(rospy.get_param("~wall_timeout", 90.0)))
        with lock, log.lock:
            mine = status[body]
            moving = log.moved(body, start - 0.5, start)
            still = log.still_since(body, start, end - 0.05)
            down = [t for t, up, _, _ in mine if start < t < end and not up]
            backoffs = [b for t, up, _, b in mine if start < t < end and not up]
            back, retries = next(((t, n) for t, up, n, _ in mine if t >= end and up and n >= 1),
                                 (None, 0))
            others = {b: max((n for _, _, n, _ in s), default=-1) for b, s in status.items()
                      if b != body}
            again = log.moved(body, end, end + 2.0)
            held = log.held_after(end + 1.0, hold)
        rospy.loginfo("check_link_loss %s [%.1f, %.1f): moving %.3f m in the last 0.5 s, "
                      "still from %s (%.3f s after the link went), link down reported %d "
                      "times with back-offs %s, back at %s (%.2f s after the robot returned, %d "
                      "connections since the cut, the last one accepted), others' "
                      "reconnects %s, moved %.3f m after, formation held at %s", body, start,
                      end, moving, still, (still or 0.0) - start, len(down),
                      ["{:.1f}".format(b) for b in backoffs], back,
                      (back or 0.0) - end, retries, others, again, held)
        self.assertGreater(moving, 0.02, "{} was not moving before the link loss".format(body))
        self.assertIsNotNone(still, "{} kept moving without a link".format(body))
        self.assertLessEqual(still - start, watchdog + 0.05, "stopped too late")
        self.assertTrue(down, "the bridge never reported the link down")
        # refused again and again for 2 s, the bridge waits twice as long each time (0.1,
        # 0.2, 0.4, 0.8, 1.6 s): a handful of refused connections, not one per 0.1 s poll
        refused = retries - 1  # the last one is the reconnection after the outage
        self.assertTrue(1 <= refused <= 7, "{} refused connections".format(refused))
        self.assertIsNotNone(back, "the bridge did not reconnect")
        self.assertTrue(all(n == 0 for n in others.values()), "other links dropped")
        self.assertGreater(again, 0.02, "{} did not drive again".format(body))
        self.assertTrue(ok and held is not None, "formation not reached after the link loss")


if __name__ == "__main__":
    rostest.rosrun("airground_formation", "check_link_loss", LinkLossTest, sys.argv)
