"""Scenario files: start poses, the desired formation, obstacles (config/scenarios/).

Schema (docs/study.md, "Scenario files")::

    name: triangle_top
    duration: 120.0          # s
    epsilon: 0.10            # m, for t-bar (33)
    drone: {start: [x, y], desired: [x, y]}   # frame I, m; desired = (x_A^d, y_A^d)
    g1: {start: [x, y, theta]}                # centre of rotation, heading in rad
    g2: {start: [x, y, theta]}
    delta_a1: [dx, dy]       # Delta_A1^d
    delta_12: [dx, dy]       # Delta_12^d
    obstacles: []            # static obstacles, [[x, y], ...]
    gains: gains_simulation.yaml   # optional, relative to config/ (or absolute)
    jammer: {start: [x, y, theta]} # optional: a fourth robot, an obstacle driven by a person
                                   # (and an optional scripted path: see jammer/script.py)
    obstacle_radius: 0.1           # optional: physical radius of the static obstacles (m)
    start_delay: {drone: 0.0, g1: 1.0, g2: 0.0}   # optional (s, default 0 each): until its
                                   # delay has passed, an agent's controller outputs zero
    guard: false                   # optional: the collision guard (core/guard.py), beyond
                                   # the paper; off by default (the paper's method)
    avoidance: paper               # optional: paper (default: the APF (26)-(28) between the
                                   # robots) or safe (core/avoidance.py: no repulsion between
                                   # the robots, a circulation, the reciprocal guard; implies
                                   # the guard, and 'guard: false' beside it is an error)
    drone_bias: [roll, pitch]      # optional (rad, default 0): the drone's attitude trim
                                   # bias, added to the attitude it flies (stub and study)
    drone_wind: [ax, ay]           # optional (m/s^2, world frame {I}, default 0): a steady
                                   # wind's acceleration on the drone

Unknown keys, missing keys, wrong lengths and non-finite numbers are
:class:`~airground_formation.errors.ConfigError` naming the key.
"""

import os
from dataclasses import dataclass, replace
from typing import Any, Mapping, Optional, Tuple

import numpy as np

from airground_formation.core.avoidance import AVOIDANCE_MODES
from airground_formation.core.control import FormationTarget
from airground_formation.errors import ConfigError
from airground_formation.jammer.script import JammerLeg, parse_path
from airground_formation.validation import check_keys, finite_float, finite_vector, load_yaml_mapping

#: The package's config/ folder, where scenario names and relative gain paths resolve.
CONFIG_DIR = os.path.normpath(os.path.join(os.path.dirname(os.path.realpath(__file__)), "..", "..", "..",
                                           "config"))
SCENARIO_DIR = os.path.join(CONFIG_DIR, "scenarios")
DEFAULT_GAINS = "gains_simulation.yaml"

_REQUIRED = ("name", "duration", "epsilon", "drone", "g1", "g2", "delta_a1", "delta_12",
             "obstacles")
_OPTIONAL = ("gains", "description", "jammer", "obstacle_radius", "start_delay", "guard",
             "drone_bias", "drone_wind", "avoidance")

#: Largest |trim bias| (rad) and |wind| (m/s^2) a scenario may give: beyond, the
#: small-angle model (5) and the inner loop's tilt limit no longer describe the drone.
MAX_DRONE_BIAS = 0.2
MAX_DRONE_WIND = 2.0

#: The agents of ``start_delay``, in the order of :attr:`Scenario.start_delay`.
AGENTS = ("drone", "g1", "g2")


@dataclass(frozen=True)
class Scenario:
    """A validated scenario."""

    name: str
    duration: float
    epsilon: float
    drone_start: Tuple[float, float]
    g1_start: Tuple[float, float, float]
    g2_start: Tuple[float, float, float]
    target: FormationTarget
    obstacles: Tuple[Tuple[float, float], ...]
    gains_path: str
    description: str = ""
    source: Optional[str] = None
    jammer_start: Optional[Tuple[float, float, float]] = None
    obstacle_radius: float = 0.0
    jammer_path: Tuple[JammerLeg, ...] = ()
    start_delay: Tuple[float, float, float] = (0.0, 0.0, 0.0)   # s: drone, g1, g2
    guard: bool = False
    drone_bias: Tuple[float, float] = (0.0, 0.0)   # rad: roll phi, pitch theta
    drone_wind: Tuple[float, float] = (0.0, 0.0)   # m/s^2, world frame {I}
    avoidance: str = "paper"                       # paper or safe (core/avoidance.py)
    guard_implied: bool = False                    # guard on only because avoidance is safe


