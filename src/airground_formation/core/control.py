"""The formation control law of Section 3, per agent, from local measurements.

Each agent uses only what hypotheses (a)-(e) give it:

* the drone, its own position and velocity (a): the errors (9) and z_A (16a) or z'_A (35);
* G1, the position of its point R relative to the drone (b): the errors (10), z_1;
* G2, its point R relative to G1's (c): the errors (11), z_2;
* both unicycles, the obstacles near them (d), with G1's priority over G2 (e).

Positions are in the world frame {I} (ENU); the drone errors are formed in the
FL-AIR frame {F} as (9) prescribes. Like :mod:`airground_formation.core.models`,
every function is elementwise on components (floats or arrays) so that the
controller nodes, the bag analysis and the compiled offline study share them.
"""

from typing import NamedTuple, Tuple

import numpy as np

from airground_formation.core import apf, avoidance, models
from airground_formation.core.compiled import elementwise


class FormationTarget(NamedTuple):
    """The desired formation: (x_A^d, y_A^d) in {I}, Delta_A1^d and Delta_12^d (m)."""

    drone_x: float
    drone_y: float
    delta_a1_x: float
    delta_a1_y: float
    delta_12_x: float
    delta_12_y: float


class GroundLimits(NamedTuple):
    """Unicycle and APF constants of Section 4 (SI units)."""

    r: float = 0.18            # m, point ahead (2)
    v_max: float = 0.5         # m/s
    omega_max: float = 0.5     # rad/s
    k_rep: float = 700.0       # (26)
    d_rep: float = 0.9         # m, 5 R
    mass: float = 1.4          # kg, JetBot, (27)


def drone_feedback_matrix(gains) -> np.ndarray:
    """G = K_A C_A restricted to the drone's errors: u_A = G [e_Ax, de_Ax, e_Ay, de_Ay].

    (24) with z_A = C_A e of (16a), or z'_A = C'_A e of (35). ``gains`` is a
    :class:`airground_formation.synthesis.gains.ControllerGains` (its ``k_a`` and
    ``model``); the core does not import the synthesis layer.
    """
    return np.ascontiguousarray(gains.k_a @ gains.model.drone_measurement_matrix()[:, :4])


@elementwise
def drone_errors(x, y, vx, vy, target):
    """(e_Ax, de_Ax, e_Ay, de_Ay) of (9) from the drone's world position and velocity.

    e_Ax = x_A^F - y_A^d with x_A^F = y_A, and e_Ay = y_A^F - x_A^d with
    y_A^F = x_A (the frame swap of (6b)-(6c)); the rates are the velocities in {F}.
    """
    x_f, y_f = models.world_to_flair(x, y)
    vx_f, vy_f = models.world_to_flair(vx, vy)
    return x_f - target.drone_y, vx_f, y_f - target.drone_x, vy_f


@elementwise
def g1_errors(r1x, r1y, drone_x, drone_y, target):
    """e_Delta_A1 of (10): (point R of G1 - drone) - Delta_A1^d, world frame."""
    return r1x - drone_x - target.delta_a1_x, r1y - drone_y - target.delta_a1_y


@elementwise
def g2_errors(r2x, r2y, r1x, r1y, target):
    """e_Delta_12 of (11): (point R of G2 - point R of G1) - Delta_12^d."""
    return r2x - r1x - target.delta_12_x, r2y - r1y - target.delta_12_y


@elementwise
def drone_attitude(e_ax, de_ax, e_ay, de_ay, feedback):
    """u_A = (phi, theta) = K_A z_A (24); ``feedback`` from :func:`drone_feedback_matrix`."""
    f = feedback
    phi = f[0, 0] * e_ax + f[0, 1] * de_ax + f[0, 2] * e_ay + f[0, 3] * de_ay
    theta = f[1, 0] * e_ax + f[1, 1] * de_ax + f[1, 2] * e_ay + f[1, 3] * de_ay
    return phi, theta


def drone_integral_matrix(gains) -> np.ndarray:
    """G_I = K_I C_I restricted to the integrals: the integral part of the PI law
    u_A = G [e_Ax, de_Ax, e_Ay, de_Ay] + G_I [iota_Ax, iota_Ay] (zero without a K_I).

    ``gains`` as in :func:`drone_feedback_matrix`; C_I is the integral part of the
    augmented drone measurement (synthesis/integral.py).
    """
    na = gains.model.drone_measurement_matrix().shape[0]
    c_i = gains.model.drone_measurement_matrix(True)[na:, -2:]
    return np.ascontiguousarray(gains.integral_gain @ c_i)


@elementwise
def drone_attitude_pi(e_ax, de_ax, e_ay, de_ay, i_ax, i_ay, feedback, integral_feedback,
                      tilt_limit):
    """The drone's PI law (beyond the paper): u_A = K_A z_A (24) + K_I z_I, clipped.

    (i_ax, i_ay) are the discrete integrals of e_Ax, e_Ay (:func:`drone_integral_step`),
    ``integral_feedback`` from :func:`drone_integral_matrix` (zero: the paper's law (24)).
    Each angle is clipped to +-``tilt_limit`` rad (the inner loop's; inf: no limit).
    Returns (phi, theta, phi_saturated, theta_saturated), the flags 1.0 or 0.0.
    """
    phi, theta = drone_attitude(e_ax, de_ax, e_ay, de_ay, feedback)
    f = integral_feedback
    phi = phi + f[0, 0] * i_ax + f[0, 1] * i_ay
    theta = theta + f[1, 0] * i_ax + f[1, 1] * i_ay
    phi_sat = 1.0 * (np.abs(phi) > tilt_limit)
    theta_sat = 1.0 * (np.abs(theta) > tilt_limit)
    return (np.minimum(np.maximum(phi, -tilt_limit), tilt_limit),
            np.minimum(np.maximum(theta, -tilt_limit), tilt_limit), phi_sat, theta_sat)


