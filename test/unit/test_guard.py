"""The collision guard (core/guard.py) and the start delays of the offline study."""

import dataclasses
import json
import math
import os

import numpy as np
import pytest
import yaml

from airground_formation.core import compiled, guard
from airground_formation.errors import ConfigError
from airground_formation.study.scenario import load_scenario, parse_scenario
from airground_formation.study.simulation import make_setup, simulate
from test_cli_gains import run_main  # the CLI's main() in this process (shared helper)

V_MAX, W_MAX, DT, GAIN = 0.5, 0.5, 0.02, guard.DEFAULT_GAIN
SHIPPED = ("triangle_top", "line_segment", "triangle_right", "cones", "cones_swapped", "jammer",
           "exp_triangle_top", "exp_line_segment", "exp_triangle_right")


def random_case(rng, projection):
    """A robot near 1-4 bodies, some approaching, some bounded unicycles."""
    n = int(rng.integers(1, 5))
    theta = rng.uniform(-math.pi, math.pi)
    limit = rng.uniform(0.15, 0.35, n)
    # the bodies' distance to the robot's point p: from just inside to well beyond the limit
    dist = limit + projection + rng.uniform(-0.01, 0.25, n)
    ang = rng.uniform(-math.pi, math.pi, n)
    ox = projection * math.cos(theta) + dist * np.cos(ang)
    oy = projection * math.sin(theta) + dist * np.sin(ang)
    vx, vy = rng.normal(0, 0.3, n), rng.normal(0, 0.3, n)
    heading = rng.uniform(-math.pi, math.pi, n)
    speed = np.where(rng.random(n) < 0.2, V_MAX, 0.0)
    margin = np.where(rng.random(n) < 0.3, 0.02, 0.0)
    return (0.0, 0.0, theta, rng.uniform(-V_MAX, V_MAX), rng.uniform(-W_MAX, W_MAX),
            ox, oy, vx, vy, heading, speed, limit, margin, V_MAX, W_MAX, DT, GAIN, projection,
            0.18 ** 2)


def rows(case, margin_scale):
    (x, y, th, _, _, ox, oy, vx, vy, hd, sp, lim, mg, _, _, dt, gain, proj, _) = case
    rate = min(gain, 1.0 / dt)
    return np.array([guard.barrier_row(x, y, th, ox[k], oy[k], vx[k], vy[k], hd[k], sp[k],
                                       lim[k] + margin_scale * mg[k], proj, rate)[:3]
                     for k in range(len(ox))])


#: The grid of grid_optimum: v along the columns, omega along the rows (201 x 201 points).
GRID_V = np.linspace(-V_MAX, V_MAX, 201)[None, :]
GRID_W = np.linspace(-W_MAX, W_MAX, 201)[:, None]


def grid_optimum(case, rows_):
    """Brute force: the feasible grid point of (v, omega) closest to the nominal. Each
    term is formed on the grid's axes and broadcast (the same floats as on a meshgrid)."""
    ok = np.ones((GRID_W.size, GRID_V.size), dtype=bool)
    for a, b, c in rows_:
        ok &= a * GRID_V + b * GRID_W >= c - 1e-9
    if not ok.any():
        return None
    cost = (GRID_V - case[3]) ** 2 + case[18] * (GRID_W - case[4]) ** 2
    return float(cost[ok].min())


@pytest.mark.parametrize("projection", [0.0, 0.05, 0.18])
@pytest.mark.parametrize("jit", [True, False])
def test_closed_form_against_a_grid_search(projection, jit):
    solve = compiled.jit(guard.guard_command) if jit else guard.guard_command
    rng = np.random.default_rng(7 if jit else 8)
    checked = {"nominal": 0, "changed": 0, "stop": 0}
    for _ in range(400):
        case = random_case(rng, projection)
        v, w, active, feasible = solve(*case)
        assert abs(v) <= V_MAX + 1e-12 and abs(w) <= W_MAX + 1e-12
        hard, wide = rows(case, 0.0), rows(case, 1.0)
        best_wide, best_hard = grid_optimum(case, wide), grid_optimum(case, hard)
        if not feasible:
            assert (v, w, active) == (0.0, 0.0, True)
            assert best_hard is None, "a feasible grid point exists, the guard stopped"
            checked["stop"] += 1
            continue
        use = wide if best_wide is not None else hard
        # The filtered command satisfies every constraint it was solved for ...
        slack = use[:, 0] * v + use[:, 1] * w - use[:, 2]
        assert np.all(slack >= -1e-7 * (1 + np.abs(use[:, 2]))), slack
        # ... and is at least as close to the nominal as any feasible grid point.
        cost = (v - case[3]) ** 2 + case[18] * (w - case[4]) ** 2
        best = best_wide if best_wide is not None else best_hard
        if best is None:   # feasible only off the grid (a thin polygon): nothing to compare
            continue
        assert cost <= best + 1e-9
        if active:
            checked["changed"] += 1
        else:
            assert (v, w) == (case[3], case[4])
            checked["nominal"] += 1
    # the random cases exercise every branch
    assert min(checked.values()) >= 10, checked


