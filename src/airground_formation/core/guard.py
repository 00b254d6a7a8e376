"""A collision guard on a ground robot's command, beyond the paper.

The paper's APF (26)-(28) acts between the points R ahead of the unicycles and keeps
nothing about their centres of rotation, which is what Fig. 5's collision test measures
(a collision when two centres come within 2 d_Safe). The guard is a safety filter placed
after the paper's law (24), the APF (27)-(28), the FL inverse (2) and the clipping of
Section 4: it returns the command closest to the paper's that keeps every pair of centres
at or beyond its limit (G1-G2: 2 d_Safe; robot-cone: cone radius + d_Safe; robot-jammer:
jammer radius + d_Safe), and stops the robot when no command within the limits can.

Anchor: the Robotarium's barrier certificates (robotarium_python_simulator,
``rps/utilities/barrier_certificates.py``: ``create_unicycle_barrier_certificate`` and
``..._with_boundary``). There the unicycle is mapped to a single integrator at a point a
projection distance l ahead, each pair gets the barrier h = |p_i - p_j|^2 - r^2 with the
condition -2 (p_i - p_j)^T (u_i - u_j) <= gamma h^3, and one QP over all robots is solved
by a generic solver (cvxopt). Differences here, and why:

* **Centres, not projected points.** The Robotarium inflates the safety radius by l only,
  which guarantees its centres no more than r - l. Here robot i's barrier is taken between
  its own point p_i = c_i + l e(theta_i) and the *centre* c_j of the other body, with radius
  rho_j = limit_j + l:

      h_j = |p_i - c_j|^2 - rho_j^2,      h_j >= 0  =>  |c_i - c_j| >= |p_i - c_j| - l >= limit_j.

  With ``projection`` l = 0 (the default) the barrier *is* the centre distance, and the
  constraint involves v alone, because the centre moves with v e(theta) whatever omega is:
  over one step the filter then changes v only and keeps the paper's omega. l > 0 buys
  sideways authority (l omega) at the price of conservatism: facing the other body the
  centres stay limit + 2l apart, facing away limit.

* **Linear decay, discrete-time argument.** The condition is the linear-class-K one,
  dh/dt >= -gamma h, for the point velocity dp = v e + l omega e_perp and the other body's
  velocity u_j taken at its worst case (below)::

      2 D_j^T dp >= 2 max_{u_j} D_j^T u_j - gamma h_j,      D_j = p_i - c_j.       (G)

  With explicit Euler over the step dt (the offline study's plant, design.md section 3) and
  gamma dt <= 1 (``gain`` is used as min(gain, 1/dt)):
  |D_j + dt (dp - u_j)|^2 = |D_j|^2 + 2 dt D_j^T (dp - u_j) + dt^2 |dp - u_j|^2
  >= |D_j|^2 - gamma dt h_j = (1 - gamma dt) |D_j|^2 + gamma dt rho_j^2, a convex
  combination: the next distance is at least min(|D_j|, rho_j). For l = 0 this is exact for
  the Euler step of (1), because the centre moves by dt v e(theta) whatever omega is; for
  l > 0 the point's turn adds at most l (omega_max dt)^2 / 2 per step (2.5e-6 m for
  l = 0.05 m). So a pair at or beyond its limit at one sample is at or beyond it at the
  next, whenever u_j lies in the set the worst case is taken over. (On the real robots the
  centre follows an arc, not the chord: the difference is below v omega dt^2 / 2 = 1e-4 m
  per step, which ``CLEARANCE`` covers.)

* **The other body's velocity, worst case over what the node knows.** The estimate
  (others_vx, others_vy) counts only when the body approaches: a body moving away is taken
  as standing, because it may stop at the next step (no credit for a retreat). When
  ``others_speed`` S_j > 0, every velocity s e(others_heading) with |s| <= S_j counts too:
  a unicycle whose command is unknown but bounded (a unicycle's centre moves along its
  heading only). max D^T u_j is then max(D^T u_est, S_j |D^T e_j|, 0).

* **Decentralised, with G1's priority (hypothesis e).** Each robot filters its own command
  with what its node has: its own pose and nominal command, the other bodies' poses,
  velocity estimates and limits. No robot knows another's filtered command:

  - G2 takes the G1-G2 pair with G1 at its worst case, any |v_1| <= v_max along G1's heading
    (``others_speed`` = v_max, G1's pose is what hypothesis (c) gives G2), and keeps, when it
    can, ``PRIORITY_MARGIN`` beyond the limit (``others_margin``); when it cannot, the bare
    limit. G2 thus yields first and alone: its constraint holds whatever G1 does.
  - G1 takes the pair with G2's estimated velocity (no credit for retreat) and the bare
    limit: while G2 complies, G1's constraint holds at G1's nominal command (G2 keeps the
    pair's h decreasing no faster than the bound, for any G1 command, and keeps its margin),
    so G1 is not changed; it yields only when G2 cannot comply, a last resort.

  Why the pair is safe: at each step either G2 found a command that keeps the bare limit
  for every G1 command in the box, so the pair keeps it whatever G1 does; or G2 found none
  and stopped (u_2 = 0), and then G1's constraint, which counts G2's approach from the last
  samples and never a retreat, over-estimates or equals G2's true approach (0), so G1 keeps
  it. Only when both find no command can the pair come closer than its limit; the filter
  reports it (``feasible`` False) and stops.

* **Closed form.** Minimise (v - v_nom)^2 + w (omega - omega_nom)^2 subject to the
  half-planes (G) and the box |v| <= v_max, |omega| <= omega_max. The weight w defaults
  to R^2: the change is then measured as the change of the paper's virtual input u at the
  point R (2), |du|^2 = dv^2 + R^2 domega^2. A strictly convex QP in two variables has its
  optimum at the nominal point, at the projection onto one constraint's line, or at the
  crossing of two lines; :func:`guard_command` enumerates these candidates (at most
  1 + m + C(m, 2) for m lines, the box counting four) and keeps the closest feasible one.
  The QP is solved first with the limits widened by the margins, then, if that has no
  solution, with the bare limits; when that has none either, the robot stops
  (v = omega = 0) and ``feasible`` is False.

Everything is plain float arithmetic on scalars and 1-D arrays, so the offline study's
kernel (compiled by numba where it is installed, :mod:`airground_formation.core.compiled`),
the controller nodes and the lab (plain Python) call the same function.
"""

