"""ROS 1 bags of the topics the live system records, written with rosbags.

Topics (design.md section 4):

* ``/vrpn_client_node/<body>/pose`` (geometry_msgs/PoseStamped, frame ``world``)
  for the bodies ``drone``, ``g1``, ``g2`` (and ``jammer``), at the mocap rate;
* ``/drone/cmd_attitude`` (airground_formation/AttitudeCommand),
  ``/g1/cmd_vel`` and ``/g2/cmd_vel`` (geometry_msgs/Twist), at 1/dt;
* ``/formation/error`` (airground_formation/FormationError), at 1/dt.

Bag time equals the header stamps. rosbags' Writer writes the index only on
close, so a bag is always written inside a ``with`` block.

The messages of a simulated run (some 60 000 for a minute of it) are packed here in the
ROS 1 serialization (little-endian, no padding; a string is its uint32 length and bytes),
not built as rosbags message objects and serialized one by one: that took three quarters of
the time of writing the bag. The bytes are the same: test_bags.py pins those of a run's
every message and holds the packed messages to rosbags' serializer.
"""

import math
import os
import struct
from typing import Dict, Iterator, List, Tuple

import numpy as np

from airground_formation.core.settling import SettledStretch

MSG_DIR = os.path.normpath(os.path.join(os.path.dirname(os.path.realpath(__file__)), "..", "..", "..",
                                        "msg"))
CUSTOM_TYPES = ("AttitudeCommand", "ControlStep", "FormationError", "FormationState",
                "LinkStatus", "MocapStatus", "ObstacleArray", "ObstacleDistances")
PACKAGE = "airground_formation"

POSE_TOPIC = "/vrpn_client_node/{}/pose"
ATTITUDE_TOPIC = "/drone/cmd_attitude"
CMD_VEL_TOPIC = "/{}/cmd_vel"
ERROR_TOPIC = "/formation/error"

#: Stamps of simulated bags start here (s since the epoch), so that every stamp is valid.
SIM_EPOCH = 1700000000.0
#: Height (m) at which the simulated drone flies.
HOVER_HEIGHT = 1.0


def typestore():
    """A ROS 1 Noetic typestore with this package's messages registered."""
    from rosbags.typesys import Stores, get_typestore, get_types_from_msg
    store = get_typestore(Stores.ROS1_NOETIC)
    types = {}
    for name in CUSTOM_TYPES:
        with open(os.path.join(MSG_DIR, name + ".msg"), "r", encoding="utf-8") as handle:
            types.update(get_types_from_msg(handle.read(), "{}/msg/{}".format(PACKAGE, name)))
    store.register(types)
    return store


def yaw_quaternion(yaw: float) -> Tuple[float, float, float, float]:
    """(x, y, z, w) of a rotation by ``yaw`` about z."""
    return 0.0, 0.0, math.sin(0.5 * yaw), math.cos(0.5 * yaw)


def drone_quaternion(phi: float, theta: float) -> Tuple[float, float, float, float]:
    """(x, y, z, w) of the drone's attitude in the ENU world frame, yaw 0.

    The paper's (5) in {F} reads ddx^I = g phi and ddy^I = -g theta in the world
    frame, which is a REP 103 body (FLU) pitched by phi and rolled by theta.
    """
    roll, pitch = theta, phi
    cr, sr = math.cos(0.5 * roll), math.sin(0.5 * roll)
    cp, sp = math.cos(0.5 * pitch), math.sin(0.5 * pitch)
    return sr * cp, cr * sp, -sr * sp, cr * cp


def _stamp_parts(t: float) -> Tuple[int, int]:
    """(sec, nanosec) of a ROS time ``t`` (s)."""
    sec = int(math.floor(t))
    return sec, int(round((t - sec) * 1e9)) % 1000000000


def _stamp(store, t: float):
    sec, nanosec = _stamp_parts(t)
    return store.types["builtin_interfaces/msg/Time"](sec=sec, nanosec=nanosec)


