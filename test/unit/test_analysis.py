"""Bag analysis on simulated bags, hand-built bags with known answers, damaged bags."""

import dataclasses
import json
import os
import struct

import numpy as np
import pytest

from airground_formation.analysis.bag_analysis import BagError, analyze_bag, load_topic_map
from airground_formation.study.bags import (pose_stamped, typestore, write_messages,
                                      write_simulation_bag, yaw_quaternion)
from airground_formation.study.scenario import load_scenario
from airground_formation.study.simulation import make_setup, simulate

from test_cli_gains import run, run_main

SC = load_scenario("triangle_top")
T = SC.target
GOAL_A = (T.drone_x, T.drone_y)
GOAL_R1 = (GOAL_A[0] + T.delta_a1_x, GOAL_A[1] + T.delta_a1_y)
GOAL_R2 = (GOAL_R1[0] + T.delta_12_x, GOAL_R1[1] + T.delta_12_y)
R = 0.18


def _pose_msgs(store, topic, times, xs, ys, yaws=None):
    out = []
    for k, t in enumerate(times):
        q = yaw_quaternion(0.0 if yaws is None else yaws[k])
        out.append((t, topic, "geometry_msgs/msg/PoseStamped",
                    pose_stamped(store, t, k, xs[k], ys[k], 0.0, q)))
    return out


def hand_bag(path, drone_dx, g2_dx=None, n=200, rate=50.0, t0=100.0, extra=()):
    """Drone at goal + drone_dx[k] along x; G1 and G2 at their goals (G2 shifted by g2_dx)."""
    store = typestore()
    times = t0 + np.arange(n) / rate
    dx = np.broadcast_to(np.asarray(drone_dx, dtype=float), (n,))
    g2 = np.zeros(n) if g2_dx is None else np.broadcast_to(np.asarray(g2_dx, float), (n,))
    msgs = _pose_msgs(store, "/vrpn_client_node/drone/pose", times, GOAL_A[0] + dx,
                      np.full(n, GOAL_A[1]))
    # ground robots keep their relative places to the drone (only the drone error moves)
    msgs += _pose_msgs(store, "/vrpn_client_node/g1/pose", times, GOAL_R1[0] - R + dx,
                       np.full(n, GOAL_R1[1]))
    msgs += _pose_msgs(store, "/vrpn_client_node/g2/pose", times, GOAL_R2[0] - R + dx + g2,
                       np.full(n, GOAL_R2[1]))
    msgs += list(extra)
    msgs.sort(key=lambda m: m[0])
    write_messages(path, store, msgs)
    return times - t0


def test_settles_at_once(tmp_path):
    path = str(tmp_path / "a.bag")
    hand_bag(path, 0.0)
    res = analyze_bag(path, SC)
    assert res.t_bar == 0.0 and res.t_bar_1 == 0.0 and res.t_bar_2 == 0.0
    assert not res.collided and not res.broken_intervals


def test_never_settles(tmp_path):
    path = str(tmp_path / "b.bag")
    dx = np.zeros(200)
    dx[-1] = 0.5
    hand_bag(path, dx)
    res = analyze_bag(path, SC)
    assert res.t_bar is None and not res.formation_reached
    assert res.t_bar_1 == 0.0  # G1 follows the drone: its own error stays zero


def test_settles_then_breaks_then_reforms(tmp_path):
    path = str(tmp_path / "c.bag")
    dx = np.zeros(200)
    dx[:50] = 0.5          # settles at sample 50 (1.0 s)
    dx[100:120] = 0.3      # broken from 2.0 to 2.4 s
    t = hand_bag(path, dx)
    res = analyze_bag(path, SC)
    assert res.t_bar == pytest.approx(t[120])
    assert res.broken_intervals == [(pytest.approx(t[100]), pytest.approx(t[120]))]
    win = analyze_bag(path, SC, start=0.5, end=1.9)
    assert win.t_bar == pytest.approx(t[50]) and win.start == pytest.approx(0.5)


