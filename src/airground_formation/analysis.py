"""Formation errors, t-bar and collisions from a bag of the live system or the study.

No ROS needed: :mod:`airground_formation.bagfile` reads the poses chunk by chunk (and
recovers what it can from unindexed or truncated bags). The six errors of (33) are
formed at every drone pose from the newest pose of each ground robot, with the library's
own error functions, and t-bar, t-bar_1, t-bar_2 with :mod:`settling`.
"""

import csv
import math
import os
from dataclasses import dataclass, field
from typing import Any, Dict, List, Mapping, Optional, Tuple

import numpy as np

from airground_formation import control, models
from airground_formation.bagfile import BagFormatError, PoseStreams, ReadReport
from airground_formation.errors import AirGroundError, ConfigError
from airground_formation.scenario import Scenario
from airground_formation.settling import settling_index
from airground_formation.validation import check_keys, load_yaml_mapping

DEFAULT_TOPICS = {body: "/vrpn_client_node/{}/pose".format(body)
                  for body in ("drone", "g1", "g2", "jammer")}
REQUIRED_BODIES = ("drone", "g1", "g2")
ERROR_NAMES = ("e_ax", "e_ay", "e_da1x", "e_da1y", "e_d12x", "e_d12y")
#: A ground robot's newest pose older than this (s) at a drone sample makes it a gap (NaN).
MAX_POSE_AGE = 0.5


class BagError(AirGroundError):
    """A bag that cannot be analysed (not a bag, or missing topics)."""


def load_topic_map(path: Optional[str]) -> Dict[str, str]:
    """The pose topic of each body: the vrpn defaults, overridden by a small YAML file
    ``{drone: /topic, g1: ..., g2: ..., jammer: ...}``."""
    topics = dict(DEFAULT_TOPICS)
    if path is None:
        return topics
    data = load_yaml_mapping(path)
    check_keys(data, (), tuple(DEFAULT_TOPICS), source=path)
    for body, topic in data.items():
        if not isinstance(topic, str) or not topic.startswith("/"):
            raise ConfigError(body, "must be a topic name starting with '/', got {!r}".format(
                topic), path)
        topics[body] = topic
    return topics


def intervals(times: np.ndarray, mask: np.ndarray) -> List[Tuple[float, Optional[float]]]:
    """[start, end) time intervals where ``mask`` holds; end None when it lasts to the end."""
    out = []  # type: List[Tuple[float, Optional[float]]]
    if not len(mask):
        return out
    edges = np.diff(np.concatenate([[0], mask.astype(np.int8), [0]]))
    starts, ends = np.flatnonzero(edges == 1), np.flatnonzero(edges == -1)
    for a, b in zip(starts, ends):
        out.append((float(times[a]), float(times[b]) if b < len(times) else None))
    return out


