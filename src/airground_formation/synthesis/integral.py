"""Integral action for the drone: the LMI (25) / (36) on the augmented error system.

Beyond the paper, which proposes it (Sections 5 and 6): the drone's steady offset of
Fig. 10 under a constant disturbance goes away with the integrals of e_Ax, e_Ay.

Augmented system (14) with iota = [iota_Ax, iota_Ay], iota(k+1) = iota(k) + dt e_A(k)::

    e_I = [e; iota] (10 states),  A_dI = [[A_d, 0], [dt E_A, I_2]],  B_dI = [B_d; 0],

E_A selecting e_Ax, e_Ay. The drone's measurement gains its integrals,
C_AI = [[C_A, 0], [0, C_I]] (:func:`airground_formation.core.error_system.measurement_drone_integral`),
so that u_A = K_A z_A + K_I z_I; C_1, C_2 gain zero columns. The cost (18) weights the
integrals in Q_eI = blkdiag(Q_e, w I_2) (``weight`` w), and the min-max problem (20) with
its LMI (25) is the paper's on (A_dI, B_dI, C_I, Q_eI), the one
:class:`airground_formation.synthesis.problem.SynthesisProblem` (``integral=True``):
gamma*, then the same rule as :mod:`airground_formation.synthesis.lmi` (fastest certified
decay among gains within cost_tolerance of gamma*, then the smallest gains), K_A per axis
with the PD structure (34) and K_I acting on each axis's own integral. Gains with a K_I are
evaluated by :func:`airground_formation.synthesis.lmi.evaluate_gains`.

The certificate differs for the drone: each axis block (e, de, iota) is 3x3, and the Jury
conditions of a cubic are not convex in the gains. Each axis is certified instead by a
contraction ||T M(K) T^-1||_2 <= rho (an LMI in K for a fixed T; V = |T x|^2 is a Lyapunov
function, so the axis's spectral radius is <= rho). T comes from the discrete Lyapunov
equation of a reference closed loop, first the paper-structured PD gain of the
non-integral rule with the integral gain that minimises the axis's spectral radius, then
the gain of the previous round: the bisection on rho is repeated with each new T while
it improves (monotone: the previous gain stays feasible). The ground blocks keep the
norm LMI of the non-integral rule. As there, the result is checked in floating point and
a gain whose closed loop is not Schur-stable is never returned.
"""

import time
from typing import List, Tuple

import numpy as np

from airground_formation.core import error_system as es
from airground_formation.errors import SynthesisError
from airground_formation.synthesis.gains import (DEFAULT_INTEGRAL_WEIGHT, ControllerGains,
                                                 GainsConfig)
from airground_formation.synthesis.lmi import (GainReport, checked_report, evaluate_gains,
                                               synthesize_gains)
from airground_formation.synthesis.problem import (MAX_BISECTION_STEPS, SynthesisProblem,
                                                   worst_case_cost)

#: The input of each drone axis and the axis's states in the augmented state: roll phi
#: (input 0) on (e_Ay, de_Ay, iota_Ay), pitch theta (input 1) on (e_Ax, de_Ax, iota_Ax).
INTEGRAL_AXES = ((0, (es.E_AY, es.DE_AY, es.I_AY)), (1, (es.E_AX, es.DE_AX, es.I_AX)))

#: Largest number of rounds (a new T each) of the decay bisection.
MAX_ROUNDS = 8


def integral_optimal_cost(config: GainsConfig, weight: float = DEFAULT_INTEGRAL_WEIGHT) -> float:
    """gamma* of (25) on the augmented system."""
    return SynthesisProblem.for_config(config, weight).optimal_cost()


def split_gain(model, k_a_aug: np.ndarray) -> Tuple[np.ndarray, np.ndarray]:
    """(K_A, K_I) from the augmented drone block [K_A, K_I]."""
    na = model.drone_measurement_matrix().shape[0]
    return np.array(k_a_aug[:, :na]), np.array(k_a_aug[:, na:])


def _axis_block(prob: SynthesisProblem, k_a_aug, states):
    """The closed-loop block of one drone axis, M = A_dI[S,S] + B_dI[S,:2] K_AI C_AI[:,S]
    (numeric or a cvxpy expression)."""
    idx = list(states)
    return prob.a_d[np.ix_(idx, idx)] + prob.b_d[idx, :2] @ (k_a_aug @ prob.c_a[:, idx])


