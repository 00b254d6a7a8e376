"""Parameters and helpers shared by the node modules of :mod:`airground_formation.ros`.

Every parameter is read through these, so that a bad value ends the node with an error
that names the node and the parameter (exit status 2). Topics follow design.md section 4.
"""

import sys

import rospy
from std_msgs.msg import Bool
from std_srvs.srv import Trigger

from airground_formation.errors import ConfigError
from airground_formation.msg import FormationState
from airground_formation.ros.subscriptions import WatchedSubscriber
from airground_formation.station import protocol
from airground_formation.station.stamps import stamp_parts
from airground_formation.station.start import StartGate
from airground_formation.station.tracking import PoseLimits, TrackedBody
from airground_formation.study.scenario import load_scenario
from airground_formation.synthesis.gains import load_controller_gains
from airground_formation.validation import (finite_float, finite_vector, nonnegative_int,
                                            port_number)

POSE_TOPIC = "/vrpn_client_node/{}/pose"


def param(name, default):
    return rospy.get_param("~" + name, default)


def number(name, default, positive=False, nonnegative=False):
    """A finite float parameter; a bad value ends the node with an error naming it."""
    try:
        return finite_float(param(name, default), "~" + name, None,
                            positive=positive, nonnegative=nonnegative)
    except ConfigError as exc:
        fatal(rospy.get_name(), exc)


def port(name, default, allow_zero=False):
    try:
        return port_number(param(name, default), "~" + name, None, allow_zero)
    except ConfigError as exc:
        fatal(rospy.get_name(), exc)


def index(name, default):
    try:
        return nonnegative_int(param(name, default), "~" + name)
    except ConfigError as exc:
        fatal(rospy.get_name(), exc)


def scenario_and_gains():
    scenario = load_scenario(param("scenario", "triangle_top"))
    gains = load_controller_gains(param("gains", "") or scenario.gains_path)
    return scenario, gains