@dataclass
class BagAnalysis:
    path: str
    times: np.ndarray          # s from the first message of the bag, at each drone pose
    errors: np.ndarray         # [N, 6], the order of (33)
    center_distance_12: np.ndarray
    drone_xy: np.ndarray
    g1_pose: np.ndarray        # [N, 3] x, y, yaw
    g2_pose: np.ndarray
    jammer_xy: np.ndarray      # [M, 2] (empty without a jammer)
    epsilon: float
    t_bar: Optional[float]
    t_bar_1: Optional[float]
    t_bar_2: Optional[float]
    collision_intervals: List[Tuple[float, Optional[float]]]
    broken_intervals: List[Tuple[float, Optional[float]]]
    min_obstacle_distance: Dict[str, Dict[str, float]]
    report: ReadReport = field(default_factory=ReadReport)
    window: Tuple[Optional[float], Optional[float]] = (None, None)

    @property
    def formation_reached(self) -> bool:
        return self.t_bar is not None

    @property
    def collided(self) -> bool:
        return bool(self.collision_intervals)

    @property
    def min_center_distance_12(self) -> float:
        return float(np.nanmin(self.center_distance_12))

    def as_dict(self) -> Dict[str, Any]:
        rep = self.report
        return {
            "bag": self.path, "t_bar": self.t_bar, "t_bar_1": self.t_bar_1, "t_bar_2": self.t_bar_2,
            "formation_reached": self.formation_reached, "collided": self.collided,
            "min_center_distance_12": self.min_center_distance_12,
            "collision_intervals": [list(i) for i in self.collision_intervals],
            "broken_intervals": [list(i) for i in self.broken_intervals],
            "min_obstacle_distance": self.min_obstacle_distance,
            "final_errors": [float(e) for e in self.errors[-1]],
            "epsilon": self.epsilon, "samples": int(len(self.times)),
            "start": float(self.times[0]), "end": float(self.times[-1]),
            "window": list(self.window),
            "recovered": {"messages": rep.messages, "chunks": rep.chunks,
                          "truncated": rep.truncated, "unreadable_chunks": rep.unreadable_chunks,
                          "problems": list(rep.problems)},
        }

    def write_csv(self, path: str) -> None:
        with open(path, "w", newline="", encoding="utf-8") as handle:
            writer = csv.writer(handle)
            writer.writerow(("t",) + ERROR_NAMES + ("center_distance_12",))
            for t, e, d in zip(self.times, self.errors, self.center_distance_12):
                writer.writerow(["{:.6f}".format(t)] + ["{:.6g}".format(x) for x in e]
                                + ["{:.6g}".format(d)])


def _read(path: str, topics: Mapping[str, str]):
    blocks = {}  # type: Dict[str, List[np.ndarray]]
    streams = PoseStreams(path, topics.values(), lambda t, rows: blocks.setdefault(t, []).append(rows))
    try:
        report = streams.read()
    except BagFormatError as exc:
        raise BagError(str(exc)) from None
    except OSError as exc:
        raise BagError("{}: {}".format(path, exc)) from None
    present = sorted({c.topic for c in streams.connections.values()})
    missing = [topics[b] for b in REQUIRED_BODIES if topics[b] not in blocks]
    if missing:
        raise BagError("{}: missing pose topics {}; topics present: {}{}".format(
            path, ", ".join(missing), ", ".join(present) or "none",
            "" if not report.damaged else " (damaged bag: {} messages recovered)".format(
                report.messages)))
    arrays = {b: np.vstack(blocks[t]) for b, t in topics.items() if t in blocks}
    return arrays, report


