"""The drone_controller node: u_A = K_A z_A (24) at 1/dT on ``/drone/cmd_attitude``."""

import threading

import rospy
from geometry_msgs.msg import PoseStamped

from airground_formation.msg import AttitudeCommand
from airground_formation.ros import params
from airground_formation.station.controllers import DroneControllerCore


def main() -> None:
    """u_A = K_A z_A at 1/dt on /drone/cmd_attitude; level (0, 0) when the pose is stale."""
    rospy.init_node("drone_controller")
    try:
        scenario, gains = params.scenario_and_gains()
    except Exception as exc:  # a config error: say it and stop
        params.fatal("drone_controller", exc)
    core = DroneControllerCore(gains, scenario.target, params.pose_limits())
    lock = threading.Lock()
    pub = rospy.Publisher("/drone/cmd_attitude", AttitudeCommand, queue_size=1)
    rospy.Subscriber(params.param("pose_topic", params.POSE_TOPIC.format("drone")), PoseStamped,
                     params.tracker_callback(core.drone, lock), queue_size=1)

    def tick(_event):
        with lock:
            phi, theta, ok = core.step(rospy.get_time())
        if not ok:
            rospy.logwarn_throttle(2.0, "drone_controller: drone pose stale, holding level")
        msg = AttitudeCommand()
        msg.header.stamp = rospy.Time.now()
        msg.header.frame_id = "flair"
        msg.roll, msg.pitch = phi, theta
        pub.publish(msg)

    params.timer(gains.model.dt, tick)
    rospy.spin()