def _header(store, t: float, seq: int, frame: str = "world"):
    header_cls = store.types["std_msgs/msg/Header"]
    return header_cls(seq=seq, stamp=_stamp(store, t), frame_id=frame)


# The ROS 1 serialization of the messages of a simulated run (the fields in the order of
# their .msg files): std_msgs/Header is uint32 seq, time stamp (sec, uint32 nsec; sec packed
# signed, as rosbags' builtin_interfaces/Time holds it: the same bytes up to 2038), string
# frame_id; then Pose (Point x, y, z; Quaternion x, y, z, w), Twist (linear x, y, z;
# angular x, y, z), AttitudeCommand (roll, pitch), FormationError (six errors,
# center_distance_12, bool collision as one byte, t_bar, held_for).
_HEADER_HEAD = struct.Struct("<IiII")
_POSE = struct.Struct("<7d")
_TWIST = struct.Struct("<6d")
_ATTITUDE = struct.Struct("<2d")
_FORMATION_ERROR = struct.Struct("<7d?2d")


def header_bytes(t: float, seq: int, frame: str = "world") -> bytes:
    """A std_msgs/Header of stamp ``t``, serialized (ROS 1)."""
    sec, nanosec = _stamp_parts(t)
    raw = frame.encode("utf-8")
    return _HEADER_HEAD.pack(seq, sec, nanosec, len(raw)) + raw


def pose_stamped_bytes(stamp: float, seq: int, x: float, y: float, z: float,
                       q: Tuple[float, float, float, float], frame: str = "world") -> bytes:
    """:func:`pose_stamped`'s message, serialized (ROS 1)."""
    return header_bytes(stamp, seq, frame) + _POSE.pack(x, y, z, q[0], q[1], q[2], q[3])


def interpolate_poses(times: np.ndarray, traj: np.ndarray, rate: float) -> Iterator[Tuple[float, np.ndarray]]:
    """Samples of a trajectory at ``rate`` Hz, linear between simulation steps.

    Explicit Euler moves each body along a straight line at constant speed within a
    step, so linear interpolation of positions (and of headings, unwrapped) is the
    simulated motion itself; the drone attitude is held (zero-order hold).
    """
    t_mocap = np.arange(times[0], times[-1] + 1e-9, 1.0 / rate)
    idx = np.clip(np.searchsorted(times, t_mocap, side="right") - 1, 0, len(times) - 2)
    frac = (t_mocap - times[idx]) / (times[idx + 1] - times[idx])
    unwrapped = traj.copy()
    for col in (6, 9):
        unwrapped[:, col] = np.unwrap(traj[:, col])
    a, b = unwrapped[idx], unwrapped[idx + 1]
    out = a + (b - a) * frac[:, None]
    out[:, 10:] = a[:, 10:]
    for t, row in zip(t_mocap, out):
        yield float(t), row


def running_settling(times: np.ndarray, errors: np.ndarray, eps: float) -> Tuple[np.ndarray, np.ndarray]:
    """t-bar as it evolves (the FormationError fields t_bar, held_for) at each sample.

    t_bar[k]: start of the settled stretch that sample k belongs to, from times[0]
    (NaN while not settled); held_for[k]: how long it has lasted at sample k.
    """
    stretch = SettledStretch(eps)
    t_bar = np.full(len(times), np.nan)
    held = np.zeros(len(times))
    for k in range(len(times)):
        since = stretch.update(times[k], errors[k])
        if since is not None:
            t_bar[k] = since - times[0]
            held[k] = times[k] - since
    return t_bar, held


def pose_stamped(store, stamp: float, seq: int, x: float, y: float, z: float,
                 q: Tuple[float, float, float, float], frame: str = "world"):
    """A geometry_msgs/PoseStamped of ``store`` (the vrpn_client_ros pose message)."""
    types = store.types
    pose = types["geometry_msgs/msg/Pose"](
        position=types["geometry_msgs/msg/Point"](x=float(x), y=float(y), z=float(z)),
        orientation=types["geometry_msgs/msg/Quaternion"](x=q[0], y=q[1], z=q[2], w=q[3]))
    return types["geometry_msgs/msg/PoseStamped"](header=_header(store, stamp, seq, frame),
                                                  pose=pose)


