"""The pure parts of bench/bench_latency.py (statistics, matching commands to the steps
that computed them, the per-command latencies) and the controllers' StepSchedule."""

import importlib.util
import math
import os

import pytest

from airground_formation.station.schedule import StepSchedule

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))


@pytest.fixture(scope="module")
def bench():
    spec = importlib.util.spec_from_file_location(
        "bench_latency", os.path.join(ROOT, "bench", "bench_latency.py"))
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_percentile_is_numpys_linear_one(bench):
    import numpy as np
    xs = [0.3, 0.1, 0.7, 0.2, 0.9, 0.4, 0.5]
    for q in (0, 1, 25, 50, 99, 100):
        assert bench.percentile(xs, q) == pytest.approx(np.percentile(xs, q))
    assert bench.percentile([], 50) is None
    s = bench.summary_ms([0.001, 0.002, 0.003])
    assert s["n"] == 3 and s["p50"] == 2.0 and s["max"] == 3.0


def test_unique_values_match_in_order_and_lost_commands_are_skipped(bench):
    steps = [((0.1 * k, -0.1 * k),) for k in range(1, 9)]
    arrivals = [steps[k] for k in (0, 1, 3, 4, 7)]   # steps 2, 5, 6 lost on the way
    pairs, counts = bench.match_commands(steps, arrivals)
    assert pairs == [(0, 0), (1, 1), (3, 2), (4, 3), (7, 4)]
    assert counts == {"matched": 5, "ambiguous": 0, "unmatched": 0}


def test_runs_of_equal_values_pair_one_to_one_or_are_dropped(bench):
    z, c = (0.0, 0.0), (0.5, 0.5)
    steps = [(z,), (z,), (z,), ((0.1, 0.2),), (c,), (c,), ((0.3, 0.4),), (c,), (c,), (c,),
             ((0.5, 0.6),)]
    # all zeros arrive, the first clipped run arrives whole, one of the second is lost
    arrivals = [(z,), (z,), (z,), ((0.1, 0.2),), (c,), (c,), ((0.3, 0.4),), (c,), (c,),
                ((0.5, 0.6),)]
    pairs, counts = bench.match_commands(steps, arrivals)
    assert (4, 4) in pairs and (5, 5) in pairs and (0, 0) in pairs
    assert not any(a in (7, 8) for _, a in pairs)       # ambiguous: dropped
    assert (10, 9) in pairs
    assert counts == {"matched": 8, "ambiguous": 2, "unmatched": 0}


def test_an_arrival_no_step_has_is_unmatched_and_the_match_resynchronises(bench):
    steps = [((float(k), 0.0),) for k in range(40)]
    arrivals = [((99.0, 0.0),), steps[25], steps[26]]   # a stray, then far ahead
    pairs, counts = bench.match_commands(steps, arrivals, window=10)
    assert pairs == [(25, 1), (26, 2)] and counts["unmatched"] == 1


def test_a_wrong_value_far_ahead_is_not_taken_after_a_match(bench):
    steps = [((float(k % 30), 0.0),) for k in range(60)]
    arrivals = [steps[0], steps[1], ((20.0, 0.0),)]   # 20 again only 19 steps on
    pairs, counts = bench.match_commands(steps, arrivals, window=10)
    assert pairs == [(0, 0), (1, 1)] and counts["unmatched"] == 1


def test_latencies_take_the_first_command_of_a_frame_and_the_older_input(bench):
    frames = [(0.0, 100.0), (1 / 120, 100.0 + 1 / 120), (2 / 120, 100.0 + 2 / 120)]

    def capture_wall(stamp):
        return 100.0 + stamp - 0.001   # the capture instant, 1 ms before the send

    steps = [((1.0, 1.0), 1 / 120, 0.0, 100.012),            # drone-like: own only
             ((2.0, 2.0), 1 / 120 + 1e-9, 0.0, 100.030),     # the same frame again (ROS ns)
             ((3.0, 3.0), 2 / 120, 1 / 120, 100.040)]        # reference one frame older
    arrivals = [((1.0, 1.0), 100.014), ((2.0, 2.0), 100.031), ((3.0, 3.0), 100.043)]
    out = bench.latencies(steps, arrivals, frames, capture_wall)
    assert out["processing"] == pytest.approx([100.014 - frames[1][1],
                                               100.043 - frames[2][1]])
    assert out["pose_age"] == pytest.approx([100.014 - 100.0 - 1 / 120 + 0.001,
                                             100.031 - 100.0 - 1 / 120 + 0.001,
                                             100.043 - 100.0 - 1 / 120 + 0.001])
    assert out["counts"]["frames_used"] == 2


