"""The mocap_relay node: mocap datagrams in, ``/vrpn_client_node/<body>/pose`` out
(RelayCore does the filtering)."""


import rospy
from geometry_msgs.msg import PoseStamped, TwistStamped
from rosgraph_msgs.msg import Clock
from std_msgs.msg import Bool

from airground_formation.msg import MocapStatus
from airground_formation.ros import params
from airground_formation.station.links import MocapReceiver
from airground_formation.station.relay import RelayCore


def main() -> None:
    """UDP mocap datagrams in; /vrpn_client_node/<body>/pose (PoseStamped, frame world,
    vrpn_client_ros conventions) out, with .../twist (velocity estimate) when
    ~publish_twist; /clock from the stub's CLOCK datagrams when ~publish_clock; ~stale
    flags per body."""
    rospy.init_node("mocap_relay")
    host, port = params.param("bind", "127.0.0.1"), params.port("port", 7411, allow_zero=True)
    publish_clock = bool(params.param("publish_clock", False))
    use_sender_stamp = params.choice("stamp", "sender", ("sender", "receipt")) == "sender"
    publish_twist = bool(params.param("publish_twist", False))
    # As vrpn_client_ros's update_frequency: publish each body at most this often (Hz).
    frequency = params.number("update_frequency", 120.0, positive=True)
    frame_id = params.param("frame_id", "world")
    limits = params.pose_limits()
    try:
        receiver = MocapReceiver(host, port)
    except OSError as exc:
        params.fatal("cannot bind udp {}:{}".format(host, port), exc)
    clock_pub = rospy.Publisher("/clock", Clock, queue_size=10) if publish_clock else None
    bodies = params.bodies(["drone", "g1", "g2", "jammer"])
    core = RelayCore(bodies, limits, frequency, use_sender_stamp)
    tracks = core.tracks
    pose_pubs = {b: rospy.Publisher(params.POSE_TOPIC.format(b), PoseStamped, queue_size=1)
                 for b in bodies}
    twist_pubs = {b: rospy.Publisher("/vrpn_client_node/{}/twist".format(b), TwistStamped,
                                     queue_size=1) for b in bodies}
    stale_pubs = {b: rospy.Publisher("/vrpn_client_node/{}/stale".format(b), Bool,
                                     queue_size=1, latch=True) for b in bodies}
    status_pubs = {b: rospy.Publisher("/mocap_relay/{}/status".format(b), MocapStatus,
                                      queue_size=1, latch=True) for b in bodies}
    rospy.loginfo("mocap_relay: udp %s:%d, clock %s", host, receiver.port, publish_clock)
    last_report = 0.0
    reported = {}  # what has been logged of the rejections (logged when they grow)
    publish_errors = [0]

    def publish(item):
        if isinstance(item, float):
            if clock_pub is not None:
                clock_pub.publish(Clock(clock=rospy.Time.from_sec(item)))
            return
        sample = core.pose(item, rospy.get_time())
        if sample is None:
            return
        msg = PoseStamped()
        msg.header.stamp = rospy.Time.from_sec(sample.stamp)
        msg.header.frame_id = frame_id
        msg.pose.position.x, msg.pose.position.y, msg.pose.position.z = item.x, item.y, item.z
        o = msg.pose.orientation
        o.x, o.y, o.z, o.w = item.qx, item.qy, item.qz, item.qw
        pose_pubs[item.name].publish(msg)
        if publish_twist:
            vx, vy = tracks[item.name].velocity.velocity()
            tw = TwistStamped()
            tw.header = msg.header
            tw.twist.linear.x, tw.twist.linear.y = vx, vy
            twist_pubs[item.name].publish(tw)

    while not rospy.is_shutdown():
        for item in receiver.receive(0.05):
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
        now = rospy.get_time()
        if now - last_report >= 0.5 or now < last_report:
            last_report = now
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
                                     datagrams_rejected=receiver.counters.rejected)
                status.header.stamp = rospy.Time.from_sec(now)
                status_pubs[name].publish(status)
                if rej.total > reported.get(name, 0):
                    reported[name] = rej.total
                    rospy.logwarn("mocap_relay: %s: %d poses rejected so far (non-finite %d, "
                                  "arena %d, jump %d, quaternion %d, old %d, bad stamp %d)", name,
                                  rej.total, rej.non_finite, rej.out_of_arena, rej.jump,
                                  rej.bad_quaternion, rej.old, rej.bad_stamp)
            if receiver.counters.rejected > reported.get("<datagrams>", 0):
                reported["<datagrams>"] = receiver.counters.rejected
                rospy.logwarn("mocap_relay: %d bad datagrams so far (last: %s)",
                              receiver.counters.rejected, receiver.last_error)
    receiver.close()
