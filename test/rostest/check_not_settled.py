#!/usr/bin/env python3
"""rostest node: the live graph does NOT hold the ground robots' formation within ~within
seconds of simulated time: the errors of G1 and G2 (e_DeltaA1, e_Delta12 of (10)-(11)) never
stay all below epsilon for ~hold s, and the whole formation is never held either. It fails
as soon as they do.

What makes this a test that can fail: the offline study of the same scenario with the
controllers' gains holds those errors below epsilon for more than ~hold s well before
~within without a command delay (asserted here first), and does not with ~delay_steps
(D or AGENT=D,..., as simulate --delay-steps) on the commands. delay_paper_120ms.test runs
the paper's simulation gains (29)-(31), whose delay margin is 4 samples, with the stub's
command_latency:=0.12 (6 samples): without the latency they hold the ground robots'
errors from about 18 s on (docs/study.md, "A command delay in the study and the stub")."""

import math
import sys
import time
import unittest
from dataclasses import replace

import numpy as np
import rospy
import rostest

from airground_formation.msg import FormationError
from airground_formation.study.simulation import simulate

from faultcheck import live_offline_setup

#: The ground robots' errors of a FormationError (e_DeltaA1, e_Delta12), in (33)'s order.
GROUND = ("e_da1x", "e_da1y", "e_d12x", "e_d12y")


def longest_hold(times, errors, epsilon, until):
    """The longest stretch (s) up to ``until`` during which every error is below epsilon."""
    best, start = 0.0, None
    for t, row in zip(times, errors):
        if t > until:
            break
        if np.all(np.abs(row) < epsilon):
            start = t if start is None else start
            best = max(best, t - start)
        else:
            start = None
    return best


class NotSettledTest(unittest.TestCase):
    def test_not_settled(self):
        rospy.init_node("check_not_settled")
        name = rospy.get_param("~scenario")
        hold = float(rospy.get_param("~hold", 2.0))
        within = float(rospy.get_param("~within", 40.0))
        scenario, setup, delay, gains = live_offline_setup(name)
        eps = scenario.epsilon
        # every error message: (stamp, four ground errors, the monitor's held_for)
        seen = []

        def on_error(msg):
            seen.append((msg.header.stamp.to_sec(), tuple(getattr(msg, k) for k in GROUND),
                         msg.held_for))

        rospy.Subscriber("/formation/error", FormationError, on_error, queue_size=200)
        # the offline study after the subscription (a slow numba start costs no samples)
        undelayed = simulate(setup, keep_series=True)[0]
        delayed = simulate(replace(setup, command_delay=delay), keep_series=True)[0]
        offline_free = longest_hold(undelayed.times, undelayed.errors[:, 2:6], eps, within)
        offline_late = longest_hold(delayed.times, delayed.errors[:, 2:6], eps, within)
        self.assertGreater(offline_free, 2 * hold, "offline, without the delay the ground "
                           "robots' errors are not held within {} s: nothing to show".format(
                               within))
        self.assertLess(offline_late, hold, "offline, the delay {} does not keep the ground "
                        "robots' errors from holding".format(delay))
        deadline = time.monotonic() + float(rospy.get_param("~wall_timeout", 120.0))
        while time.monotonic() < deadline and not rospy.is_shutdown():
            if len(seen) > 1 and seen[-1][0] - seen[0][0] >= within:
                break
            time.sleep(0.05)
        rows = list(seen)
        self.assertGreater(len(rows), 0, "no /formation/error received")
        t0 = rows[0][0]
        times = [r[0] - t0 for r in rows]
        errors = np.array([r[1] for r in rows])
        live = longest_hold(times, errors, eps, within)
        held = max((r[2] for r, t in zip(rows, times) if t <= within), default=0.0)
        last = errors[[i for i, t in enumerate(times) if t >= within - 10.0]]
        rospy.loginfo("check_not_settled %s: ground errors held below %.2f m for at most "
                      "%.2f s live in %.1f s (offline: %.2f s without the delay, %.2f s with "
                      "%s samples); formation held %.2f s; the last 10 s max |e| %s; gains %s",
                      name, eps, live, times[-1], offline_free, offline_late, delay, held,
                      np.round(np.abs(last).max(axis=0), 3) if len(last) else None,
                      gains or "the scenario's")
        self.assertGreaterEqual(times[-1], within, "{} s of formation errors never came "
                                "(only {:.1f} s)".format(within, times[-1]))
        self.assertLess(live, hold, "the ground robots' errors held below {} m for {:.2f} s"
                        .format(eps, live))
        self.assertLess(held, hold, "the formation held for {:.2f} s".format(held))
        self.assertTrue(math.isfinite(live))


if __name__ == "__main__":
    rostest.rosrun("airground_formation", "check_not_settled", NotSettledTest, sys.argv)
