#!/usr/bin/env python3
"""rostest node: with the scenario's cones, no ground robot's centre comes within
d_Safe + the cone's radius of a cone, G1 and G2 stay more than 2 d_Safe apart, and the
formation is reached and held ~hold s. Distances are computed here from the mocap
poses; the monitor's /formation/obstacle_distances must agree with them."""

import math
import sys
import threading
import time
import unittest
from dataclasses import replace

import rospy
import rostest

from airground_formation.msg import FormationError, ObstacleDistances
from airground_formation.study.simulation import make_setup, simulate
from faultcheck import FleetLog, live_scenario


class AvoidanceTest(unittest.TestCase):
    def test_cones_avoided_and_formation_reached(self):
        rospy.init_node("check_avoidance")
        scenario = live_scenario(rospy.get_param("~scenario"))
        hold = float(rospy.get_param("~hold", 1.0))
        d_safe = float(rospy.get_param("~d_safe", 0.13))
        tolerance = float(rospy.get_param("~tolerance", 0.5))
        radius = scenario.obstacle_radius
        self.assertTrue(scenario.obstacles, "scenario has no cones")
        lock = threading.Lock()
        state = {"held": 0.0, "t_bar": None, "monitor": math.inf, "monitor_msgs": 0}

        def on_error(msg):
            with lock:
                state["held"] = msg.held_for
                state["t_bar"] = None if math.isnan(msg.t_bar) else msg.t_bar

        def on_distances(msg):
            with lock:
                state["monitor_msgs"] += 1
                # the monitor's obstacles include the cones' radius from the scenario
                state["monitor"] = min(state["monitor"], msg.min_clearance)

        log = FleetLog(("g1", "g2"))  # every pose of the ground robots
        rospy.Subscriber("/formation/error", FormationError, on_error, queue_size=50)
        rospy.Subscriber("/formation/obstacle_distances", ObstacleDistances, on_distances,
                         queue_size=50)
        # the offline study after the subscriptions: a slow start of it (numba's compile on
        # a busy machine) must not cost the recording the run's beginning. The robots'
        # commands one sample late, as live (each acts on a pose a loop old; the guard's
        # limits grow by that sample's link clearance, 0.02 m): where the robots meet (the
        # cones scenario) t-bar moves with the delay
        offline = simulate(replace(make_setup(scenario, "ideal"), command_delay=(0, 1, 1)))[0]
        deadline = time.monotonic() + float(rospy.get_param("~wall_timeout", 150.0))
        while time.monotonic() < deadline and not rospy.is_shutdown():
            with lock:
                if state["held"] >= hold:
                    break
            time.sleep(0.05)
        with lock, log.lock:
            s = dict(state)
            poses = [(x, y) for b in ("g1", "g2") for _, x, y in log.poses[b]]
            s["poses"] = len(poses)
            # centre to cone centre, less the cone's radius and the robot's d_Safe
            s["clearance"] = min((math.hypot(x - ox, y - oy) - radius - d_safe for x, y in poses
                                  for ox, oy in scenario.obstacles), default=-math.inf)
            s["d12"] = log.min_distance("g1", "g2")[0]   # over poses of the same sample
        rospy.loginfo("check_avoidance %s: min cone clearance %.3f m (monitor %.3f), min d12 "
                      "%.3f m, live t_bar %s, offline %s", scenario.name, s["clearance"],
                      s["monitor"], s["d12"], s["t_bar"], offline.t_bar)
        self.assertGreater(s["poses"], 100, "no mocap poses")
        self.assertGreaterEqual(s["held"], hold, "formation not held for {} s".format(hold))
        self.assertGreater(s["clearance"], 0.0, "a centre came within d_Safe + radius of a cone")
        self.assertTrue(math.isfinite(s["d12"]), "no G1 and G2 poses of the same sample")
        self.assertGreater(s["d12"], 2.0 * d_safe, "G1 and G2 came within 2 d_Safe")
        self.assertGreater(s["monitor_msgs"], 0, "no /formation/obstacle_distances")
        # the monitor samples at 1/dt, the poses here arrive at the relay's rate
        self.assertAlmostEqual(s["monitor"], s["clearance"], delta=0.03)
        self.assertIsNotNone(offline.t_bar)
        self.assertLessEqual(abs(s["t_bar"] - offline.t_bar), tolerance * offline.t_bar)


if __name__ == "__main__":
    rostest.rosrun("airground_formation", "check_avoidance", AvoidanceTest, sys.argv)
