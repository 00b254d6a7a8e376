"""The ground_controller node (g1 or g2): the FL law (2), (24) with the APF (26)-(28)
on ``/<role>/cmd_vel``.

``~trigger``: ``timer`` (default) steps at each tick of the 1/dT timer; ``pose`` once the
own and the reference pose are both stamped at or after the next period boundary, the
timer its watchdog
(station.controllers.StepSchedule). ``~publish_steps`` (default false): a ControlStep per
step on ``/<role>/control_step``."""

import threading
import time

import rospy
from geometry_msgs.msg import PoseStamped, Twist
from std_msgs.msg import Bool

from airground_formation.core.control import GroundLimits
from airground_formation.msg import ObstacleArray
from airground_formation.ros import params
from airground_formation.ros.subscriptions import WatchedSubscriber, watch_subscriptions
from airground_formation.station.controllers import GroundControllerCore, GuardSettings


def main() -> None:
    """One unicycle (~role g1 or g2) at 1/dt on /<role>/cmd_vel; zero when an input is
    stale, before the supervisor's start and after an emergency stop. With ~guard the
    command passes the collision guard (station.controllers.GroundControllerCore)."""
    rospy.init_node("ground_controller")
    role = params.param("role", "g1")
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
        settings = None
        if params.param("guard", False):
            settings = GuardSettings(
                d_safe=params.number("d_safe", 0.13, positive=True),
                cone_radius=params.number("cone_radius", scenario.obstacle_radius,
                                          nonnegative=True),
                jammer_radius=params.number("jammer_radius", 0.13, nonnegative=True))
        core = GroundControllerCore(role, gains, scenario.target, limits, params.pose_limits(),
                                    apf_enabled=mode != "no_apf", guard_settings=settings)
        core.set_obstacles(scenario.obstacles, 0.0, static=True)  # cones: from the scenario
    except Exception as exc:
        params.fatal("ground_controller", exc)
    lock = threading.Lock()
    reference = "drone" if role == "g1" else "g1"
    # queue 10: every subscriber (the bridge, a recorder, rostopic) gets every command
    pub = rospy.Publisher("/{}/cmd_vel".format(role), Twist, queue_size=10)
    # ~trigger: timer (default) steps at each tick; pose once the own and reference poses
    # are past the next period boundary, the timer its watchdog (StepSchedule)
    schedule = params.schedule(gains.model.dt)
    report = params.step_reporter(role)   # ~publish_steps: /<role>/control_step

    def pose_callback(track):
        if schedule.trigger == "timer":
            return params.tracker_callback(track, lock)

        def on_pose(msg):   # a step once own and reference pose are past the boundary
            with lock:
                sample = track.update(*params.pose_tuple(msg))
                own, ref = core.own.last, core.reference.last
                go = (sample is not None and own is not None and ref is not None
                      and schedule.on_pose(min(own.stamp, ref.stamp), rospy.get_time()))
            if go:
                step("pose")
        return on_pose

    # every input, connected again should rospy lose a publisher (watch_subscriptions)
    watched = []
    guard_pub = None
    if settings is not None:   # the guard keeps the other robot's centre at its limit
        # True at each tick where the guard changed the command (bags: analyze's
        # guard_active_s)
        guard_pub = rospy.Publisher("/{}/guard".format(role), Bool, queue_size=10)
        other = "g2" if role == "g1" else "g1"
        watched.append(WatchedSubscriber(params.POSE_TOPIC.format(other), PoseStamped,
                                         params.tracker_callback(core.other, lock)))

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

    gate = params.start_gate(lock, watched=watched)
    ready = params.readiness_reporter(role)

    def step(trigger):
        now = rospy.get_time()
        wall = time.time()
        with lock:
            fresh = core.inputs_ready(now)
            # zero until the supervisor's start, and after an emergency stop
            t0, c0 = time.perf_counter(), time.thread_time()
            v, w, ok = core.step(now) if gate.running(now) else (0.0, 0.0, True)
            compute = (time.perf_counter() - t0, time.thread_time() - c0)
            used = (core.own.last, core.reference.last)
        if not ok:
            rospy.logwarn_throttle(2.0, "%s: input pose stale, stopping", role)
        elif settings is not None and not core.guard_feasible:
            rospy.logwarn_throttle(1.0, "%s: guard: no safe command, stopping", role)
        elif settings is not None and core.guard_active:
            rospy.loginfo_throttle(2.0, "%s: guard changed the command", role)
        msg = Twist()
        msg.linear.x, msg.angular.z = v, w
        pub.publish(msg)
        if guard_pub is not None:
            guard_pub.publish(Bool(data=ok and core.guard_active))
        if report is not None:
            report(used[0], used[1], now, wall, compute, (v, w), ok and gate.running(now),
                   trigger)
        ready(fresh and gate.ready_to_start)

    def tick(_event):
        with lock:
            trigger = schedule.on_tick(rospy.get_time())
        if trigger is not None:
            step(trigger)

    # the poses last: a pose-triggered step may come at once
    watched.append(WatchedSubscriber(params.POSE_TOPIC.format(role), PoseStamped,
                                     pose_callback(core.own), queue_size=1))
    watched.append(WatchedSubscriber(params.POSE_TOPIC.format(reference), PoseStamped,
                                     pose_callback(core.reference), queue_size=1))
    watch_subscriptions(watched)
    params.timer(gains.model.dt, tick)
    rospy.spin()
