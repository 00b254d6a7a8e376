"""The tcp_bridge node: robot commands from ROS topics onto the TCP links of docs/protocol.md."""

import threading

import rospy
from geometry_msgs.msg import Twist
from std_msgs.msg import Empty

from airground_formation.errors import ConfigError
from airground_formation.msg import AttitudeCommand, LinkStatus
from airground_formation.ros import params
from airground_formation.ros.start_stop import start_gate
from airground_formation.ros.subscriptions import WatchedSubscriber, watch_subscriptions
from airground_formation.ros.wiring import fatal, timer
from airground_formation.errors import AirGroundError
from airground_formation.station import protocol
from airground_formation.station import signing
from airground_formation.station.links import RobotLink
from airground_formation.validation import peer_address


def peer_addresses(bodies, host, port):
    """{body: (host, port)}: ~peers ({body: "host:port"}, for robots on their own hosts, a
    lab), else ``host:port`` for every body; a bad value ends the node naming it."""
    peers = params.param("peers", {}) or {}
    if not isinstance(peers, dict):
        fatal(rospy.get_name(), ConfigError("~peers", "must be a mapping body: host:port, got "
                                            "{!r}".format(peers)))
    addresses = {}
    for body in bodies:
        try:
            addresses[body] = peer_address(peers.get(body, "{}:{}".format(host, port)),
                                           "~peers/" + body, host)
        except ConfigError as exc:
            fatal(rospy.get_name(), exc)
    return addresses


def link_auth():
    """The links' signing (:class:`~airground_formation.station.signing.Auth`) of
    ~key_file (a path) and ~insecure (a bool). A bridge given neither ends, as on a bad
    parameter, with an error that names the two; a key file that cannot be used ends it
    naming the file and why (its mode, its content); ~insecure without a key: unsigned
    links, with a warning."""
    path = params.param("key_file", "") or ""
    insecure = params.param("insecure", False)
    if not isinstance(insecure, bool):
        fatal(rospy.get_name(), ConfigError("~insecure", "must be true or false, got {!r}".format(
            insecure)))
    try:
        auth = signing.auth_from(path, insecure, key_option="~key_file",
                                 insecure_option="~insecure")
    except signing.MissingKeyError as exc:
        fatal(rospy.get_name(), "{} (sim.launch, lab.launch: key_file:=FILE, or "
              "insecure:=true)".format(exc))
    except AirGroundError as exc:
        fatal(rospy.get_name(), ConfigError("~key_file", str(exc)))
    if auth.key is None:
        rospy.logwarn("tcp_bridge: no ~key_file, ~insecure: the command links are unsigned; "
                      "a robot that has a key refuses them (docs/protocol.md, 'Signed frames')")
    else:
        rospy.loginfo("tcp_bridge: command links signed with the key of %s%s", path,
                      " (~insecure: unsigned frames from the robots accepted too)"
                      if insecure else "")
    return auth


def robot_links(addresses, auth):
    """{body: RobotLink} to ``addresses``, reconnecting with ~min_backoff..~max_backoff,
    each signed as ``auth`` says (an Auth of its own per link, with the same key and
    ~insecure, so that each link counts its own refusals)."""
    backoff = (params.number("min_backoff", 0.1, positive=True),
               params.number("max_backoff", 2.0, positive=True))
    try:
        return {b: RobotLink(b, host, port, min_backoff=backoff[0], max_backoff=backoff[1],
                             auth=signing.Auth(auth.key, insecure=auth.insecure))
                for b, (host, port) in addresses.items()}
    except ValueError as exc:
        fatal(rospy.get_name(), ConfigError("~min_backoff/~max_backoff", str(exc)))


