#!/usr/bin/env python3
"""rostest node: the live graph reaches the formation of its scenario without collision,
with t-bar within ~tolerance of the offline study of the same scenario, and (with
~max_wall) plays ~sim_span seconds of simulated time within that much wall time. The
relay's TF (world -> each body, as vrpn_client_ros broadcasts it), read back through
tf2_ros's own buffer, is the pose of the same stamp.

With ~formation false only the clock and the TF are checked: an unpaced run (max_lag 0)
at a rate the machine cannot keep under load is not faithful (docs/reliability.md), so
whether it forms as the offline study says depends on how busy the machine is, and the
paced rostests are the ones that check the formation.

With ~delay_steps (D or AGENT=D,..., as simulate --delay-steps; 0 by default) the offline
study the live t-bar is compared with has that input delay on the commands (the stub's
command_latency:= on the live side); it runs with the controllers' own gains (their
~gains, sim.launch's gains:=; empty: the scenario's), as live_scenario takes their
avoidance mode."""

import math
import sys
import time
import unittest
from dataclasses import replace

import rospy
import rostest
import tf2_ros
from geometry_msgs.msg import PoseStamped
from rosgraph_msgs.msg import Clock

from airground_formation.msg import FormationError
from airground_formation.study.scenario import load_scenario, with_avoidance
from airground_formation.study.simulation import make_setup, simulate

from faultcheck import live_offline_setup


class FormationTest(unittest.TestCase):
    def test_formation(self):
        rospy.init_node("check_formation")
        name = rospy.get_param("~scenario")
        hold = float(rospy.get_param("~hold", 2.0))
        tolerance = float(rospy.get_param("~tolerance", 0.10))
        sim_span = float(rospy.get_param("~sim_span", 0.0))
        max_wall = float(rospy.get_param("~max_wall", 0.0))
        formation = bool(rospy.get_param("~formation", True))
        scenario, setup, delay, gains = live_offline_setup(name)
        tf_buffer = tf2_ros.Buffer()
        tf2_ros.TransformListener(tf_buffer)
        # the newest pose of each body, replaced whole (one assignment) by its callback
        poses = {b: None for b in ("drone", "g1", "g2")}

        def on_pose(body):
            def callback(msg):
                p = msg.pose.position
                poses[body] = (msg.header.stamp, (p.x, p.y, p.z))
            return callback

        for body in poses:
            rospy.Subscriber("/vrpn_client_node/{}/pose".format(body), PoseStamped,
                             on_pose(body), queue_size=200)
        state = {"collision": False, "min_d12": math.inf, "t_bar": None, "held": 0.0,
                 "n": 0, "clock0": None, "wall0": None, "span_wall": None}

        def on_error(msg):
            state["n"] += 1
            state["collision"] |= msg.collision
            state["min_d12"] = min(state["min_d12"], msg.center_distance_12)
            state["t_bar"] = None if math.isnan(msg.t_bar) else msg.t_bar
            state["held"] = msg.held_for

        def on_clock(msg):
            t = msg.clock.to_sec()
            if state["clock0"] is None:
                state["clock0"], state["wall0"] = t, time.monotonic()
            elif state["span_wall"] is None and sim_span and t - state["clock0"] >= sim_span:
                state["span_wall"] = time.monotonic() - state["wall0"]

        rospy.Subscriber("/formation/error", FormationError, on_error, queue_size=50)
        rospy.Subscriber("/clock", Clock, on_clock, queue_size=50)
        # the offline study after the subscriptions: a slow start of it (numba's compile on
        # a busy machine) must not cost the recording the run's beginning
        offline = simulate(replace(setup, command_delay=delay))[0]
        self.assertIsNotNone(offline.t_bar, "the offline study does not settle")
        if rospy.get_param("~paper_fails", False):
            # a start the paper's method cannot form: with its guard, both robots are held
            # with no safe command (a deadlock); without, they collide
            self.assertEqual(scenario.avoidance, "safe")
            paper = with_avoidance(load_scenario(name), "paper")
            guarded = simulate(make_setup(replace(paper, guard=True), "ideal"))[0]
            self.assertIsNone(guarded.t_bar, "the paper's guard forms this start")
            self.assertGreaterEqual(guarded.guard_infeasible_s, 2.0)
            self.assertTrue(simulate(make_setup(paper, "ideal"))[0].collided)
        deadline = time.monotonic() + float(rospy.get_param("~wall_timeout", 150.0))
        while time.monotonic() < deadline and not rospy.is_shutdown():
            done_hold = state["held"] >= hold or not formation
            done_span = not sim_span or state["span_wall"] is not None
            if done_hold and done_span:
                break
            time.sleep(0.05)
        rospy.loginfo("check_formation %s: live t_bar %s, offline %.2f (command delay %s "
                      "samples, gains %s), min d12 %.3f, collision %s, %d samples, %s s wall "
                      "for %s s sim", name, state["t_bar"], offline.t_bar, delay,
                      gains or "the scenario's", state["min_d12"], state["collision"],
                      state["n"], state["span_wall"], sim_span)
        self.assertGreater(state["n"], 0, "no /formation/error received")
        if formation:
            self.assertGreaterEqual(state["held"], hold,
                                    "formation not held for {} s".format(hold))
            self.assertFalse(state["collision"], "G1 and G2 collided")
            self.assertGreater(state["min_d12"], 0.26)
            self.assertLessEqual(abs(state["t_bar"] - offline.t_bar),
                                 tolerance * offline.t_bar,
                                 "live t_bar {:.2f} s vs offline {:.2f} s".format(
                                     state["t_bar"], offline.t_bar))
        for body in list(poses):
            seen = poses[body]
            self.assertIsNotNone(seen, "no {} pose received".format(body))
            stamp, position = seen
            # the transform of that pose's stamp: its /tf message and its pose message come on
            # two subscriptions, either first, so wait for the one of this stamp (not the latest)
            tf = tf_buffer.lookup_transform("world", body, stamp, rospy.Duration(5.0))
            t = tf.transform.translation
            self.assertEqual(tf.header.stamp, stamp)
            self.assertAlmostEqual(math.dist(position, (t.x, t.y, t.z)), 0.0, places=9,
                                   msg="TF world->{} is not its pose".format(body))
        if sim_span and max_wall:
            self.assertIsNotNone(state["span_wall"], "{} s of sim time never passed".format(sim_span))
            self.assertLessEqual(state["span_wall"], max_wall)


if __name__ == "__main__":
    rostest.rosrun("airground_formation", "check_formation", FormationTest, sys.argv)
