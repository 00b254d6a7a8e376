"""Simulated bags: the live system's topics and types, readable by rosbags and by
Debian's python3-rosbag."""

import json
import os
import subprocess

import numpy as np
import pytest

from airground_formation.study.bags import (ATTITUDE_TOPIC, ERROR_TOPIC, POSE_TOPIC, SIM_EPOCH,
                                      typestore, write_simulation_bag)
from airground_formation.study.scenario import load_scenario
from airground_formation.study.simulation import make_setup, simulate


@pytest.fixture(scope="module")
def run_and_bag(tmp_path_factory):
    import dataclasses
    sc = dataclasses.replace(load_scenario("triangle_right"), duration=10.0)
    res = simulate(make_setup(sc, "ideal"), keep_series=True)[0]
    path = str(tmp_path_factory.mktemp("bags") / "run.bag")
    counts = write_simulation_bag(path, res, 0.26, sc.epsilon)
    return res, path, counts


def test_counts_and_rates(run_and_bag):
    res, path, counts = run_and_bag
    n = len(res.times)  # 501 samples at 50 Hz over 10 s
    for body in ("drone", "g1", "g2"):
        assert counts[POSE_TOPIC.format(body)] == 1201  # 120 Hz over 10 s, both ends
    assert counts[ATTITUDE_TOPIC] == n and counts[ERROR_TOPIC] == n
    assert counts["/g1/cmd_vel"] == n and counts["/g2/cmd_vel"] == n


def test_rosbags_round_trip(run_and_bag):
    from rosbags.rosbag1 import Reader
    res, path, _ = run_and_bag
    store = typestore()
    poses, errors = [], []
    with Reader(path) as reader:
        types = {c.topic: c.msgtype for c in reader.connections}
        assert types[POSE_TOPIC.format("g1")] == "geometry_msgs/msg/PoseStamped"
        assert types[ERROR_TOPIC] == "airground_formation/msg/FormationError"
        for conn, stamp, raw in reader.messages():
            msg = store.deserialize_ros1(raw, conn.msgtype)
            if conn.topic == POSE_TOPIC.format("g1"):
                t = msg.header.stamp.sec + msg.header.stamp.nanosec * 1e-9
                assert abs(stamp * 1e-9 - t) < 1e-6  # bag time = header stamp
                assert msg.header.frame_id == "world"
                poses.append((t - SIM_EPOCH, msg.pose.position.x, msg.pose.position.y))
            elif conn.topic == ERROR_TOPIC:
                errors.append([msg.e_ax, msg.e_ay, msg.e_da1x, msg.e_da1y, msg.e_d12x,
                               msg.e_d12y])
    poses = np.array(poses)
    # Poses at the 50 Hz samples (every 12th at 120 Hz, every 5th step) equal the simulation.
    np.testing.assert_allclose(poses[::12, 1], res.trajectory[::5, 4], atol=1e-9)
    np.testing.assert_allclose(poses[::12, 2], res.trajectory[::5, 5], atol=1e-9)
    np.testing.assert_allclose(np.array(errors), res.errors, atol=1e-12)


SCRIPT = """
import json, sys, rosbag
bag = rosbag.Bag(sys.argv[1])
info = bag.get_type_and_topic_info()[1]
first = {}
for topic, msg, t in bag.read_messages():
    if topic not in first:
        if topic.endswith('/pose'):
            first[topic] = [msg.pose.position.x, msg.pose.position.y, msg.header.frame_id]
        elif topic == '/formation/error':
            first[topic] = [msg.e_ax, msg.center_distance_12, bool(msg.collision)]
print(json.dumps({"types": {k: v.msg_type for k, v in info.items()},
                  "counts": {k: v.message_count for k, v in info.items()}, "first": first}))
"""


def test_debian_rosbag_reads_it(run_and_bag):
    res, path, counts = run_and_bag
    if not os.path.exists("/usr/bin/python3"):
        pytest.fail("no /usr/bin/python3")
    env = {k: v for k, v in os.environ.items() if k != "PYTHONPATH"}
    proc = subprocess.run(["/usr/bin/python3", "-c", SCRIPT, path], stdout=subprocess.PIPE,
                          stderr=subprocess.PIPE, universal_newlines=True, env=env, timeout=300)
    assert proc.returncode == 0, proc.stderr
    out = json.loads(proc.stdout)
    assert out["counts"] == counts
    assert out["types"][ERROR_TOPIC] == "airground_formation/FormationError"
    assert out["types"]["/g2/cmd_vel"] == "geometry_msgs/Twist"
    g1 = out["first"][POSE_TOPIC.format("g1")]
    assert g1[:2] == pytest.approx(list(res.trajectory[0, 4:6])) and g1[2] == "world"
    assert out["first"][ERROR_TOPIC][0] == pytest.approx(res.errors[0, 0])


