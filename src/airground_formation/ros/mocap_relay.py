"""The mocap_relay node: Motive's NatNet stream (``~source: natnet``, NatNetClient) or the
package's POSE datagrams (``datagram``, MocapReceiver) in, ``/vrpn_client_node/<body>/pose``
out (RelayCore does the filtering)."""

import sys

import rospy
from geometry_msgs.msg import PoseStamped, TransformStamped, TwistStamped
from rosgraph_msgs.msg import Clock
from std_msgs.msg import Bool
from tf2_msgs.msg import TFMessage

from airground_formation.errors import ConfigError
from airground_formation.msg import MocapStatus
from airground_formation.ros import params
from airground_formation.ros.wiring import POSE_TOPIC, fatal, ros_time
from airground_formation.station.links import MocapReceiver
from airground_formation.station.relay import RelayCore

#: Values of ~multicast_group that mean unicast.
UNICAST = ("", "none", "unicast")


def _address(key, value, empty_ok):
    """The string parameter ``~key`` (``value`` as read); ``empty_ok``: empty means
    unicast (~multicast_group)."""
    if empty_ok and (value is None or "_{}:=".format(key) in sys.argv or (
            isinstance(value, str) and value.strip().lower() in UNICAST)):
        # rospy (and roslaunch) ignore an empty `_multicast_group:=""` (the shell passes
        # `_multicast_group:=`): it is read from the command line here; "unicast" and
        # "none" say the same where an empty value cannot be given (roslaunch args)
        value = ""
    if not isinstance(value, str) or not (value or empty_ok):
        fatal(rospy.get_name(), ConfigError("~" + key, "must be {} string, got {!r}".format(
            "a" if empty_ok else "a non-empty", value)))
    return value


def natnet_client(bodies):
    """A NatNetClient from the relay's NatNet parameters (~server, ~command_port,
    ~data_port, ~multicast_group, ~local_address, ~up_axis, ~bodies_map,
    ~natnet_version, ~drop_before_server_info); a bad value ends the node naming it."""
    from airground_formation.station.natnet_client import NatNetClient
    name = rospy.get_name()
    server = _address("server", params.param("server", "127.0.0.1"), False)
    group = _address("multicast_group", params.param("multicast_group", "239.255.42.99"), True)
    local = _address("local_address", params.param("local_address", "127.0.0.1"), False)
    drop = params.param("drop_before_server_info", False)
    if not isinstance(drop, bool):
        fatal(name, ConfigError("~drop_before_server_info", "must be true or false, got "
                                "{!r}".format(drop)))
    mapping = params.param("bodies_map", {})
    if mapping is None:
        mapping = {}
    version = params.param("natnet_version", "3.1")
    try:
        return NatNetClient(server, params.port("command_port", 1510),
                            params.port("data_port", 1511), group, local,
                            params.choice("up_axis", "y", ("y", "z")), mapping, bodies,
                            version if isinstance(version, (str, float)) else repr(version),
                            drop)
    except ConfigError as exc:
        fatal(name, ConfigError("~" + exc.key, exc.message))
    except OSError as exc:
        fatal(name, "cannot bind the NatNet sockets (~local_address {}, ~data_port {}, "
                    "~multicast_group {!r}): {}".format(local, params.param("data_port", 1511),
                                                        group, exc))