import math
from typing import Optional, Tuple

import numpy as np

from airground_formation.core.compiled import elementwise

#: Default decay rate gamma (1/s) of the barrier condition (G): 1 / (2 dt) at dt = 0.02 s,
#: h may lose at most half of what is left of it per step.
DEFAULT_GAIN = 25.0

#: Margin G2 keeps beyond the G1-G2 limit when it can (m): G2 yields first (hypothesis e).
PRIORITY_MARGIN = 0.02

#: Added to every limit (m): the collision test of Fig. 5 counts d = limit as a collision.
CLEARANCE = 0.005

def delay_clearance(v_max: float, latency: float) -> float:
    """The clearance (m) the guard adds to every limit for a command link of ``latency``
    s, beyond the paper (docs/safety.md, 'The link's delay'): 2 v_max latency.

    The guard's command acts ``latency`` later than the poses it was made from, while each
    robot still runs the commands in flight: over that time each centre moves at most
    v_max latency from where the barrier (G) took it, so a distance between two robots can
    shrink by 2 v_max latency beyond what (G) allows, and one to a cone by v_max latency
    (the larger figure is added to every limit). The same figure as the live loop's own
    delay in station/ground_control.LIVE_CLEARANCE, for the link."""
    if not (math.isfinite(latency) and latency >= 0 and math.isfinite(v_max) and v_max >= 0):
        raise ValueError("latency and v_max must be finite and >= 0, got {!r}, {!r}".format(
            latency, v_max))
    return 2.0 * v_max * latency


#: Constraint tolerance of the closed-form solve (in the units of (G), m^2/s).
TOLERANCE = 1e-9


@elementwise
def barrier_row(x, y, theta, other_x, other_y, other_vx, other_vy, other_heading,
                other_speed, limit, projection, rate):
    """Half-plane (G) for one other body: a_v v + a_omega omega >= b.

    The other body's velocity u_j enters as its worst case over what the caller knows:
    the estimate (other_vx, other_vy), counted only when it approaches (a body moving
    away is taken as standing: no credit for a retreat that may stop), and, when
    other_speed > 0, any velocity s e(other_heading) with |s| <= other_speed (a unicycle
    whose command is unknown but bounded). Returns (a_v, a_omega, b, h) with
    h = |p - c_j|^2 - (limit + l)^2 the barrier's value.
    """
    c = math.cos(theta)
    s = math.sin(theta)
    dx = x + projection * c - other_x
    dy = y + projection * s - other_y
    rho = limit + projection
    h = dx * dx + dy * dy - rho * rho
    a_v = 2.0 * (dx * c + dy * s)
    a_w = 2.0 * projection * (-dx * s + dy * c)
    approach = max(dx * other_vx + dy * other_vy, 0.0)
    if other_speed > 0.0:
        bound = other_speed * abs(dx * math.cos(other_heading) + dy * math.sin(other_heading))
        approach = max(approach, bound)
    b = 2.0 * approach - rate * h
    return a_v, a_w, b, h


