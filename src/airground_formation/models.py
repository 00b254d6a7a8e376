"""Agent models of Section 2: unicycles (1)-(2) and the quadrotor (3)-(5).

All functions take and return NumPy arrays (or floats) and broadcast over
leading batch dimensions, so that the offline study, the stub and the
controller nodes share them. SI units; angles in rad.

Frames: the Optitrack world frame {I} is ENU (REP 103), z up. The drone's
translational model is written, as in the paper, in the FL-AIR frame {F},
whose horizontal axes are swapped with respect to {I}: x^F = y^I, y^F = x^I
(see (6b)-(6c)). :func:`world_to_flair` and :func:`flair_to_world` convert.
"""

from typing import Tuple

import numpy as np

#: Gravity used by the paper, m/s^2.
GRAVITY = 9.81


def unicycle_derivative(theta, v, omega):
    """Right-hand side of the unicycle kinematics (1): (dx, dy, dtheta)."""
    theta = np.asarray(theta, dtype=float)
    return v * np.cos(theta), v * np.sin(theta), np.asarray(omega, dtype=float)


def unicycle_step(state, v, omega, dt: float):
    """One explicit Euler step of (1). ``state[..., :] = (x, y, theta)``."""
    state = np.asarray(state, dtype=float)
    dx, dy, dth = unicycle_derivative(state[..., 2], v, omega)
    out = np.empty(np.broadcast(state[..., 0], dx, dth).shape + (3,))
    out[..., 0] = state[..., 0] + dt * dx
    out[..., 1] = state[..., 1] + dt * dy
    out[..., 2] = wrap_angle(state[..., 2] + dt * dth)
    return out


def wrap_angle(angle):
    """Wrap an angle to [-pi, pi)."""
    return (np.asarray(angle, dtype=float) + np.pi) % (2.0 * np.pi) - np.pi


def point_ahead(state, r: float):
    """The point R ahead of the centre of rotation (2): (x + R cos th, y + R sin th).

    ``state[..., :] = (x, y, theta)``; returns ``[..., 2]``.
    """
    state = np.asarray(state, dtype=float)
    out = np.empty(state.shape[:-1] + (2,))
    out[..., 0] = state[..., 0] + r * np.cos(state[..., 2])
    out[..., 1] = state[..., 1] + r * np.sin(state[..., 2])
    return out


def feedback_linearization_inverse(theta, u_x, u_y, r: float) -> Tuple[np.ndarray, np.ndarray]:
    """Inverse of the point-R feedback linearisation (2).

    Gives the unicycle inputs (v, omega) that make the point R ahead move with
    velocity (u_x, u_y): v = cos th u_x + sin th u_y,
    omega = (-sin th u_x + cos th u_y) / R.
    """
    if not r > 0.0:
        raise ValueError("R must be positive, got {!r}".format(r))
    c = np.cos(theta)
    s = np.sin(theta)
    return c * u_x + s * u_y, (-s * u_x + c * u_y) / r


def clip_unicycle_command(v, omega, v_max: float, omega_max: float):
    """Saturate v and omega each on its own: |v| <= v_max, |omega| <= omega_max.

    This is the rule of Section 4 (|v_i| <= 0.5 m/s, |omega_i| <= 0.5 rad/s).
    NaN inputs become 0 (a safe stop), never a NaN command.
    """
    v = np.nan_to_num(np.asarray(v, dtype=float), nan=0.0)
    omega = np.nan_to_num(np.asarray(omega, dtype=float), nan=0.0)
    return np.clip(v, -v_max, v_max), np.clip(omega, -omega_max, omega_max)


def unicycle_command(theta, u_x, u_y, r: float, v_max: float, omega_max: float):
    """Virtual input (u_x, u_y) of (2) to clipped unicycle inputs (v, omega)."""
    v, omega = feedback_linearization_inverse(theta, u_x, u_y, r)
    return clip_unicycle_command(v, omega, v_max, omega_max)


def drone_acceleration_small_angle(phi, theta, g: float = GRAVITY):
    """Linearised drone dynamics (5) in {F}: (ddx^F, ddy^F) = (-g theta, g phi)."""
    return -g * np.asarray(theta, dtype=float), g * np.asarray(phi, dtype=float)


def z_controller_thrust(phi, theta, r1, mass: float, g: float = GRAVITY):
    """Z-controller (4): T = (r_1 + m g) / (cos phi cos theta)."""
    return (r1 + mass * g) / (np.cos(phi) * np.cos(theta))


def drone_acceleration_full(phi, theta, thrust, mass: float, g: float = GRAVITY):
    """Translational dynamics (3) in {F}: returns (ddx^F, ddy^F, ddz^F).

    m ddx = -T sin theta, m ddy = T cos theta sin phi,
    m ddz = T cos theta cos phi - m g.
    """
    ddx = -thrust * np.sin(theta) / mass
    ddy = thrust * np.cos(theta) * np.sin(phi) / mass
    ddz = thrust * np.cos(theta) * np.cos(phi) / mass - g
    return ddx, ddy, ddz


def world_to_flair(xy_world):
    """World {I} horizontal coordinates to the FL-AIR frame {F}: (x^F, y^F) = (y^I, x^I)."""
    xy_world = np.asarray(xy_world, dtype=float)
    return xy_world[..., ::-1].copy()


def flair_to_world(xy_flair):
    """FL-AIR frame {F} to world {I}; the swap is its own inverse."""
    return world_to_flair(xy_flair)