class Bridge:
    """Commands in, frames out, one link (and one lock) per body. The stop is the bridge's
    own: it holds every robot at zero whatever the controllers (dead or alive) send, until
    the supervisor starts the run again; ``stop_drone`` land also lands the drone."""

    def __init__(self, bodies, links, addresses, stop_drone) -> None:
        self.bodies, self.links, self.addresses = bodies, links, addresses
        self.stop_drone = stop_drone
        self.locks = {b: threading.Lock() for b in bodies}
        self.was_connected = {b: False for b in bodies}
        self.refusals = {b: 0 for b in bodies}   # handshakes refused, already logged
        self.status_pubs = {}
        # the stop and the commands, connected again should rospy lose a publisher
        self.watched = []
        self.gate = start_gate(threading.Lock(), self.on_state, watched=self.watched)

    def on_state(self, gate):
        if gate.stopped:
            rospy.logwarn("tcp_bridge: emergency stop: robots held at zero%s",
                          ", drone landing" if self.stop_drone == "land" else "")
            if self.stop_drone == "land" and "drone" in self.links:
                with self.locks["drone"]:
                    self.links["drone"].send_mode(rospy.get_time(), protocol.DroneMode.LAND)
            self.send_stops()

    def send_stops(self):
        for body in self.bodies:
            if body != "drone":
                with self.locks[body]:
                    self.links[body].send_twist(rospy.get_time(), 0.0, 0.0)

    def twist_callback(self, body):
        def callback(msg):
            if self.gate.stopped:
                return
            with self.locks[body]:
                self.links[body].send_twist(rospy.get_time(), msg.linear.x, msg.angular.z)
        return callback

    def mode_callback(self, mode):
        def callback(_msg):
            with self.locks["drone"]:
                self.links["drone"].send_mode(rospy.get_time(), mode)
        return callback

    def on_attitude(self, msg):
        with self.locks["drone"]:
            self.links["drone"].send_attitude(rospy.get_time(), msg.roll, msg.pitch)

    def subscribe(self):
        """The command topics of every body (the drone's modes too), watched."""
        for body in self.bodies:
            if body == "drone":
                self.watched.append(WatchedSubscriber("/drone/cmd_attitude", AttitudeCommand,
                                                      self.on_attitude, queue_size=1))
                for topic, mode in (("takeoff", protocol.DroneMode.TAKE_OFF),
                                    ("land", protocol.DroneMode.LAND),
                                    ("emergency", protocol.DroneMode.EMERGENCY)):
                    self.watched.append(WatchedSubscriber("/drone/" + topic, Empty,
                                                          self.mode_callback(mode),
                                                          queue_size=1))
            else:
                self.watched.append(WatchedSubscriber("/{}/cmd_vel".format(body), Twist,
                                                      self.twist_callback(body), queue_size=1))
        watch_subscriptions(self.watched)
        self.status_pubs = {b: rospy.Publisher("/bridge/{}/status".format(b), LinkStatus,
                                               queue_size=1) for b in self.bodies}

    def publish_status(self, body):
        link = self.links[body]
        msg = LinkStatus()
        msg.header.stamp = rospy.Time.now()
        msg.body, msg.peer = body, "{}:{}".format(*self.addresses[body])
        msg.connected = link.connected
        msg.reconnects = max(0, link.counters.connects - 1)
        msg.frames_sent = link.counters.frames_sent
        msg.send_failures = link.counters.send_failures
        msg.backoff = 0.0 if link.connected else link.backoff
        msg.signing = link.auth.signing
        msg.refused = link.counters.refused
        msg.no_challenge = link.counters.no_challenge
        self.status_pubs[body].publish(msg)

    def poll(self, _event):
        if self.gate.stopped:
            self.send_stops()
        for body, link in self.links.items():
            with self.locks[body]:
                up = link.poll()
            refusals = link.counters.refused + link.counters.no_challenge
            if refusals != self.refusals[body]:
                if self.refusals[body] == 0:   # the first; later ones are counted (status)
                    rospy.logwarn("tcp_bridge: %s link to %s:%d: %s", body,
                                  link.addr[0], link.addr[1], link.last_refusal)
                self.refusals[body] = refusals
                self.publish_status(body)
            if up != self.was_connected[body]:
                (rospy.loginfo if up else rospy.logwarn)("tcp_bridge: %s link %s", body,
                                                         "up" if up else "down")
                self.was_connected[body] = up
                self.publish_status(body)   # at once: the supervisor's start waits for it

    def status(self, _event):
        for body in self.links:
            self.publish_status(body)

    def close_links(self):
        for body, link in self.links.items():
            with self.locks[body]:  # not while a poll is opening a socket
                link.close()
            rospy.loginfo("tcp_bridge: %s link: %s; handshakes refused %d, no CHALLENGE %d; "
                          "the robot's frames: %s", body,
                          "signed" if link.auth.signing else "unsigned", link.counters.refused,
                          link.counters.no_challenge, link.auth.counters.summary())


def main() -> None:
    """Command topics in, protocol frames to the robots (or the stub) out, one TCP link per
    robot, reconnecting with back-off; /bridge/<body>/status (LinkStatus) at 2 Hz."""
    rospy.init_node("tcp_bridge")
    host, port = params.param("host", "127.0.0.1"), params.port("port", 7410)
    bodies = params.bodies(["drone", "g1", "g2"])
    addresses = peer_addresses(bodies, host, port)
    links = robot_links(addresses, link_auth())
    stop_drone = params.choice("stop_drone", "hover", ("hover", "land"))
    bridge = Bridge(bodies, links, addresses, stop_drone)
    bridge.subscribe()
    timer(0.05, bridge.poll)
    timer(0.5, bridge.status)
    rospy.on_shutdown(bridge.close_links)
    rospy.spin()
