"""The thin ROS layer: each node's main() wires rospy to the library.

Only the nodes in ``nodes/`` import this module (it imports rospy and the generated
messages). Everything that is not ROS I/O lives in :mod:`station`, :mod:`links`,
:mod:`control` and the rest of the library. Topics follow design.md section 4.
"""

import math
import threading

import rospy
from geometry_msgs.msg import Point, PoseStamped, Twist, TwistStamped
from rosgraph_msgs.msg import Clock
from std_msgs.msg import Bool, Empty
from visualization_msgs.msg import Marker, MarkerArray

from airground_formation import protocol
from airground_formation.gains import load_controller_gains
from airground_formation.links import MocapReceiver, RobotLink
from airground_formation.jammer import JammerLimits, JammerScript
from airground_formation.msg import (AttitudeCommand, FormationError, LinkStatus, MocapStatus,
                                     ObstacleArray, ObstacleDistances)
from airground_formation.plotting import desired_points
from airground_formation.scenario import load_scenario
from airground_formation.errors import ConfigError
from airground_formation.validation import (finite_float, finite_vector, nonnegative_int,
                                             peer_address, port_number)
from airground_formation.station import (DroneControllerCore, FormationMonitorCore,
                                         GroundControllerCore, PoseLimits, RelayCore,
                                         TrackedBody, obstacle_distances)
from airground_formation.control import GroundLimits

POSE_TOPIC = "/vrpn_client_node/{}/pose"


def _param(name, default):
    return rospy.get_param("~" + name, default)


def _number(name, default, positive=False, nonnegative=False):
    """A finite float parameter; a bad value ends the node with an error naming it."""
    try:
        return finite_float(_param(name, default), "~" + name, None,
                            positive=positive, nonnegative=nonnegative)
    except ConfigError as exc:
        _fatal(rospy.get_name(), exc)


def _port(name, default, allow_zero=False):
    try:
        return port_number(_param(name, default), "~" + name, None, allow_zero)
    except ConfigError as exc:
        _fatal(rospy.get_name(), exc)


def _index(name, default):
    try:
        return nonnegative_int(_param(name, default), "~" + name)
    except ConfigError as exc:
        _fatal(rospy.get_name(), exc)


def _scenario_and_gains():
    scenario = load_scenario(_param("scenario", "triangle_top"))
    gains = load_controller_gains(_param("gains", "") or scenario.gains_path)
    return scenario, gains


def _body_speeds():
    raw = _param("body_max_speed", {"drone": 3.0})
    if not isinstance(raw, dict):
        _fatal(rospy.get_name(), ConfigError("~body_max_speed", "must be a mapping body: m/s, "
                                             "got {!r}".format(raw)))
    speeds = {"drone": 3.0}   # a mapping given adds to (or overrides) the drone's default
    try:
        for key, value in raw.items():
            if key not in protocol.BODIES:
                raise ConfigError("~body_max_speed", "unknown body {!r} (bodies: {})".format(
                    key, ", ".join(protocol.BODIES)))
            speeds[str(key)] = finite_float(value, "~body_max_speed/{}".format(key), None,
                                            positive=True)
    except ConfigError as exc:
        _fatal(rospy.get_name(), exc)
    return tuple(sorted(speeds.items()))


def _pose_limits():
    try:
        lo = finite_vector(_param("arena_min", [-10.0, -10.0, -0.5]), 3, "~arena_min")
        hi = finite_vector(_param("arena_max", [10.0, 10.0, 5.0]), 3, "~arena_max")
        return PoseLimits(arena_min=tuple(float(v) for v in lo),
                          arena_max=tuple(float(v) for v in hi),
                          max_speed=_number("max_speed", 1.0, positive=True),
                          body_max_speed=_body_speeds(),
                          stale_timeout=_number("stale_timeout", 0.1, positive=True))
    except ConfigError as exc:
        _fatal(rospy.get_name(), exc)
    except ValueError as exc:
        _fatal(rospy.get_name(), ConfigError("~arena_min/~arena_max", str(exc)))


