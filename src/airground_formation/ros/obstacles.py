"""The obstacles node: the scenario's cones and the jammer's mocap pose on ``/obstacles``."""

import threading

import rospy
from geometry_msgs.msg import Point, PoseStamped

from airground_formation.msg import ObstacleArray
from airground_formation.ros import params
from airground_formation.ros.wiring import POSE_TOPIC, fatal, timer, tracker_callback
from airground_formation.ros.subscriptions import WatchedSubscriber, watch_subscriptions
from airground_formation.station.tracking import TrackedBody
from airground_formation.study.scenario import load_scenario


def main() -> None:
    """Static cones of the scenario and the jammer's mocap pose as one /obstacles topic."""
    rospy.init_node("obstacles")
    try:
        scenario = load_scenario(params.param("scenario", "triangle_top"))
    except Exception as exc:
        fatal("obstacles", exc)
    cone_radius = params.number("cone_radius", scenario.obstacle_radius, nonnegative=True)
    jammer_radius = params.number("jammer_radius", 0.13, nonnegative=True)
    jammer = TrackedBody(params.pose_limits().for_body("jammer"))
    lock = threading.Lock()
    # the guard's jammer entry: connected again should rospy lose the publisher
    watch_subscriptions([WatchedSubscriber(
        params.param("jammer_topic", POSE_TOPIC.format("jammer")), PoseStamped,
        tracker_callback(jammer, lock), queue_size=1)])
    pub = rospy.Publisher("/obstacles", ObstacleArray, queue_size=1)

    def tick(_event):
        msg = ObstacleArray()
        msg.header.stamp = rospy.Time.now()
        msg.header.frame_id = "world"
        for x, y in scenario.obstacles:
            msg.positions.append(Point(x=x, y=y, z=0.0))
            msg.radii.append(cone_radius)
            msg.dynamic.append(False)
        with lock:
            fresh = not jammer.stale(rospy.get_time())
            last = jammer.last
        if fresh:
            msg.positions.append(Point(x=last.x, y=last.y, z=0.0))
            msg.radii.append(jammer_radius)
            msg.dynamic.append(True)
        pub.publish(msg)

    timer(0.05, tick)
    rospy.spin()
