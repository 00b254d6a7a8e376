"""The jammer_script node: the scripted jammer (jammer.path legs) on ``/jammer/cmd_vel``."""

import threading

import rospy
from geometry_msgs.msg import PoseStamped, Twist

from airground_formation.jammer.script import JammerLimits, JammerScript
from airground_formation.ros import params
from airground_formation.ros.start_stop import start_gate
from airground_formation.ros.wiring import POSE_TOPIC, fatal, timer, tracker_callback
from airground_formation.station.tracking import TrackedBody
from airground_formation.study.scenario import load_scenario


def main() -> None:
    """The scenario's scripted jammer (``jammer.path``, :mod:`jammer`) on /jammer/cmd_vel
    at ~rate Hz, from the mocap poses. Time 0 is the start of the run as the formation
    monitor counts it: the supervisor's start time. Zero before it, after an emergency
    stop, while the jammer's pose is stale, outside the legs, and once the last goal is
    reached."""
    rospy.init_node("jammer_script")
    try:
        scenario = load_scenario(params.param("scenario", "jammer"))
        if not scenario.jammer_path:
            raise ValueError("scenario {!r} has no jammer.path".format(scenario.name))
        script = JammerScript(scenario.jammer_path, JammerLimits(
            r=params.number("r", 0.1, positive=True), gain=params.number("gain", 1.0, positive=True),
            v_max=params.number("v_max", 0.5, positive=True), omega_max=params.number("omega_max", 0.5, positive=True)))
        rate = params.number("rate", 50.0, positive=True)
    except Exception as exc:
        fatal("jammer_script", exc)
    lock = threading.Lock()
    tracks = {b: TrackedBody(params.pose_limits().for_body(b), track_velocity=False)
              for b in ("jammer", "drone", "g1", "g2")}
    for body, track in tracks.items():
        rospy.Subscriber(POSE_TOPIC.format(body), PoseStamped, tracker_callback(track, lock),
                         queue_size=1)
    pub = rospy.Publisher(params.param("topic", "/jammer/cmd_vel"), Twist, queue_size=1)
    state = {"leg": None}
    gate = start_gate(lock)

    def tick(_event):
        now = rospy.get_time()
        with lock:
            fresh = {b: t.last for b, t in tracks.items() if not t.stale(now)}
            t0 = gate.start_time
            moving = gate.running(now)
        cmd = Twist()
        if "jammer" not in fresh:
            rospy.logwarn_throttle(2.0, "jammer_script: jammer pose stale, standing still")
        elif moving and t0 is not None:
            t = now - t0
            leg = script.leg(t)
            if leg is not state["leg"]:
                state["leg"] = leg
                rospy.loginfo("jammer_script: %.1f s: %s", t, leg)
            j = fresh.pop("jammer")
            cmd.linear.x, cmd.angular.z = script.command(
                t, (j.x, j.y, j.yaw), {b: (s.x, s.y) for b, s in fresh.items()})
        pub.publish(cmd)

    timer(1.0 / rate, tick)
    rospy.spin()
