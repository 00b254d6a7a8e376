"""The Section 5 testbed model (study/testbed.py, issue 30): the file and its errors, the
kernel's attitude lag and mocap noise, the fit's procedure, and the shipped file's three
experiments within 15 % of the paper's t-bar."""

import json
import math
from dataclasses import replace

import numpy as np
import pytest

from airground_formation import cli
from airground_formation.errors import ConfigError
from airground_formation.study.scenario import load_scenario
from airground_formation.study.simulation import make_setup, simulate
from airground_formation.study.testbed import (DEFAULT_TESTBED, FIT_EXPERIMENTS, TestbedModel,
                                               apply_testbed, fit_testbed, load_testbed,
                                               parse_testbed)


@pytest.mark.parametrize("data,key", [
    ({"attitude_tau": -0.1}, "attitude_tau"), ({"attitude_tau": "slow"}, "attitude_tau"),
    ({"link_delay": math.nan}, "link_delay"), ({"link_delay": 2.0}, "link_delay"),
    ({"mocap_noise": True}, "mocap_noise"), ({"mocap_noise": 0.5}, "mocap_noise"),
    ({"attitude_lag": 0.2}, "attitude_lag"), ({"name": ""}, "name"), ([1, 2], "testbed"),
])
def test_a_bad_testbed_file_names_its_key(data, key):
    with pytest.raises(ConfigError) as err:
        parse_testbed(data, "t.yaml")
    assert err.value.key == key


def test_a_missing_or_broken_file_is_a_config_error(tmp_path):
    with pytest.raises(ConfigError):
        load_testbed(str(tmp_path / "none.yaml"))
    bad = tmp_path / "bad.yaml"
    bad.write_text("attitude_tau: [0.1\n")
    with pytest.raises(ConfigError):
        load_testbed(str(bad))
    bad.write_bytes(b"name: \xff\xfe\n")
    with pytest.raises(ConfigError):
        load_testbed(str(bad))
    bad.write_text("1: 2\nattitude_tau: 0.1\nzz: 3\n")   # unknown keys of mixed types
    with pytest.raises(ConfigError):
        load_testbed(str(bad))


def test_the_paper_model_changes_nothing():
    setup = make_setup(load_scenario("exp_triangle_top"), "ideal")
    plain = simulate(setup, keep_series=True)[0]
    same = simulate(apply_testbed(setup, TestbedModel()), keep_series=True)[0]
    assert np.array_equal(plain.errors, same.errors)
    assert np.array_equal(plain.trajectory, same.trajectory)


def test_the_attitude_flown_follows_the_command_as_a_first_order_lag():
    setup = make_setup(load_scenario("exp_triangle_top"), "ideal")
    tau = 0.2
    plain = simulate(setup, keep_series=True)[0].trajectory
    lagged = simulate(replace(setup, attitude_tau=tau), keep_series=True)[0].trajectory
    # the first command is the same (same state at t = 0); the first step's velocity is
    # the acceleration of the attitude flown, (1 - exp(-dt / tau)) of the command's
    beta = math.exp(-setup.dt / tau)
    assert lagged[0, 10] == plain[0, 10] != 0.0
    for col in (2, 3):
        assert lagged[1, col] == pytest.approx((1.0 - beta) * plain[1, col], rel=1e-9)
    with pytest.raises(ConfigError):
        replace(setup, attitude_tau=-1.0)


def test_the_mocap_noise_reaches_what_the_controllers_see_and_not_the_plant():
    setup = make_setup(load_scenario("exp_line_segment"), "ideal")
    plain = simulate(setup, keep_series=True)[0]
    noisy_setup = replace(setup, mocap_noise=0.01)
    noisy = simulate(noisy_setup, keep_series=True)[0]
    # at t = 0 the bodies stand where they start in both runs: the errors differ by the
    # noise alone, about 0.01 m
    diff = noisy.errors[0] - plain.errors[0]
    assert 0.0 < np.abs(diff).max() < 0.06
    # the controllers see it: their first commands differ ...
    assert not np.array_equal(noisy.trajectory[0, 10:16], plain.trajectory[0, 10:16])
    # ... and the plant does not: each robot moves from its true pose by its command
    from airground_formation.core import models
    traj = noisy.trajectory
    for k in range(0, 200, 17):
        for c, v in ((4, 12), (7, 14)):
            step = models.unicycle_step(traj[k, c], traj[k, c + 1], traj[k, c + 2],
                                        traj[k, v], traj[k, v + 1], setup.dt)
            assert np.allclose(step, traj[k + 1, c:c + 3], rtol=0, atol=1e-12)
    # the same seed, the same noise
    again = simulate(noisy_setup, keep_series=True)[0]
    assert np.array_equal(again.errors, noisy.errors)


def test_the_link_delay_is_whole_samples_added_to_any_delay():
    setup = replace(make_setup(load_scenario("exp_triangle_top"), "ideal"),
                    command_delay=(1, 0, 2))
    model = TestbedModel(link_delay=0.139)
    assert model.delay_steps(0.02) == 7
    assert apply_testbed(setup, model).command_delay == (8, 7, 9)


def test_the_fit_keeps_the_pair_with_the_least_largest_error():
    fit = fit_testbed(taus=(0.0, 0.55), delays=(0, 7))
    assert (fit.model.attitude_tau, round(fit.model.link_delay / 0.02)) == (0.55, 7)
    errors = {(tau, d): e for tau, d, e, _ in fit.grid}
    assert fit.max_error == min(e for e in errors.values() if e is not None)
    assert errors[(0.0, 0)] > 0.13    # the paper's model: 43 % off on Triangle Top


def test_the_shipped_testbed_brings_the_three_experiments_within_15_percent():
    model = load_testbed(DEFAULT_TESTBED)
    for name, paper in FIT_EXPERIMENTS:
        setup = apply_testbed(make_setup(load_scenario(name), "ideal"), model)
        t_bar = simulate(setup)[0].t_bar
        assert t_bar is not None and abs(t_bar / paper - 1.0) <= 0.15, (name, t_bar, paper)
        # and the offline study without it does not, on Triangle Top
    plain = simulate(make_setup(load_scenario("exp_triangle_top"), "ideal"))[0].t_bar
    assert abs(plain / 8.92 - 1.0) > 0.15


def test_simulate_takes_a_testbed_file(capsys, tmp_path):
    assert cli.main(["simulate", "--scenario", "exp_line_segment", "--testbed",
                     DEFAULT_TESTBED, "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["testbed"]["link_delay_steps"] == 7 and out["command_delay_steps"]["g1"] == 7
    bad = tmp_path / "bad.yaml"
    bad.write_text("attitude_tau: 5\n")
    assert cli.main(["simulate", "--scenario", "exp_line_segment", "--testbed", str(bad)]) == 2
    assert "attitude_tau" in capsys.readouterr().err


def test_a_batch_target_too_tight_for_the_guards_delay_is_refused_in_either_mode():
    from airground_formation.study.scenario import with_avoidance
    sc = replace(load_scenario("exp_line_segment"), guard=True)
    setup = replace(make_setup(sc, "ideal"), command_delay=(0, 6, 6))   # + 0.12 m
    tight = np.array([list(sc.target[:4]) + [0.70, 0.0]])               # < 0.65 + 0.12
    for s in (setup, replace(setup, scenario=with_avoidance(sc, "safe"))):
        with pytest.raises(ConfigError) as err:
            simulate(s, targets=tight)
        assert err.value.key == "delta_12"
    # without the guard nothing is refused
    simulate(replace(setup, scenario=replace(sc, guard=False)), targets=tight)