def test_collision_interval(tmp_path):
    path = str(tmp_path / "d.bag")
    g2 = np.zeros(200)
    # G2 moves onto G1 (1 m apart at goal) between samples 60 and 80
    g2[60:80] = -0.9
    t = hand_bag(path, 0.0, g2_dx=g2)
    res = analyze_bag(path, SC)
    assert res.collided
    assert res.collision_intervals == [(pytest.approx(t[60]), pytest.approx(t[80]))]
    assert res.min_center_distance_12 == pytest.approx(0.1)


def test_simulated_bag_agrees_with_the_simulator(tmp_path):
    for name, mode in (("triangle_top", "ideal"), ("line_segment", "no_apf")):
        sc = load_scenario(name)
        sim = simulate(make_setup(sc, mode), keep_series=True)[0]
        path = str(tmp_path / "{}.bag".format(name))
        write_simulation_bag(path, sim, 0.26, sc.epsilon)
        res = analyze_bag(path, sc)
        for ours, theirs in ((res.t_bar, sim.t_bar), (res.t_bar_1, sim.t_bar_1),
                             (res.t_bar_2, sim.t_bar_2)):
            assert (ours is None) == (theirs is None)
            if ours is not None:
                assert abs(ours - theirs) <= 0.02 + 1e-9  # one sample of the study
        assert res.collided == sim.collided
        if sim.collided:
            assert abs(res.collision_intervals[0][0] - sim.first_collision_time) <= 0.02 + 1e-9


def _truncate(src, dst, fraction):
    data = open(src, "rb").read()
    open(dst, "wb").write(data[:int(len(data) * fraction)])


def _unindex(src, dst):
    """What a crash of rosbag record leaves: chunks and their indexes, a header whose
    index_pos is 0, no connection and chunk-info records at the end."""
    data = bytearray(open(src, "rb").read())
    pos = data.index(b"index_pos=") + len(b"index_pos=")
    index_pos = struct.unpack_from("<Q", data, pos)[0]
    struct.pack_into("<Q", data, pos, 0)
    open(dst, "wb").write(bytes(data[:index_pos]))


@pytest.fixture(scope="module")
def sim_bag(tmp_path_factory):
    sc = dataclasses.replace(load_scenario("triangle_top"), duration=70.0)
    sim = simulate(make_setup(sc, "ideal"), keep_series=True)[0]
    path = str(tmp_path_factory.mktemp("sim") / "run.bag")
    write_simulation_bag(path, sim, 0.26, sc.epsilon)
    return path, sim


def test_truncated_bag_is_recovered(sim_bag, tmp_path):
    path, sim = sim_bag
    cut = str(tmp_path / "cut.bag")
    _truncate(path, cut, 0.6)
    from rosbags.rosbag1 import Reader, ReaderError
    with pytest.raises(ReaderError):
        with Reader(cut) as reader:
            list(reader.messages())
    res = analyze_bag(cut, SC)
    assert res.report.truncated and res.report.messages > 1000
    assert 0.4 * 70 < res.end < 0.7 * 70
    assert res.t_bar_1 == pytest.approx(sim.t_bar_1, abs=0.02)


def test_unindexed_bag_is_recovered(sim_bag, tmp_path):
    path, sim = sim_bag
    active = str(tmp_path / "run.bag.active")
    _unindex(path, active)
    res = analyze_bag(active, SC)
    assert any("no index" in p for p in res.report.problems)
    assert res.t_bar == pytest.approx(sim.t_bar, abs=0.02)
    assert res.end == pytest.approx(70.0, abs=0.01)


