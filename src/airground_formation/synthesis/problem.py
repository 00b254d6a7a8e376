"""The synthesis problem (17)-(25) and (36): one LMI problem for every gain-selection rule.

The one-step min-max problem (20) has the cost matrix of (19)-(23),

    Q_ee = Q_e + A_d' Q_e A_d,  Q_eu = A_d' Q_e B_d,  Q_uu = Q_u + B_d' Q_e B_d,

and with u = K C e its worst case over e is the largest eigenvalue of

    M(K) = Q_ee + Q_eu K C + C' K' Q_eu' + C' K' Q_uu K C,

which by a Schur complement is the smallest gamma satisfying the LMI (25) ((36) with the
drone measurement z'_A of (35)). :class:`SynthesisProblem` holds that LMI for a model and
weights, on the paper's error system (14) or on the augmented one with the drone's
integrals, and the constraints both selection rules add to it (per-axis PD structure (34),
decay certificates). The rules themselves live in :mod:`airground_formation.synthesis.lmi`
(the paper's PD law) and :mod:`airground_formation.synthesis.integral` (integral action);
both build on this module, which imports neither.
"""

import warnings
from dataclasses import dataclass
from typing import Optional, Tuple

import numpy as np

from airground_formation.core import error_system as es
from airground_formation.errors import SynthesisError
from airground_formation.synthesis.gains import FormationModel, GainsConfig, integral_weights

#: Index sets of the closed-loop diagonal blocks, and the input acting on each
#: drone axis: roll phi (input 0) on the y^F axis, pitch theta (input 1) on x^F.
DRONE_AXES = ((0, (es.E_AY, es.DE_AY)), (1, (es.E_AX, es.DE_AX)))
GROUND_BLOCKS = ((2, (es.E_A1X, es.E_A1Y)), (4, (es.E_12X, es.E_12Y)))

#: Largest number of bisection steps on the decay rate (the tolerance is at least 1e-9).
MAX_BISECTION_STEPS = 40


def jury_disc_margins(trace, det, rho, rho2=None):
    """Jury conditions for lambda^2 - trace lambda + det to have both roots in |lambda| <= rho.

    Returns the four margins (rho^2 - det, rho^2 + det, rho^2 - rho trace + det,
    rho^2 + rho trace + det); the roots lie in the closed disc exactly when all
    are >= 0. Plain arithmetic: it takes floats, arrays or cvxpy expressions
    (affine in trace and det for a fixed rho); ``rho2`` (default rho^2) lets a
    cvxpy parameter stand for rho^2.
    """
    if rho2 is None:
        rho2 = rho * rho
    return (rho2 - det, rho2 + det, rho2 - rho * trace + det, rho2 + rho * trace + det)


@dataclass(frozen=True)
class CostMatrices:
    """Q_ee, Q_eu, Q_uu of (21)-(23)."""

    q_ee: np.ndarray
    q_eu: np.ndarray
    q_uu: np.ndarray


def cost_matrices(a_d: np.ndarray, b_d: np.ndarray, q_e: np.ndarray, q_u: np.ndarray) -> CostMatrices:
    """The blocks (21)-(23) of the one-step cost (19)."""
    return CostMatrices(q_ee=q_e + a_d.T @ q_e @ a_d, q_eu=a_d.T @ q_e @ b_d,
                        q_uu=q_u + b_d.T @ q_e @ b_d)


def worst_case_cost(cost: CostMatrices, k: np.ndarray, c: np.ndarray) -> float:
    """max over e != 0 of J / ||e||^2 for u = K C e: the smallest gamma meeting (25)."""
    kc = k @ c
    m = cost.q_ee + cost.q_eu @ kc + kc.T @ cost.q_eu.T + kc.T @ cost.q_uu @ kc
    return float(np.linalg.eigvalsh(0.5 * (m + m.T)).max())


def problem_weights(config: GainsConfig, integral_weight: Optional[float] = None) -> np.ndarray:
    """Q_e of the cost (18) for ``config``: the config's own, or with ``integral_weight``
    w the augmented system's Q_eI = blkdiag(Q_e, w I_2)."""
    if integral_weight is None:
        return config.q_e
    return integral_weights(config.q_e, integral_weight)


def _cvxpy():
    try:
        import cvxpy  # imported here: only synthesis needs it, and it is slow to import
    except ImportError as exc:  # pragma: no cover - depends on the installation
        raise SynthesisError("cvxpy is not installed ({}); run 'make setup'".format(exc)) from None
    return cvxpy


