"""The formation control law of Section 3, per agent, from local measurements.

Each agent uses only what hypotheses (a)-(e) give it:

* the drone, its own position and velocity (a): the errors (9) and z_A (16a) or z'_A (35);
* G1, the position of its point R relative to the drone (b): the errors (10), z_1;
* G2, its point R relative to G1's (c): the errors (11), z_2;
* both unicycles, the obstacles near them (d), with G1's priority over G2 (e).

Positions are in the world frame {I} (ENU); the drone errors are formed in the
FL-AIR frame {F} as (9) prescribes. All functions broadcast over leading axes,
so the offline study runs them on batches and the nodes on single agents.
"""

from dataclasses import dataclass
from typing import Iterable, Tuple

import numpy as np

from airground_formation import apf, models
from airground_formation.gains import ControllerGains


@dataclass(frozen=True)
class FormationTarget:
    """The desired formation: (x_A^d, y_A^d) in {I}, Delta_A1^d and Delta_12^d."""

    drone_desired: Tuple[float, float]
    delta_a1: Tuple[float, float]
    delta_12: Tuple[float, float]


@dataclass(frozen=True)
class GroundLimits:
    """Unicycle and APF constants of Section 4 (SI units)."""

    r: float = 0.18            # m, point ahead (2)
    v_max: float = 0.5         # m/s
    omega_max: float = 0.5     # rad/s
    k_rep: float = 700.0       # (26)
    d_rep: float = 0.9         # m, 5 R
    mass: float = 1.4          # kg, JetBot, (27)


def drone_errors(drone_pos, drone_vel, target: FormationTarget):
    """[e_Ax, de_Ax, e_Ay, de_Ay] of (9) from the drone's world position and velocity.

    e_Ax = x_A^F - y_A^d with x_A^F = y_A (the frame swap of (6b)-(6c)), and
    e_Ay = y_A^F - x_A^d with y_A^F = x_A; the rates are the velocities in {F}.
    """
    pos_f = models.world_to_flair(drone_pos)
    vel_f = models.world_to_flair(drone_vel)
    xd, yd = target.drone_desired
    out = np.empty(np.shape(pos_f)[:-1] + (4,))
    out[..., 0] = pos_f[..., 0] - yd
    out[..., 1] = vel_f[..., 0]
    out[..., 2] = pos_f[..., 1] - xd
    out[..., 3] = vel_f[..., 1]
    return out


def g1_errors(r1, drone_pos, target: FormationTarget):
    """e_Delta_A1 of (10): (R point of G1 - drone) - Delta_A1^d, world frame."""
    return np.asarray(r1, dtype=float) - np.asarray(drone_pos, dtype=float) - np.asarray(target.delta_a1)


def g2_errors(r2, r1, target: FormationTarget):
    """e_Delta_12 of (11): (R point of G2 - R point of G1) - Delta_12^d."""
    return np.asarray(r2, dtype=float) - np.asarray(r1, dtype=float) - np.asarray(target.delta_12)


def formation_state(drone_pos, drone_vel, r1, r2, target: FormationTarget):
    """The full error state e of (12a), [..., 8]."""
    return np.concatenate([drone_errors(drone_pos, drone_vel, target),
                           g1_errors(r1, drone_pos, target),
                           g2_errors(r2, r1, target)], axis=-1)


def drone_attitude(e_drone, gains: ControllerGains):
    """u_A = [phi, theta] = K_A z_A (24), z_A = C_A e from the drone's own errors."""
    c_a = gains.model.drone_measurement_matrix()[:, :4]  # drone errors are e[0:4]
    z_a = np.asarray(e_drone, dtype=float) @ c_a.T
    return z_a @ gains.k_a.T


def ground_velocity_input(z_i, k_i):
    """u_i* = K_i z_i (24): the virtual input of (2) before APF corrections."""
    return np.asarray(z_i, dtype=float) @ np.asarray(k_i).T


def ground_commands(theta1, theta2, r1, r2, drone_pos, target: FormationTarget,
                    gains: ControllerGains, limits: GroundLimits, obstacles: Iterable = (),
                    apf_enabled: bool = True, disturbance=None):
    """(v, omega) of G1 and G2: (24), the APF corrections (28), the FL inverse (2), clipping.

    ``disturbance``: optional [..., 4] added to (u_1, u_2) before the FL inverse
    (the d(k) of (15)). Returns ((v1, w1), (v2, w2), (u1, u2)).
    """
    u1 = ground_velocity_input(g1_errors(r1, drone_pos, target), gains.k_1)
    u2 = ground_velocity_input(g2_errors(r2, r1, target), gains.k_2)
    if apf_enabled:
        du1, du2 = apf.ground_corrections(r1, r2, list(obstacles), limits.k_rep, limits.d_rep,
                                          limits.mass, gains.model.dt)
        u1 = u1 + du1
        u2 = u2 + du2
    if disturbance is not None:
        u1 = u1 + disturbance[..., 0:2]
        u2 = u2 + disturbance[..., 2:4]
    cmd1 = models.unicycle_command(theta1, u1[..., 0], u1[..., 1], limits.r, limits.v_max,
                                   limits.omega_max)
    cmd2 = models.unicycle_command(theta2, u2[..., 0], u2[..., 1], limits.r, limits.v_max,
                                   limits.omega_max)
    return cmd1, cmd2, (u1, u2)