def simulation_messages(times: np.ndarray, traj: np.ndarray, errors: np.ndarray,
                        d12: np.ndarray, collision_distance: float, epsilon: float,
                        mocap_rate: float = 120.0) -> List[Tuple[float, str, str, bytes]]:
    """All messages of a simulated run as (time, topic, type, serialized message), sorted
    by time."""
    out = []  # type: List[Tuple[float, str, str, bytes]]
    pose_type = "geometry_msgs/msg/PoseStamped"
    for seq, (t, row) in enumerate(interpolate_poses(times, traj, mocap_rate)):
        stamp = SIM_EPOCH + t
        bodies = (("drone", row[0], row[1], HOVER_HEIGHT, drone_quaternion(row[10], row[11])),
                  ("g1", row[4], row[5], 0.0, yaw_quaternion(row[6])),
                  ("g2", row[7], row[8], 0.0, yaw_quaternion(row[9])))
        for body, x, y, z, q in bodies:
            out.append((stamp, POSE_TOPIC.format(body), pose_type,
                        pose_stamped_bytes(stamp, seq, x, y, z, q)))
    t_bar, held = running_settling(times, errors, epsilon)
    for k, t in enumerate(times):
        stamp = SIM_EPOCH + float(t)
        row = traj[k]
        out.append((stamp, ATTITUDE_TOPIC, PACKAGE + "/msg/AttitudeCommand",
                    header_bytes(stamp, k, "flair") + _ATTITUDE.pack(row[10], row[11])))
        for body, v, w in (("g1", row[12], row[13]), ("g2", row[14], row[15])):
            out.append((stamp, CMD_VEL_TOPIC.format(body), "geometry_msgs/msg/Twist",
                        _TWIST.pack(v, 0.0, 0.0, 0.0, 0.0, w)))
        e = errors[k]
        out.append((stamp, ERROR_TOPIC, PACKAGE + "/msg/FormationError",
                    header_bytes(stamp, k) + _FORMATION_ERROR.pack(
                        e[0], e[1], e[2], e[3], e[4], e[5], d12[k],
                        bool(d12[k] <= collision_distance), t_bar[k], held[k])))
    out.sort(key=lambda item: item[0])
    return out


def write_messages(path: str, store, messages: List[Tuple[float, str, str, object]]) -> Dict[str, int]:
    """Write (time, topic, type, message) tuples to a ROS 1 bag; returns counts per topic.
    A message is a message object of ``store`` or its ROS 1 serialization (bytes)."""
    from rosbags.rosbag1 import Writer
    if os.path.exists(path):
        os.remove(path)
    counts = {}  # type: Dict[str, int]
    with Writer(path) as writer:
        connections = {}
        for t, topic, msgtype, msg in messages:
            conn = connections.get(topic)
            if conn is None:
                conn = writer.add_connection(topic, msgtype, typestore=store)
                connections[topic] = conn
            data = msg if isinstance(msg, bytes) else store.serialize_ros1(msg, msgtype)
            writer.write(conn, int(round(t * 1e9)), data)
            counts[topic] = counts.get(topic, 0) + 1
    return counts


def write_simulation_bag(path: str, result, collision_distance: float, epsilon: float,
                         mocap_rate: float = 120.0) -> Dict[str, int]:
    """Write a simulated run (a RunResult with its series) as a ROS 1 bag."""
    if result.trajectory is None:
        raise ValueError("the run was simulated without keep_series=True")
    messages = simulation_messages(result.times, result.trajectory, result.errors,
                                   result.center_distance_12, collision_distance, epsilon,
                                   mocap_rate)
    return write_messages(path, typestore(), messages)