def clean_gain(m) -> np.ndarray:
    """Zero the round-off entries a conic solver leaves where the optimum has zeros."""
    m = np.array(m, dtype=float)
    tiny = 1e-9 * max(1.0, float(np.abs(m).max()))
    m[np.abs(m) < tiny] = 0.0
    return m + 0.0  # no negative zeros


class SynthesisProblem:
    """The LMI (25)/(36) of a model and weights, built once on scaled cost matrices.

    ``integral`` selects the augmented error system with the drone's integrals
    (:mod:`airground_formation.synthesis.integral`); ``q_e`` is then its 10x10 Q_eI.
    """

    def __init__(self, model: FormationModel, q_e: np.ndarray, q_u: np.ndarray, solver: str,
                 integral: bool = False) -> None:
        self.cp = _cvxpy()
        self.model = model
        self.solver = solver
        self.integral = integral
        self.a_d, self.b_d = model.discrete_system(integral)
        self.c = model.measurement_matrix(integral)
        self.c_a = model.drone_measurement_matrix(integral)
        self.cost = cost_matrices(self.a_d, self.b_d, q_e, q_u)
        # (25) is homogeneous in (Q_e, Q_u, gamma): scale the weights so that its
        # two diagonal blocks, Q_ee and Q_uu^-1, have comparable magnitudes.
        self.scale = float(np.sqrt(np.linalg.eigvalsh(self.cost.q_ee).max()
                                   * np.linalg.eigvalsh(self.cost.q_uu).min()))
        if not (np.isfinite(self.scale) and self.scale > 0.0):
            raise SynthesisError("weights: Q_e and Q_u give a zero or non-finite cost (21)-(23); "
                                 "Q_e must not be zero")
        s = self.scale
        self.scaled = CostMatrices(self.cost.q_ee / s, self.cost.q_eu / s, self.cost.q_uu / s)
        self.q_uu_inv = np.linalg.inv(self.scaled.q_uu)

    @classmethod
    def for_config(cls, config: GainsConfig,
                   integral_weight: Optional[float] = None) -> "SynthesisProblem":
        """The problem of a gains config: (25)/(36) on the error system (14), or, with an
        ``integral_weight``, on the augmented system with Q_eI of that weight."""
        return cls(config.model, problem_weights(config, integral_weight), config.q_u,
                   config.synthesis.solver, integral=integral_weight is not None)

    def cost_lmi(self, k, gamma):
        """The matrix inequality (25) on the scaled cost, as a cvxpy constraint (``gamma``
        in units of :attr:`scale`)."""
        cp = self.cp
        n = self.a_d.shape[0]
        kc = k @ self.c
        top_left = self.scaled.q_ee - gamma * np.eye(n) + self.scaled.q_eu @ kc + (self.scaled.q_eu @ kc).T
        lmi = cp.bmat([[top_left, kc.T], [kc, -self.q_uu_inv]])
        return 0.5 * (lmi + lmi.T) << 0

    def block_gain(self, k_a, k_1, k_2):
        """K = diag(K_A, K_1, K_2) of (24) as a cvxpy expression (K_A: [K_A, K_I] for the
        augmented system)."""
        cp = self.cp
        na = self.c_a.shape[0]
        z = np.zeros
        return cp.bmat([[k_a, z((2, 2)), z((2, 2))], [z((2, na)), k_1, z((2, 2))],
                        [z((2, na)), z((2, 2)), k_2]])

    def solve(self, problem, stage: str, raise_on_failure: bool = True) -> str:
        """Solve a cvxpy problem built on this one and return its status; a solver failure
        raises :class:`SynthesisError` naming ``stage`` or, if not ``raise_on_failure``, is
        returned as the status ``"solver_error"``."""
        try:
            with warnings.catch_warnings():
                # "Solution may be inaccurate": every result is checked in NumPy.
                warnings.simplefilter("ignore", UserWarning)
                problem.solve(solver=self.solver)
        except self.cp.error.SolverError as exc:
            if not raise_on_failure:
                return "solver_error"
            raise SynthesisError("{}: solver {} failed: {}".format(stage, self.solver, exc)) from None
        return problem.status

    def optimal_cost(self) -> float:
        """gamma* of (25) over all block-diagonal K (full blocks)."""
        return self.optimal_gain()[0]

    def optimal_gain(self) -> Tuple[float, np.ndarray]:
        """gamma* of (25) and the gain the solver returns with it (one of many optima)."""
        cp = self.cp
        na = self.c_a.shape[0]
        k = self.block_gain(cp.Variable((2, na)), cp.Variable((2, 2)), cp.Variable((2, 2)))
        gamma = cp.Variable()
        problem = cp.Problem(cp.Minimize(gamma), [self.cost_lmi(k, gamma)])
        status = self.solve(problem, "gamma* (25)")
        if status not in ("optimal", "optimal_inaccurate") or gamma.value is None:
            raise SynthesisError("gamma* (25): solver {} returned status {!r}".format(
                self.solver, status))
        return float(gamma.value) * self.scale, np.array(k.value)

    def structured_problem(self, gamma_bound: float, axes=DRONE_AXES):
        """Variables and constraints of the selection rule's steps 2-3, with rho a parameter.

        Returns ``(x, basis, k_1, k_2, rho, rho2, constraints)``: K_A = sum x[n] basis[n]
        with the per-axis PD structure (34) over ``axes`` (input, states), K_1, K_2 full
        2x2 variables, rho and rho2 = rho^2 parameters, and the constraints: the LMI (25)
        at ``gamma_bound``, the Jury conditions of each drone axis (not for the augmented
        system: :mod:`airground_formation.synthesis.integral` adds its own certificate) and
        ||I + dt K_i||_2 <= rho for the ground blocks.
        """
        cp = self.cp
        na = self.c_a.shape[0]
        # Per-axis PD structure (34): row i of K_A may only read measurements
        # built from the states of the axis input i acts on.
        entries = []
        for i, states in axes:
            for j in range(na):
                support = set(np.flatnonzero(self.c_a[j]))
                if support and support <= set(states):
                    entries.append((i, j))
        x = cp.Variable(len(entries))
        basis = []
        for i, j in entries:
            e = np.zeros((2, na))
            e[i, j] = 1.0
            basis.append(e)
        k_a = sum(x[n] * basis[n] for n in range(len(entries)))
        k_1 = cp.Variable((2, 2))
        k_2 = cp.Variable((2, 2))
        k = self.block_gain(k_a, k_1, k_2)
        rho = cp.Parameter(nonneg=True)
        rho2 = cp.Parameter(nonneg=True)
        cons = [self.cost_lmi(k, gamma_bound / self.scale)]
        for i, (p, v) in (() if self.integral else DRONE_AXES):
            if np.any(self.b_d[p] != 0.0):
                raise SynthesisError("model: inputs act on a drone position directly; "
                                     "the per-axis Jury certificate does not apply")
            # Axis block [[m00, m01], [m10, m11]]: row 0 is constant.
            m00, m01 = self.a_d[p, p], self.a_d[p, v]
            kc = k_a @ self.c_a[:, [p, v]]  # 2x2 expression
            m10 = self.a_d[v, p] + self.b_d[v, :2] @ kc[:, 0]
            m11 = self.a_d[v, v] + self.b_d[v, :2] @ kc[:, 1]
            trace = m00 + m11
            det = m00 * m11 - m01 * m10
            # Jury conditions for lambda^2 - trace lambda + det in |lambda| <= rho;
            # rho^2 enters as its own parameter to keep the problem DPP.
            cons += [m >= 0 for m in jury_disc_margins(trace, det, rho, rho2)]
        for (col, states), k_i in zip(GROUND_BLOCKS, (k_1, k_2)):
            block = self.a_d[np.ix_(states, states)] + self.b_d[list(states), col:col + 2] @ k_i
            lmi = cp.bmat([[rho * np.eye(2), block], [block.T, rho * np.eye(2)]])
            cons.append(0.5 * (lmi + lmi.T) >> 0)
        return x, basis, k_1, k_2, rho, rho2, cons

    def gains_from(self, x, basis, k_1, k_2) -> Tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The solved (K_A, K_1, K_2) of :meth:`structured_problem`'s variables, round-off
        zeroed (:func:`clean_gain`)."""
        k_a = sum(float(x.value[n]) * basis[n] for n in range(len(basis)))
        return clean_gain(k_a), clean_gain(k_1.value), clean_gain(k_2.value)

    def block_radii(self, k_a, k_1, k_2) -> float:
        """Spectral radius of :meth:`closed_loop`."""
        return float(np.abs(np.linalg.eigvals(self.closed_loop(k_a, k_1, k_2))).max())

    def closed_loop(self, k_a, k_1, k_2) -> np.ndarray:
        """A_d + B_d K C for numeric blocks (K_A: [K_A, K_I] for the augmented system)."""
        return es.closed_loop_matrix(self.a_d, self.b_d, es.block_diag_gain(k_a, k_1, k_2),
                                     self.c)