def parse_drone_disturbance(value: Any, key: str, source: Optional[str] = None
                            ) -> Tuple[float, float]:
    """``drone_bias`` [roll, pitch] (rad) or ``drone_wind`` [ax, ay] (m/s^2): two finite
    numbers, each within the key's bound (None: zero)."""
    if value is None:
        return 0.0, 0.0
    bound = MAX_DRONE_BIAS if key == "drone_bias" else MAX_DRONE_WIND
    vec = finite_vector(value, 2, key, source)
    if np.any(np.abs(vec) > bound):
        raise ConfigError(key, "each component must be within +-{:g} {}, got {}".format(
            bound, "rad" if key == "drone_bias" else "m/s^2", list(_tuple(vec))), source)
    return float(vec[0]), float(vec[1])


def parse_start_delay(value: Any, source: Optional[str] = None,
                      base: Tuple[float, float, float] = (0.0, 0.0, 0.0)
                      ) -> Tuple[float, float, float]:
    """``{drone: s, g1: s, g2: s}`` (any subset; the others keep ``base``) as a triple."""
    if value is None:
        return base
    if not isinstance(value, Mapping):
        raise ConfigError("start_delay", "must be a mapping of agent: seconds (agents: {}), "
                          "got {!r}".format(", ".join(AGENTS), value), source)
    out = list(base)
    for agent, seconds in value.items():
        key = "start_delay.{}".format(agent)
        if agent not in AGENTS:
            raise ConfigError(key, "unknown agent (agents: {})".format(", ".join(AGENTS)), source)
        out[AGENTS.index(agent)] = finite_float(seconds, key, source, nonnegative=True)
    return out[0], out[1], out[2]


def _tuple(vec: np.ndarray) -> tuple:
    return tuple(float(x) for x in vec)


