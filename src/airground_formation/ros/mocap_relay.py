"""The mocap_relay node: Motive's NatNet stream (``~source: natnet``, NatNetClient) or the
package's POSE datagrams (``datagram``, MocapReceiver) in, ``/vrpn_client_node/<body>/pose``
out (RelayCore does the filtering)."""


import rospy
from geometry_msgs.msg import PoseStamped, TransformStamped, TwistStamped
from rosgraph_msgs.msg import Clock
from std_msgs.msg import Bool
from tf2_msgs.msg import TFMessage

from airground_formation.msg import MocapStatus
from airground_formation.ros import params
from airground_formation.station.links import MocapReceiver
from airground_formation.station.relay import RelayCore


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
    natnet = params.natnet_client(bodies) if source == "natnet" else None
    receiver = None
    if natnet is None or publish_clock:   # with NatNet: the stub's CLOCK datagrams only
        try:
            receiver = MocapReceiver(host, port, clock_only=natnet is not None)
        except OSError as exc:
            params.fatal("cannot bind udp {}:{}".format(host, port), exc)
    clock_pub = rospy.Publisher("/clock", Clock, queue_size=10) if publish_clock else None
    core = RelayCore(bodies, limits, frequency, use_sender_stamp)
    tracks = core.tracks
    # every subscriber gets every pose (rospy drops per connection when its queue is
    # full): the recorder and the formation monitor see the same samples, and a
    # controller keeps the newest anyway (its own subscriber's queue is 1)
    pose_pubs = {b: rospy.Publisher(params.POSE_TOPIC.format(b), PoseStamped, queue_size=50)
                 for b in bodies}
    twist_pubs = {b: rospy.Publisher("/vrpn_client_node/{}/twist".format(b), TwistStamped,
                                     queue_size=50) for b in bodies}
    # what tf2_ros's TransformBroadcaster does: TFMessage on /tf
    tf_pub = rospy.Publisher("/tf", TFMessage, queue_size=100) if broadcast_tf else None
    stale_pubs = {b: rospy.Publisher("/vrpn_client_node/{}/stale".format(b), Bool,
                                     queue_size=1, latch=True) for b in bodies}
    status_pubs = {b: rospy.Publisher("/mocap_relay/{}/status".format(b), MocapStatus,
                                      queue_size=1, latch=True) for b in bodies}
    if natnet is None:
        rospy.loginfo("mocap_relay: POSE datagrams on udp %s:%d, clock %s", host, receiver.port,
                      publish_clock)
    else:
        rospy.loginfo("mocap_relay: NatNet from %s, data port %d (%s), %s up, clock %s",
                      natnet.status()[0], natnet.data_port, "multicast" if natnet.multicast
                      else "unicast", natnet.up_axis, "udp {}:{}".format(host, receiver.port)
                      if receiver is not None else "off")
    last_report = 0.0
    reported = {}  # what has been logged of the rejections (logged when they grow)
    publish_errors = [0]

    def publish(item):
        if isinstance(item, float):
            if clock_pub is not None:
                clock_pub.publish(Clock(clock=params.ros_time(item)))
            return
        sample = core.pose(item, rospy.get_time())
        if sample is None:
            return
        msg = PoseStamped()
        msg.header.stamp = params.ros_time(sample.stamp)
        msg.header.frame_id = frame_id
        msg.pose.position.x, msg.pose.position.y, msg.pose.position.z = item.x, item.y, item.z
        o = msg.pose.orientation
        o.x, o.y, o.z, o.w = item.qx, item.qy, item.qz, item.qw
        pose_pubs[item.name].publish(msg)
        if tf_pub is not None:
            tf = TransformStamped()
            tf.header = msg.header
            tf.child_frame_id = item.name
            tf.transform.translation.x = item.x
            tf.transform.translation.y = item.y
            tf.transform.translation.z = item.z
            tf.transform.rotation = msg.pose.orientation
            tf_pub.publish(TFMessage(transforms=[tf]))
        if publish_twist:
            vx, vy = tracks[item.name].velocity.velocity()
            tw = TwistStamped()
            tw.header = msg.header
            tw.twist.linear.x, tw.twist.linear.y = vx, vy
            twist_pubs[item.name].publish(tw)

    def rejected_datagrams():
        return ((receiver.counters.rejected if receiver is not None else 0)
                + (natnet.counters.rejected if natnet is not None else 0))

    def last_error():
        return " / ".join(x.last_error for x in (receiver, natnet) if x is not None and
                          x.last_error)

    while not rospy.is_shutdown():
        items = receiver.receive(0.05) if natnet is None else natnet.receive(0.05, receiver)
        for item in items:
            try:
                publish(item)
            except (TypeError, OverflowError, rospy.ROSSerializationException) as exc:
                # a value ROS cannot carry (the filters should have refused it): count it,
                # say it, carry on; a bug elsewhere still ends the node
                publish_errors[0] += 1
                rospy.logerr_throttle(5.0, "mocap_relay: could not publish %r: %s (%d so far)",
                                      item, exc, publish_errors[0])
        if core.unknown_count > reported.get("<unknown>", 0):
            reported["<unknown>"] = core.unknown_count
            rospy.logwarn_throttle(5.0, "mocap_relay: ignoring bodies not in ~bodies: %s",
                                   ", ".join(sorted(core.unknown)))
        if natnet is not None:
            report_natnet(natnet, reported)
        now = rospy.get_time()
        if now - last_report >= 0.5 or now < last_report:
            last_report = now
            untracked = natnet.counters.untracked if natnet is not None else {}
            unmapped = natnet.counters.unmapped if natnet is not None else 0
            for name, track in tracks.items():
                stale = track.stale(now)
                stale_pubs[name].publish(Bool(data=stale))
                rej = track.filter.rejected
                status = MocapStatus(body=name, stale=stale, accepted=track.filter.accepted,
                                     rejected_non_finite=rej.non_finite,
                                     rejected_out_of_arena=rej.out_of_arena,
                                     rejected_jump=rej.jump,
                                     rejected_bad_quaternion=rej.bad_quaternion,
                                     rejected_old=rej.old,
                                     rejected_bad_stamp=rej.bad_stamp,
                                     datagrams_rejected=rejected_datagrams(),
                                     untracked=untracked.get(name, 0),
                                     rigid_bodies_unmapped=unmapped)
                status.header.stamp = params.ros_time(now)
                status_pubs[name].publish(status)
                if rej.total > reported.get(name, 0):
                    reported[name] = rej.total
                    rospy.logwarn("mocap_relay: %s: %d poses rejected so far (non-finite %d, "
                                  "arena %d, jump %d, quaternion %d, old %d, bad stamp %d)", name,
                                  rej.total, rej.non_finite, rej.out_of_arena, rej.jump,
                                  rej.bad_quaternion, rej.old, rej.bad_stamp)
            if rejected_datagrams() > reported.get("<datagrams>", 0):
                reported["<datagrams>"] = rejected_datagrams()
                rospy.logwarn("mocap_relay: %d bad datagrams so far (last: %s)",
                              rejected_datagrams(), last_error())
    for end in (receiver, natnet):
        if end is not None:
            end.close()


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
