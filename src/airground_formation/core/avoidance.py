"""The ``safe`` avoidance mode between the ground robots, beyond the paper (docs/safety.md,
'The safe mode').

The paper's APF (26)-(28) pushes G2's point R away from G1's within d_Rep = 5R = 0.9 m,
so a formation whose points R are closer than about 0.65 m settles where the repulsion
balances the law (24), outside epsilon, and is never formed; and the collision guard of
:mod:`airground_formation.core.guard`, with G2 yielding to any command G1 might give, can
find no safe command for seconds at a time. The safe mode replaces, between the two
robots only (the cones and the jammer keep the paper's APF and the guard's rows):

1. **No repulsion between the robots.** Each robot's virtual input is the paper's law
   (24) with the APF (27)-(28) of the obstacles alone (G1's correction (28) for both), so
   nothing pushes a robot away from its own desired place next to its neighbour.
2. **A circulation** (:func:`circulation`) of the virtual input u (the law (24) and the
   obstacles' APF), only while the straight way to the robot's own goal is blocked by
   the other robot: the share of u that approaches the other's centre is turned into
   the tangent on the side of the goal (to the right on a tie, RVO2's symmetry breaking:
   two robots that meet head on both turn right and pass), or on the other side where a
   cone beside the other robot closes the goal's. It is continuous in u, so a u that swings about the normal does not chatter.
   Where the way is free, at the formation and near it in particular, nothing acts
   between the robots but the guard.
3. **The guard in reciprocal form** (:func:`airground_formation.core.guard.shared_guard_command`
   with the other robot's share :data:`RECIPROCAL_SHARE`): each robot keeps its own half
   of the pair's barrier, 2 D^T (dc_i/dt) >= -gamma h / 2 while the other robot approaches
   no faster than its half allows, and the excess when it approaches faster (a robot whose
   controller died coasts until its watchdog stops it): Wang, Ames and Egerstedt's
   decentralised barrier certificates (shared responsibility), instead of G2 yielding to
   any command G1 might give. Adding the two rows, the pair's h = |D|^2 - rho^2 obeys
   dh/dt >= -gamma h, and over an Euler step with gamma dt <= 1 the next distance is at
   least min(|D|, rho), as for a cone. While the other robot keeps to its half,
   v = omega = 0 satisfies this robot's row and every static-cone row when h >= 0, so the
   guard's QP is feasible unless another body leaves no room (the jammer, or a robot
   coasting at it): the robots cannot both be held with no safe command. Grover, Liu and
   Sycara's deadlock is the other failure, an equilibrium on the boundary; the circulation
   removes it by never leaving u normal to the boundary while the way is blocked.

A formation is **feasible** (:func:`check_formation`) when every pair of desired points R
is at least ``2 (d_Safe + R) + FEASIBILITY_MARGIN`` apart: whatever the final headings, the
centres are then at least 2 d_Safe + 0.03 m apart, beyond the live guard's limit (2 d_Safe
+ its clearance, 0.025 m), so no guard binds in the formation itself. Tighter shapes would
need the final headings steered apart, which this package does not do.

Plain float arithmetic, elementwise, so the compiled offline study, the controller nodes
and the lab call the same functions.
"""

import math
from typing import Iterable, List, Optional, Sequence, Tuple

import numpy as np

from airground_formation.core import guard
from airground_formation.core.compiled import elementwise
from airground_formation.errors import ConfigError

#: The avoidance modes of a scenario (``avoidance:``), ``simulate --avoidance`` and the
#: launch files' ``avoidance:=``.
AVOIDANCE_MODES = ("paper", "safe")

#: Added to 2 (d_Safe + R) in the feasibility bound (m): the live guard's clearance
#: (0.025 m) and 5 mm more.
FEASIBILITY_MARGIN = 0.03

#: The share of the G1-G2 barrier each robot keeps in the reciprocal guard
#: (:func:`airground_formation.core.guard.shared_guard_command`).
RECIPROCAL_SHARE = 0.5

#: Width (m) of the band beyond the guard's limit in which the circulation acts.
CIRCULATION_BAND = 0.25