def test_keeps_the_nominal_command_when_safe_and_changes_only_v_on_the_centres():
    e = np.empty(0)
    assert guard.guard_command(0.0, 0.0, 0.3, 0.4, -0.2, e, e, e, e, e, e, e, e,
                               V_MAX, W_MAX, DT, GAIN, 0.0, 0.0324) == (0.4, -0.2, False, True)
    one = np.ones(1)
    # head-on, other body 0.28 m ahead closing at 0.4 m/s: brake (only v changes, l = 0)
    v, w, active, ok = guard.guard_command(0.0, 0.0, 0.0, 0.5, 0.3, 0.28 * one, 0 * one,
                                           -0.4 * one, 0 * one, 0 * one, 0 * one, 0.26 * one,
                                           0 * one, V_MAX, W_MAX, DT, GAIN, 0.0, 0.0324)
    assert active and ok and w == 0.3 and v < 0.5
    # predicted next distance (Euler) at least min(current, limit)
    assert 0.28 - 0.4 * DT - v * DT >= 0.26 - 1e-12


def test_no_safe_command_stops_the_robot():
    one = np.ones(1)
    # inside the limit with the body coming at 0.8 m/s from the side: nothing in the box
    # restores the distance, so the robot stops and says so
    v, w, active, ok = guard.guard_command(0.0, 0.0, 0.0, 0.3, 0.2, 0 * one, 0.2 * one,
                                           0 * one, -0.8 * one, 0 * one, 0 * one, 0.26 * one,
                                           0 * one, V_MAX, W_MAX, DT, GAIN, 0.0, 0.0324)
    assert (v, w, active, ok) == (0.0, 0.0, True, False)


def test_guard_limits_give_g2_the_margin():
    lim1, mg1 = guard.guard_limits("g1", 3, 0.13, 0.1, jammer_radius=0.2)
    lim2, mg2 = guard.guard_limits("g2", 3, 0.13, 0.1, jammer_radius=0.2)
    c = guard.CLEARANCE
    np.testing.assert_allclose(lim1, [0.26 + c, 0.23 + c, 0.23 + c, 0.23 + c, 0.33 + c])
    np.testing.assert_array_equal(lim1, lim2)
    assert mg1.tolist() == [0.0] * 5 and mg2.tolist() == [guard.PRIORITY_MARGIN] + [0.0] * 4
    with pytest.raises(ValueError):
        guard.guard_limits("g3", 0, 0.13, 0.1)


def _run(name, delay=(0.0, 0.0, 0.0), guard_on=False, mode="ideal", **kw):
    sc = dataclasses.replace(load_scenario(name), start_delay=delay, guard=guard_on)
    return simulate(make_setup(sc, mode), **kw)[0]


def test_start_delay_collides_without_guard_and_not_with_it():
    late = (0.0, 1.0, 0.0)
    without = _run("line_segment", late)
    assert without.collided and without.min_center_distance_12 < 0.26
    with_guard = _run("line_segment", late, guard_on=True)
    assert not with_guard.collided and with_guard.formation_reached
    assert with_guard.min_center_distance_12 > 0.26
    assert with_guard.guard_active_s > 0 and with_guard.guard_infeasible_s == 0.0


