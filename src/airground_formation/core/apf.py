"""Artificial potential fields of Section 3.2, equations (26)-(28).

Forces act between the points R ahead of the unicycles (and obstacle
positions). G1 has priority (hypothesis e): only obstacles push G1; G2 is
pushed by G1 and by the obstacles. Functions are elementwise on components
(floats or arrays), as in :mod:`airground_formation.core.models`.
"""

import numpy as np

from airground_formation.core.compiled import elementwise

#: Distances (m) are evaluated no closer than this, so a force is always finite.
#: Two points closer than this get a force of at most the magnitude there; two
#: exactly coincident points, which have no direction, get none.
MIN_DISTANCE = 1e-3


def clearance(distance, radius, d_safe):
    """What is left of a centre-to-centre distance to an obstacle once the obstacle's
    radius and the robot's safety radius d_Safe are taken off: the robot keeps clear of
    the obstacle while this is positive (the test of Section 5 with the cones). Floats
    or arrays; the formation monitor and the bag analysis both report it."""
    return distance - radius - d_safe


@elementwise
def repulsion_magnitude(distance, k_rep, d_rep):
    """|F| of (26): (k_rep / d_rep^2) (1/d - 1/d_rep) for d < d_rep, else 0."""
    d = np.maximum(distance, MIN_DISTANCE)
    return (k_rep / d_rep ** 2) * (1.0 / d - 1.0 / d_rep) * (d < d_rep)


@elementwise
def repulsive_force(px, py, sx, sy, k_rep, d_rep):
    """Force (26) on the body at (px, py) from the one at (sx, sy).

    It points away from the source, opposite to the vector from the body to the
    source. Returns (F_x, F_y).
    """
    dx = px - sx
    dy = py - sy
    d = np.maximum(np.hypot(dx, dy), MIN_DISTANCE)
    scale = repulsion_magnitude(d, k_rep, d_rep) / d
    return scale * dx, scale * dy


@elementwise
def input_correction(force, mass, dt):
    """Velocity correction of (27)-(28) for one axis: (1/2) (sum F / M) dt."""
    return 0.5 * force / mass * dt


@elementwise
def obstacle_force(px, py, obstacles_x, obstacles_y, k_rep, d_rep):
    """Sum of the forces (26) of N obstacles on the body at (px, py).

    ``obstacles_x``, ``obstacles_y``: 1-D arrays of the obstacle positions (N may be 0).
    """
    fx = 0.0 * px
    fy = 0.0 * py
    for j in range(obstacles_x.shape[0]):
        ax, ay = repulsive_force(px, py, obstacles_x[j], obstacles_y[j], k_rep, d_rep)
        fx = fx + ax
        fy = fy + ay
    return fx, fy


@elementwise
def g1_correction(r1x, r1y, obstacles_x, obstacles_y, k_rep, d_rep, mass, dt):
    """Correction (28) to u_1: G1 has priority, so only the obstacles push it."""
    fx, fy = obstacle_force(r1x, r1y, obstacles_x, obstacles_y, k_rep, d_rep)
    return input_correction(fx, mass, dt), input_correction(fy, mass, dt)


@elementwise
def g2_correction(r2x, r2y, r1x, r1y, obstacles_x, obstacles_y, k_rep, d_rep, mass, dt):
    """Correction (27)-(28) to u_2: G2 is pushed by G1's point R and by the obstacles."""
    fx, fy = repulsive_force(r2x, r2y, r1x, r1y, k_rep, d_rep)
    ox, oy = obstacle_force(r2x, r2y, obstacles_x, obstacles_y, k_rep, d_rep)
    return input_correction(fx + ox, mass, dt), input_correction(fy + oy, mass, dt)