#: The circulation cancels the share of u that opposes its turn once u's approach reaches
#: this fraction of |u| (linearly from 0 below it, so that the rule stays continuous in u).
#: A continuous rule has to leave u' = 0 for some u at the limit; this confines those u to
#: within about 0.09 rad of -t (the way round's opposite).
OPPOSITE_RAMP = 0.1


def feasible_spacing(d_safe: float, r: float, margin: float = FEASIBILITY_MARGIN) -> float:
    """The least distance (m) between two robots' desired points R of a feasible
    formation: 2 (d_Safe + R) + margin (0.65 m for the paper's d_Safe = 0.13 m, R = 0.18 m)."""
    return 2.0 * (d_safe + r) + margin


def check_formation(pairs: Iterable[Tuple[str, Sequence[float]]], d_safe: float, r: float,
                    source: Optional[str] = None, margin: float = FEASIBILITY_MARGIN,
                    link_clearance: float = 0.0) -> None:
    """Raise ConfigError naming the first pair whose desired spacing is below
    :func:`feasible_spacing` (plus ``link_clearance``, what the guard adds for the command
    link's delay: core/guard.py:delay_clearance). ``pairs``: (key, (dx, dy)) of the robots'
    desired offsets, e.g. ``[("delta_12", (dx, dy))]`` for G1-G2."""
    bound = feasible_spacing(d_safe, r, margin + link_clearance)
    link = "" if link_clearance <= 0 else (
        " and {:g} m for the command link's delay (2 v_max x the delay)".format(link_clearance))
    for key, (dx, dy) in pairs:
        spacing = math.hypot(dx, dy)
        if not spacing >= bound:
            raise ConfigError(key, "the robots' desired points R are {:.3f} m apart, below the "
                              "feasible spacing 2 (d_Safe + R) + {:g}{} = {:.3f} m "
                              "(d_Safe {:g} m, R {:g} m): their centres could end within the "
                              "guard's limit and the shape would never be formed "
                              "(docs/safety.md, 'The safe mode')".format(
                                  spacing, margin, link, bound, d_safe, r), source)


def formation_pairs(delta_12: Sequence[float]) -> List[Tuple[str, Tuple[float, float]]]:
    """The ground robots' pairs of a formation (G1-G2: Delta_12^d), for
    :func:`check_formation`."""
    return [("delta_12", (float(delta_12[0]), float(delta_12[1])))]


@elementwise
def way_blocked(cx, cy, goal_x, goal_y, other_x, other_y, limit):
    """True when the segment from this robot's centre (cx, cy) to its goal (goal_x,
    goal_y) passes within ``limit`` of the other robot's centre."""
    gx = goal_x - cx
    gy = goal_y - cy
    ox = other_x - cx
    oy = other_y - cy
    nn = gx * gx + gy * gy
    t = 0.0
    if nn > 0.0:
        t = min(max((ox * gx + oy * gy) / nn, 0.0), 1.0)
    qx = ox - t * gx
    qy = oy - t * gy
    return qx * qx + qy * qy < limit * limit


@elementwise
def side_closed(cx, cy, nx, ny, other_x, other_y, side, obstacles_x, obstacles_y,
                obstacles_room):
    """True when an obstacle closes the way round the other robot on ``side`` (+1: left of
    n, the unit vector from this robot's centre (cx, cy) to the other's; -1: right): it lies
    ahead of this centre (along n), on that side of the line through both centres, and
    nearer the other robot's centre than its ``obstacles_room`` (the robots' limit plus the
    obstacle's: no room to pass between the two)."""
    for j in range(obstacles_x.shape[0]):
        px = obstacles_x[j] - cx
        py = obstacles_y[j] - cy
        if px * nx + py * ny <= 0.0:
            continue
        if side * (nx * py - ny * px) <= 0.0:
            continue
        if math.hypot(obstacles_x[j] - other_x, obstacles_y[j] - other_y) < obstacles_room[j]:
            return True
    return False