def body_speeds():
    raw = param("body_max_speed", {"drone": 3.0})
    if not isinstance(raw, dict):
        fatal(rospy.get_name(), ConfigError("~body_max_speed", "must be a mapping body: m/s, "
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
        fatal(rospy.get_name(), exc)
    return tuple(sorted(speeds.items()))


def pose_limits():
    try:
        lo = finite_vector(param("arena_min", [-10.0, -10.0, -0.5]), 3, "~arena_min")
        hi = finite_vector(param("arena_max", [10.0, 10.0, 5.0]), 3, "~arena_max")
        return PoseLimits(arena_min=tuple(float(v) for v in lo),
                          arena_max=tuple(float(v) for v in hi),
                          max_speed=number("max_speed", 1.0, positive=True),
                          body_max_speed=body_speeds(),
                          stale_timeout=number("stale_timeout", 0.1, positive=True))
    except ConfigError as exc:
        fatal(rospy.get_name(), exc)
    except ValueError as exc:
        fatal(rospy.get_name(), ConfigError("~arena_min/~arena_max", str(exc)))


def bodies(default):
    """~bodies: a non-empty list of body names (drone, g1, g2, jammer)."""
    raw = param("bodies", default)
    known = protocol.BODIES
    if not isinstance(raw, list) or not raw or any(b not in known for b in raw):
        fatal(rospy.get_name(), ConfigError("~bodies", "must be a non-empty list of {}, got "
                                             "{!r}".format(", ".join(known), raw)))
    return [str(b) for b in raw]


def choice(name, default, choices):
    value = param(name, default)
    if value not in choices:
        fatal(rospy.get_name(), ConfigError("~" + name, "must be one of {}, got {!r}".format(
            ", ".join(choices), value)))
    return value


def ros_time(seconds: float) -> rospy.Time:
    """``seconds`` as a rospy.Time rounded to the nanosecond (``rospy.Time.from_sec``
    truncates: station/stamps.py says why that matters)."""
    return rospy.Time(*stamp_parts(seconds))


def pose_tuple(msg):
    p, q = msg.pose.position, msg.pose.orientation
    return (msg.header.stamp.to_sec(), p.x, p.y, p.z, q.x, q.y, q.z, q.w)


def tracker_callback(track: TrackedBody, lock):
    def callback(msg):
        with lock:
            track.update(*pose_tuple(msg))
    return callback


def step_reporter(body: str):
    """``report(own, reference, now, wall, compute, command, ok, trigger)``, publishing a
    ControlStep on /<body>/control_step after each step, when ~publish_steps is true
    (default false: None, the node publishes nothing more). ``own``, ``reference``: the
    samples the step used (or None); ``wall``: time.time() when the step began;
    ``compute``: (perf_counter, thread_time) seconds of the library call."""
    if not param("publish_steps", False):
        return None
    from airground_formation.msg import ControlStep
    pub = rospy.Publisher("/{}/control_step".format(body), ControlStep, queue_size=50)

    def report(own, reference, now, wall, compute, command, ok, trigger):
        msg = ControlStep()
        msg.wall_time = wall
        if own is not None:
            msg.header.stamp = ros_time(own.stamp)
        msg.body = body
        msg.reference_stamp = reference.stamp if reference is not None else 0.0
        msg.step_time = now
        msg.compute_time, msg.compute_cpu_time = compute
        msg.command, msg.ok, msg.trigger = list(command), bool(ok), trigger
        pub.publish(msg)
    return report


def schedule(dt: float):
    """The node's StepSchedule from ~trigger (timer, the default, or pose)."""
    from airground_formation.station.controllers import TRIGGERS, StepSchedule
    return StepSchedule(dt, choice("trigger", "timer", TRIGGERS))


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


def fatal(what: str, exc) -> None:
    rospy.logfatal("%s: %s", what, exc)
    raise SystemExit(2)




STATE_TOPIC = "/formation/state"


def start_gate(lock, on_change=None, watched=None):
    """A StartGate fed by the supervisor's latched /formation/state (~start_barrier false:
    always open, for tests that show the graph without the barrier). ``on_change(gate)``
    is called, under ``lock``, when the state changes. ``watched``: a list the
    subscription is appended to (a WatchedSubscriber, for watch_subscriptions)."""
    gate = StartGate(enabled=bool(param("start_barrier", rospy.get_param("/start_barrier", True))))

    def callback(msg):
        with lock:
            before = (gate.state, gate.resume_time)
            gate.update(msg.state, msg.start_time.to_sec(), msg.resume_time.to_sec())
            if on_change is not None and (gate.state, gate.resume_time) != before:
                on_change(gate)
    sub = WatchedSubscriber(STATE_TOPIC, FormationState, callback, queue_size=10)
    if watched is not None:
        watched.append(sub)
    return gate


def readiness_reporter(agent, every=5):
    """report(ready), to call at every control tick: the agent's readiness on
    /formation/ready/<agent> (std_msgs/Bool) at every ``every``-th call, which the
    supervisor counts only while it keeps coming (READY_TIMEOUT)."""
    pub = rospy.Publisher("/formation/ready/" + agent, Bool, queue_size=1)
    calls = [0]

    def report(ready):
        calls[0] += 1
        if calls[0] % every == 0:
            pub.publish(Bool(data=bool(ready)))
    return report


def fleet_stop(who):
    """Call the supervisor's /formation/stop (std_srvs/Trigger) for ``who``; a failure is
    logged, never raised (the robots' watchdogs stop them if the station is gone)."""
    try:
        rospy.wait_for_service("/formation/stop", timeout=1.0)
        answer = rospy.ServiceProxy("/formation/stop", Trigger)()
        rospy.logwarn("%s: emergency stop: %s", who, answer.message)
    except (rospy.ROSException, rospy.ServiceException) as exc:
        rospy.logerr("%s: emergency stop failed: %s", who, exc)


#: Values of ~multicast_group that mean unicast.
UNICAST = ("", "none", "unicast")


def natnet_client(bodies):
    """A NatNetClient from the relay's NatNet parameters (~server, ~command_port,
    ~data_port, ~multicast_group, ~local_address, ~up_axis, ~bodies_map,
    ~natnet_version, ~drop_before_server_info); a bad value ends the node naming it."""
    from airground_formation.station.natnet_client import NatNetClient
    name = rospy.get_name()
    texts = {}
    for key, default, empty_ok in (("server", "127.0.0.1", False),
                                   ("multicast_group", "239.255.42.99", True),
                                   ("local_address", "127.0.0.1", False)):
        value = param(key, default)
        if empty_ok and (value is None or "_{}:=".format(key) in sys.argv or (
                isinstance(value, str) and value.strip().lower() in UNICAST)):
            # rospy (and roslaunch) ignore an empty `_multicast_group:=""` (the shell passes
            # `_multicast_group:=`): it is read from the command line here; "unicast" and
            # "none" say the same where an empty value cannot be given (roslaunch args)
            value = ""
        if not isinstance(value, str) or not (value or empty_ok):
            fatal(name, ConfigError("~" + key, "must be {} string, got {!r}".format(
                "a" if empty_ok else "a non-empty", value)))
        texts[key] = value
    drop = param("drop_before_server_info", False)
    if not isinstance(drop, bool):
        fatal(name, ConfigError("~drop_before_server_info", "must be true or false, got "
                                "{!r}".format(drop)))
    mapping = param("bodies_map", {})
    if mapping is None:
        mapping = {}
    version = param("natnet_version", "3.1")
    try:
        return NatNetClient(texts["server"], port("command_port", 1510),
                            port("data_port", 1511), texts["multicast_group"],
                            texts["local_address"], choice("up_axis", "y", ("y", "z")),
                            mapping, bodies, version if isinstance(version, (str, float))
                            else repr(version), drop)
    except ConfigError as exc:
        fatal(name, ConfigError("~" + exc.key, exc.message))
    except OSError as exc:
        fatal(name, "cannot bind the NatNet sockets (~local_address {}, ~data_port {}, "
                    "~multicast_group {!r}): {}".format(texts["local_address"],
                                                        param("data_port", 1511),
                                                        texts["multicast_group"], exc))
