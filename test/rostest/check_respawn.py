#!/usr/bin/env python3
"""rostest node: ~node (a controller) is killed with SIGKILL ~kill_at s after the
supervisor's start, while the fleet moves. Its robot stops within the stub's watchdog, the fleet stays apart
(G1-G2 beyond 2 d_Safe), roslaunch respawns the node (a new process), the robot drives
again and the formation is reached."""

import math
import os
import signal
import sys
import time
import unittest
import xmlrpc.client

import rosgraph
import rospy
import rostest

from faultcheck import FleetLog

from airground_formation.msg import FormationState


def node_pid(name):
    try:
        uri = rosgraph.Master(rospy.get_name()).lookupNode(name)
    except rosgraph.MasterError:
        return None
    try:
        code, _, pid = xmlrpc.client.ServerProxy(uri).getPid(rospy.get_name())
    except OSError:   # the master still lists the killed node's URI: nobody answers there
        return None
    return pid if code == 1 else None


class RespawnTest(unittest.TestCase):
    def test_killed_controller_is_respawned(self):
        rospy.init_node("check_respawn")
        node = rospy.get_param("~node", "/g1_controller")
        robot = rospy.get_param("~robot", "g1")
        kill_at = float(rospy.get_param("~kill_at", 2.5))
        watchdog = float(rospy.get_param("~watchdog", 0.25))
        d_safe = float(rospy.get_param("~d_safe", 0.13))
        hold = float(rospy.get_param("~hold", 1.0))
        log = FleetLog()
        start = []
        rospy.Subscriber("/formation/state", FormationState, lambda m: start.append(
            m.start_time.to_sec()) if m.state == FormationState.RUNNING else None)
        self.assertTrue(log.wait_for(lambda f: start, 60.0), "the run never started")
        kill_at += start[0]
        self.assertTrue(log.wait_for(lambda f: rospy.get_time() >= kill_at, 60.0))
        pid = node_pid(node)
        self.assertIsNotNone(pid, "no pid for {}".format(node))
        os.kill(pid, signal.SIGKILL)
        killed = rospy.get_time()
        # the respawned node: the master lists a new pid (a poll with a deadline)
        deadline = time.monotonic() + 60.0
        new_pid = node_pid(node)
        while new_pid in (None, pid) and time.monotonic() < deadline:
            time.sleep(0.05)   # a poll of the master with a deadline, not a wait for time
            new_pid = node_pid(node)
        self.assertNotIn(new_pid, (None, pid), "{} was not respawned".format(node))
        seen_new = rospy.get_time()
        # ... and commands: a command received after the new process was seen is its own
        resumed = log.wait_for(lambda f: f.commands(robot, seen_new, math.inf), 60.0)
        self.assertTrue(resumed, "the respawned {} never commanded".format(node))
        ok = log.wait_for(lambda f: f.held_after(killed + 1.0, hold) is not None, 60.0)
        with log.lock:
            upto = log.commands(robot, seen_new, math.inf)[0][0]
            times = [t for t, _, _ in log.commands(robot, killed - 1.0, upto + 1e-9)]
            # the controller's absence: the longest silence in the robot's commands from
            # before the kill to the new process's first command, whenever the commands
            # the old one had sent before it died were delivered
            last_old, first_new = max(zip(times, times[1:]), key=lambda p: p[1] - p[0])
            gap = first_new - last_old
            still = log.still_since(robot, last_old, first_new)
            d12 = log.min_distance("g1", "g2")[0]
            held = log.held_after(killed + 1.0, hold)
        rospy.loginfo("check_respawn %s (pid %s -> %s): killed at %.2f s, last command %.2f s, "
                      "%s still from %s, first command of the new node %.2f s (%.2f s "
                      "without a controller), min d12 %.3f m, formation held at %s", node, pid,
                      new_pid, killed, last_old, robot, still, first_new, first_new - last_old,
                      d12, held)
        # the robot's stop can only be seen if the node was away longer than the watchdog:
        # the launch's respawn_delay (1 s) makes sure it was, whatever the machine's speed
        self.assertGreater(gap, watchdog + 0.15, "respawned too fast to see the stop")
        self.assertIsNotNone(still, "{} kept moving without its controller".format(robot))
        self.assertLessEqual(still - last_old, watchdog + 0.05, "stopped too late")
        self.assertTrue(math.isfinite(d12), "no G1 and G2 poses of the same sample")
        self.assertGreater(d12, 2.0 * d_safe, "G1 and G2 came too close")
        self.assertTrue(ok and held is not None, "formation not reached after the respawn")


if __name__ == "__main__":
    rostest.rosrun("airground_formation", "check_respawn", RespawnTest, sys.argv)