@elementwise
def drone_integral_step(i_ax, i_ay, e_ax, e_ay, phi_saturated, theta_saturated, dt):
    """iota(k+1) = iota(k) + dt e_A(k), the integrals of the augmented error system, with
    anti-windup: each integral is frozen while the angle acting on its axis saturates
    (pitch theta on x^F: iota_Ax; roll phi on y^F: iota_Ay)."""
    return (i_ax + dt * e_ax * (1.0 - theta_saturated),
            i_ay + dt * e_ay * (1.0 - phi_saturated))


@elementwise
def ground_velocity_input(z_x, z_y, k):
    """u_i* = K_i z_i (24): the virtual input of (2) before the APF corrections."""
    return k[0, 0] * z_x + k[0, 1] * z_y, k[1, 0] * z_x + k[1, 1] * z_y


@elementwise
def ground_command(theta, z_x, z_y, k, c_x, c_y, d_x, d_y, limits):
    """u = K_i z_i (24) + APF correction c (27)-(28) + disturbance d (15), then the FL
    inverse (2) and the clipping of Section 4. Returns (v, omega, u_x, u_y)."""
    ux, uy = ground_velocity_input(z_x, z_y, k)
    ux = ux + c_x + d_x
    uy = uy + c_y + d_y
    v, omega = models.unicycle_command(theta, ux, uy, limits.r, limits.v_max, limits.omega_max)
    return v, omega, ux, uy


@elementwise
def g1_command(theta1, r1x, r1y, drone_x, drone_y, target, k_1, obstacles_x, obstacles_y,
               limits, dt, apf_enabled, d_x, d_y):
    """G1's command from z_1 (10) and the obstacles only (hypothesis e).

    (d_x, d_y) is the input disturbance of (15) (zero outside the offline study).
    Returns (v, omega, u_x, u_y).
    """
    zx, zy = g1_errors(r1x, r1y, drone_x, drone_y, target)
    cx, cy = apf.g1_correction(r1x, r1y, obstacles_x, obstacles_y, limits.k_rep, limits.d_rep,
                               limits.mass, dt)
    if not apf_enabled:
        cx, cy = 0.0 * cx, 0.0 * cy
    return ground_command(theta1, zx, zy, k_1, cx, cy, d_x, d_y, limits)


@elementwise
def g2_command(theta2, r2x, r2y, r1x, r1y, target, k_2, obstacles_x, obstacles_y,
               limits, dt, apf_enabled, d_x, d_y):
    """G2's command from z_2 (11), pushed by G1's point R and the obstacles."""
    zx, zy = g2_errors(r2x, r2y, r1x, r1y, target)
    cx, cy = apf.g2_correction(r2x, r2y, r1x, r1y, obstacles_x, obstacles_y, limits.k_rep,
                               limits.d_rep, limits.mass, dt)
    if not apf_enabled:
        cx, cy = 0.0 * cx, 0.0 * cy
    return ground_command(theta2, zx, zy, k_2, cx, cy, d_x, d_y, limits)


@elementwise
def safe_ground_command(theta, cx, cy, rx, ry, z_x, z_y, k, obstacles_x, obstacles_y,
                        obstacles_room, other_x, other_y, limits, dt, apf_enabled, d_x, d_y,
                        limit, band):
    """Either robot's command in the ``safe`` avoidance mode (core/avoidance.py): the law
    (24) from its errors z (10) or (11), the APF (27)-(28) of the obstacles alone (no
    repulsion from the other robot), the circulation about the other robot's centre
    (other_x, other_y) within ``limit`` + ``band`` (``obstacles_room``: per obstacle,
    ``limit`` plus the obstacle's own limit, for the side it turns to), the disturbance d
    of (15), then the FL inverse (2) and the clipping. (cx, cy): this robot's centre, (rx,
    ry) its point R. Returns (v, omega, u_x, u_y)."""
    ux, uy = ground_velocity_input(z_x, z_y, k)
    if apf_enabled:
        cox, coy = apf.g1_correction(rx, ry, obstacles_x, obstacles_y, limits.k_rep,
                                     limits.d_rep, limits.mass, dt)
        ux = ux + cox
        uy = uy + coy
    ux, uy = avoidance.circulation(ux, uy, cx, cy, rx - z_x, ry - z_y, other_x, other_y, limit,
                                   band, obstacles_x, obstacles_y, obstacles_room)
    ux = ux + d_x
    uy = uy + d_y
    v, omega = models.unicycle_command(theta, ux, uy, limits.r, limits.v_max, limits.omega_max)
    return v, omega, ux, uy


def obstacle_arrays(obstacles) -> Tuple[np.ndarray, np.ndarray]:
    """Obstacle positions [[x, y], ...] as the two 1-D arrays the APF functions take."""
    arr = np.asarray(obstacles, dtype=float).reshape(-1, 2)
    return np.ascontiguousarray(arr[:, 0]), np.ascontiguousarray(arr[:, 1])
