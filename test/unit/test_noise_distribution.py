"""The readings of d(k) of (15) (study/noise.py) and the disturbed study as a distribution
(study/distribution.py, issue 17): the withdrawn criterion "disturbed reaches the formation
in all three shapes" is replaced by statements about the distribution."""

import math

import numpy as np
import pytest

from airground_formation.errors import ConfigError
from airground_formation.study import distribution as dist
from airground_formation.study.noise import (PER_STEP, NoiseReading, noise_sequence,
                                             parse_noise_reading)
from airground_formation.study.simulation import disturbance

DT = 0.02


def test_readings_parse_and_name_themselves():
    assert parse_noise_reading("per-step") is PER_STEP
    held = parse_noise_reading("held:0.1")
    assert (held.kind, held.sample_time, held.label) == ("held", 0.1, "held:0.1")
    bl = parse_noise_reading("band-limited:0.1,0.02")
    assert (bl.kind, bl.power, bl.sample_time) == ("band-limited", 0.1, 0.02)
    assert bl.block_variance(123.0) == pytest.approx(5.0)   # POWER / TS, --variance unused


@pytest.mark.parametrize("text", ["", "held", "held:", "held:-1", "held:x", "band-limited:0.1",
                                  "band-limited:0.1,0", "white", "per-step:1"])
def test_bad_readings_are_config_errors(text):
    with pytest.raises(ConfigError, match="noise_reading"):
        parse_noise_reading(text)


def test_sample_time_must_fit_the_step():
    with pytest.raises(ConfigError, match="multiple"):
        noise_sequence(0, 10, DT, 0.1, parse_noise_reading("held:0.03"))


def test_per_step_is_the_default_disturbance():
    np.testing.assert_array_equal(noise_sequence(7, 100, DT, 0.1), disturbance(7, 100, 0.1))


def test_held_draws_are_held_over_their_sample_time():
    d = noise_sequence(1, 25, DT, 0.1, parse_noise_reading("held:0.1"))
    assert d.shape == (25, 6)
    for start in range(0, 25, 5):
        assert np.all(d[start:start + 5] == d[start])
    assert not np.all(d[0] == d[5])


def test_faster_blocks_average_over_a_step_and_powers_match():
    """Sub-step sample times give N(0, V TS/dt) per step; the low-frequency power
    spectral density is V dt, V TS and POWER for the three readings."""
    d = noise_sequence(2, 200000, DT, 0.1, parse_noise_reading("held:0.004"))
    assert np.var(d) == pytest.approx(0.1 * 0.004 / DT, rel=0.02)
    assert PER_STEP.low_frequency_psd(0.1, DT) == pytest.approx(0.002)
    assert parse_noise_reading("held:0.1").low_frequency_psd(0.1, DT) == pytest.approx(0.01)
    assert parse_noise_reading("held:0.004").low_frequency_psd(0.1, DT) == pytest.approx(4e-4)
    bl = parse_noise_reading("band-limited:0.1,0.1")
    assert bl.low_frequency_psd(0.0, DT) == pytest.approx(0.1)
    held = noise_sequence(3, 100000, DT, 0.0, bl)
    assert np.var(held) == pytest.approx(1.0, rel=0.05)


def test_sweep_grid_is_log_spaced_over_the_asked_range():
    vs = dist.sweep_variances()
    assert vs[0] == pytest.approx(1e-3) and vs[-1] >= 0.3 and len(vs) >= 10
    assert any(abs(v - 0.1) < 1e-12 for v in vs)
    ratios = np.diff(np.log10(vs))
    np.testing.assert_allclose(ratios, ratios[0])


def _batch(shape, t, coll=None):
    t = np.asarray(t, dtype=float)
    coll = np.zeros(t.size, bool) if coll is None else np.asarray(coll, bool)
    return dist.Batch(shape, 0.1, PER_STEP, t, coll)


def test_batch_statistics_and_the_histogram_likelihood():
    b = _batch("line_segment", [111.5, 112.9, 113.5, math.nan], [False, True, False, False])
    assert b.share_reached == 0.75 and b.share_collided == 0.25
    assert b.median == pytest.approx(112.9)
    # in the 2 s bin around 112.14: 111.5 (counted) and 112.9 (collided: not counted)
    assert b.density_at(112.14) == pytest.approx(1 / (4 * dist.BIN_WIDTH))
    groups = {s: _batch(s, [dist.PAPER_DISTURBED[s], math.nan]) for s in dist.SHAPES}
    lik = dist.likelihood(groups)
    assert lik.joint_hist == pytest.approx((1 / (2 * dist.BIN_WIDTH)) ** 3)
    peak = 1 / (2 * dist.KERNEL_BANDWIDTH * math.sqrt(2 * math.pi))   # one run of two, on it
    assert lik.joint == pytest.approx(peak ** 3)
    assert b.kde_at(111.5) > b.kde_at(115.0) > b.kde_at(125.0) > 0.0
    assert lik.joint_same_seed == 1
    assert dist.by_noise(list(groups.values())) == [groups]


