"""Shared recording for the fault rostests (check_*.py import it from their own folder):
every pose, command and formation sample of the live graph, stamped with the test's
clock (the stub's simulated time), and helpers that read the records."""

import math
import threading
import time

import rospy
from geometry_msgs.msg import PoseStamped, Twist

from airground_formation.msg import AttitudeCommand, ControlStep, FormationError
from airground_formation.study.scenario import load_scenario, with_avoidance

BODIES = ("drone", "g1", "g2")
G = 9.81


def live_scenario(name):
    """The scenario in the avoidance mode the controllers run (their ~avoidance, set by
    sim.launch's avoidance:=; empty: the scenario's own), for the offline comparison."""
    scenario = load_scenario(name)
    mode = rospy.get_param("/g1_controller/avoidance", "") or scenario.avoidance
    return with_avoidance(scenario, mode)


def live_offline_setup(name):
    """(scenario, setup, command delay, gains) of the offline run a live one is compared
    with: the controllers' avoidance mode (live_scenario) and gains (their ~gains, sim.launch's
    gains:=; None: the scenario's), and the checker's ~delay_steps (D or AGENT=D,..., as
    simulate --delay-steps; 0 by default), left for the caller to apply."""
    from airground_formation.cli.simulate import parse_delay_steps
    from airground_formation.study.simulation import make_setup
    scenario = live_scenario(name)
    delay = parse_delay_steps(str(rospy.get_param("~delay_steps", 0)))
    gains = rospy.get_param("/g1_controller/gains", "") or None
    return scenario, make_setup(scenario, "ideal", gains_path=gains), delay, gains


def velocity_of(poses, t0, t1):
    """Least-squares velocity of the poses (stamp, x, y) in [t0, t1), or None."""
    rows = [(s, x, y) for s, x, y in poses if t0 <= s < t1]
    if len(rows) < 3:
        return None
    n = float(len(rows))
    ts = sum(r[0] for r in rows) / n
    den = sum((r[0] - ts) ** 2 for r in rows)
    return tuple(sum((r[0] - ts) * r[i] for r in rows) / den for i in (1, 2))


