"""The formation's errors (33) on stamped poses: each drone pose joined with the newest
pose of each ground robot, as the bag analysis and the formation monitor both form them.

The samples are the drone's poses, timed by their stamps. At a drone sample at time t a
ground robot contributes its newest pose stamped at or before t, if that pose is at most
``max_age`` old (else NaN: not known, so not settled). A gap of more than ``max_age``
between two drone samples breaks the settled stretch before the second: the formation is
not known to have held meanwhile. A drone sample is joined only once every ground robot's
stream has reached its time, so the result does not depend on the order or the moment in
which the poses of different bodies arrive: the monitor, fed live, and the analysis,
reading a bag, form the same samples from the same poses.
"""

import math
from typing import Dict, NamedTuple, Optional, Sequence, Tuple

import numpy as np

from airground_formation.core import control, models

#: A ground robot's newest pose older than this (s) at a drone sample makes it a gap (NaN);
#: drone samples further apart than this break the settled stretch.
MAX_POSE_AGE = 0.5


class NewestPose:
    """The newest pose of one body at given (increasing) times, from rows fed in about
    time order; keeps only the rows a later time may still need."""

    def __init__(self, max_age: float = MAX_POSE_AGE, horizon: float = math.inf) -> None:
        self.max_age = max_age
        self.horizon = horizon
        self.carry = None  # type: Optional[np.ndarray]
        self.pending = np.zeros((0, 4))  # time, x, y, yaw
        self.latest = -math.inf

    def add(self, rows: np.ndarray) -> None:
        """Rows (t, x, y, yaw). With a finite ``horizon``, rows older than ``latest -
        horizon - max_age`` are let go (the newest of them kept as the carry): a body
        whose poses come while nobody asks for them (no drone pose) stays bounded."""
        if len(rows):
            merged = np.vstack([self.pending, rows])
            self.pending = merged[np.argsort(merged[:, 0], kind="stable")]
            self.latest = max(self.latest, float(self.pending[-1, 0]))
            if math.isfinite(self.horizon):
                cut = int(np.searchsorted(self.pending[:, 0],
                                          self.latest - self.horizon - self.max_age))
                if cut > 0:
                    self.carry, self.pending = self.pending[cut - 1], self.pending[cut:]

    def at(self, times: np.ndarray) -> np.ndarray:
        """[n, 3] (x, y, yaw); NaN where no pose is at most ``max_age`` old."""
        rows = self.pending if self.carry is None else np.vstack([self.carry[None, :],
                                                                  self.pending])
        out = np.full((len(times), 3), np.nan)
        if len(rows) and len(times):
            idx = np.searchsorted(rows[:, 0], times, side="right") - 1
            picked = rows[np.clip(idx, 0, len(rows) - 1)]
            ok = (idx >= 0) & ((times - picked[:, 0]) <= self.max_age)
            out[ok] = picked[ok, 1:4]
            used = int(np.searchsorted(rows[:, 0], times[-1], side="right"))
            if used > 0:
                self.carry, self.pending = rows[used - 1], rows[used:]
        return out


class JoinedSamples(NamedTuple):
    """Drone samples joined with the ground robots' poses."""

    t: np.ndarray                  # [n] stamps
    drone: np.ndarray              # [n, 2] x, y
    bodies: Dict[str, np.ndarray]  # name -> [n, 3] x, y, yaw (NaN: no recent pose)
    breaks: np.ndarray             # [n] bool: more than max_age after the previous sample


