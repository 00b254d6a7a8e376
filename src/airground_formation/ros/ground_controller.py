"""The ground_controller node (g1 or g2): the FL law (2), (24) with the APF (26)-(28)
on ``/<role>/cmd_vel``.

``~trigger``: ``timer`` (default) steps at each tick of the 1/dT timer; ``pose`` once the
own and the reference pose are both stamped at or after the next period boundary, the
timer its watchdog
(station.schedule.StepSchedule). ``~publish_steps`` (default false): a ControlStep per
step on ``/<role>/control_step``."""

import threading

import rospy
from geometry_msgs.msg import PoseStamped, Twist
from std_msgs.msg import Bool

from airground_formation.core.avoidance import check_formation, formation_pairs
from airground_formation.core.control import GroundLimits
from airground_formation.core.guard import delay_clearance
from airground_formation.latency import latency_of
from airground_formation.msg import ObstacleArray
from airground_formation.ros import params
from airground_formation.ros.controller_loop import ControllerAgent, ControllerLoop
from airground_formation.ros.start_stop import start_gate
from airground_formation.ros.subscriptions import WatchedSubscriber
from airground_formation.ros.wiring import POSE_TOPIC, fatal, tracker_callback
from airground_formation.station.ground_control import (LIVE_CLEARANCE, GroundControllerCore,
                                                        GuardSettings)


class GroundAgent(ControllerAgent):
    """One ground robot's part of the loop: GroundControllerCore's step (zero until the
    supervisor's start, and after an emergency stop), a Twist, and with the guard a Bool
    on /<role>/guard."""

    def __init__(self, core: GroundControllerCore, gate, pub, guard_pub=None) -> None:
        self.core, self.gate, self.pub, self.guard_pub = core, gate, pub, guard_pub

    def inputs_ready(self, now):
        return self.core.inputs_ready(now)

    def step(self, now):
        # zero until the supervisor's start, and after an emergency stop
        v, w, ok = self.core.step(now) if self.gate.running(now) else (0.0, 0.0, True)
        return (v, w), ok

    def samples(self):
        return self.core.own.last, self.core.reference.last

    def publish(self, command, ok, _status, now):
        core, role = self.core, self.core.role
        if not ok:
            rospy.logwarn_throttle(2.0, "%s: input pose stale (or, with the guard, the other "
                                   "robot not seen yet), stopping", role)
        elif core.guard is not None and not core.guard_feasible:
            rospy.logwarn_throttle(1.0, "%s: guard: no safe command, %s", role,
                                   "backing out or turning" if core.guard.avoidance == "safe"
                                   else "stopping")
        elif core.guard is not None and core.guard_active:
            rospy.loginfo_throttle(2.0, "%s: guard changed the command", role)
        msg = Twist()
        msg.linear.x, msg.angular.z = command
        self.pub.publish(msg)
        if self.guard_pub is not None:
            self.guard_pub.publish(Bool(data=ok and core.guard_active))
        return ok and self.gate.running(now)


