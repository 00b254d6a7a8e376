"""Control core on hand-made cases: FL inverse and clipping, drone models, APF, t-bar."""

import math

import numpy as np
import pytest

from airground_formation.core import apf, models
from airground_formation.core import error_system as es
from airground_formation.core.settling import settling_index, settling_time

R = 0.18


@pytest.mark.parametrize("theta,ux,uy", [(0.0, 0.2, 0.0), (0.7, -0.1, 0.15), (-2.5, 0.05, -0.2),
                                         (math.pi, 0.0, 0.3)])
def test_fl_inverse_moves_the_point_ahead_with_the_virtual_input(theta, ux, uy):
    v, omega = models.feedback_linearization_inverse(theta, ux, uy, R)
    h = 1e-6
    p0 = np.array(models.point_ahead(0.3, -0.4, theta, R))
    p1 = np.array(models.point_ahead(*models.unicycle_step(0.3, -0.4, theta, v, omega, h), R))
    np.testing.assert_allclose((p1 - p0) / h, [ux, uy], atol=1e-5)


def test_fl_inverse_formula():
    v, omega = models.feedback_linearization_inverse(math.pi / 2, 0.1, 0.2, R)
    assert v == pytest.approx(0.2)
    assert omega == pytest.approx(-0.1 / R)


def test_clipping_is_per_channel_and_safe():
    v, w = models.clip_unicycle_command(np.array([0.7, -0.9, 0.3, np.nan]),
                                        np.array([0.1, -2.0, 0.8, 0.2]), 0.5, 0.5)
    np.testing.assert_allclose(v, [0.5, -0.5, 0.3, 0.0])
    np.testing.assert_allclose(w, [0.1, -0.5, 0.5, 0.2])
    v, w = models.unicycle_command(0.0, 10.0, 10.0, R, 0.5, 0.5)
    assert (v, w) == (0.5, 0.5)


def test_unicycle_step_wraps_heading():
    x, y, th = models.unicycle_step(0.0, 0.0, math.pi - 0.01, 0.0, 1.0, 0.02)
    assert -math.pi <= th < -math.pi + 0.02


def test_full_drone_model_reduces_to_small_angle_model():
    mass, g = 0.42, models.GRAVITY
    phi, theta = 1e-3, -2e-3
    thrust = models.z_controller_thrust(phi, theta, 0.0, mass, g)
    ddx, ddy, ddz = models.drone_acceleration_full(phi, theta, thrust, mass, g)
    sx, sy = models.drone_acceleration_small_angle(phi, theta, g)
    assert ddz == pytest.approx(0.0, abs=1e-12)  # (4) with r_1 = 0 holds altitude
    assert ddx == pytest.approx(sx, rel=1e-5)
    assert ddy == pytest.approx(sy, rel=1e-5)
    # At larger angles (3) with (4) gives ddy = g tan(phi), no longer the g phi of (5).
    phi, theta = 0.3, 0.0
    thrust = models.z_controller_thrust(phi, theta, 0.0, mass, g)
    _, ddy, _ = models.drone_acceleration_full(phi, theta, thrust, mass, g)
    assert ddy == pytest.approx(g * math.tan(phi))


def test_frame_swap_is_an_involution():
    assert models.world_to_flair(1.0, 2.0) == (2.0, 1.0)
    assert models.flair_to_world(*models.world_to_flair(-3.0, 0.5)) == (-3.0, 0.5)


def test_error_system_matrices():
    """A and B of (13), written out from (8) entry by entry."""
    g = 9.81
    a, b = es.continuous_error_system(g)
    a_expected = np.zeros((8, 8))
    a_expected[0, 1] = 1.0   # d e_Ax = de_Ax
    a_expected[2, 3] = 1.0   # d e_Ay = de_Ay
    a_expected[4, 3] = -1.0  # d e_dA1x = u_1x - de_Ay
    a_expected[5, 1] = -1.0  # d e_dA1y = u_1y - de_Ax
    b_expected = np.array([
        [0, 0, 0, 0, 0, 0],
        [0, -g, 0, 0, 0, 0],   # dd e_Ax = -g theta
        [0, 0, 0, 0, 0, 0],
        [g, 0, 0, 0, 0, 0],    # dd e_Ay = g phi
        [0, 0, 1, 0, 0, 0],
        [0, 0, 0, 1, 0, 0],
        [0, 0, -1, 0, 1, 0],   # d e_d12x = u_2x - u_1x
        [0, 0, 0, -1, 0, 1],   # d e_d12y = u_2y - u_1y
    ], dtype=float)
    np.testing.assert_array_equal(a, a_expected)
    np.testing.assert_array_equal(b, b_expected)
    a_d, b_d = es.discretize_euler(a, b, 0.02)
    np.testing.assert_array_equal(a_d, np.eye(8) + 0.02 * a)
    np.testing.assert_array_equal(b_d, 0.02 * b)
    c = es.stacked_measurement(es.measurement_drone())
    c_expected = np.zeros((8, 8))
    for row, col in enumerate([0, 2, 1, 3, 4, 5, 6, 7]):  # z_A = [e_Ax, e_Ay, de_Ax, de_Ay]
        c_expected[row, col] = 1.0
    np.testing.assert_array_equal(c, c_expected)
    cp = es.measurement_drone_pd(1.222)
    cp_expected = np.zeros((2, 8))
    cp_expected[0, [2, 3]] = [1.0, 1.222]   # z'_A1 = e_Ay + alpha de_Ay (erratum)
    cp_expected[1, [0, 1]] = [1.0, 1.222]   # z'_A2 = e_Ax + alpha de_Ax
    np.testing.assert_array_equal(cp, cp_expected)