class DroneJoin:
    """Drone samples joined, in stamp order, with the newest poses of ``bodies``.

    :meth:`take` returns the drone samples up to a time; :meth:`ready` the ones every
    body in ``required`` has reached (no pose still to come can change them). ``horizon``
    bounds what is kept when a body's poses stop (the live monitor's case); the bag
    analysis keeps everything (inf)."""

    def __init__(self, bodies: Sequence[str] = ("g1", "g2"),
                 required: Sequence[str] = ("g1", "g2"), max_age: float = MAX_POSE_AGE,
                 horizon: float = math.inf) -> None:
        self.max_age = max_age
        self.horizon = horizon
        self.required = tuple(required)
        self.joins = {b: NewestPose(max_age, horizon) for b in bodies}
        self._drone = []  # type: list
        self._newest_drone = -math.inf
        self._previous = None  # type: Optional[float]  # the last drone sample taken

    def add_drone(self, rows: np.ndarray) -> None:
        """[n, 3] rows (t, x, y) of drone poses."""
        if len(rows):
            rows = np.asarray(rows, dtype=float)
            self._drone.append(rows)
            self._newest_drone = max(self._newest_drone, float(rows[:, 0].max()))

    def add(self, body: str, rows: np.ndarray) -> None:
        """[n, 4] rows (t, x, y, yaw) of a ground body's poses."""
        self.joins[body].add(np.asarray(rows, dtype=float))

    def reached(self) -> float:
        """The time up to which every required body's poses are known."""
        return min(self.joins[b].latest for b in self.required)

    def ready(self) -> JoinedSamples:
        """The samples every required body has reached, and with a finite ``horizon``
        those more than ``horizon`` older than the newest drone pose, whatever has come
        (a body that is not tracked, or late by more than that, is missing: NaN)."""
        return self.take(max(self.reached(), self._newest_drone - self.horizon))

    def take(self, upto: float) -> JoinedSamples:
        """The drone samples stamped at or before ``upto``, joined; they are consumed."""
        if self._drone:
            rows = np.vstack(self._drone)
            rows = rows[np.argsort(rows[:, 0], kind="stable")]
        else:
            rows = np.zeros((0, 3))
        cut = int(np.searchsorted(rows[:, 0], upto, side="right"))
        batch, rest = rows[:cut], rows[cut:]
        self._drone = [rest] if len(rest) else []
        t = batch[:, 0]
        previous = np.concatenate([[self._previous if self._previous is not None
                                    else -math.inf], t[:-1]]) if len(t) else t
        breaks = (t - previous) > self.max_age
        if self._previous is None and len(t):
            breaks[0] = False        # the first sample: nothing before it to break
        if len(t):
            self._previous = float(t[-1])
        bodies = {b: j.at(t) for b, j in self.joins.items()}
        return JoinedSamples(t, batch[:, 1:3], bodies, breaks)


def formation_errors(drone_x, drone_y, g1, g2, target: control.FormationTarget,
                     r: float) -> Tuple[np.ndarray, np.ndarray]:
    """The six errors of (33), [n, 6] (e_Ax, e_Ay, e_DeltaA1 x, y, e_Delta12 x, y), and
    the G1-G2 centre distance [n], from the drone's position and the ground robots'
    poses ``g1``, ``g2`` ([n, 3] x, y, yaw): the errors (9)-(11) at the points R (2)."""
    g1, g2 = np.asarray(g1, dtype=float), np.asarray(g2, dtype=float)
    drone_x, drone_y = np.asarray(drone_x, dtype=float), np.asarray(drone_y, dtype=float)
    r1x, r1y = models.point_ahead(g1[:, 0], g1[:, 1], g1[:, 2], r)
    r2x, r2y = models.point_ahead(g2[:, 0], g2[:, 1], g2[:, 2], r)
    zero = 0.0 * drone_x
    e_ax, _, e_ay, _ = control.drone_errors(drone_x, drone_y, zero, zero, target)
    e1 = control.g1_errors(r1x, r1y, drone_x, drone_y, target)
    e2 = control.g2_errors(r2x, r2y, r1x, r1y, target)
    errors = np.column_stack([e_ax, e_ay, e1[0], e1[1], e2[0], e2[1]])
    d12 = np.hypot(g2[:, 0] - g1[:, 0], g2[:, 1] - g1[:, 1])
    return errors, d12
