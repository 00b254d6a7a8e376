"""Integral action for the drone (issue 18; the paper's Sections 5-6 propose it).

The augmented error system and its LMI, the certified synthesis, gains files with K_I, the
PI law with anti-windup (offline kernel and the drone node's core), the constant drone
disturbance (trim bias, wind) and the steady offset the closed loop's static gain predicts.
"""

import json
import math
import os
from dataclasses import replace

import numpy as np
import pytest

from airground_formation.core import control
from airground_formation.core import error_system as es
from airground_formation.core.compiled import python_version_of
from airground_formation.core.control import GroundLimits
from airground_formation.errors import ConfigError
from airground_formation.station.drone_control import DroneControllerCore, GatedDroneController
from airground_formation.station.ground_control import GroundControllerCore
from airground_formation.station.relay import RelayCore
from airground_formation.station.start import RunState, StartGate
from airground_formation.station.tracking import PoseLimits
from airground_formation.study.scenario import load_scenario, parse_scenario
from airground_formation.study.simulation import make_setup, simulate
from airground_formation.stub.world import StubConfig, StubWorld
from airground_formation.synthesis.gains import (gains_file_text,
                                                 load_controller_gains, parse_controller_gains)
from airground_formation.synthesis.integral import steady_state_errors, synthesize_integral_gains
from airground_formation.synthesis.lmi import closed_loop_eigenvalues, evaluate_gains

from test_cli_gains import run_main

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
INTEGRAL_FILE = os.path.join(ROOT, "config", "gains_experiment_integral.yaml")
EXP_FILE = os.path.join(ROOT, "config", "gains_experiment.yaml")
LIMITS = PoseLimits()


@pytest.fixture(scope="module")
def pi_gains():
    return load_controller_gains(INTEGRAL_FILE)


@pytest.fixture(scope="module")
def pd_gains():
    return load_controller_gains(EXP_FILE)


def final_run(scenario, gains, bias=(0.0, 0.0), wind=(0.0, 0.0)):
    sc = replace(load_scenario(scenario), drone_bias=bias, drone_wind=wind)
    return simulate(replace(make_setup(sc), gains=gains))[0]


# --- the augmented error system ---------------------------------------------------------

def test_augmented_system_is_the_paper_system_with_the_integrals_appended():
    a, b = es.continuous_error_system_integral(9.81)
    a8, b8 = es.continuous_error_system(9.81)
    assert a.shape == (10, 10) and b.shape == (10, 6)
    assert np.array_equal(a[:8, :8], a8) and np.array_equal(b[:8], b8)
    assert not b[8:].any()                           # the inputs do not act on iota
    assert a[es.I_AX, es.E_AX] == 1.0 and a[es.I_AY, es.E_AY] == 1.0
    assert np.count_nonzero(a[8:]) == 2
    a_d, _ = es.discretize_euler(a, b, 0.02)         # iota(k+1) = iota(k) + dt e_A(k)
    assert a_d[es.I_AX, es.I_AX] == 1.0 and a_d[es.I_AX, es.E_AX] == pytest.approx(0.02)


def test_integral_measurement_follows_the_order_of_the_drone_measurement():
    c = es.measurement_drone_integral(es.measurement_drone())            # z_A (16a)
    assert c.shape == (6, 10)
    assert c[4, es.I_AX] == 1.0 and c[5, es.I_AY] == 1.0
    c = es.measurement_drone_integral(es.measurement_drone_pd(1.222))    # z'_A (35)
    assert c.shape == (4, 10)
    assert c[2, es.I_AY] == 1.0 and c[3, es.I_AX] == 1.0   # roll reads e_Ay first
    assert np.array_equal(c[:2, :8], es.measurement_drone_pd(1.222))


def test_no_integral_gain_is_the_paper_law(pd_gains):
    """A file without K_I, or with K_I = 0, is the paper's law and loop exactly."""
    assert pd_gains.k_i is None and not pd_gains.has_integral
    zero = replace(pd_gains, k_i=np.zeros((2, 2)))
    assert not zero.has_integral and np.array_equal(zero.stacked(), pd_gains.stacked())
    fb = control.drone_feedback_matrix(pd_gains)
    fi = control.drone_integral_matrix(pd_gains)
    assert not fi.any()
    e = (0.3, -0.1, -0.7, 0.2)
    phi, theta, sp, st = control.drone_attitude_pi(*e, 5.0, -3.0, fb, fi, math.inf)
    assert (phi, theta) == control.drone_attitude(*e, fb) and sp == st == 0.0


