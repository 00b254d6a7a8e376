"""The offline study of Section 4 on the shipped scenarios and on hand-made cases."""

import dataclasses

import numpy as np
import pytest

from airground_formation.core import error_system as es
from airground_formation.study.scenario import load_scenario, parse_scenario
from airground_formation.study.simulation import (make_setup, plain_python_kernel, simulate)
from airground_formation.study.reproduction import stationary_error_std

SHAPES = ("triangle_top", "line_segment", "triangle_right")


@pytest.fixture(scope="module")
def scenarios():
    return {name: load_scenario(name) for name in SHAPES}


@pytest.mark.parametrize("name", SHAPES)
def test_ideal_reaches_formation_without_collision(scenarios, name):
    res = simulate(make_setup(scenarios[name], "ideal"))[0]
    assert res.formation_reached and not res.collided
    assert res.min_center_distance_12 > 0.26
    assert max(abs(e) for e in res.final_errors) < scenarios[name].epsilon


@pytest.mark.parametrize("name,collides", [("triangle_top", False), ("line_segment", True),
                                           ("triangle_right", True)])
def test_without_apf_crossing_paths_collide_and_halt(scenarios, name, collides):
    res = simulate(make_setup(scenarios[name], "no_apf"), keep_series=True)[0]
    assert res.collided == collides
    if collides:
        assert not res.formation_reached
        k = int(round(res.first_collision_time / 0.02))
        traj = res.trajectory
        # both ground robots halt for the rest of the run (the paper's rule)
        assert np.all(traj[k:, 12:16] == 0.0)
        np.testing.assert_array_equal(traj[k:, 4:10], np.broadcast_to(traj[k, 4:10],
                                                                      traj[k:, 4:10].shape))
        assert res.first_collision_time == pytest.approx(res.times[np.argmax(
            res.center_distance_12 <= 0.26)])
    else:
        assert res.formation_reached


def test_apf_prevents_the_collisions(scenarios):
    for name in ("line_segment", "triangle_right"):
        with_apf = simulate(make_setup(scenarios[name], "ideal"))[0]
        assert not with_apf.collided


def test_same_seed_same_result_and_seeds_differ(scenarios):
    setup = make_setup(scenarios["triangle_top"], "disturbed")
    a = simulate(setup, seeds=[5, 6])
    b = simulate(setup, seeds=[5])
    assert a[0].as_dict() == b[0].as_dict()
    assert a[0].final_errors != a[1].final_errors


def test_batches_equal_single_runs_across_chunks(scenarios):
    setup = make_setup(scenarios["line_segment"], "disturbed")
    batch = simulate(setup, seeds=list(range(10, 15)), chunk=2)
    for res in batch:
        assert res.as_dict() == simulate(setup, seeds=[res.seed])[0].as_dict()


def test_compiled_and_plain_loops_agree(scenarios):
    sc = dataclasses.replace(scenarios["triangle_right"], duration=10.0)
    setup = make_setup(sc, "disturbed")
    fast = simulate(setup, seeds=[1], keep_series=True)[0]
    slow = simulate(setup, seeds=[1], keep_series=True, kernel=plain_python_kernel())[0]
    np.testing.assert_allclose(fast.errors, slow.errors, atol=1e-12)
    np.testing.assert_allclose(fast.trajectory, slow.trajectory, atol=1e-12)


def test_drone_decay_follows_the_slowest_pole(scenarios):
    """Two agents in formation from the start: the drone's error decays at the slow
    pole of (32) (0.9988 per step), G1 keeps its offset to the drone."""
    sc = scenarios["triangle_top"]
    # G1 and G2 start exactly in formation relative to the drone's start, heading 0.
    ax, ay = sc.drone_start
    t = sc.target
    r1 = (ax + t.delta_a1_x, ay + t.delta_a1_y)
    r2 = (r1[0] + t.delta_12_x, r1[1] + t.delta_12_y)
    sc = dataclasses.replace(sc, g1_start=(r1[0] - 0.18, r1[1], 0.0),
                             g2_start=(r2[0] - 0.18, r2[1], 0.0), duration=60.0)
    setup = make_setup(sc, "ideal")
    res = simulate(setup, keep_series=True)[0]
    gains = setup.gains
    a_d, b_d = gains.model.discrete_system()
    a_cl = es.closed_loop_matrix(a_d, b_d, gains.stacked(), gains.model.measurement_matrix())
    slow = np.abs(np.linalg.eigvals(a_cl)).max()
    assert round(slow, 4) == 0.9988
    e_ax = res.errors[:, 0]
    k0, k1 = 1000, 2500  # tail, where the fast drone pole 0.757 has died out
    assert e_ax[k1] / e_ax[k0] == pytest.approx(slow ** (k1 - k0), rel=1e-3)
    assert np.abs(res.errors[k0:, 2:4]).max() < 0.05  # G1 tracks the moving drone


