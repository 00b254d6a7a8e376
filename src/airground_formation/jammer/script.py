"""The scripted jammer: a path of legs that drives the fourth robot as a person would in
Fig. 12 (close to G2, away, then close to G1), for tests and demos. ROS-free.

Schema (the ``jammer.path`` key of a scenario file)::

    jammer:
      start: [2.0, 0.5, 3.1416]
      path:                                    # legs, in order of their start time
        - {at: 15.0, approach: g2, distance: 0.45}   # chase G2, stop 0.45 m short of it
        - {at: 27.0, goal: [2.0, 0.5]}               # drive to a point and stop there
        - {at: 45.0, approach: g1, distance: 0.45}
        - {at: 57.0, goal: [2.0, -1.5]}

``at`` is in seconds from the start of the run (the first drone command, the monitor's t = 0);
a leg lasts until the next leg's ``at``; before the first leg and after the last goal is
reached the jammer stands still. The node ``jammer_script`` feeds poses in and publishes
the (v, omega) of :meth:`JammerScript.command` on /jammer/cmd_vel, like a teleop node.

The law is that of the ground robots, with its own R (``JammerLimits.r``): the point R
ahead of the centre (2) is moved with a saturated proportional velocity u = k (p* - p),
turned into (v, omega) by the inverse feedback linearisation and the limits of Section 4
(:func:`~airground_formation.core.models.unicycle_command`).
"""

import math
from dataclasses import dataclass
from typing import Any, Mapping, Optional, Sequence, Tuple

from airground_formation.core import models
from airground_formation.errors import ConfigError
from airground_formation.validation import check_keys, finite_float, finite_vector

#: Robots a leg may approach.
APPROACHABLE = ("g1", "g2", "drone")


@dataclass(frozen=True)
class JammerLeg:
    """One leg: from ``at`` (s) drive to ``goal`` or chase ``approach`` up to ``distance``."""

    at: float
    goal: Optional[Tuple[float, float]] = None
    approach: Optional[str] = None
    distance: float = 0.0


def parse_path(raw: Any, source: Optional[str] = None, prefix: str = "jammer.path"
               ) -> Tuple[JammerLeg, ...]:
    """Validate the list of legs; errors name the key (``jammer.path[1].goal``)."""
    if raw is None:
        return ()
    if not isinstance(raw, (list, tuple)):
        raise ConfigError(prefix, "must be a list of legs, got {!r}".format(raw), source)
    legs = []
    for i, item in enumerate(raw):
        key = "{}[{}]".format(prefix, i)
        check_keys(item, ("at",), ("goal", "approach", "distance"), prefix=key + ".",
                   source=source)
        at = finite_float(item["at"], key + ".at", source, nonnegative=True)
        if legs and at <= legs[-1].at:
            raise ConfigError(key + ".at", "legs must start in increasing order ({} after {})"
                              .format(at, legs[-1].at), source)
        has_goal, has_approach = "goal" in item, "approach" in item
        if has_goal == has_approach:
            raise ConfigError(key, "needs exactly one of goal or approach", source)
        if has_goal:
            if "distance" in item:
                raise ConfigError(key + ".distance", "only for an approach leg", source)
            goal = tuple(float(v) for v in finite_vector(item["goal"], 2, key + ".goal", source))
            legs.append(JammerLeg(at=at, goal=goal))
        else:
            target = item["approach"]
            if target not in APPROACHABLE:
                raise ConfigError(key + ".approach", "must be one of {}, got {!r}".format(
                    ", ".join(APPROACHABLE), target), source)
            distance = finite_float(item.get("distance", 0.5), key + ".distance", source,
                                    positive=True)
            legs.append(JammerLeg(at=at, approach=target, distance=distance))
    return tuple(legs)


@dataclass(frozen=True)
class JammerLimits:
    """The jammer's steering: point R ahead (m), gain (1/s), limits of Section 4."""

    r: float = 0.1
    gain: float = 1.0
    v_max: float = 0.5
    omega_max: float = 0.5
    tolerance: float = 0.05     # m: a goal this close is reached


class JammerScript:
    """(v, omega) of the jammer at time ``t`` (s from the start of the run)."""

    def __init__(self, legs: Sequence[JammerLeg], limits: JammerLimits = JammerLimits()) -> None:
        self.legs = tuple(legs)
        self.limits = limits

    def leg(self, t: float) -> Optional[JammerLeg]:
        """The leg in force at ``t``; None before the first."""
        current = None
        for leg in self.legs:
            if leg.at <= t:
                current = leg
        return current

    def aim(self, t: float, jammer: Tuple[float, float], robots: Mapping[str, Tuple[float, float]]
            ) -> Optional[Tuple[float, float]]:
        """The point the jammer's centre heads for at ``t``; None to stand still.

        An approach leg aims at the point ``distance`` short of the robot on the line from
        the robot to the jammer; it stands still while the robot's pose is unknown."""
        leg = self.leg(t)
        if leg is None:
            return None
        if leg.goal is not None:
            return leg.goal
        robot = robots.get(leg.approach)
        if robot is None:
            return None
        dx, dy = jammer[0] - robot[0], jammer[1] - robot[1]
        norm = math.hypot(dx, dy)
        if norm < 1e-9:
            return robot
        return robot[0] + leg.distance * dx / norm, robot[1] + leg.distance * dy / norm

    def command(self, t: float, jammer: Tuple[float, float, float],
                robots: Mapping[str, Tuple[float, float]]) -> Tuple[float, float]:
        """(v, omega) for the jammer at pose (x, y, theta); (0, 0) when there is no aim or
        the aim is within ``tolerance``."""
        lim = self.limits
        x, y, theta = jammer
        aim = self.aim(t, (x, y), robots)
        if aim is None or math.hypot(aim[0] - x, aim[1] - y) <= lim.tolerance:
            return 0.0, 0.0
        # The point R ahead moves with u; with u = k (aim - centre) the centre ends on aim.
        ux, uy = lim.gain * (aim[0] - x), lim.gain * (aim[1] - y)
        speed = math.hypot(ux, uy)
        if speed > lim.v_max:
            ux, uy = ux * lim.v_max / speed, uy * lim.v_max / speed
        v, omega = models.unicycle_command(theta, ux, uy, lim.r, lim.v_max, lim.omega_max)
        return float(v), float(omega)
