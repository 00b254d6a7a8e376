"""What every node does around its topics: the end on a bad configuration, timers that
survive the shutdown, stamps and poses between messages and the library, the pose topics.
Topics follow design.md section 4."""

import rospy

from airground_formation.station.stamps import stamp_parts
from airground_formation.station.tracking import TrackedBody

#: A body's pose topic, as vrpn_client_ros names it.
POSE_TOPIC = "/vrpn_client_node/{}/pose"


def fatal(what: str, exc) -> None:
    """Log ``what: exc`` as fatal and end the node with exit status 2."""
    rospy.logfatal("%s: %s", what, exc)
    raise SystemExit(2)


def timer(period: float, callback) -> rospy.Timer:
    """A rospy.Timer whose callback may race the node's shutdown: a publish to a topic that
    shutdown has closed ends quietly instead of printing a traceback."""
    def guarded(event):
        try:
            callback(event)
        except rospy.ROSException:
            if not rospy.is_shutdown():
                raise
    return rospy.Timer(rospy.Duration(period), guarded)


def ros_time(seconds: float) -> rospy.Time:
    """``seconds`` as a rospy.Time rounded to the nanosecond (``rospy.Time.from_sec``
    truncates: station/stamps.py says why that matters)."""
    return rospy.Time(*stamp_parts(seconds))


def pose_tuple(msg):
    """(stamp, x, y, z, qx, qy, qz, qw) of a PoseStamped, as TrackedBody.update takes them."""
    p, q = msg.pose.position, msg.pose.orientation
    return (msg.header.stamp.to_sec(), p.x, p.y, p.z, q.x, q.y, q.z, q.w)


def tracker_callback(track: TrackedBody, lock):
    """A PoseStamped callback that feeds ``track`` under ``lock``."""
    def callback(msg):
        with lock:
            track.update(*pose_tuple(msg))
    return callback
