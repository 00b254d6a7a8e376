"""The per-agent control law against the error system it was derived from."""

import numpy as np

from airground_formation.core import control, models
from airground_formation.core import error_system as es

TARGET = control.FormationTarget(1.0, 2.0, 0.5, -0.3, -0.6, 0.0)
LIMITS = control.GroundLimits()
NONE = np.zeros(0)


def test_errors_follow_the_frame_swap():
    # e_Ax = y_A - y_A^d, de_Ax = dy_A; e_Ay = x_A - x_A^d, de_Ay = dx_A (9)
    np.testing.assert_allclose(control.drone_errors(1.5, 2.25, 0.1, -0.2, TARGET),
                               [0.25, -0.2, 0.5, 0.1])
    np.testing.assert_allclose(control.g1_errors(2.0, 2.0, 1.5, 2.25, TARGET),
                               [2.0 - 1.5 - 0.5, 2.0 - 2.25 + 0.3])
    np.testing.assert_allclose(control.g2_errors(1.0, 2.5, 2.0, 2.0, TARGET),
                               [1.0 - 2.0 + 0.6, 0.5])


def test_agent_laws_equal_the_stacked_gain(sim_config, exp_config):
    rng = np.random.default_rng(3)
    for config in (sim_config, exp_config):
        gains = config.published
        e = rng.normal(size=(5, 8))
        u_stacked = e @ (gains.stacked() @ gains.model.measurement_matrix()).T
        u_a = control.drone_attitude(*e[:, :4].T, control.drone_feedback_matrix(gains))
        u_1 = control.ground_velocity_input(e[:, 4], e[:, 5], gains.k_1)
        u_2 = control.ground_velocity_input(e[:, 6], e[:, 7], gains.k_2)
        np.testing.assert_allclose(np.column_stack(u_a + u_1 + u_2), u_stacked, atol=1e-12)


def test_ground_commands_without_apf_are_fl_of_the_gain(sim_config):
    gains = sim_config.published
    v, w, ux, uy = control.g1_command(0.3, 0.02, 0.01, 0.0, 0.0,
                                      control.FormationTarget(0, 0, 0, 0, 0, 0), gains.k_1,
                                      NONE, NONE, LIMITS, 0.02, False, 0.0, 0.0)
    assert (ux, uy) == (gains.k_1[0, 0] * 0.02, gains.k_1[1, 1] * 0.01)
    np.testing.assert_allclose((v, w), models.unicycle_command(0.3, ux, uy, 0.18, 0.5, 0.5))
    # G2 next to G1: APF on pushes it away, APF off does not.
    args = (0.0, 0.3, 0.0, 0.0, 0.0, control.FormationTarget(0, 0, 0, 0, 0.3, 0.0), gains.k_2,
            NONE, NONE, LIMITS, 0.02)
    assert control.g2_command(*args, True, 0.0, 0.0)[2] > 0.0
    assert control.g2_command(*args, False, 0.0, 0.0)[2] == 0.0


def test_drone_law_decays_like_the_closed_loop(sim_config):
    """(5) with u_A = K_A z_A, stepped in the world frame, equals A_cl^k on the drone
    block of (14), and the slowest pole 0.9988 of (32) sets its decay."""
    gains = sim_config.published
    dt, g = gains.model.dt, gains.model.g
    feedback = control.drone_feedback_matrix(gains)
    target = control.FormationTarget(0, 0, 0, 0, 0, 0)
    x, y, vx, vy = 3.0, 1.0, 0.0, 0.0
    for _ in range(1500):
        phi, theta = control.drone_attitude(*control.drone_errors(x, y, vx, vy, target), feedback)
        ax, ay = models.flair_to_world(*models.drone_acceleration_small_angle(phi, theta, g))
        x, y, vx, vy = x + dt * vx, y + dt * vy, vx + dt * ax, vy + dt * ay
    a_d, b_d = gains.model.discrete_system()
    a_cl = es.closed_loop_matrix(a_d, b_d, gains.stacked(), gains.model.measurement_matrix())
    e0 = np.array(control.drone_errors(3.0, 1.0, 0.0, 0.0, target))
    e_k = np.linalg.matrix_power(a_cl[:4, :4], 1500) @ e0
    np.testing.assert_allclose(control.drone_errors(x, y, vx, vy, target), e_k, atol=1e-9)
    l2, l1 = sorted(np.linalg.eigvals(a_cl[2:4, 2:4]).real)  # world x is e_Ay's axis
    assert round(l1, 4) == 0.9988 and round(l2, 4) == 0.7572  # (32)
    predicted = 3.0 * (1 - l2) / (l1 - l2) * l1 ** 1500  # from rest: the slow mode's share
    assert abs(x - predicted) < 1e-3 * 3.0