class RelayTopics:
    """The relay's outputs for ``bodies``: each pose (with its transform on /tf when
    ``broadcast_tf``, its velocity when ``publish_twist``), /clock when ``publish_clock``,
    and each body's stale flag and MocapStatus (latched)."""

    def __init__(self, core: RelayCore, bodies, frame_id, publish_clock, publish_twist,
                 broadcast_tf) -> None:
        self.core, self.frame_id, self.publish_twist = core, frame_id, publish_twist
        self.clock = rospy.Publisher("/clock", Clock, queue_size=10) if publish_clock else None
        # every subscriber gets every pose (rospy drops per connection when its queue is
        # full): the recorder and the formation monitor see the same samples, and a
        # controller keeps the newest anyway (its own subscriber's queue is 1)
        self.poses = {b: rospy.Publisher(POSE_TOPIC.format(b), PoseStamped, queue_size=50)
                      for b in bodies}
        self.twists = {b: rospy.Publisher("/vrpn_client_node/{}/twist".format(b),
                                          TwistStamped, queue_size=50) for b in bodies}
        # what tf2_ros's TransformBroadcaster does: TFMessage on /tf
        self.tf = rospy.Publisher("/tf", TFMessage, queue_size=100) if broadcast_tf else None
        self.stale = {b: rospy.Publisher("/vrpn_client_node/{}/stale".format(b), Bool,
                                         queue_size=1, latch=True) for b in bodies}
        self.status = {b: rospy.Publisher("/mocap_relay/{}/status".format(b), MocapStatus,
                                          queue_size=1, latch=True) for b in bodies}

    def publish(self, item) -> None:
        """A received item: a clock (float seconds) or a pose, which RelayCore may drop."""
        if isinstance(item, float):
            if self.clock is not None:
                self.clock.publish(Clock(clock=ros_time(item)))
            return
        sample = self.core.pose(item, rospy.get_time())
        if sample is None:
            return
        msg = PoseStamped()
        msg.header.stamp = ros_time(sample.stamp)
        msg.header.frame_id = self.frame_id
        msg.pose.position.x, msg.pose.position.y, msg.pose.position.z = item.x, item.y, item.z
        o = msg.pose.orientation
        o.x, o.y, o.z, o.w = item.qx, item.qy, item.qz, item.qw
        self.poses[item.name].publish(msg)
        if self.tf is not None:
            tf = TransformStamped()
            tf.header = msg.header
            tf.child_frame_id = item.name
            tf.transform.translation.x = item.x
            tf.transform.translation.y = item.y
            tf.transform.translation.z = item.z
            tf.transform.rotation = msg.pose.orientation
            self.tf.publish(TFMessage(transforms=[tf]))
        if self.publish_twist:
            vx, vy = self.core.tracks[item.name].velocity.velocity()
            tw = TwistStamped()
            tw.header = msg.header
            tw.twist.linear.x, tw.twist.linear.y = vx, vy
            self.twists[item.name].publish(tw)

    def publish_status(self, name, track, now, datagrams_rejected, untracked, unmapped):
        """``name``'s stale flag and MocapStatus from its track at ``now``; returns the
        stale flag."""
        stale = track.stale(now)
        self.stale[name].publish(Bool(data=stale))
        rej = track.filter.rejected
        status = MocapStatus(body=name, stale=stale, accepted=track.filter.accepted,
                             rejected_non_finite=rej.non_finite,
                             rejected_out_of_arena=rej.out_of_arena,
                             rejected_jump=rej.jump,
                             rejected_bad_quaternion=rej.bad_quaternion,
                             rejected_old=rej.old,
                             rejected_bad_stamp=rej.bad_stamp,
                             datagrams_rejected=datagrams_rejected,
                             untracked=untracked, rigid_bodies_unmapped=unmapped)
        status.header.stamp = ros_time(now)
        self.status[name].publish(status)
        return stale


class Relay:
    """The relay's loop: items from ``receiver`` (POSE and CLOCK datagrams) or ``natnet``
    (then ``receiver``, if any, for the stub's CLOCK datagrams alone) to ``topics``; each
    body's status at 2 Hz; what was rejected logged when it grows."""

    def __init__(self, core: RelayCore, topics: RelayTopics, receiver, natnet) -> None:
        self.core, self.topics, self.receiver, self.natnet = core, topics, receiver, natnet
        self.last_report = 0.0
        self.reported = {}  # what has been logged of the rejections (logged when they grow)
        self.publish_errors = 0

    def rejected_datagrams(self):
        return ((self.receiver.counters.rejected if self.receiver is not None else 0)
                + (self.natnet.counters.rejected if self.natnet is not None else 0))

    def last_error(self):
        return " / ".join(x.last_error for x in (self.receiver, self.natnet)
                          if x is not None and x.last_error)

    def run(self) -> None:
        """Until the shutdown; then close the sockets."""
        core, natnet, reported = self.core, self.natnet, self.reported
        while not rospy.is_shutdown():
            items = (self.receiver.receive(0.05) if natnet is None
                     else natnet.receive(0.05, self.receiver))
            for item in items:
                self.publish(item)
            if core.unknown_count > reported.get("<unknown>", 0):
                reported["<unknown>"] = core.unknown_count
                rospy.logwarn_throttle(5.0, "mocap_relay: ignoring bodies not in ~bodies: %s",
                                       ", ".join(sorted(core.unknown)))
            if natnet is not None:
                report_natnet(natnet, reported)
            now = rospy.get_time()
            if now - self.last_report >= 0.5 or now < self.last_report:
                self.last_report = now
                self.report(now)
        for end in (self.receiver, natnet):
            if end is not None:
                end.close()

    def publish(self, item) -> None:
        try:
            self.topics.publish(item)
        except (TypeError, OverflowError, rospy.ROSSerializationException) as exc:
            # a value ROS cannot carry (the filters should have refused it): count it,
            # say it, carry on; a bug elsewhere still ends the node
            self.publish_errors += 1
            rospy.logerr_throttle(5.0, "mocap_relay: could not publish %r: %s (%d so far)",
                                  item, exc, self.publish_errors)

    def report(self, now) -> None:
        """Each body's stale flag and status; the rejections logged when they grew."""
        natnet, reported = self.natnet, self.reported
        untracked = natnet.counters.untracked if natnet is not None else {}
        unmapped = natnet.counters.unmapped if natnet is not None else 0
        for name, track in self.core.tracks.items():
            self.topics.publish_status(name, track, now, self.rejected_datagrams(),
                                       untracked.get(name, 0), unmapped)
            rej = track.filter.rejected
            if rej.total > reported.get(name, 0):
                reported[name] = rej.total
                rospy.logwarn("mocap_relay: %s: %d poses rejected so far (non-finite %d, "
                              "arena %d, jump %d, quaternion %d, old %d, bad stamp %d)", name,
                              rej.total, rej.non_finite, rej.out_of_arena, rej.jump,
                              rej.bad_quaternion, rej.old, rej.bad_stamp)
        if self.rejected_datagrams() > reported.get("<datagrams>", 0):
            reported["<datagrams>"] = self.rejected_datagrams()
            rospy.logwarn("mocap_relay: %d bad datagrams so far (last: %s)",
                          self.rejected_datagrams(), self.last_error())