def test_a_late_controller_outputs_zero_until_its_delay():
    res = _run("line_segment", (0.5, 1.0, 0.3), keep_series=True)
    traj = res.trajectory
    k = {"drone": 25, "g1": 50, "g2": 15}
    assert np.all(traj[:k["drone"], 10:12] == 0.0) and np.any(traj[k["drone"], 10:12] != 0.0)
    assert np.all(traj[:k["g1"], 12:14] == 0.0) and np.any(traj[k["g1"], 12:14] != 0.0)
    assert np.all(traj[:k["g2"], 14:16] == 0.0) and np.any(traj[k["g2"], 14:16] != 0.0)
    still = traj[:k["g1"] + 1]          # G1 has not moved (its heading is only wrapped)
    np.testing.assert_array_equal(still[:, 4:6], np.broadcast_to(still[0, 4:6], (51, 2)))
    np.testing.assert_allclose(np.cos(still[:, 6]), math.cos(still[0, 6]), atol=1e-12)
    assert res.times[0] == 0.0   # t-bar still counts from t = 0


@pytest.mark.parametrize("name", SHIPPED)
def test_guard_never_engages_from_a_simultaneous_start(name):
    off = _run(name)
    on = _run(name, guard_on=True)
    assert on.guard_active_s == 0.0 and on.guard_infeasible_s == 0.0
    d_on, d_off = on.as_dict(), off.as_dict()
    assert d_on.pop("guard_active_s") == 0.0 and d_on.pop("guard_infeasible_s") == 0.0
    assert d_on == d_off          # t-bar and everything else unchanged


@pytest.mark.parametrize("name", ["triangle_top", "line_segment", "triangle_right"])
@pytest.mark.parametrize("mode", ["ideal", "no_apf", "disturbed"])
def test_guard_off_changes_nothing(name, mode):
    """Guard off and no delay: the series equal those of the paper's method, bit for bit,
    and the summary has no guard keys."""
    seeds = [3] if mode == "disturbed" else None
    plain = simulate(make_setup(load_scenario(name), mode), seeds=seeds, keep_series=True)[0]
    sc = dataclasses.replace(load_scenario(name), guard=False, start_delay=(0.0, 0.0, 0.0))
    again = simulate(make_setup(sc, mode), seeds=seeds, keep_series=True)[0]
    np.testing.assert_array_equal(plain.trajectory, again.trajectory)
    assert "guard_active_s" not in plain.as_dict()


def test_guard_keeps_the_no_apf_crossings_apart():
    """Without the APF the crossing shapes collide (Fig. 7); with the guard they do not."""
    for name in ("line_segment", "triangle_right"):
        assert _run(name, mode="no_apf").collided
        res = _run(name, mode="no_apf", guard_on=True)
        assert not res.collided and res.min_center_distance_12 > 0.26


def _scenario_data():
    with open(os.path.join(os.path.dirname(__file__), "..", "..", "config", "scenarios",
                           "line_segment.yaml")) as handle:
        return yaml.safe_load(handle)


@pytest.mark.parametrize("patch,key", [
    ({"start_delay": {"g3": 1.0}}, "start_delay.g3"),
    ({"start_delay": {"g1": -1.0}}, "start_delay.g1"),
    ({"start_delay": {"drone": float("nan")}}, "start_delay.drone"),
    ({"start_delay": {"g2": float("inf")}}, "start_delay.g2"),
    ({"start_delay": {"g2": "soon"}}, "start_delay.g2"),
    ({"start_delay": [1.0, 0.0, 0.0]}, "start_delay"),
    ({"guard": "yes"}, "guard"),
])
def test_bad_keys_name_the_key(patch, key):
    data = _scenario_data()
    data.update(patch)
    with pytest.raises(ConfigError) as info:
        parse_scenario(data)
    assert info.value.key == key
    if key == "start_delay.g3":
        assert "unknown agent" in str(info.value)


def test_scenario_keys_are_read():
    data = _scenario_data()
    data.update({"start_delay": {"g1": 1.0}, "guard": True})
    sc = parse_scenario(data)
    assert sc.start_delay == (0.0, 1.0, 0.0) and sc.guard is True
    assert load_scenario("line_segment").start_delay == (0.0, 0.0, 0.0)
    assert load_scenario("line_segment").guard is False


