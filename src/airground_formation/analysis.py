"""Formation errors, t-bar and collisions from a bag of the live system or the study.

Reads with rosbags (no ROS needed), streaming: poses of the vrpn-style topics are
turned into the six errors of (33) at every drone pose, using the newest pose of each
ground robot, with the library's own error functions; nothing holds a list of messages.
"""

import math
import os
from dataclasses import dataclass
from typing import Dict, List, Optional

import numpy as np

from airground_formation import control, models
from airground_formation.errors import AirGroundError
from airground_formation.scenario import Scenario
from airground_formation.settling import settling_index

POSE_TOPICS = {body: "/vrpn_client_node/{}/pose".format(body) for body in ("drone", "g1", "g2")}


class BagError(AirGroundError):
    """A bag that cannot be analysed (unreadable, or missing topics)."""


@dataclass
class BagAnalysis:
    path: str
    times: np.ndarray          # s from the first drone pose
    errors: np.ndarray         # [N, 6] in the order of (33)
    center_distance_12: np.ndarray
    drone_xy: np.ndarray
    g1_pose: np.ndarray        # [N, 3]
    g2_pose: np.ndarray
    t_bar: Optional[float]
    t_bar_1: Optional[float]
    t_bar_2: Optional[float]
    collided: bool
    min_center_distance_12: float

    @property
    def formation_reached(self) -> bool:
        return self.t_bar is not None

    def as_dict(self) -> Dict[str, object]:
        return {"bag": self.path, "t_bar": self.t_bar, "t_bar_1": self.t_bar_1,
                "t_bar_2": self.t_bar_2, "formation_reached": self.formation_reached,
                "collided": self.collided, "min_center_distance_12": self.min_center_distance_12,
                "final_errors": [float(e) for e in self.errors[-1]], "samples": len(self.times),
                "duration": float(self.times[-1]) if len(self.times) else 0.0}


def _opt(times: np.ndarray, idx: int) -> Optional[float]:
    return None if idx < 0 else float(times[idx])


def analyze_bag(path: str, scenario: Scenario, r: float = 0.18, d_safe: float = 0.13,
                epsilon: Optional[float] = None) -> BagAnalysis:
    """Errors (33), t-bar, t-bar_1, t-bar_2 and collisions of the run recorded in ``path``."""
    from rosbags.rosbag1 import Reader, ReaderError
    from rosbags.typesys import Stores, get_typestore
    store = get_typestore(Stores.ROS1_NOETIC)
    eps = scenario.epsilon if epsilon is None else epsilon
    latest = {}  # type: Dict[str, tuple]
    rows = []    # type: List[tuple]
    try:
        with Reader(path) as reader:
            present = {c.topic for c in reader.connections}
            missing = [t for t in POSE_TOPICS.values() if t not in present]
            if missing:
                raise BagError("{}: missing topics {}; present: {}".format(
                    path, ", ".join(missing), ", ".join(sorted(present)) or "none"))
            conns = [c for c in reader.connections if c.topic in POSE_TOPICS.values()]
            body_of = {t: b for b, t in POSE_TOPICS.items()}
            for conn, _, raw in reader.messages(connections=conns):
                msg = store.deserialize_ros1(raw, conn.msgtype)
                p, q = msg.pose.position, msg.pose.orientation
                stamp = msg.header.stamp.sec + msg.header.stamp.nanosec * 1e-9
                yaw = math.atan2(2.0 * (q.w * q.z + q.x * q.y), 1.0 - 2.0 * (q.y * q.y + q.z * q.z))
                body = body_of[conn.topic]
                latest[body] = (stamp, p.x, p.y, yaw)
                if body == "drone" and "g1" in latest and "g2" in latest:
                    rows.append(latest["drone"] + latest["g1"][1:] + latest["g2"][1:])
    except ReaderError as exc:
        raise BagError("{}: cannot read the bag: {}".format(path, exc)) from None
    if not rows:
        raise BagError("{}: no sample with all three bodies".format(path))
    arr = np.array(rows)
    t = arr[:, 0] - arr[0, 0]
    r1x, r1y = models.point_ahead(arr[:, 4], arr[:, 5], arr[:, 6], r)
    r2x, r2y = models.point_ahead(arr[:, 7], arr[:, 8], arr[:, 9], r)
    e_ax, _, e_ay, _ = control.drone_errors(arr[:, 1], arr[:, 2], 0.0 * t, 0.0 * t,
                                            scenario.target)
    e1 = control.g1_errors(r1x, r1y, arr[:, 1], arr[:, 2], scenario.target)
    e2 = control.g2_errors(r2x, r2y, r1x, r1y, scenario.target)
    errors = np.column_stack([e_ax, e_ay, e1[0], e1[1], e2[0], e2[1]])
    d12 = np.hypot(arr[:, 7] - arr[:, 4], arr[:, 8] - arr[:, 5])
    return BagAnalysis(
        path=os.path.basename(path), times=t, errors=errors, center_distance_12=d12,
        drone_xy=arr[:, 1:3], g1_pose=arr[:, 4:7], g2_pose=arr[:, 7:10],
        t_bar=_opt(t, int(settling_index(errors, eps))),
        t_bar_1=_opt(t, int(settling_index(errors[:, 2:4], eps))),
        t_bar_2=_opt(t, int(settling_index(errors[:, 4:6], eps))),
        collided=bool(np.any(d12 <= 2.0 * d_safe)), min_center_distance_12=float(d12.min()))