def lyapunov_coordinates(m: np.ndarray, radius: float) -> np.ndarray:
    """T with ||T m T^-1||_2 < radius for radius > rho(m): P of (m/r)' P (m/r) - P = -I,
    T' T = P (scaled to unit largest singular value)."""
    from scipy.linalg import solve_discrete_lyapunov
    p = solve_discrete_lyapunov((m / radius).T, np.eye(m.shape[0]))
    p = 0.5 * (p + p.T)
    t = np.linalg.cholesky(p / np.linalg.eigvalsh(p).max()).T
    return t


def _reference_axes(prob: SynthesisProblem, config: GainsConfig) -> List[np.ndarray]:
    """The axis blocks of the reference gain: the non-integral rule's K_A, and per axis
    the integral gain (on a logarithmic grid, both signs) of smallest spectral radius."""
    pd = synthesize_gains(config).gains.k_a
    na = pd.shape[1]
    blocks = []
    for i, states in INTEGRAL_AXES:
        col = na + [n for n in range(prob.c_a.shape[0] - na)
                    if prob.c_a[na + n, states[2]] != 0.0][0]
        best = None
        for k_i in np.concatenate([-np.logspace(-4, 1, 400), np.logspace(-4, 1, 400)]):
            k = np.zeros((2, prob.c_a.shape[0]))
            k[:, :na] = pd
            k[i, col] = k_i
            m = _axis_block(prob, k, states)
            r = float(np.abs(np.linalg.eigvals(m)).max())
            if best is None or r < best[0]:
                best = (r, m)
        if best[0] >= 1.0:
            raise SynthesisError("integral action: no integral gain stabilises the reference "
                                 "PD gain of axis {}".format(i))
        blocks.append(best[1])
    return blocks


