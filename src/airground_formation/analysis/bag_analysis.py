"""Formation errors, t-bar and collisions from a bag of the live system or the study.

No ROS needed: :mod:`airground_formation.analysis.bagfile` reads the poses chunk by chunk (and
recovers what it can from unindexed or truncated bags). The six errors of (33) are
formed at every drone pose from the newest pose of each ground robot
(:mod:`airground_formation.core.formation`, as the formation monitor forms them live),
batch by batch as the chunks arrive; drone poses more than 0.5 s apart break the settled
stretch. Memory is a chunk, the
accumulators and a decimated copy of the trajectories for the figure (at most
``MAX_PLOT_POINTS`` samples), whatever the length of the bag. t-bar follows (33): the time
of the first sample after the last one at which some |error| >= eps.
"""

import csv
import math
import os
from dataclasses import dataclass, field
from typing import Any, Dict, List, Mapping, Optional, Tuple

import numpy as np

from airground_formation.analysis.bagfile import BagFormatError, PoseStreams, ReadReport
from airground_formation.analysis.guard_time import GUARD_TOPICS, guard_active_time
from airground_formation.core import apf
from airground_formation.core.formation import DroneJoin, formation_errors
from airground_formation.core.settling import SettledStretch, within
from airground_formation.errors import AirGroundError, ConfigError
from airground_formation.study.scenario import Scenario
from airground_formation.validation import check_keys, load_yaml_mapping

DEFAULT_TOPICS = {body: "/vrpn_client_node/{}/pose".format(body)
                  for body in ("drone", "g1", "g2", "jammer")}
REQUIRED_BODIES = ("drone", "g1", "g2")
ERROR_NAMES = ("e_ax", "e_ay", "e_da1x", "e_da1y", "e_d12x", "e_d12y")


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
    epsilon: float
    samples: int
    start: float                 # s from the first message: the first drone sample used
    end: float
    final_errors: Tuple[float, ...]
    t_bar: Optional[float]
    t_bar_1: Optional[float]
    t_bar_2: Optional[float]
    min_center_distance_12: float
    collision_intervals: List[Tuple[float, Optional[float]]]
    broken_intervals: List[Tuple[float, Optional[float]]]
    min_obstacle_distance: Dict[str, Dict[str, float]]   # robot -> obstacle -> centre distance
    min_obstacle_clearance: Dict[str, Dict[str, float]]  # ... minus radius and d_Safe
    plot_drone_xy: np.ndarray    # decimated trajectories, for the figure
    plot_g1_pose: np.ndarray
    plot_g2_pose: np.ndarray
    plot_jammer_xy: np.ndarray
    report: ReadReport = field(default_factory=ReadReport)
    window: Tuple[Optional[float], Optional[float]] = (None, None)
    guard_active_s: Optional[float] = None   # None: the run had no guard topics
    origin: Optional[float] = None   # the stamp (or record time) of t = 0: the first pose

    @property
    def formation_reached(self) -> bool:
        return self.t_bar is not None

    @property
    def collided(self) -> bool:
        return bool(self.collision_intervals)

    def as_dict(self) -> Dict[str, Any]:
        rep = self.report
        return {
            "bag": self.path, "t_bar": self.t_bar, "t_bar_1": self.t_bar_1, "t_bar_2": self.t_bar_2,
            "formation_reached": self.formation_reached, "collided": self.collided,
            "min_center_distance_12": self.min_center_distance_12,
            "collision_intervals": [list(i) for i in self.collision_intervals],
            "broken_intervals": [list(i) for i in self.broken_intervals],
            "min_obstacle_distance": self.min_obstacle_distance,
            "min_obstacle_clearance": self.min_obstacle_clearance,
            "final_errors": [float(e) for e in self.final_errors],
            "epsilon": self.epsilon, "samples": self.samples, "start": self.start,
            **({} if self.guard_active_s is None else {"guard_active_s": self.guard_active_s}),
            "end": self.end, "window": list(self.window), "origin": self.origin,
            "recovered": {"messages": rep.messages, "chunks": rep.chunks,
                          "truncated": rep.truncated, "unreadable_chunks": rep.unreadable_chunks,
                          "problems": list(rep.problems)},
        }


#: The figure keeps at most this many samples of each trajectory (every k-th sample).
MAX_PLOT_POINTS = 5000


class StreamIntervals:
    """Intervals [start, end) where a condition holds, from consecutive (times, mask) batches."""

    def __init__(self) -> None:
        self.closed = []  # type: List[Tuple[float, Optional[float]]]
        self.open = None  # type: Optional[float]

    def add(self, t: np.ndarray, mask: np.ndarray) -> None:
        if not len(t):
            return
        if self.open is not None and not mask[0]:
            self.closed.append((self.open, float(t[0])))
            self.open = None
        for a, b in intervals(t, mask):
            if self.open is not None:   # the open interval continues at t[0]
                a, self.open = self.open, None
            if b is None:
                self.open = a
            else:
                self.closed.append((a, b))

    def finish(self) -> List[Tuple[float, Optional[float]]]:
        return self.closed + ([(self.open, None)] if self.open is not None else [])