def test_cli_start_delay_and_guard(root):
    base = ["simulate", "--scenario", "line_segment", "--start-delay", "g1=1.0", "--json"]
    without = json.loads(run_main(root, *base).stdout)
    assert without["collided"] is True and "guard_active_s" not in without
    proc = run_main(root, *(base + ["--guard"]))
    assert proc.returncode == 0, proc.stderr
    with_guard = json.loads(proc.stdout)
    assert with_guard["collided"] is False and with_guard["formation_reached"] is True
    assert with_guard["guard_active_s"] > 0
    plain = json.loads(run_main(root, "simulate", "--scenario", "line_segment", "--json",
                                "--guard").stdout)
    assert plain["guard_active_s"] == 0.0
    text = run_main(root, "simulate", "--scenario", "line_segment", "--guard")
    assert text.returncode == 0 and "guard: changed a command during 0.00 s" in text.stdout


def test_cli_start_delay_overrides_the_scenario(root, tmp_path):
    data = _scenario_data()
    data["start_delay"] = {"g1": 1.0}
    path = tmp_path / "late.yaml"
    path.write_text(yaml.safe_dump(data))
    late = json.loads(run_main(root, "simulate", "--scenario", str(path), "--json").stdout)
    assert late["collided"] is True
    fixed = json.loads(run_main(root, "simulate", "--scenario", str(path), "--start-delay",
                                "g1=0", "--json").stdout)
    plain = json.loads(run_main(root, "simulate", "--scenario", "line_segment",
                                "--json").stdout)
    assert fixed == plain


@pytest.mark.parametrize("value,needle", [
    ("g3=1", "start_delay.g3: unknown agent"),
    ("g1=-1", "start_delay.g1"),
    ("g1=nan", "start_delay.g1"),
    ("g1", "AGENT=SECONDS"),
])
def test_cli_bad_start_delay_is_clear(root, value, needle):
    proc = run_main(root, "simulate", "--scenario", "line_segment", "--start-delay", value)
    assert proc.returncode == 2 and needle in proc.stderr and "Traceback" not in proc.stderr


def test_monte_carlo_cases_follow_their_spec():
    from airground_formation.study.safety import ARENA, draw_cases
    states, targets, delays = draw_cases(300, 11)
    (x0, x1), (y0, y1) = ARENA
    centres = states[:, [0, 1, 4, 5, 7, 8]].reshape(-1, 3, 2)
    for a, b in ((0, 1), (0, 2), (1, 2)):
        assert np.all(np.hypot(*(centres[:, a] - centres[:, b]).T) >= 0.4)
    assert np.all((centres[..., 0] >= x0) & (centres[..., 0] <= x1))
    assert np.all((centres[..., 1] >= y0) & (centres[..., 1] <= y1))
    assert np.all(states[:, 2:4] == 0.0)
    for k in (2, 4):
        length = np.hypot(targets[:, k], targets[:, k + 1])
        assert np.all((length >= 0.5) & (length <= 1.5))
    r2 = targets[:, 0:2] + targets[:, 2:4] + targets[:, 4:6]
    assert np.all((r2[:, 0] >= x0) & (r2[:, 0] <= x1) & (r2[:, 1] >= y0) & (r2[:, 1] <= y1))
    assert np.all((delays >= 0.0) & (delays <= 2.0))
    again = draw_cases(300, 11)
    np.testing.assert_array_equal(again[0], states)


def test_monte_carlo_machinery_runs_per_case_arrays():
    """A few cases through run_configuration equal the same cases run one by one."""
    from airground_formation.study.safety import compare, draw_cases, run_configuration
    states, targets, delays = draw_cases(6, 3)
    seeds = list(range(6))
    off = run_configuration(states, targets, delays, seeds, "ideal", None, False, processes=1,
                            chunk=4)
    on = run_configuration(states, targets, delays, seeds, "ideal", None, True, processes=1)
    row = compare(off, on)
    assert row["runs"] == 6 and row["collided_with"] == 0
    sc = dataclasses.replace(load_scenario("line_segment"), obstacles=(), guard=False)
    one = simulate(make_setup(sc, "ideal"), initial_states=states[4:5], targets=targets[4:5],
                   start_delays=delays[4:5])[0]
    assert one.min_center_distance_12 == off["d_min"][4]
    assert (one.t_bar is None and np.isnan(off["t_bar"][4])) or one.t_bar == off["t_bar"][4]