# --- synthesis --------------------------------------------------------------------------

@pytest.fixture(scope="module")
def exp_report(exp_config):
    return synthesize_integral_gains(exp_config)


def test_integral_synthesis_is_certified_and_schur_stable(exp_report, exp_config):
    r = exp_report
    assert r.stable and r.spectral_radius < 1.0
    assert r.spectral_radius <= r.certified_decay + 1e-6
    assert r.relative_gap <= exp_config.synthesis.cost_tolerance * (1 + 1e-3)
    g = r.gains
    # PI-D per axis: roll on y^F (K'_A[0,0] < 0 as (38)), pitch on x^F; K_I the same shape
    assert g.k_a[0, 0] < 0 < g.k_a[1, 1] and g.k_a[0, 1] == g.k_a[1, 0] == 0.0
    assert g.k_i[0, 0] < 0 < g.k_i[1, 1] and g.k_i[0, 1] == g.k_i[1, 0] == 0.0
    eig = closed_loop_eigenvalues(g.model, g.stacked())
    assert len(eig) == 10 and np.abs(eig).max() == pytest.approx(r.spectral_radius)


def test_integral_synthesis_with_the_simulation_measurement(sim_config):
    """z_A (16a): the integral gain reads each axis's own integral."""
    r = synthesize_integral_gains(sim_config)
    assert r.stable and r.relative_gap <= sim_config.synthesis.cost_tolerance * (1 + 1e-3)
    k_i = r.gains.k_i
    assert k_i[0, 0] == k_i[1, 1] == 0.0 and k_i[0, 1] < 0 < k_i[1, 0]


def test_shipped_integral_file_is_what_the_command_gives(exp_report, pi_gains):
    g = exp_report.gains
    for a, b in ((g.k_a, pi_gains.k_a), (g.k_i, pi_gains.k_i), (g.k_1, pi_gains.k_1),
                 (g.k_2, pi_gains.k_2)):
        assert np.allclose(a, b, rtol=1e-4, atol=1e-7)


def test_evaluating_the_shipped_gains_reports_the_augmented_loop(exp_config, pi_gains):
    r = evaluate_gains(exp_config, pi_gains)   # K_I: the augmented loop, Q_eI of weight 100
    assert r.stable and r.relative_gap < 1e-4 and len(r.eigenvalues) == 10


def test_gains_files_carry_k_i_and_old_files_keep_loading(pi_gains, tmp_path):
    text = gains_file_text(pi_gains)
    assert "K_I" in text
    path = tmp_path / "g.yaml"
    path.write_text(text)
    back = load_controller_gains(str(path))
    assert back.has_integral and np.array_equal(back.k_i, pi_gains.k_i)
    old = load_controller_gains(EXP_FILE)
    assert "K_I" not in gains_file_text(old) and not old.has_integral
    import yaml
    data = yaml.safe_load(text)
    data["K_I"] = [[1.0, 2.0]]
    with pytest.raises(ConfigError) as exc:
        parse_controller_gains(data, "bad.yaml")
    assert "K_I" in str(exc.value)


def _same_problem(a, b):
    """Two gains configs that pose the same synthesis (model, weights, options)."""
    return (a.model == b.model and a.synthesis == b.synthesis
            and np.array_equal(a.q_e, b.q_e) and np.array_equal(a.q_u, b.q_u))


def test_gains_cli_integral_json(root, tmp_path, exp_config, exp_report, monkeypatch):
    """gains --integral through the CLI's main(). The synthesis it asks for, of
    gains_experiment.yaml at the default weight, is exp_report's: that report, already
    computed, is handed back for that very problem (anything else is synthesised), so what
    runs here is the command's own part: options, the call, the JSON and the gains file."""
    from airground_formation.synthesis import integral
    synthesize = integral.synthesize_integral_gains

    def shared(config, weight=integral.DEFAULT_INTEGRAL_WEIGHT):
        if weight == integral.DEFAULT_INTEGRAL_WEIGHT and _same_problem(config, exp_config):
            return exp_report
        return synthesize(config, weight)
    monkeypatch.setattr(integral, "synthesize_integral_gains", shared)
    out = str(tmp_path / "pi.yaml")
    proc = run_main(root, "gains", "--config", "config/gains_experiment.yaml", "--integral",
                    "--json", "--out", out)
    assert proc.returncode == 0, proc.stderr
    data = json.loads(proc.stdout)
    assert data["stable"] and data["spectral_radius"] < 1.0 and data["certified_decay"]
    for key in ("K_A", "K_I", "K_1", "K_2"):
        assert key in data
    assert data["K_I"][0][0] < 0 < data["K_I"][1][1]
    assert load_controller_gains(out).has_integral
    bad = run_main(root, "gains", "--config", "config/gains_experiment.yaml",
                   "--integral-weight", "5")
    assert bad.returncode == 2 and "--integral" in bad.stderr


