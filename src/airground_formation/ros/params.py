"""The nodes' parameters: every private parameter of :mod:`airground_formation.ros` is read
through these, so that a bad value ends the node with an error that names the node and the
parameter (exit status 2).

The readers take the parameter's name as a literal string (``params.number("v_max", 0.5)``);
the readers of several parameters at once read each one with ``rospy.get_param("~name")``.
What the nodes do with the values (timers, topics, the start gate) is in
:mod:`.wiring`, :mod:`.start_stop` and :mod:`.controller_loop`.
"""

import rospy

from airground_formation.errors import ConfigError
from airground_formation.ros.wiring import fatal
from airground_formation.station import protocol
from airground_formation.station.tracking import PoseLimits
from airground_formation.study.scenario import load_scenario
from airground_formation.synthesis.gains import load_controller_gains
from airground_formation.validation import (finite_float, finite_vector, nonnegative_int,
                                            port_number)


def param(name, default):
    """``~name`` as it is (the caller validates it), or ``default``."""
    return rospy.get_param("~" + name, default)


def _number(value, name, positive=False, nonnegative=False):
    try:
        return finite_float(value, "~" + name, None, positive=positive, nonnegative=nonnegative)
    except ConfigError as exc:
        fatal(rospy.get_name(), exc)


def number(name, default, positive=False, nonnegative=False):
    """A finite float parameter; a bad value ends the node with an error naming it."""
    return _number(param(name, default), name, positive=positive, nonnegative=nonnegative)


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


def choice(name, default, choices):
    value = param(name, default)
    if value not in choices:
        fatal(rospy.get_name(), ConfigError("~" + name, "must be one of {}, got {!r}".format(
            ", ".join(choices), value)))
    return value


def scenario_and_gains():
    """(scenario, controller gains) of ~scenario and ~gains (default: the scenario's)."""
    scenario = load_scenario(rospy.get_param("~scenario", "triangle_top"))
    gains = load_controller_gains(rospy.get_param("~gains", "") or scenario.gains_path)
    return scenario, gains


def body_speeds():
    raw = rospy.get_param("~body_max_speed", {"drone": 3.0})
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
    """The pose filter's limits: ~arena_min, ~arena_max, ~max_speed, ~body_max_speed,
    ~stale_timeout."""
    try:
        lo = finite_vector(rospy.get_param("~arena_min", [-10.0, -10.0, -0.5]), 3,
                           "~arena_min")
        hi = finite_vector(rospy.get_param("~arena_max", [10.0, 10.0, 5.0]), 3, "~arena_max")
        return PoseLimits(arena_min=tuple(float(v) for v in lo),
                          arena_max=tuple(float(v) for v in hi),
                          max_speed=_number(rospy.get_param("~max_speed", 1.0), "max_speed",
                                            positive=True),
                          body_max_speed=body_speeds(),
                          stale_timeout=_number(rospy.get_param("~stale_timeout", 0.1),
                                                "stale_timeout", positive=True))
    except ConfigError as exc:
        fatal(rospy.get_name(), exc)
    except ValueError as exc:
        fatal(rospy.get_name(), ConfigError("~arena_min/~arena_max", str(exc)))


def bodies(default):
    """~bodies: a non-empty list of body names (drone, g1, g2, jammer)."""
    raw = rospy.get_param("~bodies", default)
    known = protocol.BODIES
    if not isinstance(raw, list) or not raw or any(b not in known for b in raw):
        fatal(rospy.get_name(), ConfigError("~bodies", "must be a non-empty list of {}, got "
                                             "{!r}".format(", ".join(known), raw)))
    return [str(b) for b in raw]