def test_nearest_needs_the_tolerance(bench):
    keys = [0.0, 0.5, 1.0]
    assert bench.nearest(keys, 0.500001) == 1
    assert bench.nearest(keys, 0.6) is None


def test_timer_schedule_steps_at_every_tick_and_ignores_poses():
    s = StepSchedule(0.02)
    assert s.on_tick(0.0) == "timer" and s.on_tick(0.02) == "timer"
    assert not s.on_pose(0.05, 0.05)


def test_pose_schedule_steps_once_per_period_on_the_first_pose_past_the_boundary():
    s = StepSchedule(0.02, "pose")
    stamps = [k / 120 for k in range(1, 120)]           # 1 s of 120 Hz mocap
    steps = [t for t in stamps if s.on_pose(t, t)]
    assert len(steps) == 50                              # 50 Hz on average
    gaps = [b - a for a, b in zip(steps, steps[1:])]
    assert min(gaps) > 0.016 and max(gaps) < 0.026
    assert sum(gaps) / len(gaps) == pytest.approx(0.02, abs=5e-4)
    for t in steps:                                      # never two in a period
        assert sum(1 for u in steps if math.floor(u / 0.02 + 1e-6)
                   == math.floor(t / 0.02 + 1e-6)) == 1


def test_pose_schedule_watchdog_steps_only_when_poses_stop():
    s = StepSchedule(0.02, "pose")
    assert s.on_tick(0.0) == "watchdog"                  # nothing yet
    assert s.on_pose(0.01, 0.01)
    assert s.on_tick(0.02) is None and s.on_tick(0.04) is None
    assert s.on_tick(0.07) == "watchdog"                 # 3 periods without a pose step
    assert s.on_tick(0.08) is None
    assert s.on_pose(0.5, 0.5) and s.on_pose(0.1, 0.5)   # a source that restarted


def test_schedule_refuses_bad_arguments():
    with pytest.raises(ValueError):
        StepSchedule(0.02, "event")
    with pytest.raises(ValueError):
        StepSchedule(0.0, "pose")


def test_runs_and_the_share_of_other_processes(bench):
    assert bench.runs([1, 1, 2, 3, 3, 3]) == [(0, 2), (2, 1), (3, 3)]
    assert bench.runs([]) == []
    # the machine was busy 3 s over 2 s of wall time, 1 s of it this bench's: 100 % of a core
    assert bench.others_percent(10.0, 13.0, {1: 5.0, 2: 1.0}, {1: 5.5, 2: 1.5, 3: 9.0},
                                2.0) == 100.0
    assert bench.others_percent(0.0, 1.0, {1: 0.0}, {1: 2.0}, 1.0) == 0.0


def test_the_delay_budget_reads_the_chain_against_each_gains_margin(bench):
    margins = bench.gains_margins()
    # the shipped gains' margins (synthesis/delay.py): 4 and 8 samples of 20 ms, and the
    # delay-certified gains' at least their 8
    assert margins["gains_simulation.yaml"] == (4, 0.02, True)
    assert margins["gains_experiment.yaml"] == (8, 0.02, True)
    assert margins["gains_delay8.yaml"][0] >= 8
    ms = {"n": 10, "p50": 1.0, "p99": 2.0}
    fig = {"stub_send_delay_ms": ms,
           "pooled": {"relay_to_step": ms, "step_to_arrival": ms, "compute": ms,
                      "pose_age": {"n": 10, "p50": 9.0, "p99": 15.0}}}
    budget = bench.delay_budget(fig, margins)
    assert budget["margins"]["gains_simulation.yaml"] == {
        "margin_steps": 4, "margin_ms": 80.0, "margin_is_lower_bound": False,
        "headroom_ms": 65.0}
    assert budget["margins"]["gains_experiment.yaml"]["headroom_ms"] == 145.0
    assert budget["capture_to_robot_ms"]["p99"] == 15.0
