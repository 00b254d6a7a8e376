"""The per-agent control law against the error system it was derived from."""

import numpy as np

from airground_formation import control, models
from airground_formation import error_system as es

TARGET = control.FormationTarget(drone_desired=(1.0, 2.0), delta_a1=(0.5, -0.3),
                                 delta_12=(-0.6, 0.0))


def test_formation_state_follows_the_frame_swap():
    e = control.formation_state(np.array([1.5, 2.25]), np.array([0.1, -0.2]),
                                np.array([2.0, 2.0]), np.array([1.0, 2.5]), TARGET)
    # e_Ax = y_A - y_A^d, de_Ax = dy_A; e_Ay = x_A - x_A^d, de_Ay = dx_A (9)
    np.testing.assert_allclose(e[:4], [0.25, -0.2, 0.5, 0.1])
    np.testing.assert_allclose(e[4:6], [2.0 - 1.5 - 0.5, 2.0 - 2.25 + 0.3])
    np.testing.assert_allclose(e[6:8], [1.0 - 2.0 + 0.6, 0.5])


def test_agent_laws_equal_the_stacked_gain(sim_config, exp_config):
    rng = np.random.default_rng(3)
    for config in (sim_config, exp_config):
        gains = config.published
        e = rng.normal(size=(5, 8))
        u_stacked = e @ (gains.stacked() @ gains.model.measurement_matrix()).T
        u_a = control.drone_attitude(e[:, :4], gains)
        u_1 = control.ground_velocity_input(e[:, 4:6], gains.k_1)
        u_2 = control.ground_velocity_input(e[:, 6:8], gains.k_2)
        np.testing.assert_allclose(np.hstack([u_a, u_1, u_2]), u_stacked, atol=1e-12)


def test_drone_law_drives_drone_errors_to_zero(sim_config):
    """(5) with u_A = K_A z_A, simulated in {F}, decays like the slowest pole 0.9988."""
    gains = sim_config.published
    dt, g = gains.model.dt, gains.model.g
    pos = np.array([3.0, 1.0])  # world
    vel = np.zeros(2)
    target = control.FormationTarget((0.0, 0.0), (0.0, 0.0), (0.0, 0.0))
    for _ in range(1500):
        phi, theta = control.drone_attitude(control.drone_errors(pos, vel, target), gains)
        acc_f = np.array(models.drone_acceleration_small_angle(phi, theta, g))
        pos = pos + dt * vel
        vel = vel + dt * models.flair_to_world(acc_f)
    # The same Euler recursion is A_cl^1500 on the drone block of (14): exact agreement.
    a_d, b_d = gains.model.discrete_system()
    a_cl = es.closed_loop_matrix(a_d, b_d, gains.stacked(), gains.model.measurement_matrix())
    e0 = control.drone_errors(np.array([3.0, 1.0]), np.zeros(2), target)
    e_k = np.linalg.matrix_power(a_cl[:4, :4], 1500) @ e0
    np.testing.assert_allclose(control.drone_errors(pos, vel, target), e_k, atol=1e-9)
    # and the slow pole sets the decay: from rest, x(k) ~ x0 (1 - l2)/(l1 - l2) l1^k.
    l2, l1 = sorted(np.linalg.eigvals(a_cl[2:4, 2:4]).real)  # world x is e_Ay's axis
    assert round(l1, 4) == 0.9988 and round(l2, 4) == 0.7572  # (32)
    predicted = 3.0 * (1 - l2) / (l1 - l2) * l1 ** 1500
    assert abs(pos[0] - predicted) < 1e-3 * 3.0