# --- the PI law and its anti-windup ------------------------------------------------------

@pytest.mark.parametrize("law", [control.drone_attitude_pi,
                                 python_version_of(control.drone_attitude_pi)])
def test_pi_law_clips_and_flags_saturation(law, pi_gains):
    fb = control.drone_feedback_matrix(pi_gains)
    fi = control.drone_integral_matrix(pi_gains)
    # the integral term alone: phi = K_I[0,0] iota_Ay, theta = K_I[1,1] iota_Ax
    phi, theta, sp, st = law(0.0, 0.0, 0.0, 0.0, 2.0, -3.0, fb, fi, 10.0)
    assert phi == pytest.approx(pi_gains.k_i[0, 0] * -3.0)
    assert theta == pytest.approx(pi_gains.k_i[1, 1] * 2.0)
    assert sp == st == 0.0
    phi, theta, sp, st = law(0.0, 0.0, 20.0, 0.0, 0.0, 0.0, fb, fi, 0.35)   # e_Ay = 20 m
    assert phi == -0.35 and sp == 1.0 and st == 0.0 and theta == 0.0


def test_integrals_freeze_while_their_axis_saturates():
    step = control.drone_integral_step
    assert step(1.0, 2.0, 0.5, -0.5, 0.0, 0.0, 0.02) == pytest.approx((1.01, 1.99))
    assert step(1.0, 2.0, 0.5, -0.5, 1.0, 0.0, 0.02) == pytest.approx((1.01, 2.0))  # phi: iota_Ay
    assert step(1.0, 2.0, 0.5, -0.5, 0.0, 1.0, 0.02) == pytest.approx((1.0, 1.99))  # theta: iota_Ax


def test_anti_windup_limits_the_overshoot_after_saturation(pi_gains):
    """From 8 m off the goal the PI command saturates; without the anti-windup the integral
    winds up during the saturated approach and the drone overshoots further."""
    fb = control.drone_feedback_matrix(pi_gains)
    fi = control.drone_integral_matrix(pi_gains)

    def overshoot(freeze):
        e, de, i = 8.0, 0.0, 0.0     # the y^F axis: d2e = g phi
        worst = 0.0
        for _ in range(4000):
            phi, _, sat, _ = control.drone_attitude_pi(0.0, 0.0, e, de, 0.0, i, fb, fi, 0.1)
            _, i = control.drone_integral_step(0.0, i, 0.0, e, sat if freeze else 0.0, 0.0,
                                               0.02)
            e, de = e + 0.02 * de, de + 0.02 * 9.81 * phi
            worst = min(worst, e)
        return -worst
    assert overshoot(True) < 0.5 * overshoot(False)


# --- the disturbance and the static gain ------------------------------------------------

def test_scenario_keys_drone_bias_and_wind(root):
    data = {"name": "t", "duration": 1.0, "epsilon": 0.2,
            "drone": {"start": [0, 0], "desired": [0, 0]}, "g1": {"start": [1, 0, 0]},
            "g2": {"start": [2, 0, 0]}, "delta_a1": [1, 0], "delta_12": [1, 0], "obstacles": []}
    sc = parse_scenario(dict(data, drone_bias=[0.01, -0.02], drone_wind=[0.1, 0.0]))
    assert sc.drone_bias == (0.01, -0.02) and sc.drone_wind == (0.1, 0.0)
    assert parse_scenario(data).drone_bias == (0.0, 0.0)
    for key, value in (("drone_bias", [0.01]), ("drone_bias", [0.5, 0.0]),
                       ("drone_wind", [0.0, "x"]), ("drone_wind", [float("nan"), 0.0])):
        with pytest.raises(ConfigError) as exc:
            parse_scenario(dict(data, **{key: value}))
        assert key in str(exc.value)


