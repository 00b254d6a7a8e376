"""The drone_controller node: u_A = K_A z_A (24) at 1/dT on ``/drone/cmd_attitude``.

With a gains file that carries K_I (``gains --integral``; ``~gains``, sim.launch's
``gains:=FILE``), the PI law u_A = K_A z_A + K_I z_I of the offline study, clipped to
``~tilt_limit`` (rad, default 0.35, the inner loop's) with anti-windup; its integrals
restart at each start and emergency stop (DroneControllerCore).

Before the supervisor's start, and after an emergency stop, the same law holds the
drone where it was (its start position; where the stop found it): a hover that brakes.

``~trigger``: ``timer`` (default) steps at each tick of the 1/dT timer, with the newest
pose; ``pose`` steps on the first pose at or after each period boundary, the timer its
watchdog (station.controllers.StepSchedule; docs/protocol.md, "The loop's latency").
``~publish_steps`` (default false): a ControlStep per step on ``/drone/control_step``
(the pose stamp it used, the command, the law's compute time).
"""

import threading
import time

import rospy
from geometry_msgs.msg import PoseStamped

from airground_formation.msg import AttitudeCommand
from airground_formation.ros import params
from airground_formation.ros.subscriptions import WatchedSubscriber, watch_subscriptions
from airground_formation.station.controllers import GatedDroneController


def main() -> None:
    """u_A = K_A z_A at 1/dt on /drone/cmd_attitude; when the pose is stale, a hover
    (braking to zero velocity, then level: DroneControllerCore)."""
    rospy.init_node("drone_controller")
    try:
        scenario, gains = params.scenario_and_gains()
    except Exception as exc:  # a config error: say it and stop
        params.fatal("drone_controller", exc)
    tilt_limit = None
    if gains.has_integral:
        tilt_limit = params.number("tilt_limit", 0.35, positive=True)
        rospy.loginfo("drone_controller: PI law, K_I = %s, tilt limit %.3f rad",
                      gains.integral_gain.tolist(), tilt_limit)
    ctl = GatedDroneController(gains, scenario.target, params.pose_limits(),
                               tilt_limit=tilt_limit)
    lock = threading.Lock()
    # queue 10: every subscriber (the bridge, a recorder, rostopic) gets every command
    pub = rospy.Publisher("/drone/cmd_attitude", AttitudeCommand, queue_size=10)
    # ~trigger: timer (default) steps at each tick; pose steps on the first pose at or
    # after each period boundary, the timer its watchdog (StepSchedule)
    schedule = params.schedule(gains.model.dt)
    report = params.step_reporter("drone")   # ~publish_steps: /drone/control_step

    def on_pose(msg):
        with lock:
            sample = ctl.drone.update(*params.pose_tuple(msg))
            go = sample is not None and schedule.on_pose(sample.stamp, rospy.get_time())
        if go:
            step("pose")

    watched = []   # connected again should rospy lose a publisher (watch_subscriptions)
    gate = params.start_gate(lock, lambda _gate: ctl.state_changed(), watched=watched)
    ready = params.readiness_reporter("drone")

    def step(trigger):
        now = rospy.get_time()
        wall = time.time()
        with lock:
            fresh = not ctl.drone.stale(now)
            t0, c0 = time.perf_counter(), time.thread_time()
            phi, theta, ok = ctl.step(now, gate)
            compute = (time.perf_counter() - t0, time.thread_time() - c0)
            hold = ctl.active(now, gate).hold
            used = ctl.drone.last
        if not ok:
            rospy.logwarn_throttle(2.0, "drone_controller: drone pose stale, %s",
                                   "braking to a stop" if hold == "brake" else "holding level")
        msg = AttitudeCommand()
        msg.header.stamp = rospy.Time.now()
        msg.header.frame_id = "flair"
        msg.roll, msg.pitch = phi, theta
        pub.publish(msg)
        if report is not None:
            report(used, used, now, wall, compute, (phi, theta), ok, trigger)
        ready(fresh and gate.ready_to_start)

    def tick(_event):
        with lock:
            trigger = schedule.on_tick(rospy.get_time())
        if trigger is not None:
            step(trigger)

    # the pose last: a pose-triggered step may come at once
    watched.append(WatchedSubscriber(
        params.param("pose_topic", params.POSE_TOPIC.format("drone")), PoseStamped,
        params.tracker_callback(ctl.drone, lock) if schedule.trigger == "timer" else on_pose))
    watch_subscriptions(watched)
    params.timer(gains.model.dt, tick)
    rospy.spin()
