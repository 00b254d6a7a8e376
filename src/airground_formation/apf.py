"""Artificial potential fields of Section 3.2, equations (26)-(28).

Forces act between the points R ahead of the unicycles (and obstacle
positions). G1 has priority (hypothesis e): only obstacles push G1; G2 is
pushed by G1 and by the obstacles.
"""

from typing import Iterable, Tuple

import numpy as np

#: Below this distance (m) the direction of a repulsion is taken along +x and
#: its magnitude evaluated at this distance, so a force is always finite.
MIN_DISTANCE = 1e-3


def repulsion_magnitude(distance, k_rep: float, d_rep: float):
    """|F| of (26): (k_rep / d_rep^2) (1/d - 1/d_rep) for d < d_rep, else 0."""
    d = np.maximum(np.asarray(distance, dtype=float), MIN_DISTANCE)
    mag = (k_rep / d_rep ** 2) * (1.0 / d - 1.0 / d_rep)
    return np.where(d < d_rep, mag, 0.0)


def repulsive_force(p_self, p_source, k_rep: float, d_rep: float):
    """Force (26) on the body at ``p_self`` from the one at ``p_source``.

    It points away from the source (opposite to the vector from ``p_self`` to
    ``p_source``). Arrays of shape ``[..., 2]``; returns ``[..., 2]``.
    """
    diff = np.asarray(p_self, dtype=float) - np.asarray(p_source, dtype=float)
    dist = np.hypot(diff[..., 0], diff[..., 1])
    coincident = dist < MIN_DISTANCE
    safe = np.where(coincident, 1.0, dist)
    ux = np.where(coincident, 1.0, diff[..., 0] / safe)
    uy = np.where(coincident, 0.0, diff[..., 1] / safe)
    mag = repulsion_magnitude(dist, k_rep, d_rep)
    return np.stack([mag * ux, mag * uy], axis=-1)


def input_correction(total_force, mass: float, dt: float):
    """Velocity correction of (27)-(28): (1/2) (sum F / M) dt."""
    return 0.5 * np.asarray(total_force, dtype=float) / mass * dt


def ground_corrections(r1, r2, obstacles: Iterable, k_rep: float, d_rep: float,
                       mass: float, dt: float) -> Tuple[np.ndarray, np.ndarray]:
    """Corrections (28) to u_1 and u_2 from G1, G2 and N obstacles.

    ``r1``, ``r2``: points R ahead of G1 and G2, ``[..., 2]``; ``obstacles``: a
    sequence of obstacle positions, each broadcastable to ``[..., 2]``.
    """
    f1 = np.zeros(np.shape(r1))
    f2 = repulsive_force(r2, r1, k_rep, d_rep)
    for obstacle in obstacles:
        f1 = f1 + repulsive_force(r1, obstacle, k_rep, d_rep)
        f2 = f2 + repulsive_force(r2, obstacle, k_rep, d_rep)
    return input_correction(f1, mass, dt), input_correction(f2, mass, dt)