@pytest.mark.parametrize("bias,wind", [((0.02, 0.0), (0.0, 0.0)), ((0.0, -0.015), (0.0, 0.0)),
                                       ((0.0, 0.0), (0.1, 0.05)),
                                       ((0.01, -0.01), (0.1, -0.2))])
def test_pd_offset_is_the_static_gain_and_pi_removes_it(bias, wind, pd_gains, pi_gains):
    pred = steady_state_errors(pd_gains, bias, wind)
    res = final_run("exp_triangle_top", pd_gains, bias, wind)
    fe = res.final_errors
    assert fe[0] == pytest.approx(pred[es.E_AX], abs=1e-6)
    assert fe[1] == pytest.approx(pred[es.E_AY], abs=1e-6)
    assert math.hypot(*fe[2:]) < 1e-6          # the robots follow the drone: e_Delta -> 0
    assert math.hypot(pred[es.E_AX], pred[es.E_AY]) > 0.03
    assert np.abs(steady_state_errors(pi_gains, bias, wind)).max() < 1e-9
    pi = final_run("exp_triangle_top", pi_gains, bias, wind).final_errors
    assert math.hypot(pi[0], pi[1]) < 1e-3


def test_bias_bench_pd_above_0_1_m_pi_below_0_02_m(pd_gains, pi_gains):
    """The issue's figures (docs/reproduction.md, "Integral action"), exp_triangle_top with
    the experimental gains and a roll trim bias of 0.02 rad."""
    pd = final_run("exp_triangle_top", pd_gains, (0.02, 0.0))
    pi = final_run("exp_triangle_top", pi_gains, (0.02, 0.0))
    assert math.hypot(*pd.final_errors[:2]) > 0.1
    assert math.hypot(*pi.final_errors[:2]) < 0.02
    assert pd.t_bar is not None and pi.t_bar is not None and not pi.collided
    clean = final_run("exp_triangle_top", pi_gains)
    assert clean.t_bar is not None and math.hypot(*clean.final_errors) < 1e-3


def test_simulate_cli_drone_bias(root):
    for gains, check in ((None, lambda e: e > 0.1), (INTEGRAL_FILE, lambda e: e < 0.02)):
        args = ["simulate", "--scenario", "exp_triangle_top", "--drone-bias", "0.02,0.0",
                "--json"] + (["--gains", gains] if gains else [])
        proc = run_main(root, *args)
        assert proc.returncode == 0, proc.stderr
        fe = json.loads(proc.stdout)["final_errors"]
        assert check(math.hypot(fe[0], fe[1]))
    bad = run_main(root, "simulate", "--scenario", "exp_triangle_top", "--drone-bias", "0.02")
    assert bad.returncode == 2 and "--drone-bias" in bad.stderr


# --- the drone node's core --------------------------------------------------------------

def test_gated_controller_resets_the_integrals_on_start_and_stop(pi_gains):
    sc = load_scenario("exp_triangle_top")
    ctl = GatedDroneController(pi_gains, sc.target, LIMITS)
    gate = StartGate()
    x, y = sc.drone_start
    for k in range(5):
        ctl.drone.update(k * 0.02, x, y, 1.0, 0.0, 0.0, 0.0, 1.0)
    ctl.step(0.08, gate)                       # waiting: the hold at the start, no offset
    gate.update(RunState.RUNNING, 0.1, 0.1)
    ctl.state_changed()
    t = 0.1
    for _ in range(10):
        ctl.drone.update(t, x, y, 1.0, 0.0, 0.0, 0.0, 1.0)
        ctl.step(t, gate)
        t += 0.02
    assert ctl.core.integral != (0.0, 0.0)     # the law integrates the offset from its goal
    ctl.core.integral = (5.0, 5.0)
    gate.update(RunState.STOPPED, 0.1, 0.1)
    ctl.state_changed()
    ctl.drone.update(t, x, y, 1.0, 0.0, 0.0, 0.0, 1.0)
    ctl.step(t, gate)
    assert ctl.hold.integral == (0.0, 0.0) or max(map(abs, ctl.hold.integral)) < 1e-3
    gate.update(RunState.RUNNING, t + 0.02, t + 0.02)
    ctl.state_changed()
    t += 0.02
    ctl.drone.update(t, x, y, 1.0, 0.0, 0.0, 0.0, 1.0)
    ctl.step(t, gate)
    # restarted from zero: one step's worth, not the 5.0 left before the stop
    assert max(map(abs, ctl.core.integral)) < 0.1


