"""LMI gain synthesis (17)-(25) and (36) of the paper's PD law, and evaluation of given gains.

The problem, its cost (19)-(23) and the LMI (25), is
:class:`airground_formation.synthesis.problem.SynthesisProblem`, shared with the integral
synthesis (:mod:`airground_formation.synthesis.integral`). The optimum gamma* of (25) is not
unique in K (design.md section 2): some optimal gains are unstable. :func:`synthesize_gains`
therefore picks one with a stated rule, *fastest certified decay, then smallest gains*:

1. gamma* = min gamma s.t. (25), K = diag(K_A, K_1, K_2) with full blocks.
2. Gains are restricted to those whose worst-case cost is at most
   (1 + cost_tolerance) gamma*, with the drone gain split per axis into two PD
   laws, (34) (roll acts on the y^F error only, pitch on the x^F error only).
   The closed loop is block lower-triangular (drone, then G1, then G2), so its
   spectral radius is at most rho when each drone axis satisfies the Jury
   conditions for the disc of radius rho (linear in the gains for a fixed rho)
   and ||I + dt K_i||_2 <= rho (an LMI) for i = 1, 2. rho* is the smallest rho
   for which such a gain exists, found by bisection to decay_tolerance.
3. At rho_t = min(rho* + decay_margin, (1 + rho*) / 2) the gain of smallest
   Frobenius norm is returned: every mode decays at least as fast as rho_t per
   step, the best rate any near-optimal gain can certify, and no gain is larger
   than that needs. The problem of step 3 is strictly convex, so its solution
   is unique and the result deterministic.

The result is then checked in floating point: its worst-case cost and the
eigenvalues of A_d + B_d K C are computed with NumPy, and a gain whose closed
loop is not Schur-stable is never returned (:class:`SynthesisError`).
"""

import time
from dataclasses import dataclass, field
from typing import Dict, List, Optional, Tuple

import numpy as np

from airground_formation.core import error_system as es
from airground_formation.errors import SynthesisError
from airground_formation.synthesis.gains import (DEFAULT_INTEGRAL_WEIGHT, ControllerGains,
                                                 FormationModel, GainsConfig)
from airground_formation.synthesis.problem import (MAX_BISECTION_STEPS, SynthesisProblem,
                                                   cost_matrices, problem_weights,
                                                   worst_case_cost)


def closed_loop_eigenvalues(model: FormationModel, k: np.ndarray) -> np.ndarray:
    """Eigenvalues of A_d + B_d K C, (32) and (41), sorted by (real, imag); a K of the
    augmented measurement (integral action) gives those of the augmented system."""
    integral = k.shape[1] > model.measurement_matrix().shape[0]
    a_d, b_d = model.discrete_system(integral)
    eig = np.linalg.eigvals(es.closed_loop_matrix(a_d, b_d, k, model.measurement_matrix(integral)))
    return np.array(sorted(eig, key=lambda z: (round(z.real, 12), round(z.imag, 12))))


@dataclass
class GainReport:
    """Gains with their worst-case cost, the optimum gamma*, and closed-loop poles."""

    gains: ControllerGains
    gamma: float
    gamma_optimal: float
    eigenvalues: np.ndarray
    certified_decay: Optional[float] = None
    timings: Dict[str, float] = field(default_factory=dict)

    @property
    def spectral_radius(self) -> float:
        return float(np.abs(self.eigenvalues).max())

    @property
    def stable(self) -> bool:
        return self.spectral_radius < 1.0

    @property
    def relative_gap(self) -> float:
        """(gamma - gamma*) / gamma*."""
        return (self.gamma - self.gamma_optimal) / self.gamma_optimal

    def as_dict(self) -> Dict[str, object]:
        g = self.gains

        def rows(m):
            return [[float(x) for x in row] for row in m]

        return {
            "source": g.source,
            "gamma": self.gamma,
            "gamma_optimal": self.gamma_optimal,
            "relative_gap": self.relative_gap,
            "K_A": rows(g.k_a), "K_I": rows(g.integral_gain), "K_1": rows(g.k_1),
            "K_2": rows(g.k_2),
            "eigenvalues": [[float(z.real), float(z.imag)] for z in self.eigenvalues],
            "spectral_radius": self.spectral_radius,
            "stable": self.stable,
            "certified_decay": self.certified_decay,
            "drone_measurement": g.model.drone_measurement,
            "timings_s": dict(self.timings),
        }


def optimal_cost(config: GainsConfig) -> float:
    """gamma* of (25) (or (36)) for a gains config."""
    return optimal_gain(config)[0]


def optimal_gain(config: GainsConfig) -> Tuple[float, np.ndarray]:
    """gamma* and the stacked K the solver returns for (25) alone, with no selection rule.

    design.md section 2: this K is optimal but not necessarily stable.
    """
    return SynthesisProblem.for_config(config).optimal_gain()


