"""The tcp_bridge node: robot commands from ROS topics onto the TCP links of docs/protocol.md."""

import threading

import rospy
from geometry_msgs.msg import Twist
from std_msgs.msg import Empty

from airground_formation.errors import ConfigError
from airground_formation.msg import AttitudeCommand, LinkStatus
from airground_formation.ros import params
from airground_formation.ros.subscriptions import WatchedSubscriber, watch_subscriptions
from airground_formation.station import protocol
from airground_formation.station.links import RobotLink
from airground_formation.validation import peer_address


def main() -> None:
    """Command topics in, protocol frames to the robots (or the stub) out, one TCP link per
    robot, reconnecting with back-off; /bridge/<body>/status (LinkStatus) at 2 Hz."""
    rospy.init_node("tcp_bridge")
    host, port = params.param("host", "127.0.0.1"), params.port("port", 7410)
    bodies = params.bodies(["drone", "g1", "g2"])
    # ~peers: {body: "host:port"} for robots on their own hosts (a lab); else host:port.
    peers = params.param("peers", {}) or {}
    if not isinstance(peers, dict):
        params.fatal(rospy.get_name(), ConfigError("~peers", "must be a mapping body: host:port, got "
                                             "{!r}".format(peers)))
    addresses = {}
    for body in bodies:
        try:
            addresses[body] = peer_address(peers.get(body, "{}:{}".format(host, port)),
                                           "~peers/" + body, host)
        except ConfigError as exc:
            params.fatal(rospy.get_name(), exc)
    backoff = (params.number("min_backoff", 0.1, positive=True),
               params.number("max_backoff", 2.0, positive=True))
    try:
        links = {b: RobotLink(b, addresses[b][0], addresses[b][1], min_backoff=backoff[0],
                              max_backoff=backoff[1]) for b in bodies}
    except ValueError as exc:
        params.fatal(rospy.get_name(), ConfigError("~min_backoff/~max_backoff", str(exc)))
    locks = {b: threading.Lock() for b in bodies}
    stop_drone = params.choice("stop_drone", "hover", ("hover", "land"))

    def on_state(gate):
        if gate.stopped:
            rospy.logwarn("tcp_bridge: emergency stop: robots held at zero%s",
                          ", drone landing" if stop_drone == "land" else "")
            if stop_drone == "land" and "drone" in links:
                with locks["drone"]:
                    links["drone"].send_mode(rospy.get_time(), protocol.DroneMode.LAND)
            send_stops()

    # The stop is the bridge's own: it holds every robot at zero whatever the controllers
    # (dead or alive) send, until the supervisor starts the run again.
    # the stop and the commands, connected again should rospy lose a publisher
    watched = []
    gate = params.start_gate(threading.Lock(), on_state, watched=watched)

    def send_stops():
        for body in bodies:
            if body != "drone":
                with locks[body]:
                    links[body].send_twist(rospy.get_time(), 0.0, 0.0)

    def twist_callback(body):
        def callback(msg):
            if gate.stopped:
                return
            with locks[body]:
                links[body].send_twist(rospy.get_time(), msg.linear.x, msg.angular.z)
        return callback

    def mode_callback(mode):
        def callback(_msg):
            with locks["drone"]:
                links["drone"].send_mode(rospy.get_time(), mode)
        return callback

    for body in bodies:
        if body == "drone":
            def on_attitude(msg):
                with locks["drone"]:
                    links["drone"].send_attitude(rospy.get_time(), msg.roll, msg.pitch)
            watched.append(WatchedSubscriber("/drone/cmd_attitude", AttitudeCommand,
                                             on_attitude, queue_size=1))
            for topic, mode in (("takeoff", protocol.DroneMode.TAKE_OFF),
                                ("land", protocol.DroneMode.LAND),
                                ("emergency", protocol.DroneMode.EMERGENCY)):
                watched.append(WatchedSubscriber("/drone/" + topic, Empty, mode_callback(mode),
                                                 queue_size=1))
        else:
            watched.append(WatchedSubscriber("/{}/cmd_vel".format(body), Twist,
                                             twist_callback(body), queue_size=1))
    watch_subscriptions(watched)
    status_pubs = {b: rospy.Publisher("/bridge/{}/status".format(b), LinkStatus, queue_size=1)
                   for b in bodies}
    was_connected = {b: False for b in bodies}

    def publish_status(body):
        link = links[body]
        msg = LinkStatus()
        msg.header.stamp = rospy.Time.now()
        msg.body, msg.peer = body, "{}:{}".format(*addresses[body])
        msg.connected = link.connected
        msg.reconnects = max(0, link.counters.connects - 1)
        msg.frames_sent = link.counters.frames_sent
        msg.send_failures = link.counters.send_failures
        msg.backoff = 0.0 if link.connected else link.backoff
        status_pubs[body].publish(msg)

    def poll(_event):
        if gate.stopped:
            send_stops()
        for body, link in links.items():
            with locks[body]:
                up = link.poll()
            if up != was_connected[body]:
                (rospy.loginfo if up else rospy.logwarn)("tcp_bridge: %s link %s", body,
                                                         "up" if up else "down")
                was_connected[body] = up
                publish_status(body)   # at once: the supervisor's start waits for it

    def status(_event):
        for body in links:
            publish_status(body)

    params.timer(0.05, poll)
    params.timer(0.5, status)

    def close_links():
        for body, link in links.items():
            with locks[body]:  # not while a poll is opening a socket
                link.close()

    rospy.on_shutdown(close_links)
    rospy.spin()