def report_natnet(natnet, reported) -> None:
    """Log what the NatNet client learnt (server info, model def) and what it ignores
    (unmapped rigid bodies, frames dropped before the server info), when it changes."""
    status = natnet.status()[1]
    if status != reported.get("<natnet>"):
        reported["<natnet>"] = status
        rospy.loginfo("mocap_relay: NatNet server %s: %s", natnet.status()[0], status)
    c = natnet.counters
    if c.unmapped > reported.get("<unmapped>", 0):
        reported["<unmapped>"] = c.unmapped
        rospy.logwarn_throttle(5.0, "mocap_relay: %d rigid-body poses map to no body (not in "
                               "~bodies_map, not named as a body): %s", c.unmapped,
                               ", ".join(sorted(str(n) for n in natnet.unmapped_names)))
    if c.frames_dropped > reported.get("<dropped>", 0):
        reported["<dropped>"] = c.frames_dropped
        rospy.logwarn_throttle(5.0, "mocap_relay: %d NatNet frames dropped before the server "
                               "info (~drop_before_server_info)", c.frames_dropped)


def log_source(natnet, receiver, host, publish_clock) -> None:
    """Say where the poses (and the clock) come from."""
    if natnet is None:
        rospy.loginfo("mocap_relay: POSE datagrams on udp %s:%d, clock %s", host, receiver.port,
                      publish_clock)
    else:
        rospy.loginfo("mocap_relay: NatNet from %s, data port %d (%s), %s up, clock %s",
                      natnet.status()[0], natnet.data_port, "multicast" if natnet.multicast
                      else "unicast", natnet.up_axis, "udp {}:{}".format(host, receiver.port)
                      if receiver is not None else "off")


def main() -> None:
    """Motive's NatNet stream (~source natnet) or UDP POSE datagrams (datagram) in;
    /vrpn_client_node/<body>/pose (PoseStamped, frame world, vrpn_client_ros conventions)
    out, with the transform ~frame_id -> <body> on /tf for each published pose when
    ~broadcast_tf (default true, as vrpn_client_ros does), .../twist (velocity estimate)
    when ~publish_twist; /clock from the stub's
    CLOCK datagrams on ~bind:~port when ~publish_clock (with either source); ~stale flags
    per body."""
    rospy.init_node("mocap_relay")
    source = params.choice("source", "natnet", ("natnet", "datagram"))
    host, port = params.param("bind", "127.0.0.1"), params.port("port", 7411, allow_zero=True)
    publish_clock = bool(params.param("publish_clock", False))
    # NatNet's stamps count from Motive's start: moved onto this clock unless told otherwise
    use_sender_stamp = params.choice("stamp", "receipt" if source == "natnet" else "sender",
                                     ("sender", "receipt")) == "sender"
    publish_twist = bool(params.param("publish_twist", False))
    broadcast_tf = bool(params.param("broadcast_tf", True))
    # As vrpn_client_ros's update_frequency: publish each body at most this often (Hz).
    frequency = params.number("update_frequency", 120.0, positive=True)
    frame_id = params.param("frame_id", "world")
    limits = params.pose_limits()
    bodies = params.bodies(["drone", "g1", "g2", "jammer"])
    natnet = natnet_client(bodies) if source == "natnet" else None
    receiver = None
    if natnet is None or publish_clock:   # with NatNet: the stub's CLOCK datagrams only
        try:
            receiver = MocapReceiver(host, port, clock_only=natnet is not None)
        except OSError as exc:
            fatal("cannot bind udp {}:{}".format(host, port), exc)
    core = RelayCore(bodies, limits, frequency, use_sender_stamp)
    topics = RelayTopics(core, bodies, frame_id, publish_clock, publish_twist, broadcast_tf)
    log_source(natnet, receiver, host, publish_clock)
    Relay(core, topics, receiver, natnet).run()