class Decimator:
    """Keeps every k-th row of a stream, doubling k whenever more than ``limit`` are kept."""

    def __init__(self, limit: int, width: int) -> None:
        self.limit, self.width = limit, width
        self.stride = 1
        self.count = 0
        self.parts = []  # type: List[np.ndarray]
        self.kept = 0

    def add(self, rows: np.ndarray) -> None:
        picked = rows[(self.count + np.arange(len(rows))) % self.stride == 0]
        self.count += len(rows)
        self.parts.append(picked)
        self.kept += len(picked)
        if self.kept > self.limit:
            merged = np.vstack(self.parts)[::2]
            self.parts, self.kept, self.stride = [merged], len(merged), 2 * self.stride

    def result(self) -> np.ndarray:
        return np.vstack(self.parts) if self.parts else np.zeros((0, self.width))


def _yaw(rows: np.ndarray) -> np.ndarray:
    qx, qy, qz, qw = rows[:, 5], rows[:, 6], rows[:, 7], rows[:, 8]
    return np.arctan2(2.0 * (qw * qz + qx * qy), 1.0 - 2.0 * (qy * qy + qz * qz))


def _update_min(table: Dict[str, float], key: str, values: np.ndarray) -> None:
    if np.any(np.isfinite(values)):
        table[key] = min(table.get(key, math.inf), float(np.nanmin(values)))


class _Analysis:
    """The accumulators of one bag's analysis."""

    def __init__(self, scenario: Scenario, eps: float, lo: float, hi: float, r: float,
                 d_safe: float, obstacle_radius: float, jammer_radius: float, writer) -> None:
        self.scenario, self.eps, self.lo, self.hi, self.r = scenario, eps, lo, hi, r
        self.collision_distance = 2.0 * d_safe
        self.d_safe = d_safe
        self.obstacle_radius = obstacle_radius
        self.jammer_radius = jammer_radius
        self.writer = writer
        self.join = DroneJoin(bodies=("g1", "g2", "jammer"))
        self.samples = 0
        self.first = self.last = None  # type: Optional[float]
        self.final = ()  # type: Tuple[float, ...]
        self.min_d12 = math.inf
        self.settle = {k: SettledStretch(eps) for k in ("all", "g1", "g2")}
        self.collisions, self.broken = StreamIntervals(), StreamIntervals()
        self.reached = False
        self.obstacles = {"g1": {}, "g2": {}}  # type: Dict[str, Dict[str, float]]
        self.clearances = {"g1": {}, "g2": {}}  # type: Dict[str, Dict[str, float]]
        self.plot = Decimator(MAX_PLOT_POINTS, 8)
        self.jammer_plot = Decimator(MAX_PLOT_POINTS, 2)

    def process(self, upto: float) -> None:
        """Analyse the drone samples up to ``upto``, once both ground robots are known there."""
        batch = self.join.take(upto)
        t = batch.t
        if not len(t):
            return
        keep = (t >= self.lo) & (t <= self.hi)
        if not np.any(keep):
            return
        t, ax, ay = t[keep], batch.drone[keep, 0], batch.drone[keep, 1]
        g1, g2, jam = (batch.bodies[b][keep] for b in ("g1", "g2", "jammer"))
        breaks = batch.breaks[keep]
        errors, d12 = formation_errors(ax, ay, g1, g2, self.scenario.target, self.r)
        settled = within(errors, self.eps)   # NaN: not settled
        self.settle["all"].add(t, errors, breaks)
        self.settle["g1"].add(t, errors[:, 2:4], breaks)
        self.settle["g2"].add(t, errors[:, 4:6], breaks)
        self.collisions.add(t, d12 <= self.collision_distance)
        if not self.reached and np.any(settled):
            first = int(np.argmax(settled))
            self.reached = True
            self.broken.add(t[first:], ~settled[first:])
        elif self.reached:
            self.broken.add(t, ~settled)
        if np.any(np.isfinite(d12)):
            self.min_d12 = min(self.min_d12, float(np.nanmin(d12)))
        sources = [("obstacle_{}".format(i), ox, oy, self.obstacle_radius)
                   for i, (ox, oy) in enumerate(self.scenario.obstacles)]
        sources.append(("jammer", jam[:, 0], jam[:, 1], self.jammer_radius))
        for name, g in (("g1", g1), ("g2", g2)):
            for key, ox, oy, radius in sources:
                d = np.hypot(g[:, 0] - ox, g[:, 1] - oy)
                _update_min(self.obstacles[name], key, d)
                _update_min(self.clearances[name], key, apf.clearance(d, radius, self.d_safe))
        self.samples += len(t)
        self.first = float(t[0]) if self.first is None else self.first
        self.last = float(t[-1])
        self.final = tuple(float(e) for e in errors[-1])
        self.plot.add(np.column_stack([ax, ay, g1, g2]))
        seen = np.isfinite(jam[:, 0])
        if np.any(seen):
            self.jammer_plot.add(jam[seen, :2])
        if self.writer is not None:
            for k in range(len(t)):
                self.writer.writerow(["{:.6f}".format(t[k])]
                                     + ["{:.6g}".format(x) for x in errors[k]]
                                     + ["{:.6g}".format(d12[k])])