def test_the_paper_sigma_is_a_coin_flip_not_a_guarantee():
    """At Sigma = 0.1 I_6 the drone's spread equals eps: a fair share of runs reaches the
    formation, and then only late; none reaches it as early as the paper's 54.22 s."""
    b = dist.run_batch("triangle_top", 0.1, 200)
    assert 0.25 < b.share_reached < 0.65
    assert b.median > 100.0
    assert np.nanmin(b.t_bar) > 60.0


def test_little_noise_keeps_the_ideal_t_bar():
    """At V = 0.001 every run reaches the formation, the median within a second of the ideal
    run (the drone's error crosses eps slowly, near its slow pole, so the noise still moves
    each run's crossing by seconds)."""
    from airground_formation.study.scenario import load_scenario
    from airground_formation.study.simulation import make_setup, simulate
    ideal = simulate(make_setup(load_scenario("line_segment"), "ideal"))[0].t_bar
    b = dist.run_batch("line_segment", 0.001, 50)
    assert b.share_reached == 1.0 and b.share_collided == 0.0
    assert abs(b.median - ideal) < 1.0
    assert np.all(np.abs(b.t_bar - ideal) < 10.0)


def test_reading_reaches_the_kernel():
    """A held reading changes the runs; a sub-step one matches per-step at V TS/dt in law
    (the shares agree within the Monte Carlo spread)."""
    from dataclasses import replace
    fast = dist.run_batch("triangle_top", 0.1, 100, reading=parse_noise_reading("held:0.002"))
    same = dist.run_batch("triangle_top", 0.01, 100)
    slow = dist.run_batch("triangle_top", 0.1, 100, reading=parse_noise_reading("held:0.1"))
    assert abs(fast.share_reached - same.share_reached) < 0.1
    assert slow.share_reached < dist.run_batch("triangle_top", 0.1, 100).share_reached
    assert replace(PER_STEP) == NoiseReading()


def test_live_graph_section_keeps_its_place_and_tabulates_runs():
    from airground_formation.study.reproduction import LIVE_MARK, live_graph_section
    empty = live_graph_section(None, "no roslaunch on this machine")
    assert LIVE_MARK in empty and "Not generated" in empty and "no roslaunch" in empty
    runs = [{"scenario": "cones", "seed": s, "rate": 3.0, "t_bar": t, "t_bar_1": t1,
             "t_bar_2": t, "collided": s == 1, "min_d12": d, "error": None}
            for s, t, t1, d in ((0, 15.0, 9.0, 0.41), (1, 16.0, 10.0, 0.25),
                                (2, None, None, 0.5))]
    runs.append(dict(runs[0], seed=3, t_bar=99.0, error="no bag"))   # not counted
    table = live_graph_section(runs)
    row = next(line for line in table.splitlines() if line.startswith("| cones |"))
    cells = [c.strip() for c in row.strip("|").split("|")]
    assert cells[1] == "15.94 (9.80, 15.94)"            # the paper's
    assert cells[3] == "2 / 4"                           # reached / launched
    assert cells[4] == "15.50 (15.00-16.00)"             # median (min-max) of the read runs
    assert cells[5] == "9.50, 15.50"
    assert cells[7] == "{:+.1f} %".format(100 * (15.5 - 15.94) / 15.94)
    assert cells[9] == "1" and cells[10] == "0.250"
    assert "could not be read" in table and "no bag" in table
    offline = float(cells[2])
    assert cells[6] == "{:+.1f} %".format(100 * (15.5 - offline) / offline)
    jam = live_graph_section([{"scenario": "jammer", "seed": 0, "rate": 3.0, "t_bar": 30.0,
                               "t_bar_1": 29.0, "t_bar_2": 30.0, "collided": False,
                               "min_d12": 0.33, "error": None}])
    row = next(line for line in jam.splitlines() if line.startswith("| jammer |"))
    assert "no t̄ in the paper" in row and "| - |" in row   # no offline jammer either


def test_live_runs_launch_arguments():
    from airground_formation.live.runs import HOLD, JAMMER_TAIL, launch_args
    args = launch_args("cones", 7, 3.0, "/tmp/b", [1, 2, 3, 4])
    assert "stub_args:=--seed 7" in args and "hold_time:={:g}".format(HOLD) in args
    assert "jammer:=true" not in args and "record:=true" in args
    assert ["command_port:=1", "mocap_port:=2", "natnet_command_port:=3",
            "natnet_data_port:=4"] == [a for a in args if "port:=" in a]
    jam = launch_args("jammer", 0, 2.0, "/tmp/b", [1, 2, 3, 4])
    assert "jammer:=true" in jam and "jammer_script:=true" in jam and "hold_time:=0" in jam
    assert "duration:={:g}".format(58.0 + JAMMER_TAIL) in jam   # jammer.yaml's last leg


def test_cones_order_study_draws_both_families_alike():
    from airground_formation.study.cones import HEADINGS, OrderSpec, order_study
    spec = OrderSpec(row_y=(-0.6,), spacing=(0.6,))
    res = order_study(3, seed=1, spec=spec)
    assert [r.family for r in res] == list(HEADINGS)
    for r in res:
        assert r.draws == 3 and 0.0 <= r.share_paper_order() <= 1.0
