#!/usr/bin/env python3
"""rostest node: the synchronised start and the emergency stop on the live graph.

~expect (barrier | no_barrier):

* barrier: with one controller's process started late (the launch's delay_*), no agent
  is commanded to move and no robot (nor the drone, which holds its start position)
  moves before the supervisor's start; the robots' first non-zero commands come after it;
  no collision; the formation is reached. With
  ~stop_at > 0, /formation/stop at that many seconds after the start brings every robot
  to rest within one watchdog period and the drone to a hover, and /formation/start
  resumes the run, which reaches the formation again. With ~onset > 0, each robot's pose
  starts moving (by more than MOVED) within ~onset s of its controller's first non-zero
  command: the commands reached the robots from the start on (the bridge's links were
  up). Measured from the command, not from the start time, so that a start message that
  reached the controllers late on a busy machine (the clock runs on meanwhile) is not
  taken for a link that was down.
* no_barrier (the launch's start_barrier:=false, the late controller gated by the
  launch's gate_<late> on the parameter ~release): the other robot moves while the late
  controller's process has not started (the barrier is what prevents it); this node
  releases it ~lead s of simulated time after that motion began, and the collision guard
  still keeps G1 and G2 apart over the next ~watch seconds.

Times are the stub's simulated time (/clock); pose stamps are the stub's.
"""

import math
import os
import sys
import unittest

import rospy
import rostest
from std_srvs.srv import Trigger

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from faultcheck import FleetLog  # noqa: E402

from airground_formation.msg import FormationState  # noqa: E402

DT = 0.02          # the controllers' period (s)
MOVED = 0.005      # m: more than the mocap noise (2e-4 m) ever shows on a robot held at zero
#: The drone is not held at zero but by the law (24) about its start, a feedback loop on
#: noisy poses whose slowest pole is 0.9988 a step: it wanders by millimetres (5.06 mm seen
#: in 5.8 s). 3 cm is still far below any move towards its goal (metres away).
DRONE_HOLD = 0.03


def _drift_before(log, body, t):
    """How far (m) the body's pose got from its first pose before ``t`` (0 with no pose)."""
    poses = [(x, y) for s, x, y in log.poses[body] if s < t]
    if not poses:
        return 0.0
    x0, y0 = poses[0]
    return max(math.hypot(x - x0, y - y0) for x, y in poses)


def _moved_before(log, body, t):
    """True when the body's pose moved by more than MOVED (DRONE_HOLD for the drone)
    before ``t``."""
    return _drift_before(log, body, t) > (DRONE_HOLD if body == "drone" else MOVED)


def _motion_onset(log, body, start):
    """The stamp of the body's first pose after ``start`` more than MOVED from where it
    stood at ``start``; None if it has not moved yet."""
    before = [(x, y) for s, x, y in log.poses[body] if s <= start]
    if not before:
        return None
    x0, y0 = before[-1]
    return next((s for s, x, y in log.poses[body]
                 if s > start and math.hypot(x - x0, y - y0) > MOVED), None)


def _first_move(log, body):
    """The stamp of the body's first pose more than MOVED from its first pose; None if it
    has not moved."""
    poses = log.poses[body]
    if not poses:
        return None
    _, x0, y0 = poses[0]
    return next((s for s, x, y in poses if math.hypot(x - x0, y - y0) > MOVED), None)


def _first_nonzero(log, body, after=-math.inf):
    return next((t for t, a, b in log.cmds[body] if t >= after and (a != 0.0 or b != 0.0)), None)