@elementwise
def circulation(ux, uy, cx, cy, goal_x, goal_y, other_x, other_y, limit, band, obstacles_x,
                obstacles_y, obstacles_room):
    """u' from the virtual input u (the law (24) and the obstacles' APF (28)) of the robot
    whose centre is (cx, cy) and whose point R is to go to (goal_x, goal_y), given the other
    robot's centre (other_x, other_y); see the module docstring, item 2.

    Acts only when the way to the goal is blocked (:func:`way_blocked`), the goal itself
    lies beyond the limit of the other centre (else no way round reaches it, and going
    round it would only chatter: the guard holds the robot), u approaches the other
    centre and the centres are closer than limit + band. With n the unit vector towards
    the other centre, a = u . n > 0 the approach, t the tangent on the side of the goal
    (right of n when the goal lies on the line: the tie-break) and w = clip((limit + band -
    d) / band, 0, 1), u' = u + w (a (t - n) + c t): the approach fades into a turn about
    the other robot, continuously in u (nothing changes as a goes to 0, so a robot whose u
    swings about the normal does not chatter between two commands); c cancels the share
    b = u . t < 0 that opposes the turn, c = -b min(1, a / (OPPOSITE_RAMP |u|)), so that
    at the limit (w = 1) u' = (a + b + c) t is a turn for every u but those within about
    0.09 rad of -t. The side is the goal's, not
    u's: a robot turning on the spot swings its point R and with it u, not the goal; and
    as the robot goes round, the goal moves further to that side until the way is free.
    Where an obstacle closes the goal's side (:func:`side_closed`; ``obstacles_room``: per
    obstacle, ``limit`` plus the obstacle's own limit) and not the other, the turn is to
    the other side: a cone beside the other robot leaves no way round there, and turning
    into it held both robots live, each between the other and a cone.
    """
    dx = other_x - cx
    dy = other_y - cy
    d = math.hypot(dx, dy)
    if d <= 0.0 or band <= 0.0:
        return ux, uy
    w = min(max((limit + band - d) / band, 0.0), 1.0)
    if w <= 0.0:
        return ux, uy
    nx = dx / d
    ny = dy / d
    a = ux * nx + uy * ny
    if a <= 0.0:
        return ux, uy
    if not way_blocked(cx, cy, goal_x, goal_y, other_x, other_y, limit):
        return ux, uy
    gx = goal_x - other_x
    gy = goal_y - other_y
    if gx * gx + gy * gy < limit * limit:
        return ux, uy     # the goal itself is within the limit: nothing to go round to
    side = -1.0        # right of n: the tie-break
    if nx * (goal_y - cy) - ny * (goal_x - cx) > 0.0:
        side = 1.0     # the goal lies left of the line: turn left
    if side_closed(cx, cy, nx, ny, other_x, other_y, side, obstacles_x, obstacles_y,
                   obstacles_room) and not side_closed(cx, cy, nx, ny, other_x, other_y, -side,
                                                       obstacles_x, obstacles_y, obstacles_room):
        side = -side
    tx = -side * ny    # left of n is (-ny, nx)
    ty = side * nx
    # the share of u across the line that opposes t is cancelled too, fully once u
    # approaches by OPPOSITE_RAMP |u| or more (continuously from a = 0): else a u pointing
    # between n and -t turned into u' = 0 at the limit, a stop with the way blocked
    b = ux * tx + uy * ty
    cancel = 0.0
    if b < 0.0:
        cancel = -b * min(1.0, a / (OPPOSITE_RAMP * math.hypot(ux, uy)))
    return (ux + w * (a * (tx - nx) + cancel * tx),
            uy + w * (a * (ty - ny) + cancel * ty))


