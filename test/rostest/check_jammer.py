#!/usr/bin/env python3
"""rostest node: the scripted jammer of the scenario (Fig. 12). In order:
the formation is reached; the jammer comes within d_rep of G2 and G2 moves away from it;
the formation is broken; once the jammer has left, the formation is re-formed; the
jammer comes within d_rep of G1 and G1 moves. Throughout, no ground robot comes within
2 d_Safe of the jammer or of the other. Positions are the mocap poses (centres of
rotation); the phases follow what the robots do, not the script's clock."""

import math
import sys
import time
import unittest

import rospy
import rostest

from airground_formation.msg import FormationError
from faultcheck import FleetLog

PHASES = ("formation reached", "jammer near G2", "jammer left G2", "formation re-formed",
          "jammer near G1", "jammer left G1")


class JammerTest(unittest.TestCase):
    def test_jammer_breaks_and_formation_recovers(self):
        rospy.init_node("check_jammer")
        hold = float(rospy.get_param("~hold", 1.0))
        d_safe = float(rospy.get_param("~d_safe", 0.13))
        d_rep = float(rospy.get_param("~d_rep", 0.9))
        moved = float(rospy.get_param("~moved", 0.10))
        s = {"phase": 0, "times": [], "broken_near_g2": False, "g2_away": 0.0, "g1_moved": 0.0,
             "p0": None, "j0": None}
        log = FleetLog(("g1", "g2", "jammer"))   # every pose
        lock = log.lock
        pos = {}   # the newest position of each body, read from the log under its lock

        def dist(a, b):
            return math.hypot(pos[a][0] - pos[b][0], pos[a][1] - pos[b][1])

        def advance(t):
            s["phase"] += 1
            s["times"].append(t)
            rospy.loginfo("check_jammer: %.2f s: %s", t, PHASES[s["phase"] - 1])

        def on_error(msg):
            t = msg.header.stamp.to_sec()
            with lock:
                for body, poses in log.poses.items():
                    if poses:
                        pos[body] = poses[-1][1:]
                if len(pos) < 3:
                    return
                held = msg.held_for >= hold
                phase = s["phase"]
                if phase in (0, 3) and held:
                    advance(t)
                elif phase in (1, 4) and dist("jammer", "g2" if phase == 1 else "g1") < d_rep:
                    body = "g2" if phase == 1 else "g1"
                    s["p0"], s["j0"] = pos[body], pos["jammer"]
                    advance(t)
                elif phase == 2:
                    # G2's displacement along the direction from the jammer to G2
                    (px, py), (jx, jy) = s["p0"], s["j0"]
                    ux, uy = px - jx, py - jy
                    n = math.hypot(ux, uy)
                    away = ((pos["g2"][0] - px) * ux + (pos["g2"][1] - py) * uy) / n
                    s["g2_away"] = max(s["g2_away"], away)
                    s["broken_near_g2"] |= math.isnan(msg.t_bar)
                    if dist("jammer", "g2") > d_rep + 0.1:
                        advance(t)
                elif phase == 5:
                    s["g1_moved"] = max(s["g1_moved"], math.hypot(pos["g1"][0] - s["p0"][0],
                                                                  pos["g1"][1] - s["p0"][1]))
                    if dist("jammer", "g1") > d_rep + 0.1:
                        advance(t)

        rospy.Subscriber("/formation/error", FormationError, on_error, queue_size=50)
        deadline = time.monotonic() + float(rospy.get_param("~wall_timeout", 150.0))
        while time.monotonic() < deadline and not rospy.is_shutdown():
            with lock:
                if s["phase"] >= len(PHASES):
                    break
            time.sleep(0.05)
        with lock:
            r = dict(s)
            # over poses of the same mocap sample, so that a late callback cannot fake them
            r["min_d12"], r["d12_at"] = log.min_distance("g1", "g2")
            r["min_jammer"], r["jammer_at"] = min(log.min_distance("jammer", "g1"),
                                                  log.min_distance("jammer", "g2"),
                                                  key=lambda d: d[0])
        rospy.loginfo("check_jammer: phases %s at %s; G2 moved away %.3f m, broken %s, G1 "
                      "moved %.3f m; min jammer distance %.3f m at %s s, min d12 %.3f m at %s s",
                      PHASES[:r["phase"]], r["times"], r["g2_away"], r["broken_near_g2"],
                      r["g1_moved"], r["min_jammer"], r["jammer_at"], r["min_d12"], r["d12_at"])
        self.assertGreaterEqual(r["phase"], 3, "stopped before: " + PHASES[min(r["phase"], 2)])
        self.assertGreater(r["g2_away"], moved, "G2 did not move away from the jammer")
        self.assertTrue(r["broken_near_g2"], "the jammer did not break the formation")
        self.assertGreaterEqual(r["phase"], len(PHASES), "stopped before: " + PHASES[r["phase"]]
                                if r["phase"] < len(PHASES) else "")
        self.assertGreater(r["g1_moved"], moved, "G1 did not move when the jammer came close")
        self.assertTrue(r["d12_at"] is not None and r["jammer_at"] is not None,
                        "no poses of the same sample")
        self.assertGreater(r["min_jammer"], 2.0 * d_safe, "the jammer touched a ground robot")
        self.assertGreater(r["min_d12"], 2.0 * d_safe, "G1 and G2 came within 2 d_Safe")


if __name__ == "__main__":
    rostest.rosrun("airground_formation", "check_jammer", JammerTest, sys.argv)