def test_damaged_index_is_recovered(sim_bag, tmp_path):
    path, sim = sim_bag
    data = bytearray(open(path, "rb").read())
    pos = data.index(b"index_pos=") + len(b"index_pos=")
    index_pos = struct.unpack_from("<Q", data, pos)[0]
    data[index_pos:] = os.urandom(len(data) - index_pos)  # the connection and chunk records
    bad = str(tmp_path / "index.bag")
    open(bad, "wb").write(bytes(data))
    res = analyze_bag(bad, SC)
    assert res.t_bar == pytest.approx(sim.t_bar, abs=0.02)


def test_damaged_chunk_and_garbage(sim_bag, tmp_path):
    path, _ = sim_bag
    data = bytearray(open(path, "rb").read())
    middle = len(data) // 2
    data[middle:middle + 3000] = os.urandom(3000)
    bad = str(tmp_path / "bad.bag")
    open(bad, "wb").write(bytes(data))
    res = analyze_bag(bad, SC)  # no exception; whole messages elsewhere are kept
    assert res.report.messages > 1000
    junk = str(tmp_path / "junk.bag")
    open(junk, "wb").write(b"#ROSBAG V2.0\n" + os.urandom(5000))
    with pytest.raises(BagError):
        analyze_bag(junk, SC)
    with pytest.raises(BagError, match="not a ROS 1 bag"):
        open(junk, "wb").write(b"hello")
        analyze_bag(junk, SC)


def test_missing_topic_names_it_and_lists_the_present(tmp_path):
    store = typestore()
    path = str(tmp_path / "m.bag")
    times = np.arange(10) / 50.0
    msgs = _pose_msgs(store, "/vrpn_client_node/drone/pose", times, np.zeros(10), np.zeros(10))
    msgs += _pose_msgs(store, "/vrpn_client_node/g1/pose", times, np.zeros(10), np.zeros(10))
    write_messages(path, store, msgs)
    with pytest.raises(BagError) as info:
        analyze_bag(path, SC)
    text = str(info.value)
    assert "/vrpn_client_node/g2/pose" in text and "/vrpn_client_node/g1/pose" in text


def test_topic_remapping(tmp_path):
    store = typestore()
    path = str(tmp_path / "r.bag")
    times = np.arange(20) / 50.0
    msgs = []
    for body, goal in (("drone", (GOAL_A[0], GOAL_A[1])), ("g1", (GOAL_R1[0] - R, GOAL_R1[1])),
                       ("g2", (GOAL_R2[0] - R, GOAL_R2[1]))):
        msgs += _pose_msgs(store, "/natnet/{}/pose".format(body), times, np.full(20, goal[0]),
                           np.full(20, goal[1]))
    write_messages(path, store, msgs)
    remap = tmp_path / "topics.yaml"
    remap.write_text("drone: /natnet/drone/pose\ng1: /natnet/g1/pose\ng2: /natnet/g2/pose\n")
    res = analyze_bag(path, SC, topics=load_topic_map(str(remap)))
    assert res.t_bar == 0.0


def test_cli_json_csv_and_several_bags(sim_bag, root, tmp_path):
    path, sim = sim_bag
    csv_path = str(tmp_path / "e.csv")
    proc = run(root, "analyze", path, path, "--scenario", "triangle_top", "--json", "--csv",
               csv_path)
    assert proc.returncode == 0, proc.stderr
    data = json.loads(proc.stdout)
    assert isinstance(data, list) and len(data) == 2
    for key in ("t_bar", "t_bar_1", "t_bar_2", "formation_reached", "collided",
                "min_center_distance_12", "final_errors"):
        assert key in data[0]
    assert os.path.exists(str(tmp_path / "e_1.csv")) and os.path.exists(str(tmp_path / "e_2.csv"))
    # the first run above in a fresh process, these through main() in this process
    text = run_main(root, "analyze", path, path, "--scenario", "triangle_top")
    assert "t_bar_1" in text.stdout.splitlines()[-3]  # the comparison table's header
    bad = run_main(root, "analyze", str(tmp_path / "nope.bag"), "--scenario", "triangle_top")
    assert bad.returncode == 2 and "no such bag" in bad.stderr