def _bodies(default):
    """~bodies: a non-empty list of body names (drone, g1, g2, jammer)."""
    raw = _param("bodies", default)
    known = protocol.BODIES
    if not isinstance(raw, list) or not raw or any(b not in known for b in raw):
        _fatal(rospy.get_name(), ConfigError("~bodies", "must be a non-empty list of {}, got "
                                             "{!r}".format(", ".join(known), raw)))
    return [str(b) for b in raw]


def _choice(name, default, choices):
    value = _param(name, default)
    if value not in choices:
        _fatal(rospy.get_name(), ConfigError("~" + name, "must be one of {}, got {!r}".format(
            ", ".join(choices), value)))
    return value


def _pose_tuple(msg):
    p, q = msg.pose.position, msg.pose.orientation
    return (msg.header.stamp.to_sec(), p.x, p.y, p.z, q.x, q.y, q.z, q.w)


def _tracker_callback(track: TrackedBody, lock):
    def callback(msg):
        with lock:
            track.update(*_pose_tuple(msg))
    return callback


def _timer(period: float, callback) -> rospy.Timer:
    """A rospy.Timer whose callback may race the node's shutdown: a publish to a topic that
    shutdown has closed ends quietly instead of printing a traceback."""
    def guarded(event):
        try:
            callback(event)
        except rospy.ROSException:
            if not rospy.is_shutdown():
                raise
    return rospy.Timer(rospy.Duration(period), guarded)


def _fatal(what: str, exc: Exception) -> None:
    rospy.logfatal("%s: %s", what, exc)
    raise SystemExit(2)


# --- mocap relay -----------------------------------------------------------------------

