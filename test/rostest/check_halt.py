#!/usr/bin/env python3
"""rostest node: in mode no_apf a scenario whose paths cross ends in a collision, after
which both ground robots are halted (zero commands) for the rest of the run, as in the
offline study; the collision comes within ~margin s of the study's."""

import math
import sys
import time
import unittest

import rospy
import rostest

from airground_formation.msg import ControlStep, FormationError, FormationState
from airground_formation.study.scenario import load_scenario
from airground_formation.study.simulation import make_setup, simulate


class HaltTest(unittest.TestCase):
    def test_collision_halts_the_ground_robots(self):
        rospy.init_node("check_halt")
        name = rospy.get_param("~scenario")
        margin = float(rospy.get_param("~margin", 2.0))
        state = {"collision_at": None, "start": None, "t_bar": None}
        cmds = {"g1": [], "g2": []}

        def on_error(msg):
            t = msg.header.stamp.to_sec()
            state["start"] = t if state["start"] is None else state["start"]
            if msg.collision and state["collision_at"] is None:
                state["collision_at"] = t
            state["t_bar"] = None if math.isnan(msg.t_bar) else msg.t_bar

        def on_step(body):
            # the controller's own step time (ControlStep), whenever this node hears of it
            def callback(msg):
                if len(msg.command) != 2:
                    return
                v, w = msg.command
                cmds[body].append((msg.step_time, v, w))
                if state.get("moving") is None and (v or w):
                    state["moving"] = msg.step_time  # they stand still until commanded
            return callback

        def on_state(msg):
            if msg.state == FormationState.RUNNING and state.get("started") is None:
                state["started"] = msg.start_time.to_sec()   # every agent starts at it

        rospy.Subscriber("/formation/state", FormationState, on_state, queue_size=5)
        rospy.Subscriber("/formation/error", FormationError, on_error, queue_size=50)
        rospy.Subscriber("/g1/control_step", ControlStep, on_step("g1"), queue_size=200)
        rospy.Subscriber("/g2/control_step", ControlStep, on_step("g2"), queue_size=200)
        # the offline run once subscribed: the graph does not wait for this node
        offline = simulate(make_setup(load_scenario(name), "no_apf"))[0]
        self.assertTrue(offline.collided)
        deadline = time.monotonic() + 60.0
        while time.monotonic() < deadline:
            hit = state["collision_at"]
            if hit is not None and rospy.get_time() > hit + 10.0:
                break
            time.sleep(0.05)
        hit = state["collision_at"]
        self.assertIsNotNone(hit, "no collision without APF")
        self.assertIsNotNone(state.get("moving"), "the robots never moved")
        self.assertIsNotNone(state.get("started"), "the supervisor never started the run")
        self.assertGreaterEqual(state["moving"], state["started"])  # not before it
        rospy.loginfo("check_halt: collision %.2f s after the start (offline %.2f s)",
                      hit - state["started"], offline.first_collision_time)
        self.assertLess(abs((hit - state["started"]) - offline.first_collision_time), margin)
        for body in ("g1", "g2"):
            after = [(v, w) for t, v, w in cmds[body] if t > hit + 0.2]
            self.assertGreater(len(after), 100)
            self.assertTrue(all(v == 0.0 and w == 0.0 for v, w in after),
                            "{} moved after the collision".format(body))
        self.assertIsNone(state["t_bar"], "the formation cannot be reached once halted")


if __name__ == "__main__":
    rostest.rosrun("airground_formation", "check_halt", HaltTest, sys.argv)