def test_streaming_accumulators_equal_the_whole_series():
    from airground_formation.analysis.bag_analysis import StreamIntervals, intervals
    from airground_formation.core.settling import SettledStretch, settling_time
    rng = np.random.default_rng(11)
    for trial in range(300):
        n = int(rng.integers(1, 60))
        t = np.arange(n) * 0.02
        errors = rng.choice([0.0, 0.05, 0.2], size=(n, 2), p=[0.6, 0.2, 0.2])
        cuts = np.sort(rng.choice(np.arange(1, n), size=min(n - 1, int(rng.integers(0, 5))),
                                  replace=False)) if n > 1 else []
        settle, spans, single = SettledStretch(0.1), StreamIntervals(), SettledStretch(0.1)
        mask = np.any(np.abs(errors) >= 0.1, axis=1)
        for part in np.split(np.arange(n), cuts):
            settle.add(t[part], errors[part])
            spans.add(t[part], mask[part])
        for k in range(n):
            single.update(t[k], errors[k])
        assert settle.since == settling_time(t, errors, 0.1), trial
        assert single.since == settle.since, trial
        assert spans.finish() == intervals(t, mask), trial


def test_obstacle_distances_and_clearances_have_known_values(tmp_path):
    """A cone of radius 0.1 m 0.5 m from G1's centre and a jammer passing 0.4 m from G2:
    centre distances as placed, clearances with the radii and d_Safe taken off, as the
    formation monitor reports them (apf.clearance)."""
    g1 = (GOAL_R1[0] - R, GOAL_R1[1])
    g2 = (GOAL_R2[0] - R, GOAL_R2[1])
    sc = dataclasses.replace(SC, obstacles=((g1[0], g1[1] - 0.5),), obstacle_radius=0.1)
    store = typestore()
    n = 200
    times = 100.0 + np.arange(n) / 50.0
    jam_y = g2[1] + 0.4 + np.abs(np.linspace(-1.0, 1.0, n))   # closest, 0.4 m, mid-run
    extra = _pose_msgs(store, "/vrpn_client_node/jammer/pose", times, np.full(n, g2[0]), jam_y)
    path = str(tmp_path / "o.bag")
    hand_bag(path, 0.0, extra=extra)
    res = analyze_bag(path, sc)
    assert res.min_obstacle_distance["g1"]["obstacle_0"] == pytest.approx(0.5)
    assert res.min_obstacle_clearance["g1"]["obstacle_0"] == pytest.approx(0.5 - 0.1 - 0.13)
    assert res.min_obstacle_distance["g2"]["jammer"] == pytest.approx(0.4, abs=0.011)
    assert res.min_obstacle_clearance["g2"]["jammer"] == pytest.approx(0.4 - 0.13 - 0.13,
                                                                       abs=0.011)
    assert "clearance" in json.dumps(res.as_dict())


def test_guard_active_time_is_the_union_of_both_robots_active_ticks(tmp_path):
    """/g1/guard and /g2/guard (std_msgs/Bool per control tick, as the controllers publish
    with the guard on): G1 active for 50 ticks, G2 for 50 ticks of which 25 overlap."""
    store = typestore()
    bool_type = "std_msgs/msg/Bool"
    Bool = store.types[bool_type]
    extra = []
    for k in range(200):
        t = 100.0 + k * 0.02
        extra.append((t, "/g1/guard", bool_type, Bool(data=20 <= k < 70)))
        extra.append((t, "/g2/guard", bool_type, Bool(data=45 <= k < 95)))
    path = str(tmp_path / "guard.bag")
    hand_bag(path, 0.0, extra=extra)
    res = analyze_bag(path, SC)
    assert res.guard_active_s == pytest.approx(75 * 0.02)
    assert res.as_dict()["guard_active_s"] == pytest.approx(1.5)
    assert analyze_bag(path, SC, start=1.0).guard_active_s == pytest.approx(45 * 0.02)
    plain = str(tmp_path / "plain.bag")
    hand_bag(plain, 0.0)
    assert analyze_bag(plain, SC).guard_active_s is None
    assert "guard_active_s" not in analyze_bag(plain, SC).as_dict()