# --- APF (26)-(28) -------------------------------------------------------------------------

K_REP, D_REP, MASS, DT = 700.0, 5 * R, 1.4, 0.02


def test_apf_magnitude_and_direction():
    d = 0.5
    fx, fy = apf.repulsive_force(0.0, 0.0, 0.0, d, K_REP, D_REP)
    expected = K_REP / D_REP ** 2 * (1 / d - 1 / D_REP)
    assert fx == pytest.approx(0.0)
    assert fy == pytest.approx(-expected)  # away from the source, which is at +y
    dx, dy = apf.repulsive_force(1.0, 1.0, 0.8, 0.8, K_REP, D_REP)
    assert dx > 0 and dy > 0 and dx == pytest.approx(dy)
    assert math.hypot(dx, dy) == pytest.approx(apf.repulsion_magnitude(math.hypot(0.2, 0.2),
                                                                       K_REP, D_REP))


@pytest.mark.parametrize("d", [D_REP, D_REP + 1e-9, 2.0, 100.0])
def test_apf_is_zero_at_and_beyond_d_rep(d):
    assert apf.repulsive_force(0.0, 0.0, d, 0.0, K_REP, D_REP) == (0.0, 0.0)


def test_apf_is_finite_for_close_points():
    fx, fy = apf.repulsive_force(1.0, 1.0, 1.0 - 1e-9, 1.0, K_REP, D_REP)
    assert np.isfinite(fx) and fx > 0 and fy == 0.0


def test_apf_works_on_arrays():
    fx, fy = apf.repulsive_force(np.array([0.0, 0.0]), np.zeros(2), np.array([0.3, 2.0]),
                                 np.zeros(2), K_REP, D_REP)
    assert fx[0] < 0 and fx[1] == 0.0 and np.all(fy == 0.0)


def test_ground_corrections_respect_priority():
    none = np.zeros(0)
    du1 = apf.g1_correction(0.0, 0.0, none, none, K_REP, D_REP, MASS, DT)
    assert du1 == (0.0, 0.0)  # no obstacle: G1 is not pushed, even by G2 (hypothesis e)
    du2 = apf.g2_correction(0.3, 0.0, 0.0, 0.0, none, none, K_REP, D_REP, MASS, DT)
    f = K_REP / D_REP ** 2 * (1 / 0.3 - 1 / D_REP)
    np.testing.assert_allclose(du2, [0.5 * f / MASS * DT, 0.0])
    obs_x, obs_y = np.array([-0.2]), np.array([0.0])
    du1 = apf.g1_correction(0.0, 0.0, obs_x, obs_y, K_REP, D_REP, MASS, DT)
    assert du1[0] > 0  # the obstacle at -x pushes G1 towards +x
    du2b = apf.g2_correction(0.3, 0.0, 0.0, 0.0, obs_x, obs_y, K_REP, D_REP, MASS, DT)
    assert du2b[0] > du2[0]  # G1 and the obstacle add up on G2


# --- t-bar (33) ----------------------------------------------------------------------------

T = np.arange(6) * 0.02


def test_settled_from_the_start():
    assert settling_time(T, np.full((6, 6), 0.01), 0.1) == T[0]


def test_never_settled():
    e = np.full((6, 6), 0.01)
    e[-1, 3] = 0.2
    assert settling_time(T, e, 0.1) is None


def test_settled_at_the_last_sample():
    e = np.full((6, 6), 0.01)
    e[-2, 0] = -0.5
    assert settling_time(T, e, 0.1) == pytest.approx(T[-1])


def test_threshold_is_strict_and_nan_is_not_settled():
    e = np.full((6, 2), 0.01)
    e[2, 1] = 0.1  # |e| = eps is not below eps
    assert settling_time(T, e, 0.1) == pytest.approx(T[3])
    e[4, 0] = np.nan
    assert settling_time(T, e, 0.1) == pytest.approx(T[5])


def test_subset_of_errors_and_batches():
    e = np.full((6, 6), 0.01)
    e[:4, 0] = 1.0  # drone error settles late
    e[:2, 4] = 1.0  # G2 error settles early
    assert settling_time(T, e, 0.1) == pytest.approx(T[4])
    assert settling_time(T, e, 0.1, columns=[4, 5]) == pytest.approx(T[2])
    assert settling_time(T, e, 0.1, columns=[2, 3]) == T[0]
    batch = np.stack([e, np.full((6, 6), 1.0)])
    np.testing.assert_array_equal(settling_index(batch, 0.1), [4, -1])