@elementwise
def _feasible(v, w, av, aw, b, m):
    """(v, w) satisfies the first m rows (the box is checked by the caller)."""
    for k in range(m):
        if av[k] * v + aw[k] * w < b[k] - TOLERANCE * (1.0 + abs(b[k])):
            return False
    return True


@elementwise
def _in_box(v, w, v_max, omega_max):
    return abs(v) <= v_max * (1.0 + 1e-12) + 1e-12 and \
        abs(w) <= omega_max * (1.0 + 1e-12) + 1e-12


@elementwise
def _solve(x, y, theta, v0, w0, others_x, others_y, others_vx, others_vy, others_heading,
           others_speed, others_limit, others_margin, others_share, margin_scale, v_max,
           omega_max, rate, projection, omega_weight):
    """The QP of the module docstring with limits limit + margin_scale * margin.

    Returns (v, omega, feasible); (0, 0, False) when no candidate is feasible.
    """
    n = others_x.shape[0]
    # Rows a_v v + a_w omega >= b of the barriers that can bind inside the box (a row that
    # every corner of the box satisfies is left out: it cannot be active), then the box.
    av = [0.0] * (n + 4)
    aw = [0.0] * (n + 4)
    b = [0.0] * (n + 4)
    m = 0
    for k in range(n):
        row_v, row_w, row_b, h_k = barrier_row(x, y, theta, others_x[k], others_y[k],
                                             others_vx[k], others_vy[k], others_heading[k],
                                             others_speed[k],
                                             others_limit[k] + margin_scale * others_margin[k],
                                             projection, rate)
        # a body that keeps its own share of the pair's barrier (shared_guard_command)
        row_b = max(row_b, -others_share[k] * rate * h_k)
        if -abs(row_v) * v_max - abs(row_w) * omega_max >= row_b:
            continue
        av[m] = row_v
        aw[m] = row_w
        b[m] = row_b
        m += 1
    if _feasible(v0, w0, av, aw, b, m):
        return v0, w0, True
    n_barriers = m
    for row_v, row_w, row_b in ((1.0, 0.0, -v_max), (-1.0, 0.0, -v_max),
                                (0.0, 1.0, -omega_max), (0.0, -1.0, -omega_max)):
        av[m] = row_v
        aw[m] = row_w
        b[m] = row_b
        m += 1
    # Scaled coordinates (v, s), s = sqrt(w) omega: the cost is the squared Euclidean
    # distance, and a row a_v v + a_w omega >= b reads a_v v + (a_w / sqrt(w)) s >= b.
    sw = math.sqrt(omega_weight) if omega_weight > 0.0 else 1.0
    s0 = sw * w0
    best_v = 0.0
    best_w = 0.0
    best_cost = math.inf
    # Candidates on one line: the projection of the nominal point onto it.
    for i in range(m):
        ai = av[i]
        bi = aw[i] / sw
        nn = ai * ai + bi * bi
        if nn <= 1e-300:
            continue
        t = (b[i] - ai * v0 - bi * s0) / nn
        cv = v0 + t * ai
        cw = (s0 + t * bi) / sw
        cost = (cv - v0) ** 2 + (sw * cw - s0) ** 2
        if cost < best_cost and _in_box(cv, cw, v_max, omega_max) and \
                _feasible(cv, cw, av, aw, b, n_barriers):
            best_cost, best_v, best_w = cost, cv, cw
    # Candidates at the crossing of two lines (vertices of the feasible polygon).
    for i in range(m):
        for j in range(i + 1, m):
            det = av[i] * aw[j] - aw[i] * av[j]
            scale = (abs(av[i]) + abs(aw[i])) * (abs(av[j]) + abs(aw[j]))
            if scale == 0.0 or abs(det) <= 1e-12 * scale:
                continue
            cv = (b[i] * aw[j] - aw[i] * b[j]) / det
            cw = (av[i] * b[j] - b[i] * av[j]) / det
            cost = (cv - v0) ** 2 + (sw * cw - s0) ** 2
            if cost < best_cost and _in_box(cv, cw, v_max, omega_max) and \
                    _feasible(cv, cw, av, aw, b, n_barriers):
                best_cost, best_v, best_w = cost, cv, cw
    if best_cost == math.inf:
        return 0.0, 0.0, False
    # The box exactly (a crossing may lie a rounding error outside it).
    return min(max(best_v, -v_max), v_max), min(max(best_w, -omega_max), omega_max), True