def test_a_drone_gap_longer_than_half_a_second_restarts_t_bar(tmp_path):
    """Drone poses missing for 0.6 s (the ground robots' keep coming): the formation is
    not known to hold meanwhile, so t-bar restarts at the first drone pose after the gap;
    a 0.4 s gap leaves it alone. The formation monitor applies the same rule."""
    store = typestore()
    times = 100.0 + np.arange(200) / 50.0

    def bag(gap, name):
        keep = ~((times > 101.0) & (times < 101.0 + gap))
        msgs = _pose_msgs(store, "/vrpn_client_node/drone/pose", times[keep],
                          np.full(keep.sum(), GOAL_A[0]), np.full(keep.sum(), GOAL_A[1]))
        msgs += _pose_msgs(store, "/vrpn_client_node/g1/pose", times, np.full(200, GOAL_R1[0] - R),
                           np.full(200, GOAL_R1[1]))
        msgs += _pose_msgs(store, "/vrpn_client_node/g2/pose", times, np.full(200, GOAL_R2[0] - R),
                           np.full(200, GOAL_R2[1]))
        msgs.sort(key=lambda m: m[0])
        path = str(tmp_path / name)
        write_messages(path, store, msgs)
        return analyze_bag(path, SC)

    long_gap, short_gap = bag(0.6, "long.bag"), bag(0.4, "short.bag")
    assert long_gap.t_bar == pytest.approx(1.6, abs=1e-9)   # the first pose after 101.6
    assert short_gap.t_bar == 0.0


def test_the_monitor_fed_a_bags_poses_in_any_order_agrees_with_analyze(sim_bag):
    """The simulated bag's poses fed to FormationMonitorCore body by body in random-sized
    batches of up to 0.8 s (as a busy machine delivers them, one topic ahead), with a tick
    after each batch: its t-bar is analyze's on the bag, to a microsecond."""
    from airground_formation.analysis.bagfile import PoseStreams
    from airground_formation.station.monitor import FormationMonitorCore
    sc = load_scenario("triangle_top")
    path = sim_bag[0]
    want = analyze_bag(path, sc)
    assert want.t_bar is not None
    rows = {}

    def on_block(topic, block):
        rows.setdefault(topic.split("/")[2], []).append(block)
    PoseStreams(path, ["/vrpn_client_node/{}/pose".format(b) for b in ("drone", "g1", "g2")],
                on_block).read()
    rows = {b: np.vstack(v) for b, v in rows.items()}
    core = FormationMonitorCore(sc.target, R, sc.epsilon)
    rng = np.random.default_rng(7)
    cursor = {b: 0 for b in rows}
    newest = -np.inf
    while any(cursor[b] < len(rows[b]) for b in rows):
        left = [b for b in rows if cursor[b] < len(rows[b])]
        body = str(rng.choice(left))
        behind = min(left, key=lambda b: rows[b][cursor[b], 1])
        if rows[body][cursor[body], 1] > rows[behind][cursor[behind], 1] + 1.0:
            body = behind      # at most 1.8 s ahead: within the monitor's HORIZON
        batch = rows[body][cursor[body]:cursor[body] + int(rng.integers(1, 40))]
        cursor[body] += len(batch)
        for r in batch:
            core.bodies[body].update(r[1], r[2], r[3], r[4], r[5], r[6], r[7], r[8])
        newest = max(newest, float(batch[-1, 1]))
        core.sample(newest)
    last = core.sample(newest)
    assert last is not None and last.t_bar is not None
    assert last.t_bar == pytest.approx(want.t_bar, abs=1e-6), (last.t_bar, want.t_bar)