def controller(role):
    """(GroundControllerCore, dt) from the node's parameters: the scenario's target and
    cones, ~v_max, ~omega_max, ~k_rep, ~d_rep, ~mass, ~mode, ~avoidance, ~d_safe,
    ~command_latency, and with ~guard ~cone_radius, ~jammer_radius; a bad value, or a
    formation below the feasible spacing (core/avoidance.py), ends the node naming it."""
    try:
        scenario, gains = params.scenario_and_gains()
        limits = GroundLimits(r=gains.model.r, v_max=params.number("v_max", 0.5, positive=True),
                              omega_max=params.number("omega_max", 0.5, positive=True),
                              k_rep=params.number("k_rep", 700.0, nonnegative=True),
                              d_rep=params.number("d_rep", 5.0 * gains.model.r, positive=True),
                              mass=params.number("mass", 1.4, positive=True))
        mode = params.param("mode", "ideal")
        if mode not in ("ideal", "no_apf"):
            raise ValueError("~mode must be ideal or no_apf, got {!r}".format(mode))
        if role not in ("g1", "g2"):
            raise ValueError("~role must be g1 or g2, got {!r}".format(role))
        # ~avoidance: paper or safe (core/avoidance.py); empty: the scenario's
        avoidance_mode = params.param("avoidance", "") or scenario.avoidance
        d_safe = params.number("d_safe", 0.13, positive=True)
        guard_on = params.param("guard", False)
        # ~command_latency: the command link's delay the guard allows for (S or BODY=S,...,
        # as the stub's --command-latency; the robots' larger one counts)
        bodies = ("drone", "g1", "g2") + (("jammer",) if scenario.jammer_start else ())
        latency_text = str(params.param("command_latency", "0"))
        latency = max(latency_of(latency_text, body, bodies, scenario.name)
                      for body in ("g1", "g2"))
        link = delay_clearance(limits.v_max, latency) if guard_on else 0.0
        check_formation(formation_pairs(scenario.target[4:6]), d_safe, gains.model.r,
                        scenario.source, link_clearance=link)
        settings = None
        if avoidance_mode == "safe" and not guard_on:
            raise ValueError("~guard must be true with ~avoidance safe (its reciprocal guard "
                             "is what keeps the robots apart), got false")
        if guard_on:
            settings = GuardSettings(
                d_safe=d_safe,
                cone_radius=params.number("cone_radius", scenario.obstacle_radius,
                                          nonnegative=True),
                jammer_radius=params.number("jammer_radius", 0.13, nonnegative=True),
                clearance=LIVE_CLEARANCE + link, avoidance_mode=avoidance_mode)
        core = GroundControllerCore(role, gains, scenario.target, limits, params.pose_limits(),
                                    apf_enabled=mode != "no_apf", guard_settings=settings)
        core.set_obstacles(scenario.obstacles, 0.0, static=True)  # cones: from the scenario
    except Exception as exc:
        fatal("ground_controller", exc)
    return core, gains.model.dt


def subscribe_inputs(core: GroundControllerCore, lock):
    """The inputs besides the poses the law steps on: the dynamic obstacles, the monitor's
    halt and, with the guard, the other robot's pose. Returns their WatchedSubscribers."""
    role = core.role
    watched = []
    if core.guard is not None:   # the guard keeps the other robot's centre at its limit
        other = "g2" if role == "g1" else "g1"
        watched.append(WatchedSubscriber(POSE_TOPIC.format(other), PoseStamped,
                                         tracker_callback(core.other, lock)))

    def on_obstacles(msg):
        # static cones come from the scenario itself, so a late obstacles node cannot hide them
        dynamic = [(p.x, p.y) for p, d in zip(msg.positions, msg.dynamic) if d]
        with lock:
            core.set_obstacles(dynamic, msg.header.stamp.to_sec(), static=False)

    def on_halt(msg):
        if msg.data and not core.halted:
            rospy.logwarn("%s: halted by the formation monitor (collision, mode no_apf)", role)
        with lock:
            core.halted = core.halted or msg.data

    watched.append(WatchedSubscriber("/obstacles", ObstacleArray, on_obstacles, queue_size=1))
    watched.append(WatchedSubscriber("/formation/halt", Bool, on_halt, queue_size=1))
    return watched


def main() -> None:
    """One unicycle (~role g1 or g2) at 1/dt on /<role>/cmd_vel; zero when an input is
    stale, before the supervisor's start and after an emergency stop. With ~guard the
    command passes the collision guard (station.ground_control.GroundControllerCore)."""
    rospy.init_node("ground_controller")
    role = params.param("role", "g1")
    core, dt = controller(role)
    lock = threading.Lock()
    reference = "drone" if role == "g1" else "g1"
    # queue 10: every subscriber (the bridge, a recorder, rostopic) gets every command
    pub = rospy.Publisher("/{}/cmd_vel".format(role), Twist, queue_size=10)
    loop = ControllerLoop(role, dt, lock)   # ~trigger, ~publish_steps
    guard_pub = None
    if core.guard is not None:
        # True at each tick where the guard changed the command (bags: analyze's
        # guard_active_s)
        guard_pub = rospy.Publisher("/{}/guard".format(role), Bool, queue_size=10)
    # every input, connected again should rospy lose a publisher (watch_subscriptions)
    watched = subscribe_inputs(core, lock)
    gate = start_gate(lock, watched=watched)
    poses = [(POSE_TOPIC.format(role), core.own, 1), (POSE_TOPIC.format(reference),
                                                       core.reference, 1)]
    loop.start(GroundAgent(core, gate, pub, guard_pub), gate, poses, watched)
    rospy.spin()