@elementwise
def shared_guard_command(x, y, theta, v_nom, omega_nom, others_x, others_y, others_vx,
                         others_vy, others_heading, others_speed, others_limit, others_margin,
                         others_share, v_max, omega_max, dt, gain, projection, omega_weight):
    """The safe command closest to (v_nom, omega_nom), each body with a share (below);
    :func:`guard_command` is this with every share 1.

    x, y, theta: the robot's own pose (centre of rotation, heading), world frame. v_nom,
    omega_nom: the paper's command after (24), (27)-(28), the FL inverse (2) and the
    clipping. others_*: 1-D arrays, one entry per other body (any number, 0 included):
    centre position (m), estimated velocity (m/s; 0 for a static cone), limit (m: the
    least centre distance to keep) and margin (m: a wider distance this robot keeps when it
    can, to yield first; 0 for none). v_max, omega_max: the box of Section 4. dt: the
    control step (s). gain: gamma of (G) in 1/s, used as min(gain, 1/dt). projection: l >= 0
    (m; 0 = the constraint on the centres directly). omega_weight: w of the cost (m^2; R^2
    measures the change of the paper's u at the point R). others_share: 1-D array, per
    body, the share s of the pair's barrier this robot keeps: 1 for a body that does
    nothing for the pair (a cone, the jammer, the paper's rule between the robots), 1/2 for
    another robot that runs the same filter (the safe mode's reciprocal guard). The row of
    a body becomes a_v v + a_omega omega >= max(b, -s gamma h): while the other robot
    approaches no faster than its own share allows, this robot keeps only its share;
    beyond, it takes the excess (a robot whose controller died and which coasts until its
    watchdog stops it). Summing the two robots' rows, dh/dt >= -gamma h for the pair in
    either case, the condition (G) of the module docstring.

    The QP is solved with the limits widened by the margins; when that has no solution,
    with the bare limits; when that has none either, the robot stops.

    Returns (v, omega, active, feasible): ``active`` is True when the command differs
    from the nominal one (clipped to the box); ``feasible`` is False when no command in the
    box keeps every bare limit, in which case (v, omega) = (0, 0).
    """
    v0 = min(max(v_nom, -v_max), v_max)
    w0 = min(max(omega_nom, -omega_max), omega_max)
    rate = min(gain, 1.0 / dt)
    v, w, ok = _solve(x, y, theta, v0, w0, others_x, others_y, others_vx, others_vy,
                      others_heading, others_speed, others_limit, others_margin, others_share,
                      1.0, v_max, omega_max, rate, projection, omega_weight)
    if not ok:
        widened = False
        for k in range(others_margin.shape[0]):
            if others_margin[k] != 0.0:
                widened = True
        if widened:
            v, w, ok = _solve(x, y, theta, v0, w0, others_x, others_y, others_vx,
                              others_vy, others_heading, others_speed, others_limit,
                              others_margin, others_share, 0.0, v_max, omega_max, rate,
                              projection, omega_weight)
    if not ok:
        return 0.0, 0.0, True, False
    return v, w, (v != v_nom) or (w != omega_nom), True


@elementwise
def guard_command(x, y, theta, v_nom, omega_nom, others_x, others_y, others_vx, others_vy,
                  others_heading, others_speed, others_limit, others_margin, v_max, omega_max,
                  dt, gain, projection, omega_weight):
    """The safe command closest to (v_nom, omega_nom); see the module docstring and
    :func:`shared_guard_command` (this is it with every body's share 1: each robot keeps
    the whole of each barrier). Returns (v, omega, active, feasible)."""
    return shared_guard_command(x, y, theta, v_nom, omega_nom, others_x, others_y, others_vx,
                                others_vy, others_heading, others_speed, others_limit,
                                others_margin, np.ones(others_x.shape[0]), v_max, omega_max,
                                dt, gain, projection, omega_weight)


def guard_limits(role: str, n_obstacles: int, d_safe: float, obstacle_radius: float,
                 jammer_radius: Optional[float] = None,
                 priority_margin: float = PRIORITY_MARGIN, clearance: float = CLEARANCE
                 ) -> Tuple[np.ndarray, np.ndarray]:
    """(others_limit, others_margin) of a ground robot for :func:`guard_command`, in the
    order [other robot, static obstacles..., jammer (when ``jammer_radius`` is given)].

    Limits: 2 d_Safe to the other robot (Fig. 5), radius + d_Safe to an obstacle, each plus
    ``clearance`` (the collision test counts a distance equal to the limit as a collision).
    Margins: ``priority_margin`` for G2 towards G1 (G2 yields first, hypothesis e), 0
    otherwise (G1 yields to G2 only as a last resort).
    """
    if role not in ("g1", "g2"):
        raise ValueError("role must be g1 or g2, got {!r}".format(role))
    limits = [2.0 * d_safe] + [obstacle_radius + d_safe] * int(n_obstacles)
    if jammer_radius is not None:
        limits.append(jammer_radius + d_safe)
    margins = [0.0] * len(limits)
    if role == "g2":
        margins[0] = priority_margin
    return np.asarray(limits, dtype=float) + clearance, np.asarray(margins, dtype=float)