def test_core_saturates_at_the_tilt_limit_and_freezes_its_integral(pi_gains):
    sc = load_scenario("exp_triangle_top")
    core = DroneControllerCore(pi_gains, sc.target, LIMITS)
    assert core.tilt_limit == 0.35
    far = (sc.target.drone_x + 9.0, sc.target.drone_y)   # 9 m off along x^I = y^F
    for k in range(6):
        core.drone.update(k * 0.02, far[0], far[1], 1.0, 0.0, 0.0, 0.0, 1.0)
    phi, theta, ok = core.step(0.1)
    assert ok and phi == -0.35 and core.integral[1] == 0.0   # iota_Ay frozen
    assert DroneControllerCore(load_controller_gains(EXP_FILE), sc.target,
                               LIMITS).tilt_limit == math.inf


class StubLoop:
    """The stub's world (attitude lag, dynamics (3)-(4), tilt limit, the bias) closed by
    the station's cores through the relay, on the simulated clock (as test_jitter.py)."""

    def __init__(self, gains, bias):
        sc = self.sc = load_scenario("exp_triangle_top")
        self.world = StubWorld({"drone": sc.drone_start, "g1": sc.g1_start,
                                "g2": sc.g2_start}, StubConfig(drone_bias=bias))
        self.relay = RelayCore(["drone", "g1", "g2"], LIMITS, 120.0)
        self.drone = DroneControllerCore(gains, sc.target, LIMITS)
        self.g1 = GroundControllerCore("g1", gains, sc.target, GroundLimits(), LIMITS)
        self.g2 = GroundControllerCore("g2", gains, sc.target, GroundLimits(), LIMITS)
        self.subs = {"drone": (self.drone.drone, self.g1.reference),
                     "g1": (self.g1.own, self.g2.reference), "g2": (self.g2.own,)}
        self.dt = gains.model.dt

    def run(self, until):
        world, tick = self.world, 0.0
        while world.time < until - 1e-9:
            for pose in world.step():
                sample = self.relay.pose(pose, world.time)
                if sample is not None:
                    for track in self.subs[pose.name]:
                        track.update(sample.stamp, *pose[2:])
            if world.time + 1e-9 >= tick:
                tick += self.dt
                now = world.time
                world.drone.command_attitude(*self.drone.step(now)[:2], now)
                world.unicycles["g1"].command(*self.g1.step(now)[:2], now)
                world.unicycles["g2"].command(*self.g2.step(now)[:2], now)
        d = world.drone.pos
        return d[0] - self.sc.target.drone_x, d[1] - self.sc.target.drone_y


def test_stub_drone_with_the_node_core_pd_offset_pi_none(pd_gains, pi_gains):
    """What the live graph should show (sim.launch stub_args:="--drone-bias 0.02,0"), without
    ROS: the PD drone settles near the static-gain offset, the PI drone on its goal."""
    pred = steady_state_errors(pd_gains, (0.02, 0.0))[es.E_AY]   # e_Ay = x^I - x_A^d
    ex, ey = StubLoop(pd_gains, (0.02, 0.0)).run(40.0)
    assert ex == pytest.approx(pred, rel=0.05) and abs(ey) < 0.01
    ex, ey = StubLoop(pi_gains, (0.02, 0.0)).run(40.0)
    assert math.hypot(ex, ey) < 0.02


def test_stub_cli_takes_the_drone_disturbance():
    from airground_formation.cli.common import drone_disturbance_option
    from airground_formation.errors import AirGroundError
    assert drone_disturbance_option("--drone-bias", "0.02,-0.01", (0.0, 0.0)) == (0.02, -0.01)
    assert drone_disturbance_option("--drone-wind", None, (0.1, 0.2)) == (0.1, 0.2)
    for text in ("0.02", "a,b", "0.5,0"):
        with pytest.raises(AirGroundError):
            drone_disturbance_option("--drone-bias", text, (0.0, 0.0))
    world = StubWorld({"drone": (0.0, 0.0)}, StubConfig(drone_wind=(0.5, 0.0)))
    for _ in range(500):
        world.step()
    assert world.drone.vel[0] == pytest.approx(0.5, rel=0.02)    # 1 s of 0.5 m/s^2