def run_mocap_relay() -> None:
    """UDP mocap datagrams in; /vrpn_client_node/<body>/pose (PoseStamped, frame world,
    vrpn_client_ros conventions) out, with .../twist (velocity estimate) when
    ~publish_twist; /clock from the stub's CLOCK datagrams when ~publish_clock; ~stale
    flags per body."""
    rospy.init_node("mocap_relay")
    host, port = _param("bind", "127.0.0.1"), _port("port", 7411, allow_zero=True)
    publish_clock = bool(_param("publish_clock", False))
    use_sender_stamp = _choice("stamp", "sender", ("sender", "receipt")) == "sender"
    publish_twist = bool(_param("publish_twist", False))
    # As vrpn_client_ros's update_frequency: publish each body at most this often (Hz).
    frequency = _number("update_frequency", 120.0, positive=True)
    frame_id = _param("frame_id", "world")
    limits = _pose_limits()
    try:
        receiver = MocapReceiver(host, port)
    except OSError as exc:
        _fatal("cannot bind udp {}:{}".format(host, port), exc)
    clock_pub = rospy.Publisher("/clock", Clock, queue_size=10) if publish_clock else None
    bodies = _bodies(["drone", "g1", "g2", "jammer"])
    core = RelayCore(bodies, limits, frequency, use_sender_stamp)
    tracks = core.tracks
    pose_pubs = {b: rospy.Publisher(POSE_TOPIC.format(b), PoseStamped, queue_size=1)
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


# --- controllers -----------------------------------------------------------------------

def run_drone_controller() -> None:
    """u_A = K_A z_A at 1/dt on /drone/cmd_attitude; level (0, 0) when the pose is stale."""
    rospy.init_node("drone_controller")
    try:
        scenario, gains = _scenario_and_gains()
    except Exception as exc:  # a config error: say it and stop
        _fatal("drone_controller", exc)
    core = DroneControllerCore(gains, scenario.target, _pose_limits())
    lock = threading.Lock()
    pub = rospy.Publisher("/drone/cmd_attitude", AttitudeCommand, queue_size=1)
    rospy.Subscriber(_param("pose_topic", POSE_TOPIC.format("drone")), PoseStamped,
                     _tracker_callback(core.drone, lock), queue_size=1)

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

    _timer(gains.model.dt, tick)
    rospy.spin()


def run_ground_controller() -> None:
    """One unicycle (~role g1 or g2) at 1/dt on /<role>/cmd_vel; zero when an input is stale."""
    rospy.init_node("ground_controller")
    role = _param("role", "g1")
    try:
        scenario, gains = _scenario_and_gains()
        limits = GroundLimits(r=gains.model.r, v_max=_number("v_max", 0.5, positive=True),
                              omega_max=_number("omega_max", 0.5, positive=True),
                              k_rep=_number("k_rep", 700.0, nonnegative=True),
                              d_rep=_number("d_rep", 5.0 * gains.model.r, positive=True),
                              mass=_number("mass", 1.4, positive=True))
        mode = _param("mode", "ideal")
        if mode not in ("ideal", "no_apf"):
            raise ValueError("~mode must be ideal or no_apf, got {!r}".format(mode))
        if role not in ("g1", "g2"):
            raise ValueError("~role must be g1 or g2, got {!r}".format(role))
        core = GroundControllerCore(role, gains, scenario.target, limits, _pose_limits(),
                                    apf_enabled=mode != "no_apf")
        core.set_obstacles(scenario.obstacles, 0.0, static=True)  # cones: from the scenario
    except Exception as exc:
        _fatal("ground_controller", exc)
    lock = threading.Lock()
    reference = "drone" if role == "g1" else "g1"
    pub = rospy.Publisher("/{}/cmd_vel".format(role), Twist, queue_size=1)
    rospy.Subscriber(POSE_TOPIC.format(role), PoseStamped, _tracker_callback(core.own, lock),
                     queue_size=1)
    rospy.Subscriber(POSE_TOPIC.format(reference), PoseStamped,
                     _tracker_callback(core.reference, lock), queue_size=1)

    def on_obstacles(msg):
        # static cones come from the scenario itself, so a late obstacles node cannot hide them
        dynamic = [(p.x, p.y) for p, d in zip(msg.positions, msg.dynamic) if d]
        with lock:
            core.set_obstacles(dynamic, msg.header.stamp.to_sec(), static=False)

    def on_halt(msg):
        if msg.data and not core.halted:
            rospy.logwarn("%s: halted by the formation monitor (collision, mode no_apf)", role)
        with lock:
            core.halted = core.halted or msg.data

    rospy.Subscriber("/obstacles", ObstacleArray, on_obstacles, queue_size=1)
    rospy.Subscriber("/formation/halt", Bool, on_halt, queue_size=1)

    def tick(_event):
        with lock:
            v, w, ok = core.step(rospy.get_time())
        if not ok:
            rospy.logwarn_throttle(2.0, "%s: input pose stale, stopping", role)
        msg = Twist()
        msg.linear.x, msg.angular.z = v, w
        pub.publish(msg)

    _timer(gains.model.dt, tick)
    rospy.spin()


# --- bridge ----------------------------------------------------------------------------

def run_tcp_bridge() -> None:
    """Command topics in, protocol frames to the robots (or the stub) out, one TCP link per
    robot, reconnecting with back-off; /bridge/<body>/status (LinkStatus) at 2 Hz."""
    rospy.init_node("tcp_bridge")
    host, port = _param("host", "127.0.0.1"), _port("port", 7410)
    bodies = _bodies(["drone", "g1", "g2"])
    # ~peers: {body: "host:port"} for robots on their own hosts (a lab); else host:port.
    peers = _param("peers", {}) or {}
    if not isinstance(peers, dict):
        _fatal(rospy.get_name(), ConfigError("~peers", "must be a mapping body: host:port, got "
                                             "{!r}".format(peers)))
    addresses = {}
    for body in bodies:
        try:
            addresses[body] = peer_address(peers.get(body, "{}:{}".format(host, port)),
                                           "~peers/" + body, host)
        except ConfigError as exc:
            _fatal(rospy.get_name(), exc)
    backoff = (_number("min_backoff", 0.1, positive=True),
               _number("max_backoff", 2.0, positive=True))
    try:
        links = {b: RobotLink(b, addresses[b][0], addresses[b][1], min_backoff=backoff[0],
                              max_backoff=backoff[1]) for b in bodies}
    except ValueError as exc:
        _fatal(rospy.get_name(), ConfigError("~min_backoff/~max_backoff", str(exc)))
    locks = {b: threading.Lock() for b in bodies}

    def twist_callback(body):
        def callback(msg):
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
            rospy.Subscriber("/drone/cmd_attitude", AttitudeCommand, on_attitude, queue_size=1)
            for topic, mode in (("takeoff", protocol.DroneMode.TAKE_OFF),
                                ("land", protocol.DroneMode.LAND),
                                ("emergency", protocol.DroneMode.EMERGENCY)):
                rospy.Subscriber("/drone/" + topic, Empty, mode_callback(mode), queue_size=1)
        else:
            rospy.Subscriber("/{}/cmd_vel".format(body), Twist, twist_callback(body), queue_size=1)
    status_pubs = {b: rospy.Publisher("/bridge/{}/status".format(b), LinkStatus, queue_size=1)
                   for b in bodies}
    was_connected = {b: False for b in bodies}

    def poll(_event):
        for body, link in links.items():
            with locks[body]:
                up = link.poll()
            if up != was_connected[body]:
                (rospy.loginfo if up else rospy.logwarn)("tcp_bridge: %s link %s", body,
                                                         "up" if up else "down")
                was_connected[body] = up

    def status(_event):
        for body, link in links.items():
            msg = LinkStatus()
            msg.header.stamp = rospy.Time.now()
            msg.body, msg.peer = body, "{}:{}".format(*addresses[body])
            msg.connected = link.connected
            msg.reconnects = max(0, link.counters.connects - 1)
            msg.frames_sent = link.counters.frames_sent
            msg.send_failures = link.counters.send_failures
            msg.backoff = 0.0 if link.connected else link.backoff
            status_pubs[body].publish(msg)

    _timer(0.05, poll)
    _timer(0.5, status)
    def close_links():
        for body, link in links.items():
            with locks[body]:  # not while a poll is opening a socket
                link.close()

    rospy.on_shutdown(close_links)
    rospy.spin()


# --- obstacles -------------------------------------------------------------------------

def run_obstacles() -> None:
    """Static cones of the scenario and the jammer's mocap pose as one /obstacles topic."""
    rospy.init_node("obstacles")
    try:
        scenario = load_scenario(_param("scenario", "triangle_top"))
    except Exception as exc:
        _fatal("obstacles", exc)
    cone_radius = _number("cone_radius", scenario.obstacle_radius, nonnegative=True)
    jammer_radius = _number("jammer_radius", 0.13, nonnegative=True)
    jammer = TrackedBody(_pose_limits().for_body("jammer"))
    lock = threading.Lock()
    rospy.Subscriber(_param("jammer_topic", POSE_TOPIC.format("jammer")), PoseStamped,
                     _tracker_callback(jammer, lock), queue_size=1)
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

    _timer(0.05, tick)
    rospy.spin()


# --- formation monitor -----------------------------------------------------------------

def _markers(scenario, now):
    arr = MarkerArray()
    a, r1, r2 = desired_points(scenario.target)
    line = Marker()
    line.header.frame_id, line.header.stamp = "world", now
    line.ns, line.id, line.type, line.action = "desired", 0, Marker.LINE_STRIP, Marker.ADD
    line.scale.x = 0.02
    line.color.r = line.color.g = line.color.b = 0.0
    line.color.a = 1.0
    line.pose.orientation.w = 1.0
    line.points = [Point(x=p[0], y=p[1], z=0.0) for p in (a, r1, r2)]
    arr.markers.append(line)
    for i, (p, rgb) in enumerate(((a, (1, 0, 0)), (r1, (0, 0, 1)), (r2, (0, 0.6, 0)))):
        m = Marker()
        m.header.frame_id, m.header.stamp = "world", now
        m.ns, m.id, m.type, m.action = "goals", i, Marker.SPHERE, Marker.ADD
        m.pose.position.x, m.pose.position.y = p
        m.pose.orientation.w = 1.0
        m.scale.x = m.scale.y = m.scale.z = 0.12
        m.color.r, m.color.g, m.color.b = rgb
        m.color.a = 0.8
        arr.markers.append(m)
    for i, (x, y) in enumerate(scenario.obstacles):
        m = Marker()
        m.header.frame_id, m.header.stamp = "world", now
        m.ns, m.id, m.type, m.action = "obstacles", i, Marker.CUBE, Marker.ADD
        m.pose.position.x, m.pose.position.y, m.pose.position.z = x, y, 0.1
        m.pose.orientation.w = 1.0
        m.scale.x = m.scale.y = m.scale.z = 0.2
        m.color.r, m.color.a = 1.0, 0.8
        arr.markers.append(m)
    return arr


def run_formation_monitor() -> None:
    """The six errors, distances, collisions and t-bar as it evolves on /formation/error;
    each ground robot's distance to each obstacle of /obstacles on
    /formation/obstacle_distances; rviz markers on /formation/markers. With ~hold_time > 0 it ends the launch (when the
    launch marks it required) once the formation has held that long, and with ~duration > 0
    after that many seconds."""
    rospy.init_node("formation_monitor")
    try:
        scenario, gains = _scenario_and_gains()
    except Exception as exc:
        _fatal("formation_monitor", exc)
    epsilon = _number("epsilon", scenario.epsilon, positive=True)
    d_safe = _number("d_safe", 0.13, positive=True)
    core = FormationMonitorCore(scenario.target, gains.model.r, epsilon, d_safe=d_safe,
                                pose_limits=_pose_limits(),
                                max_gap=_number("max_gap", 0.5, positive=True))
    lock = threading.Lock()
    for body in ("drone", "g1", "g2"):
        rospy.Subscriber(POSE_TOPIC.format(body), PoseStamped,
                         _tracker_callback(core.bodies[body], lock), queue_size=1)
    pub = rospy.Publisher("/formation/error", FormationError, queue_size=10)
    obstacles = {"msg": None}
    distance_pub = rospy.Publisher("/formation/obstacle_distances", ObstacleDistances,
                                   queue_size=10)

    def on_obstacles(msg):
        obstacles["msg"] = msg

    rospy.Subscriber("/obstacles", ObstacleArray, on_obstacles, queue_size=1)

    def publish_distances(sample, stamp):
        """From the same poses as the errors; a dynamic obstacle (the jammer) of an
        /obstacles message older than 0.5 s is left out, the static cones stay."""
        seen = obstacles["msg"]
        if seen is None:
            return
        fresh = sample.stamp - seen.header.stamp.to_sec() <= 0.5
        kept = [(p, r) for p, r, d in zip(seen.positions, seen.radii, seen.dynamic)
                if fresh or not d]
        if not kept:
            return
        table = obstacle_distances(sample.centres, [(p.x, p.y, r) for p, r in kept], d_safe)
        msg = ObstacleDistances()
        msg.header.stamp, msg.header.frame_id = stamp, "world"
        msg.robots = list(table.robots)
        msg.obstacles, msg.radii = [p for p, _ in kept], [r for _, r in kept]
        msg.distances = [d for row in table.distances for d in row]
        msg.min_clearance = table.min_clearance
        distance_pub.publish(msg)

    halt_pub = rospy.Publisher("/formation/halt", Bool, queue_size=1, latch=True)
    halt_on_collision = _choice("mode", "ideal", ("ideal", "no_apf")) == "no_apf"

    def on_command(_msg):
        with lock:
            core.engage(rospy.get_time())

    rospy.Subscriber("/drone/cmd_attitude", AttitudeCommand, on_command, queue_size=1)
    markers = rospy.Publisher("/formation/markers", MarkerArray, queue_size=1, latch=True)
    hold_time = _number("hold_time", 0.0, nonnegative=True)
    duration = _number("duration", 0.0, nonnegative=True)
    state = {"start": None, "collisions": 0, "reported": False, "last_markers": -1e9}

    def finish(reason):
        if not state["reported"]:
            state["reported"] = True
            rospy.loginfo("formation_monitor: %s; collisions %d", reason, core.collisions)
            rospy.signal_shutdown(reason)

    def tick(_event):
        now = rospy.get_time()
        with lock:
            sample = core.sample(now)
        if state["start"] is None and sample is not None:
            state["start"] = now
        if sample is not None:
            msg = FormationError()
            msg.header.stamp = rospy.Time.from_sec(now)
            msg.header.frame_id = "world"
            (msg.e_ax, msg.e_ay, msg.e_da1x, msg.e_da1y, msg.e_d12x, msg.e_d12y) = sample.errors
            msg.center_distance_12 = sample.center_distance_12
            msg.collision = sample.collision
            msg.t_bar = math.nan if sample.t_bar is None else sample.t_bar
            msg.held_for = sample.held_for
            pub.publish(msg)
            publish_distances(sample, msg.header.stamp)
            if sample.collision and halt_on_collision and not state.get("halted"):
                state["halted"] = True
                rospy.logwarn("formation_monitor: collision at %.2f s: halting the ground robots "
                              "(mode no_apf)", now)
                halt_pub.publish(Bool(data=True))
            if hold_time > 0 and sample.held_for >= hold_time:
                finish("formation held for {:.1f} s, t_bar {:.2f} s".format(sample.held_for,
                                                                            sample.t_bar))
        if now - state["last_markers"] >= 1.0 or now < state["last_markers"]:
            state["last_markers"] = now
            markers.publish(_markers(scenario, rospy.Time.now()))
        if duration > 0 and state["start"] is not None and now - state["start"] >= duration:
            finish("duration of {:.1f} s reached".format(duration))

    _timer(gains.model.dt, tick)
    rospy.spin()


# --- teleop ----------------------------------------------------------------------------

def run_teleop_keyboard() -> None:
    """The jammer from a keyboard (teleop_twist_keyboard's layout) on /jammer/cmd_vel,
    repeated at ~repeat_rate; a released key stops it after ~key_timeout."""
    import os
    import select
    import sys
    import termios
    import tty
    from airground_formation.teleop import HELP, KeyboardTeleop
    rospy.init_node("teleop_keyboard")
    try:
        core = KeyboardTeleop(speed=_number("speed", 0.3, positive=True), turn=_number("turn", 0.5, positive=True),
                              max_speed=_number("max_speed", 0.5, positive=True),
                              max_turn=_number("max_turn", 0.5, positive=True),
                              key_timeout=_number("key_timeout", 0.5, positive=True))
        rate = _number("repeat_rate", 10.0, positive=True)
    except ValueError as exc:
        _fatal("teleop_keyboard", exc)
    topic = _param("topic", "/jammer/cmd_vel")
    pub = rospy.Publisher(topic, Twist, queue_size=1)
    stdin = sys.stdin
    if not stdin.isatty():
        _fatal("teleop_keyboard", RuntimeError("stdin is not a terminal (run it in a terminal, "
                                               "e.g. rosrun, or launch-prefix=\"xterm -e\")"))
    saved = termios.tcgetattr(stdin)
    print(HELP, flush=True)
    period = 1.0 / rate
    try:
        tty.setraw(stdin.fileno())
        next_pub = 0.0
        while not rospy.is_shutdown():
            ready, _, _ = select.select([stdin], [], [], period / 2)
            now = rospy.get_time()
            if ready:
                # read the descriptor itself: a buffered read(1) would keep the keys that
                # arrived together in Python's buffer, where select() cannot see them
                keys = os.read(stdin.fileno(), 64).decode("latin-1")
                if "\x03" in keys:  # CTRL-C
                    break
                for key in keys:
                    status = core.key(key, now)
                    if status:
                        sys.stdout.write(status + "\r\n")
                        sys.stdout.flush()
            if now >= next_pub or ready:
                v, w = core.command(now)
                msg = Twist()
                msg.linear.x, msg.angular.z = v, w
                pub.publish(msg)
                next_pub = now + period
    finally:
        pub.publish(Twist())
        termios.tcsetattr(stdin, termios.TCSADRAIN, saved)


def run_teleop_joy() -> None:
    """The jammer from a joystick: sensor_msgs/Joy in (the joy driver), Twist out while the
    enable (dead-man) button is held, one zero Twist when it is released."""
    from sensor_msgs.msg import Joy
    from airground_formation.teleop import JoyTeleop
    rospy.init_node("teleop_joy")
    try:
        core = JoyTeleop(enable_button=_index("enable_button", 0),
                         axis_linear=_index("axis_linear", 1),
                         axis_angular=_index("axis_angular", 0),
                         scale_linear=_number("scale_linear", 0.5),
                         scale_angular=_number("scale_angular", 0.5))
    except ValueError as exc:
        _fatal("teleop_joy", exc)
    pub = rospy.Publisher(_param("topic", "/jammer/cmd_vel"), Twist, queue_size=1)

    def on_joy(msg):
        cmd = core.joy(msg.axes, msg.buttons)
        if cmd is not None:
            out = Twist()
            out.linear.x, out.angular.z = cmd
            pub.publish(out)

    rospy.Subscriber("/joy", Joy, on_joy, queue_size=1)
    rospy.spin()


def run_jammer_script() -> None:
    """The scenario's scripted jammer (``jammer.path``, :mod:`jammer`) on /jammer/cmd_vel
    at ~rate Hz, from the mocap poses. Time 0 is the start of the run as the formation
    monitor counts it: the first drone command. Zero before it, while the jammer's pose
    is stale, outside the legs, and once the last goal is reached."""
    rospy.init_node("jammer_script")
    try:
        scenario = load_scenario(_param("scenario", "jammer"))
        if not scenario.jammer_path:
            raise ValueError("scenario {!r} has no jammer.path".format(scenario.name))
        script = JammerScript(scenario.jammer_path, JammerLimits(
            r=_number("r", 0.1, positive=True), gain=_number("gain", 1.0, positive=True),
            v_max=_number("v_max", 0.5, positive=True), omega_max=_number("omega_max", 0.5, positive=True)))
        rate = _number("rate", 50.0, positive=True)
    except Exception as exc:
        _fatal("jammer_script", exc)
    lock = threading.Lock()
    tracks = {b: TrackedBody(_pose_limits().for_body(b), track_velocity=False)
              for b in ("jammer", "drone", "g1", "g2")}
    for body, track in tracks.items():
        rospy.Subscriber(POSE_TOPIC.format(body), PoseStamped, _tracker_callback(track, lock),
                         queue_size=1)
    pub = rospy.Publisher(_param("topic", "/jammer/cmd_vel"), Twist, queue_size=1)
    state = {"t0": None, "leg": None}

    def on_drone_command(_msg):
        with lock:
            if state["t0"] is None:
                state["t0"] = rospy.get_time()

    rospy.Subscriber("/drone/cmd_attitude", AttitudeCommand, on_drone_command, queue_size=1)

    def tick(_event):
        now = rospy.get_time()
        with lock:
            fresh = {b: t.last for b, t in tracks.items() if not t.stale(now)}
            t0 = state["t0"]
        cmd = Twist()
        if "jammer" not in fresh:
            rospy.logwarn_throttle(2.0, "jammer_script: jammer pose stale, standing still")
        elif t0 is not None:
            t = now - t0
            leg = script.leg(t)
            if leg is not state["leg"]:
                state["leg"] = leg
                rospy.loginfo("jammer_script: %.1f s: %s", t, leg)
            j = fresh.pop("jammer")
            cmd.linear.x, cmd.angular.z = script.command(
                t, (j.x, j.y, j.yaw), {b: (s.x, s.y) for b, s in fresh.items()})
        pub.publish(cmd)

    _timer(1.0 / rate, tick)
    rospy.spin()