def _synthetic_run():
    """A run's series made by arithmetic alone (no simulator, no libm), so that its bag is
    the same on every machine, NumPy and numba: 3 s at 50 Hz, the headings wrapping past
    +-pi (interpolate_poses unwraps them), errors settling below epsilon = 0.1 after 1.27 s,
    the centres within 0.26 m (a collision) for the first 0.6 s."""
    from airground_formation.study.results import RunResult
    n = 151
    times = np.arange(n) * 0.02
    traj = np.empty((n, 16))
    for col in range(16):
        traj[:, col] = 0.1 * (col + 1) * times - 0.003 * col * times ** 2 + 0.25 * col - 1.0
    for col, speed in ((6, 2.5), (9, -3.0)):
        traj[:, col] = np.mod(-3.0 + speed * times + np.pi, 2 * np.pi) - np.pi
    traj[:, 10:12] *= 0.01                                      # attitudes (rad)
    errors = np.empty((n, 6))
    for col in range(6):
        errors[:, col] = (0.3 - 0.02 * col) * (1.0 - times / 3.0) ** 2 * (-1.0) ** col
    d12 = 0.2 + 0.1 * times
    return RunResult(None, None, None, None, True, 0.0, 0.2, list(errors[-1]), times=times,
                     errors=errors, center_distance_12=d12, trajectory=traj)


#: sha256 of every (topic, bag time, serialized message) of the synthetic run's bag, in
#: order, as study/bags.py wrote it with rosbags' message classes and serializer (before
#: it packed the messages itself): the writer must keep every message byte for byte.
SYNTHETIC_BAG_SHA256 = "12b8d7700e95828db24f3c2d36b05bedc580ebb1c42c85416b9e935e3dd1ed05"


def test_simulated_bag_messages_keep_their_bytes(tmp_path):
    import hashlib
    from rosbags.rosbag1 import Reader
    path = str(tmp_path / "synthetic.bag")
    counts = write_simulation_bag(path, _synthetic_run(), 0.26, 0.1)
    assert counts[POSE_TOPIC.format("drone")] == 361 and counts[ERROR_TOPIC] == 151
    digest = hashlib.sha256()
    total = 0
    with Reader(path) as reader:
        for conn, stamp, raw in reader.messages():
            digest.update(conn.topic.encode() + b"\0" + str(stamp).encode() + b"\0")
            digest.update(len(raw).to_bytes(4, "little") + bytes(raw))
            total += 1
    assert total == sum(counts.values())
    assert digest.hexdigest() == SYNTHETIC_BAG_SHA256


def test_packed_messages_are_what_rosbags_serializes():
    """The messages study/bags.py packs itself are rosbags' serialization of the same
    messages: each one deserialized and serialized again by rosbags gives its bytes back
    (every topic of a run: a NaN t_bar, both values of collision), and pose_stamped_bytes
    is pose_stamped serialized, stamps on and near a second boundary among them."""
    from airground_formation.study.bags import (pose_stamped, pose_stamped_bytes,
                                                simulation_messages)
    store = typestore()
    run = _synthetic_run()
    messages = simulation_messages(run.times, run.trajectory, run.errors,
                                   run.center_distance_12, 0.26, 0.1)
    seen = set()
    for _, topic, msgtype, raw in messages:
        assert isinstance(raw, bytes)
        msg = store.deserialize_ros1(raw, msgtype)
        assert bytes(store.serialize_ros1(msg, msgtype)) == raw, topic
        if topic == ERROR_TOPIC:
            seen.add((bool(msg.collision), bool(np.isnan(msg.t_bar))))
    assert seen == {(True, True), (False, True), (False, False)}
    q = (0.1, -0.2, 0.3, 0.9)
    for stamp in (SIM_EPOCH, SIM_EPOCH + 0.0125, 1.5, 2.0 - 1e-10, 1e-12, -1.25):
        for frame in ("world", "flair", ""):
            want = store.serialize_ros1(pose_stamped(store, stamp, 7, 1.5, -2.25, 1.0, q, frame),
                                        "geometry_msgs/msg/PoseStamped")
            assert pose_stamped_bytes(stamp, 7, 1.5, -2.25, 1.0, q, frame) == bytes(want)