def test_disturbance_spread_matches_the_lyapunov_prediction(scenarios):
    """The seeded d(k) enters u as (15) says: the drone's stationary error spread over a
    Monte Carlo batch matches the discrete Lyapunov equation of the closed loop."""
    sc = dataclasses.replace(scenarios["triangle_top"], duration=100.0)
    setup = make_setup(sc, "disturbed", disturbance_variance=0.01)
    drone_start_on_goal = dataclasses.replace(sc, drone_start=(sc.target.drone_x,
                                                               sc.target.drone_y))
    setup = dataclasses.replace(setup, scenario=drone_start_on_goal)
    res = simulate(setup, seeds=list(range(40)), keep_series=True)
    tail = np.concatenate([r.errors[2500:, 0] for r in res])  # e_Ax after 50 s
    predicted = stationary_error_std(setup)[es.E_AX]
    assert np.std(tail) == pytest.approx(predicted, rel=0.15)


def test_disturbed_runs_settle_at_a_tenth_of_the_variance(scenarios):
    """With Sigma = 0.01 I_6 (stationary drone spread 0.03 m) every shape settles."""
    for name in SHAPES:
        res = simulate(make_setup(scenarios[name], "disturbed", disturbance_variance=0.01),
                       seeds=list(range(20)))
        assert all(r.formation_reached for r in res)


def test_zero_duration_is_an_error(scenarios):
    from airground_formation.errors import ConfigError
    sc = dataclasses.replace(scenarios["triangle_top"], duration=0.001)
    with pytest.raises(ConfigError, match="duration"):
        simulate(make_setup(sc, "ideal"))


def test_static_obstacle_pushes_the_robots_away():
    data = {"name": "obst", "duration": 30.0, "epsilon": 0.1,
            "drone": {"start": [0.0, 1.0], "desired": [0.0, 1.0]},
            "g1": {"start": [-0.68, -2.0, 1.5708]}, "g2": {"start": [1.5, -2.0, 1.5708]},
            "delta_a1": [-0.5, -1.0], "delta_12": [1.0, 0.0], "obstacles": [[-0.5, -1.0]]}
    sc = parse_scenario(data)
    res = simulate(make_setup(sc, "ideal"), keep_series=True)[0]
    d_obst = np.hypot(res.trajectory[:, 4] + 0.5, res.trajectory[:, 5] + 1.0)
    free = simulate(make_setup(parse_scenario(dict(data, obstacles=[])), "ideal"),
                    keep_series=True)[0]
    d_free = np.hypot(free.trajectory[:, 4] + 0.5, free.trajectory[:, 5] + 1.0)
    assert d_obst.min() > d_free.min() + 0.1


@pytest.mark.parametrize("name", ["cones", "cones_swapped"])
def test_cones_are_avoided_from_either_start(name):
    """Section 5's cones (offline study, experimental gains): no centre within d_Safe + the
    cone's radius of a cone, no G1-G2 collision, the formation reached."""
    sc = load_scenario(name)
    setup = make_setup(sc, "ideal")
    res = simulate(setup, keep_series=True)[0]
    traj = res.trajectory
    limit = setup.params.d_safe + sc.obstacle_radius
    for col in (4, 7):
        for ox, oy in sc.obstacles:
            assert np.hypot(traj[:, col] - ox, traj[:, col + 1] - oy).min() > limit
    assert not res.collided and res.formation_reached


@pytest.mark.parametrize("name", ["exp_triangle_top", "exp_line_segment", "exp_triangle_right"])
def test_experiment_shapes_reach_formation(name):
    sc = load_scenario(name)
    assert sc.epsilon == 0.2 and sc.gains_path.endswith("gains_experiment.yaml")
    res = simulate(make_setup(sc, "ideal"))[0]
    assert res.formation_reached and not res.collided