@elementwise
def _recovery_speed(x, y, theta, others_x, others_y, others_vx, others_vy, others_heading,
                    others_speed, others_limit, others_share, v_max, rate):
    """The v for a robot whose guard found no command (projection 0: every row reads
    a_k v >= b_k, omega free). First the rows that v = 0 keeps (b_k <= 0: a cone or a robot
    the robot is clear of) stay kept: v is held to the interval [lo, hi] (it holds 0) that
    keeps them all. Inside it, v maximises the least slack of the others, each row
    normalised by 2 |D_k| (m/s: the rate at which that distance opens beyond what the
    barrier asks), at an end of the interval, at 0 or at a crossing of two rows (ties: the
    smaller |v|)."""
    n = others_x.shape[0]
    av = np.zeros(n)
    b = np.zeros(n)
    lo = -v_max
    hi = v_max
    for k in range(n):
        row_v, _, row_b, h = guard.barrier_row(x, y, theta, others_x[k], others_y[k],
                                               others_vx[k], others_vy[k], others_heading[k],
                                               others_speed[k], others_limit[k], 0.0, rate)
        row_b = max(row_b, -others_share[k] * rate * h)
        scale = 2.0 * math.sqrt(max(h + others_limit[k] * others_limit[k], 1e-12))
        av[k] = row_v / scale
        b[k] = row_b / scale
        if b[k] <= 0.0:       # kept at v = 0: keep it
            if av[k] > 0.0:
                lo = max(lo, b[k] / av[k])
            elif av[k] < 0.0:
                hi = min(hi, b[k] / av[k])
    best_v = 0.0
    best_f = -math.inf
    for c in range(n * n + 3):
        if c == 0:
            v = 0.0
        elif c == 1:
            v = lo
        elif c == 2:
            v = hi
        else:
            i = (c - 3) // n
            j = (c - 3) % n
            if j <= i or av[i] == av[j]:
                continue
            v = (b[i] - b[j]) / (av[i] - av[j])
            if not lo <= v <= hi:
                continue
        f = math.inf
        for k in range(n):
            if b[k] > 0.0:
                f = min(f, av[k] * v - b[k])
        if f > best_f + 1e-12 or (abs(f - best_f) <= 1e-12 and abs(v) < abs(best_v)):
            best_f = f
            best_v = v
    return best_v


@elementwise
def safe_guard_command(x, y, theta, v_nom, omega_nom, others_x, others_y, others_vx,
                       others_vy, others_heading, others_speed, others_limit, others_margin,
                       others_share, v_max, omega_max, dt, gain, projection, omega_weight):
    """The safe mode's guard: :func:`airground_formation.core.guard.shared_guard_command`
    (the other robot's share :data:`RECIPROCAL_SHARE`), except where it finds no safe
    command. There the paper's guard stops the robot (v = omega = 0), which holds for good
    a robot that finds itself within a limit (seen live, after a robot whose controller
    died had coasted into the other): no v can open the distance as fast as the barrier
    asks, and a heading square to the other body opens none. This one keeps turning (the
    nominal omega, or -omega_max, to the right, when that is nil), which moves no centre
    with the barrier on the centres (``projection`` 0), and takes the v of
    :func:`_recovery_speed`: every row that stopping would keep stays kept (no cone or
    robot it is clear of is given up), and within that, the fastest way out of the others
    along its heading, or none when the heading is square. Arguments and returns as
    shared_guard_command's; ``feasible`` stays False while no command keeps every row."""
    v, w, active, ok = guard.shared_guard_command(
        x, y, theta, v_nom, omega_nom, others_x, others_y, others_vx, others_vy,
        others_heading, others_speed, others_limit, others_margin, others_share, v_max,
        omega_max, dt, gain, projection, omega_weight)
    if ok or projection != 0.0:
        return v, w, active, ok
    w = min(max(omega_nom, -omega_max), omega_max)
    if abs(w) < 1e-3:
        w = -omega_max
    v = _recovery_speed(x, y, theta, others_x, others_y, others_vx, others_vy,
                        others_heading, others_speed, others_limit, others_share, v_max,
                        min(gain, 1.0 / dt))
    return v, w, True, False


@elementwise
def guarded_command(safe, x, y, theta, v_nom, omega_nom, others_x, others_y, others_vx,
                    others_vy, others_heading, others_speed, others_limit, others_margin,
                    others_share, v_max, omega_max, dt, gain, projection, omega_weight):
    """The guard of either mode: :func:`safe_guard_command` when ``safe``, else the
    paper's :func:`airground_formation.core.guard.guard_command` (``others_share`` unused:
    every share 1). The offline kernel and the controller nodes call it."""
    if safe:
        return safe_guard_command(x, y, theta, v_nom, omega_nom, others_x, others_y,
                                  others_vx, others_vy, others_heading, others_speed,
                                  others_limit, others_margin, others_share, v_max, omega_max,
                                  dt, gain, projection, omega_weight)
    return guard.guard_command(x, y, theta, v_nom, omega_nom, others_x, others_y, others_vx,
                               others_vy, others_heading, others_speed, others_limit,
                               others_margin, v_max, omega_max, dt, gain, projection,
                               omega_weight)