def synthesize_integral_gains(config: GainsConfig,
                              weight: float = DEFAULT_INTEGRAL_WEIGHT) -> GainReport:
    """(25)/(36) on the augmented system; the rule and certificate of the module docstring."""
    opts = config.synthesis
    timings = {}
    t0 = time.perf_counter()
    prob = SynthesisProblem.for_config(config, weight)
    gamma_star = prob.optimal_cost()
    timings["gamma_optimal"] = time.perf_counter() - t0
    gamma_bound = gamma_star * (1.0 + opts.cost_tolerance)
    cp = prob.cp
    x, basis, k_1, k_2, rho, rho2, base = prob.structured_problem(
        gamma_star * (1.0 + 0.5 * opts.cost_tolerance), axes=INTEGRAL_AXES)
    k_a_expr = sum(x[n] * basis[n] for n in range(len(basis)))
    objective = cp.Minimize(cp.sum_squares(prob.block_gain(k_a_expr, k_1, k_2)))

    def build(coords):
        cons = list(base)
        for (_, states), t in zip(INTEGRAL_AXES, coords):
            n = t.shape[0]
            block = t @ _axis_block(prob, k_a_expr, states) @ np.linalg.inv(t)
            lmi = cp.bmat([[rho * np.eye(n), block], [block.T, rho * np.eye(n)]])
            cons.append(0.5 * (lmi + lmi.T) >> 0)
        return cp.Problem(objective, cons)

    def feasible(problem, r: float):
        rho.value, rho2.value = r, r * r
        status = prob.solve(problem, "decay bisection", raise_on_failure=False)
        if status not in ("optimal", "optimal_inaccurate") or x.value is None:
            return None
        k_a, k1, k2 = prob.gains_from(x, basis, k_1, k_2)
        k = es.block_diag_gain(k_a, k1, k2)
        if worst_case_cost(prob.cost, k, prob.c) > gamma_bound or \
                prob.block_radii(k_a, k1, k2) > r + 1e-6:
            return None
        return k_a

    t1 = time.perf_counter()
    axes = _reference_axes(prob, config)
    timings["reference"] = time.perf_counter() - t1
    t1 = time.perf_counter()
    best_hi, best_problem = None, None
    for _ in range(MAX_ROUNDS):
        radii = [float(np.abs(np.linalg.eigvals(m)).max()) for m in axes]
        top = best_hi if best_hi is not None else 1.0
        coords = [lyapunov_coordinates(m, r + 0.5 * (max(top, r + 2e-6) - r)) for m, r in
                  zip(axes, radii)]
        problem = build(coords)
        k_a = feasible(problem, top)
        if k_a is None:
            if best_hi is None:
                raise SynthesisError(
                    "integral action: no gain with the per-axis PI-D structure has a worst-case "
                    "cost within {:g} of gamma* = {:.6g} and a certified stable closed loop; "
                    "lower --integral-weight or raise synthesis.cost_tolerance".format(
                        opts.cost_tolerance, gamma_star))
            break
        lo, hi, k_hi = 0.0, top, k_a
        for _ in range(MAX_BISECTION_STEPS):
            if hi - lo <= opts.decay_tolerance:
                break
            mid = 0.5 * (lo + hi)
            k_mid = feasible(problem, mid)
            if k_mid is not None:
                hi, k_hi = mid, k_mid
            else:
                lo = mid
        improved = best_hi is None or hi < best_hi - opts.decay_tolerance
        if best_hi is None or hi < best_hi:
            best_hi, best_problem = hi, problem
        axes = [_axis_block(prob, k_hi, states) for _, states in INTEGRAL_AXES]
        if not improved:
            break
    timings["decay_bisection"] = time.perf_counter() - t1
    rho_t = min(best_hi + opts.decay_margin, 0.5 * (1.0 + best_hi))
    t2 = time.perf_counter()
    rho.value, rho2.value = rho_t, rho_t * rho_t
    status = prob.solve(best_problem, "smallest gain")
    if status not in ("optimal", "optimal_inaccurate") or x.value is None:
        raise SynthesisError("smallest gain at decay {:.6f}: solver {} returned status {!r}".format(
            rho_t, opts.solver, status))
    k_a_aug, k1, k2 = prob.gains_from(x, basis, k_1, k_2)
    timings["smallest_gain"] = time.perf_counter() - t2
    k_a, k_i = split_gain(config.model, k_a_aug)
    gains = ControllerGains(model=config.model, k_a=k_a, k_1=k1, k_2=k2, source="synthesised",
                            k_i=k_i)
    report = evaluate_gains(config, gains, gamma_optimal=gamma_star, integral_weight=weight)
    return checked_report(report, rho_t, timings, t0, opts)


def steady_state_errors(gains: ControllerGains, drone_bias=(0.0, 0.0),
                        drone_wind=(0.0, 0.0)) -> np.ndarray:
    """The errors (12a) at which the closed loop settles under a constant drone disturbance.

    A trim bias (phi_b, theta_b) (rad) adds to the attitude flown, a wind (a_x, a_y)
    (m/s^2, frame {I}) to the acceleration; by (5) together they are the constant input
    disturbance d_A = (phi_b + a_y^F / g, theta_b - a_x^F / g) of (15) (a^F the wind in
    {F}). The loop e(k+1) = A_cl e(k) + B_d[:, :2] d_A settles at the static gain
    e_ss = (I - A_cl)^-1 B_d[:, :2] d_A. For the PD law (24) on the y^F axis this is
    e_Ay = -d_phi / K'_A[0, 0] (the drone settles where its command cancels the bias) and the
    robots follow it (e_Delta -> 0): the whole shape is translated, Fig. 10. With integral
    action e_ss = 0 (the integrals settle at the cancelling command). Returns the 8 errors.
    """
    model = gains.model
    integral = gains.has_integral
    a_d, b_d = model.discrete_system(integral)
    a_cl = es.closed_loop_matrix(a_d, b_d, gains.stacked(), model.measurement_matrix(integral))
    wind_xf, wind_yf = drone_wind[1], drone_wind[0]   # {I} -> {F}: (x^F, y^F) = (y^I, x^I)
    d_a = np.array([drone_bias[0] + wind_yf / model.g, drone_bias[1] - wind_xf / model.g])
    e_ss = np.linalg.solve(np.eye(a_cl.shape[0]) - a_cl, b_d[:, :2] @ d_a)
    return e_ss[: es.N_STATES]