def parse_scenario(data: Mapping[str, Any], source: Optional[str] = None) -> Scenario:
    """Validate a scenario mapping."""
    check_keys(data, _REQUIRED, _OPTIONAL, source=source)
    name = data["name"]
    if not isinstance(name, str) or not name:
        raise ConfigError("name", "must be a non-empty string, got {!r}".format(name), source)
    duration = finite_float(data["duration"], "duration", source, positive=True)
    epsilon = finite_float(data["epsilon"], "epsilon", source, positive=True)
    check_keys(data["drone"], ("start", "desired"), prefix="drone.", source=source)
    drone_start = finite_vector(data["drone"]["start"], 2, "drone.start", source)
    desired = finite_vector(data["drone"]["desired"], 2, "drone.desired", source)
    starts = []
    for robot in ("g1", "g2"):
        check_keys(data[robot], ("start",), prefix=robot + ".", source=source)
        starts.append(finite_vector(data[robot]["start"], 3, robot + ".start", source))
    delta_a1 = finite_vector(data["delta_a1"], 2, "delta_a1", source)
    delta_12 = finite_vector(data["delta_12"], 2, "delta_12", source)
    obstacles_raw = data["obstacles"]
    if obstacles_raw is None:
        obstacles_raw = []
    if not isinstance(obstacles_raw, (list, tuple)):
        raise ConfigError("obstacles", "must be a list of [x, y], got {!r}".format(obstacles_raw),
                          source)
    obstacles = tuple(_tuple(finite_vector(o, 2, "obstacles[{}]".format(i), source))
                      for i, o in enumerate(obstacles_raw))
    gains = data.get("gains", DEFAULT_GAINS)
    if not isinstance(gains, str) or not gains:
        raise ConfigError("gains", "must be a file name, got {!r}".format(gains), source)
    base = os.path.dirname(source) if source else CONFIG_DIR
    candidates = [gains] if os.path.isabs(gains) else [os.path.join(base, gains),
                                                       os.path.join(CONFIG_DIR, gains)]
    gains_path = next((p for p in candidates if os.path.isfile(p)), None)
    if gains_path is None:
        raise ConfigError("gains", "no such file: {}".format(" or ".join(candidates)), source)
    jammer_start, jammer_path = None, ()
    if data.get("jammer") is not None:
        check_keys(data["jammer"], ("start",), ("path",), prefix="jammer.", source=source)
        jammer_start = _tuple(finite_vector(data["jammer"]["start"], 3, "jammer.start", source))
        jammer_path = parse_path(data["jammer"].get("path"), source)
    obstacle_radius = finite_float(data.get("obstacle_radius", 0.0), "obstacle_radius", source,
                                   nonnegative=True)
    start_delay = parse_start_delay(data.get("start_delay"), source)
    avoidance = data.get("avoidance", "paper")
    if avoidance not in AVOIDANCE_MODES:
        raise ConfigError("avoidance", "must be one of {}, got {!r}".format(
            ", ".join(AVOIDANCE_MODES), avoidance), source)
    guard_implied = avoidance == "safe" and data.get("guard") is None
    guard = data.get("guard", avoidance == "safe")
    if not isinstance(guard, bool):
        raise ConfigError("guard", "must be true or false, got {!r}".format(guard), source)
    if avoidance == "safe" and not guard:
        raise ConfigError("guard", "must be true with 'avoidance: safe' (its reciprocal guard "
                          "is what keeps the robots apart), got false", source)
    drone_bias = parse_drone_disturbance(data.get("drone_bias"), "drone_bias", source)
    drone_wind = parse_drone_disturbance(data.get("drone_wind"), "drone_wind", source)
    description = data.get("description", "")
    if not isinstance(description, str):
        raise ConfigError("description", "must be a string", source)
    return Scenario(name=name, duration=duration, epsilon=epsilon,
                    drone_start=_tuple(drone_start), g1_start=_tuple(starts[0]),
                    g2_start=_tuple(starts[1]),
                    target=FormationTarget(*(_tuple(desired) + _tuple(delta_a1) + _tuple(delta_12))),
                    obstacles=obstacles, gains_path=os.path.normpath(gains_path),
                    description=description, source=source, jammer_start=jammer_start,
                    obstacle_radius=obstacle_radius, jammer_path=jammer_path,
                    start_delay=start_delay, guard=guard, drone_bias=drone_bias,
                    drone_wind=drone_wind, avoidance=avoidance, guard_implied=guard_implied)


def with_avoidance(scenario: Scenario, avoidance: str) -> Scenario:
    """The scenario in another avoidance mode (``simulate --avoidance``, the launch files'
    ``avoidance:=``): ``safe`` turns the guard on with it; ``paper`` leaves it on only when
    it was asked for (a ``guard`` key, ``--guard``), not when ``safe`` implied it."""
    if avoidance not in AVOIDANCE_MODES:
        raise ConfigError("avoidance", "must be one of {}, got {!r}".format(
            ", ".join(AVOIDANCE_MODES), avoidance), scenario.source)
    if avoidance == "safe":
        return replace(scenario, avoidance=avoidance, guard=True,
                       guard_implied=scenario.guard_implied or not scenario.guard)
    # back to paper: the guard only where it was asked for, not where safe implied it
    return replace(scenario, avoidance=avoidance, guard_implied=False,
                   guard=scenario.guard and not scenario.guard_implied)


def resolve_scenario_path(name_or_file: str) -> str:
    """A scenario file path from a file name or a shipped scenario's name."""
    if os.path.isfile(name_or_file):
        return name_or_file
    shipped = os.path.join(SCENARIO_DIR, name_or_file + ".yaml")
    if os.path.isfile(shipped):
        return shipped
    names = sorted(f[:-5] for f in os.listdir(SCENARIO_DIR) if f.endswith(".yaml")) \
        if os.path.isdir(SCENARIO_DIR) else []
    raise ConfigError("<scenario>", "{!r} is neither a file nor a shipped scenario (shipped: {})"
                      .format(name_or_file, ", ".join(names) or "none"))


def load_scenario(name_or_file: str) -> Scenario:
    """Load a scenario by shipped name (``triangle_top``) or file path."""
    path = resolve_scenario_path(name_or_file)
    return parse_scenario(load_yaml_mapping(path), source=path)