def evaluate_gains(config: GainsConfig, gains: ControllerGains,
                   gamma_optimal: Optional[float] = None,
                   integral_weight: Optional[float] = None) -> GainReport:
    """Worst-case cost (19)-(23), gamma* of (25)/(36) and closed-loop eigenvalues of given
    gains. Gains with a K_I are evaluated on the augmented system
    (:mod:`airground_formation.synthesis.integral`), the integrals weighted
    ``integral_weight`` in Q_eI (default :data:`DEFAULT_INTEGRAL_WEIGHT`); without one,
    ``integral_weight`` is ignored."""
    t0 = time.perf_counter()
    integral = gains.has_integral
    weight = None
    if integral:
        weight = DEFAULT_INTEGRAL_WEIGHT if integral_weight is None else integral_weight
    if gamma_optimal is None:
        gamma_optimal = SynthesisProblem.for_config(config, weight).optimal_cost()
    model = config.model
    a_d, b_d = model.discrete_system(integral)
    cost = cost_matrices(a_d, b_d, problem_weights(config, weight), config.q_u)
    k = gains.stacked()
    gamma = worst_case_cost(cost, k, model.measurement_matrix(integral))
    return GainReport(gains=gains, gamma=gamma, gamma_optimal=gamma_optimal,
                      eigenvalues=closed_loop_eigenvalues(model, k),
                      timings={"evaluate": time.perf_counter() - t0})


def synthesize_gains(config: GainsConfig) -> GainReport:
    """Solve (25)/(36) and choose a certified gain by the rule of this module's docstring."""
    opts = config.synthesis
    timings = {}  # type: Dict[str, float]
    t0 = time.perf_counter()
    prob = SynthesisProblem.for_config(config)
    gamma_star = prob.optimal_cost()
    timings["gamma_optimal"] = time.perf_counter() - t0
    # The LMI is imposed at half the tolerance, and a solution accepted up to the
    # whole tolerance: the solver's own inaccuracy (about 1e-6 relative) then
    # never decides whether a decay rate is feasible.
    gamma_bound = gamma_star * (1.0 + opts.cost_tolerance)
    cp = prob.cp
    x, basis, k_1, k_2, rho, rho2, cons = prob.structured_problem(
        gamma_star * (1.0 + 0.5 * opts.cost_tolerance))
    # One compiled problem serves steps 2 and 3: the bisection only needs to know
    # whether it is feasible, step 3 needs its solution at rho_t.
    k_expr = prob.block_gain(sum(x[n] * basis[n] for n in range(len(basis))), k_1, k_2)
    problem = cp.Problem(cp.Minimize(cp.sum_squares(k_expr)), cons)

    def feasible(r: float) -> bool:
        rho.value, rho2.value = r, r * r
        status = prob.solve(problem, "decay bisection", raise_on_failure=False)
        if status not in ("optimal", "optimal_inaccurate") or x.value is None:
            return False
        k_a, k1, k2 = prob.gains_from(x, basis, k_1, k_2)
        cost = worst_case_cost(prob.cost, es.block_diag_gain(k_a, k1, k2), prob.c)
        return cost <= gamma_bound and prob.block_radii(k_a, k1, k2) <= r + 1e-6

    t1 = time.perf_counter()
    if not feasible(1.0):
        raise SynthesisError(
            "no gain with the per-axis PD drone structure (34) has a worst-case cost within "
            "{:g} of gamma* = {:.6g} and a certified stable closed loop; raise "
            "synthesis.cost_tolerance or change the weights".format(opts.cost_tolerance, gamma_star))
    lo, hi = 0.0, 1.0
    for _ in range(MAX_BISECTION_STEPS):
        if hi - lo <= opts.decay_tolerance:
            break
        mid = 0.5 * (lo + hi)
        if feasible(mid):
            hi = mid
        else:
            lo = mid
    timings["decay_bisection"] = time.perf_counter() - t1
    rho_t = min(hi + opts.decay_margin, 0.5 * (1.0 + hi))
    t2 = time.perf_counter()
    rho.value, rho2.value = rho_t, rho_t * rho_t
    status = prob.solve(problem, "smallest gain")
    if status not in ("optimal", "optimal_inaccurate") or x.value is None:
        raise SynthesisError("smallest gain at decay {:.6f}: solver {} returned status {!r}".format(
            rho_t, opts.solver, status))
    k_a, k1, k2 = prob.gains_from(x, basis, k_1, k_2)
    timings["smallest_gain"] = time.perf_counter() - t2
    gains = ControllerGains(model=config.model, k_a=k_a, k_1=k1, k_2=k2, source="synthesised")
    report = evaluate_gains(config, gains, gamma_optimal=gamma_star)
    return checked_report(report, rho_t, timings, t0, opts)


def checked_report(report, rho_t: float, timings: dict, t0: float, opts):
    """``report`` of the chosen gain with its certified decay and timings, once it is
    Schur-stable and within the cost tolerance of gamma* (the selection rule's last step,
    shared by the paper's synthesis and the integral one)."""
    report.certified_decay = rho_t
    timings["total"] = time.perf_counter() - t0
    report.timings = timings
    if not report.stable:
        raise SynthesisError("the chosen gain is not Schur-stable (spectral radius {:.6f})".format(
            report.spectral_radius))
    if report.relative_gap > opts.cost_tolerance * (1.0 + 1e-3):
        raise SynthesisError("the chosen gain's worst-case cost {:.6g} is {:.3g} above gamma* "
                             "(tolerance {:g})".format(report.gamma, report.relative_gap,
                                                       opts.cost_tolerance))
    return report


def pole_summary(eigenvalues: np.ndarray) -> List[Tuple[complex, int]]:
    """Distinct eigenvalues (to 4 decimals) with their multiplicities, as (32) and (41) list them."""
    out = []  # type: List[Tuple[complex, int]]
    for z in eigenvalues:
        zr = complex(round(z.real, 4), round(z.imag, 4))
        for n, (w, mult) in enumerate(out):
            if w == zr:
                out[n] = (w, mult + 1)
                break
        else:
            out.append((zr, 1))
    return out