def analyze_bag(path: str, scenario: Scenario, topics: Optional[Mapping[str, str]] = None,
                epsilon: Optional[float] = None, start: Optional[float] = None,
                end: Optional[float] = None, time_source: str = "header", r: float = 0.18,
                d_safe: float = 0.13, obstacle_radius: Optional[float] = None,
                jammer_radius: float = 0.13, csv_path: Optional[str] = None) -> BagAnalysis:
    """Analyse the run in ``path`` against ``scenario``.

    ``start``/``end`` (s from the bag's first message) select a window; ``time_source``
    is ``header`` (stamps) or ``bag`` (record time); ``csv_path`` receives the error
    series as it is computed. Distances to obstacles are between centres; their
    clearances take off the obstacle's radius (the scenario's ``obstacle_radius`` for
    the cones, ``jammer_radius`` for the jammer) and d_Safe, as the monitor does.
    """
    if obstacle_radius is None:
        obstacle_radius = scenario.obstacle_radius
    if time_source not in ("header", "bag"):
        raise ConfigError("time", "must be header or bag, got {!r}".format(time_source))
    topics = dict(DEFAULT_TOPICS if topics is None else topics)
    eps = scenario.epsilon if epsilon is None else epsilon
    col = 1 if time_source == "header" else 0
    body_of = {t: b for b, t in topics.items()}
    handle = open(csv_path, "w", newline="", encoding="utf-8") if csv_path else None
    writer = csv.writer(handle) if handle is not None else None
    if writer is not None:
        writer.writerow(("t",) + ERROR_NAMES + ("center_distance_12",))
    job = _Analysis(scenario, eps, -math.inf if start is None else start,
                    math.inf if end is None else end, r, d_safe, obstacle_radius,
                    jammer_radius, writer)
    seen = set()
    origin = []  # type: List[float]

    def on_block(topic: str, rows: np.ndarray) -> None:
        body = body_of.get(topic)
        rows = rows[np.all(np.isfinite(rows[:, 1:]), axis=1) & np.isfinite(rows[:, col])]
        if body is None or not len(rows):
            return
        seen.add(body)
        if not origin:
            origin.append(float(rows[:, col].min()))
        rel = rows[:, col] - origin[0]
        if body == "drone":
            job.join.add_drone(np.column_stack([rel, rows[:, 2], rows[:, 3]]))
        else:
            job.join.add(body, np.column_stack([rel, rows[:, 2], rows[:, 3], _yaw(rows)]))

    def on_chunk() -> None:
        # Every topic of the chunk has been delivered (the jammer's poses may come after
        # the drone's within a chunk): the drone samples up to both ground robots' newest
        # pose can be analysed now.
        upto = job.join.reached()
        if math.isfinite(upto):
            job.process(upto)

    streams = PoseStreams(path, topics.values(), on_block, on_chunk)
    try:
        report = streams.read()
        job.process(math.inf)
    except BagFormatError as exc:
        raise BagError(str(exc)) from None
    except OSError as exc:
        raise BagError("{}: {}".format(path, exc)) from None
    finally:
        if handle is not None:
            handle.close()
    missing = [topics[b] for b in REQUIRED_BODIES if b not in seen]
    if missing:
        present = sorted({c.topic for c in streams.connections.values()})
        raise BagError("{}: missing pose topics {}; topics present: {}{}".format(
            path, ", ".join(missing), ", ".join(present) or "none",
            "" if not report.damaged else " (damaged bag: {} messages recovered)".format(
                report.messages)))
    if not job.samples:
        raise BagError("{}: no drone pose in the window {} to {} s".format(path, start, end))
    traj = job.plot.result()
    # rosbags reads the guard's Bool messages, but opening a bag reads all of its index (about
    # 1 s for 288 000 messages): only when the bag has a guard topic (the guard was on).
    guard_s = None
    if any(c.topic in GUARD_TOPICS for c in streams.connections.values()):
        guard_s = guard_active_time(path, start, end)
    return BagAnalysis(
        path=os.path.basename(path), epsilon=eps, samples=job.samples, start=job.first,
        end=job.last, final_errors=job.final, t_bar=job.settle["all"].since,
        t_bar_1=job.settle["g1"].since, t_bar_2=job.settle["g2"].since,
        min_center_distance_12=job.min_d12, collision_intervals=job.collisions.finish(),
        broken_intervals=job.broken.finish(), min_obstacle_distance=job.obstacles,
        min_obstacle_clearance=job.clearances,
        plot_drone_xy=traj[:, 0:2], plot_g1_pose=traj[:, 2:5], plot_g2_pose=traj[:, 5:8],
        plot_jammer_xy=job.jammer_plot.result(), report=report, window=(start, end),
        guard_active_s=guard_s, origin=origin[0] if origin else None)