class FleetLog:
    """Subscribes to the poses, the commands and /formation/error and keeps them all."""

    def __init__(self, bodies=BODIES, steps=False):
        """``steps``: the ground robots' commands from their controllers' ControlStep
        (/<body>/control_step, the launch's publish_steps:=true), timed by the step's own
        simulated time, instead of the cmd_vel Twists timed by their receipt here (which a
        busy machine delays: this node is not paced)."""
        self.lock = threading.Lock()
        self.poses = {b: [] for b in bodies}      # (stamp, x, y)
        # (time, a, b): v, w on receipt here (or at the step, with steps), or roll, pitch
        # at the controller's stamp
        self.cmds = {b: [] for b in bodies}
        self.errors = []                          # (stamp, held_for, t_bar)
        for body in bodies:
            rospy.Subscriber("/vrpn_client_node/{}/pose".format(body), PoseStamped,
                             self._on_pose(body), queue_size=200)
            if body == "drone":
                rospy.Subscriber("/drone/cmd_attitude", AttitudeCommand, self._on_attitude,
                                 queue_size=200)
            elif steps:
                rospy.Subscriber("/{}/control_step".format(body), ControlStep,
                                 self._on_step(body), queue_size=200)
            else:
                rospy.Subscriber("/{}/cmd_vel".format(body), Twist, self._on_twist(body),
                                 queue_size=200)
        rospy.Subscriber("/formation/error", FormationError, self._on_error, queue_size=200)

    def _on_pose(self, body):
        def callback(msg):
            p = msg.pose.position
            with self.lock:
                self.poses[body].append((msg.header.stamp.to_sec(), p.x, p.y))
        return callback

    def _on_attitude(self, msg):
        with self.lock:
            self.cmds["drone"].append((msg.header.stamp.to_sec(), msg.roll, msg.pitch))

    def _on_step(self, body):
        def callback(msg):
            if len(msg.command) == 2:
                with self.lock:
                    self.cmds[body].append((msg.step_time, msg.command[0], msg.command[1]))
        return callback

    def _on_twist(self, body):
        def callback(msg):
            now = rospy.get_time()
            if now <= 0.0:
                # this node has no /clock message yet: its time reads 0, which is not when
                # the command came (a CI run recorded a late controller's first command
                # "at 0.00 s", before everything): such a command is not recorded
                return
            with self.lock:
                self.cmds[body].append((now, msg.linear.x, msg.angular.z))
        return callback

    def _on_error(self, msg):
        with self.lock:
            self.errors.append((msg.header.stamp.to_sec(), msg.held_for, msg.t_bar))

    # --- waiting ----------------------------------------------------------------------
    def wait_for(self, condition, wall_timeout):
        """Poll ``condition(self)`` (under the lock) until true or the wall deadline."""
        deadline = time.monotonic() + wall_timeout
        while time.monotonic() < deadline and not rospy.is_shutdown():
            with self.lock:
                if condition(self):
                    return True
            time.sleep(0.05)
        with self.lock:
            return bool(condition(self))

    def held_after(self, t, hold):
        """The first stamp after ``t`` at which the formation had held ``hold`` s, or None."""
        return next((s for s, held, _ in self.errors if s > t and held >= hold), None)

    # --- reading ----------------------------------------------------------------------
    def last_pose_before(self, body, t):
        stamps = [s for s, _, _ in self.poses[body] if s < t]
        return max(stamps) if stamps else None

    def first_zero_command(self, body, after):
        """Time of the first all-zero command after ``after``, or None."""
        return next((t for t, a, b in self.cmds[body] if t >= after and a == 0.0 and b == 0.0),
                    None)

    def stopped_since(self, body, t0, t1):
        """Time of the first command in [t0, t1) from which every command up to t1
        is all-zero (the robot stopped and stayed stopped), or None when the last command
        before t1 moved it or there is none."""
        stopped = None
        for t, a, b in self.commands(body, t0, t1):
            if a == 0.0 and b == 0.0:
                stopped = t if stopped is None else stopped
            else:
                stopped = None
        return stopped

    def commands(self, body, t0, t1):
        return [(t, a, b) for t, a, b in self.cmds[body] if t0 <= t < t1]

    def still_since(self, body, t0, t1, tolerance=0.003, min_still=0.1):
        """The earliest stamp in [t0, t1) from which the body's pose stays within
        ``tolerance`` m of its last pose in the window (it has stopped), or None when it
        was not still for at least ``min_still`` s before t1 (it never stopped)."""
        poses = [(s, x, y) for s, x, y in self.poses[body] if t0 <= s < t1]
        if not poses:
            return None
        still = poses[-1]
        for s, x, y in reversed(poses):
            if math.hypot(x - poses[-1][1], y - poses[-1][2]) > tolerance:
                break
            still = (s, x, y)
        return still[0] if poses[-1][0] - still[0] >= min_still else None

    def min_distance(self, a, b, t0=-math.inf, t1=math.inf):
        """(distance, stamp): the closest two bodies came, over poses of the same mocap
        sample (equal stamps), so that a late callback cannot fake a near miss; (inf, None)
        without common samples."""
        other = {round(s, 4): (x, y) for s, x, y in self.poses[b] if t0 <= s < t1}
        best = (math.inf, None)
        for s, x, y in self.poses[a]:
            q = other.get(round(s, 4))
            if q is not None and t0 <= s < t1:
                d = math.hypot(x - q[0], y - q[1])
                if d < best[0]:
                    best = (d, s)
        return best

    def drone_hovered(self, start, end, t_from):
        """(ok, text): while the drone's pose was unusable in [start, end), it hovered:
        every attitude commanded from ``t_from`` on (AttitudeCommand stamps) accelerates
        it ((g roll, -g pitch) in the world frame, model (5)) against the velocity it had
        before ``start`` or not at all (braking, then level), and it crossed the window no
        faster than it went before the hover began: its mean velocity from its last pose
        before ``start`` to its first after ``end`` (the window's alone, not the
        controller's answer to the poses that came back) at most its fastest before
        ``t_from``, plus what the last command before it adds in 0.1 s (the attitude loop's
        lag and the command's delivery), plus 0.02 m/s. Its velocity until ``t_from`` is
        the one measured before ``start`` carried on by the commands: until the
        pose is stale the law flies on, and a drone that enters the window accelerating
        (seen: at 0.004 m/s, turning round) leaves its first 0.1 s faster."""
        before = velocity_of(self.poses["drone"], start - 0.3, start)
        p0 = [p for p in self.poses["drone"] if p[0] < start]
        p1 = [p for p in self.poses["drone"] if p[0] >= end]
        during = self.commands("drone", t_from, end - 0.1)
        fit = [p[0] for p in p0 if p[0] >= start - 0.3]
        if not (before and p0 and p1 and during and fit):
            return False, "no drone poses or commands around [{}, {})".format(start, end)
        (s0, x0, y0), (s1, x1, y1) = p0[-1], p1[0]
        along = max(G * roll * before[0] - G * pitch * before[1] for _, roll, pitch in during)
        # the velocity measured is the one at the middle of its fit window; the commands
        # (piecewise constant from their stamps) carry it on to t_from
        t = sum(fit) / len(fit)
        cmds = sorted(self.cmds["drone"])
        roll, pitch = next(((r, q) for s, r, q in reversed(cmds) if s <= t), (0.0, 0.0))
        vx, vy = before
        fastest = math.hypot(vx, vy)   # speed is linear between commands: the fastest is
        for s, r, q in [c for c in cmds if t < c[0] < t_from] + [(t_from, None, None)]:
            vx, vy = vx + G * roll * (s - t), vy - G * pitch * (s - t)
            fastest = max(fastest, math.hypot(vx, vy))   # at a command's stamp
            t = s
            if r is not None:
                roll, pitch = r, q
        v0, v_hover = math.hypot(*before), math.hypot(vx, vy)
        lag = 0.1 * G * math.hypot(roll, pitch)
        across = math.hypot(x1 - x0, y1 - y0) / (s1 - s0)
        text = ("drone entered [{}, {}) at {:.3f} m/s, was at {:.3f} m/s when the hover began "
                "(at most {:.3f} before it, +{:.3f} for the lag) and crossed the window at "
                "{:.3f} m/s".format(start, end, v0, v_hover, fastest, lag, across))
        if along > 1e-9:
            return False, text + ", accelerated along its velocity"
        # from t_from on it only brakes or levels: nowhere in the window faster than it
        # was before that (and the lag), so neither on the mean
        return across <= fastest + lag + 0.02, text

    def moved(self, body, t0, t1):
        """Largest distance from its pose at t0 the body reached in [t0, t1)."""
        poses = [(x, y) for s, x, y in self.poses[body] if t0 <= s < t1]
        if not poses:
            return 0.0
        return max(math.hypot(x - poses[0][0], y - poses[0][1]) for x, y in poses)