class StartTest(unittest.TestCase):
    def test_start(self):
        rospy.init_node("check_start")
        expect = rospy.get_param("~expect", "barrier")
        late = rospy.get_param("~late", "g1")
        stop_at = float(rospy.get_param("~stop_at", 0.0))
        onset = float(rospy.get_param("~onset", 0.0))
        hold = float(rospy.get_param("~hold", 2.0))
        watchdog = float(rospy.get_param("~watchdog", 0.25))
        wall_timeout = float(rospy.get_param("~wall_timeout", 150.0))
        log = FleetLog(steps=True)   # ground commands at their steps' own times
        states = []
        rospy.Subscriber("/formation/state", FormationState,
                         lambda m: states.append((m.state, m.start_time.to_sec(),
                                                  m.resume_time.to_sec())), queue_size=20)
        if expect == "no_barrier":
            # The late controller's process waits for ~release (sim.launch's gate_<late>):
            # the other robot must move while it is absent, which only the barrier
            # prevents; the late one is then released ~lead s of simulated time later,
            # whatever the machine's speed.
            release = rospy.get_param("~release")
            lead = float(rospy.get_param("~lead", 2.0))
            others = [b for b in ("g1", "g2") if b != late]
            got = log.wait_for(lambda lg: any(_first_move(lg, b) is not None
                                              for b in others), wall_timeout)
            with log.lock:
                onsets = {b: _first_move(log, b) for b in others}
                absent = _first_nonzero(log, late) is None and not log.cmds[late]
            rospy.loginfo("check_start no_barrier: %s's controller held back; moving from %s",
                          late, onsets)
            self.assertTrue(got, "without the barrier no robot moved while {}'s controller "
                                 "was absent".format(late))
            self.assertTrue(absent, "{} commanded before it was released".format(late))
            moving = min(t for t in onsets.values() if t is not None)
            log.wait_for(lambda lg: rospy.get_time() >= moving + lead, wall_timeout)
            rospy.set_param(release, True)
            rospy.loginfo("check_start no_barrier: released %s at %.2f s", late,
                          rospy.get_time())
            got = log.wait_for(lambda lg: _first_nonzero(lg, late) is not None, wall_timeout)
            self.assertTrue(got, "the late controller never commanded")
            with log.lock:
                late_first = _first_nonzero(log, late)
                early = [b for b in others if _moved_before(log, b, late_first - 0.1)]
            rospy.loginfo("check_start no_barrier: %s first commanded at %.2f s; moved before: "
                          "%s", late, late_first, early)
            self.assertTrue(early, "no robot moved before {}'s first command".format(late))
            # The collision guard (on by default) keeps them apart all the same, over the
            # next ~watch s. (Whether the formation is then reached is not asserted: from
            # such a start the guard may hold both robots at their limit, a deadlock that
            # docs/safety.md counts; the barrier is what keeps a run out of it.)
            watch = float(rospy.get_param("~watch", 30.0))
            log.wait_for(lambda lg: rospy.get_time() >= late_first + watch, wall_timeout)
            with log.lock:
                d12, when = log.min_distance("g1", "g2")
                reached = log.held_after(0.0, hold)
            rospy.loginfo("check_start no_barrier: min centre distance G1-G2 %.3f m at %s s "
                          "over %.0f s; formation held at %s", d12, when, watch, reached)
            self.assertGreater(d12, 0.26, "G1 and G2 collided")
            return

        self.assertTrue(log.wait_for(lambda lg: any(s[0] == FormationState.RUNNING
                                                    for s in states), wall_timeout),
                        "the supervisor never started the run")
        start = next(s[1] for s in states if s[0] == FormationState.RUNNING)
        self.assertTrue(log.wait_for(lambda lg: all(_first_nonzero(lg, b) is not None
                                                    for b in ("drone", "g1", "g2")), 60.0),
                        "an agent never commanded")
        with log.lock:
            firsts = {b: _first_nonzero(log, b) for b in ("drone", "g1", "g2")}
            moved = [b for b in ("drone", "g1", "g2") if _moved_before(log, b, start)]
            drift = {b: round(_drift_before(log, b, start), 4) for b in ("drone", "g1", "g2")}
        rospy.loginfo("check_start: start at %.3f s; first non-zero commands %s; moved before "
                      "the start: %s (drift %s m; limits %s m, drone %s m)", start, firsts,
                      moved, drift, MOVED, DRONE_HOLD)
        for body in ("g1", "g2"):
            # the step's own time (ControlStep), not when this node heard of it
            self.assertGreaterEqual(firsts[body], start, "{} commanded at {:.3f} s, before "
                                    "the start {:.3f} s".format(body, firsts[body], start))
        # The drone holds its start position until the start (small attitude commands that
        # keep it where it is): it must not move, like the robots.
        self.assertFalse(moved, "moved before the start: {}".format(moved))
        # Both robots' first commands are their first ticks at or after the start, one
        # control period apart unless a timer fires late on a busy machine (the pacing
        # lets the clock go on after 0.25 s of wall time without a command), so the bound
        # checked is loose (25 periods: without the barrier the skew is seconds) and the
        # measured skew is logged.
        skew = abs(firsts["g1"] - firsts["g2"])
        rospy.loginfo("check_start: first-command skew G1-G2 %.3f s (control period %.2f s)",
                      skew, DT)
        self.assertLess(skew, 25 * DT)
        if onset > 0:
            # A robot at 0.5 m/s moves MOVED in 10 ms, one or two control periods after its
            # first command reaches it. A robot whose link was down at the start moves only
            # when the link comes up: seconds later (the launch delays the bridge by
            # seconds of wall time). The bound lies between the two.
            latest = max(firsts["g1"], firsts["g2"])
            log.wait_for(lambda lg: rospy.get_time() >= latest + onset + 2.0, wall_timeout)
            with log.lock:
                onsets = {b: _motion_onset(log, b, firsts[b]) for b in ("g1", "g2")}
            rospy.loginfo("check_start: robots moving from %s (start %.3f s; first commands "
                          "%s)", onsets, start, {b: firsts[b] for b in ("g1", "g2")})
            for body, when in onsets.items():
                self.assertIsNotNone(when, "{} never moved after the start".format(body))
                self.assertLessEqual(when - firsts[body], onset,
                                     "{} started moving {:.3f} s after its first command: "
                                     "its commands did not reach it".format(
                                         body, when - firsts[body]))
        if stop_at > 0:
            self._stop_and_resume(log, start + stop_at, watchdog, hold, wall_timeout)
        self.assertTrue(log.wait_for(lambda lg: lg.held_after(start, hold) is not None,
                                     wall_timeout), "formation not reached")
        with log.lock:
            d12, when = log.min_distance("g1", "g2")
        rospy.loginfo("check_start: min centre distance G1-G2 %.3f m at %s s", d12, when)
        self.assertGreater(d12, 0.26, "G1 and G2 collided")

    def _stop_and_resume(self, log, when, watchdog, hold, wall_timeout):
        self.assertTrue(log.wait_for(lambda lg: rospy.get_time() >= when, wall_timeout))
        rospy.wait_for_service("/formation/stop", 10.0)
        answer = rospy.ServiceProxy("/formation/stop", Trigger)()
        stopped_at = rospy.get_time()
        self.assertTrue(answer.success, answer.message)
        settle = stopped_at + 3.0
        self.assertTrue(log.wait_for(lambda lg: rospy.get_time() >= settle + 2.0, wall_timeout))
        with log.lock:
            still = {b: log.still_since(b, stopped_at, settle + 2.0) for b in ("g1", "g2")}
            drone = [(s, x, y) for s, x, y in log.poses["drone"] if settle <= s < settle + 2.0]
        rospy.loginfo("check_start: stop at %.2f s; robots still from %s; drone moved %.3f m "
                      "in the 2 s after %.1f s", stopped_at, still,
                      math.hypot(drone[-1][1] - drone[0][1], drone[-1][2] - drone[0][2]),
                      settle)
        for body, since in still.items():
            self.assertIsNotNone(since, "{} never came to rest after the stop".format(body))
            # at rest within one watchdog period (plus a control period and pose sampling)
            self.assertLess(since - stopped_at, watchdog + 0.05,
                            "{} still moving {:.2f} s after the stop".format(body,
                                                                           since - stopped_at))
        drift = math.hypot(drone[-1][1] - drone[0][1], drone[-1][2] - drone[0][2])
        self.assertLess(drift, 0.05, "the drone did not hover after the stop")
        answer = rospy.ServiceProxy("/formation/start", Trigger)()
        self.assertTrue(answer.success, answer.message)
        resumed = rospy.get_time()
        self.assertTrue(log.wait_for(lambda lg: lg.held_after(resumed, hold) is not None,
                                     wall_timeout), "formation not reached after the resume")


if __name__ == "__main__":
    rostest.rosrun("airground_formation", "check_start", StartTest, sys.argv)