def analyze_bag(path: str, scenario: Scenario, topics: Optional[Mapping[str, str]] = None,
                epsilon: Optional[float] = None, start: Optional[float] = None,
                end: Optional[float] = None, time_source: str = "header", r: float = 0.18,
                d_safe: float = 0.13, obstacle_radius: float = 0.0) -> BagAnalysis:
    """Analyse the run in ``path`` against ``scenario``; ``start``/``end`` (s from the first
    message) select a window; ``time_source`` is ``header`` (stamps) or ``bag`` (record time)."""
    if time_source not in ("header", "bag"):
        raise ConfigError("time", "must be header or bag, got {!r}".format(time_source))
    topics = dict(DEFAULT_TOPICS if topics is None else topics)
    eps = scenario.epsilon if epsilon is None else epsilon
    arrays, report = _read(path, topics)
    col = 1 if time_source == "header" else 0
    for body, rows in arrays.items():
        keep = np.all(np.isfinite(rows[:, 1:]), axis=1) & np.isfinite(rows[:, col])
        rows = rows[keep]
        arrays[body] = rows[np.argsort(rows[:, col], kind="stable")]
    t0 = min(float(a[0, col]) for a in arrays.values() if len(a))
    drone = arrays["drone"]
    t = drone[:, col] - t0
    lo = -math.inf if start is None else start
    hi = math.inf if end is None else end
    sel = (t >= lo) & (t <= hi)
    if not np.any(sel):
        raise BagError("{}: no drone pose between {} and {} s (the bag spans 0 to {:.2f} s)".format(
            path, start, end, float(t[-1]) if len(t) else 0.0))
    drone, t = drone[sel], t[sel]

    def newest(body):
        rows = arrays[body]
        bt = rows[:, col] - t0
        idx = np.searchsorted(bt, t, side="right") - 1
        ok = idx >= 0
        idx = np.clip(idx, 0, len(rows) - 1)
        age = t - bt[idx]
        picked = rows[idx]
        x, y = picked[:, 2].copy(), picked[:, 3].copy()
        yaw = np.arctan2(2.0 * (picked[:, 8] * picked[:, 7] + picked[:, 5] * picked[:, 6]),
                         1.0 - 2.0 * (picked[:, 6] ** 2 + picked[:, 7] ** 2))
        bad = ~ok | (age > MAX_POSE_AGE)
        x[bad] = y[bad] = yaw[bad] = np.nan
        return x, y, yaw

    ax, ay = drone[:, 2], drone[:, 3]
    g1x, g1y, g1h = newest("g1")
    g2x, g2y, g2h = newest("g2")
    r1x, r1y = models.point_ahead(g1x, g1y, g1h, r)
    r2x, r2y = models.point_ahead(g2x, g2y, g2h, r)
    zero = 0.0 * t
    e_ax, _, e_ay, _ = control.drone_errors(ax, ay, zero, zero, scenario.target)
    e1 = control.g1_errors(r1x, r1y, ax, ay, scenario.target)
    e2 = control.g2_errors(r2x, r2y, r1x, r1y, scenario.target)
    errors = np.column_stack([e_ax, e_ay, e1[0], e1[1], e2[0], e2[1]])
    d12 = np.hypot(g2x - g1x, g2y - g1y)
    settled = np.all(np.abs(errors) < eps, axis=1)
    first_ok = int(np.argmax(settled)) if np.any(settled) else len(t)
    broken = np.zeros_like(settled)
    broken[first_ok:] = ~settled[first_ok:]
    obstacles = {}  # type: Dict[str, Dict[str, float]]
    jammer_xy = np.zeros((0, 2))
    if "jammer" in arrays:
        jx, jy, _ = newest("jammer")
        jammer_xy = np.column_stack([jx, jy])[np.isfinite(jx)]
    for name, (gx, gy) in (("g1", (g1x, g1y)), ("g2", (g2x, g2y))):
        dists = {}
        for i, (ox, oy) in enumerate(scenario.obstacles):
            dists["obstacle_{}".format(i)] = float(np.nanmin(np.hypot(gx - ox, gy - oy))) \
                - obstacle_radius
        if "jammer" in arrays:
            jx, jy, _ = newest("jammer")
            d = np.hypot(gx - jx, gy - jy)
            if np.any(np.isfinite(d)):
                dists["jammer"] = float(np.nanmin(d))
        obstacles[name] = dists
    return BagAnalysis(
        path=os.path.basename(path), times=t, errors=errors, center_distance_12=d12,
        drone_xy=np.column_stack([ax, ay]), g1_pose=np.column_stack([g1x, g1y, g1h]),
        g2_pose=np.column_stack([g2x, g2y, g2h]), jammer_xy=jammer_xy, epsilon=eps,
        t_bar=_time(t, settling_index(errors, eps)),
        t_bar_1=_time(t, settling_index(errors[:, 2:4], eps)),
        t_bar_2=_time(t, settling_index(errors[:, 4:6], eps)),
        collision_intervals=intervals(t, d12 <= 2.0 * d_safe),
        broken_intervals=intervals(t, broken),
        min_obstacle_distance=obstacles, report=report, window=(start, end))


def _time(t: np.ndarray, idx) -> Optional[float]:
    idx = int(idx)
    return None if idx < 0 else float(t[idx])
