"""Input delay: the augmented model, delay margins, and gains certified for a delay in [0, D].

Beyond the paper, whose loop (14), (24) applies u(k) = K C e(k) in the step it is computed.
Here the input acts d samples (d dt seconds) later: e(k+1) = A_d e(k) + B_d u(k - d), the
same delay on every input (one command link), u(k) = K C e(k) with K = diag(K_A, K_1, K_2)
of (24) and C of (25) (C'_A of (36) with the experiment's z'_A).

Constant delay d: the augmented model (exact)
    xi(k) = [e(k); u(k-d); ...; u(k-1)]  (n + d m states, m = 6 inputs),
    xi(k+1) = F_d xi(k) + G_d u(k),  u(k) = K C H xi(k),  H = [I_n, 0],
    F_d = [[A_d, B_d, 0, ..., 0], [0, 0, I, ..., 0], ..., [0, ..., 0, I], [0, ..., 0]],
    G_d = [0; ...; 0; I_m],
so the closed loop is A_cl(d) = F_d + G_d K C H (d = 0: A_d + B_d K C, whose eigenvalues
are (32) and (41)). The loop is stable at delay d exactly when rho(A_cl(d)) < 1
(:func:`delay_spectral_radius`). :func:`delay_margin` gives the largest D for which it is
stable at every constant delay 0..D, and the first unstable one, searched up to a bound.

Delay varying in [0, D]: the switched model
    The input applied at step k is u(k - d_k) with d_k in {0, ..., D} any sequence (it may
    repeat or skip commands, so it covers a FIFO link whose delay jitters in [0, D]). With
    xi(k) = [e(k); u(k-D); ...; u(k-1)] (n + D m states) the loop is
    xi(k+1) = Phi_{d_k}(K) xi(k), one mode per delay (:func:`varying_delay_modes`): mode d
    feeds slot D - d (u(k-d)) to B_d, mode 0 feeds u(k) = K C e(k); every mode shifts the
    slots and stores u(k). Phi_d(K) is affine in K. For a constant delay d <= D the loop
    is mode d for ever; its spectrum is that of A_cl(d) plus (D - d) m zeros.

The certificate (what :func:`synthesize_delay_gains` proves)
    The synthesis keeps the per-axis PD structure (34) of K_A (roll reads the y^F errors,
    pitch the x^F ones, as :mod:`airground_formation.synthesis.lmi` does) and takes
    K_1, K_2 diagonal, per axis as the paper's (30)-(31) and (39)-(40) are (the
    delay-free rule's gains are diagonal too). The closed loop is then block lower
    triangular in six scalar-input channels, in this order: the drone's y^F and x^F axes
    (2 states each), G1's x and y channels, G2's x and y channels (1 state each); G1 is
    driven by the drone's velocity, G2 by G1's applied input, never the other way
    (:func:`block_structure` checks this on the model and on every gain, it is not
    assumed). Each channel b has its own switched model (its states and the D held
    values of its own input, modes Phi_{b,d}). The gains are certified at rate rho < 1
    when for each channel b there is an invertible T_b with

        ||T_b Phi_{b,d}(K) T_b^-1||_2 <= rho   for every d = 0, ..., D,

    i.e. V_b = |T_b xi_b|^2 is a common quadratic Lyapunov function of the channel's D + 1
    modes: V_b(k+1) <= rho^2 V_b(k) whatever the delay does at each step. V_b is a
    quadratic Lyapunov-Krasovskii functional of the channel (its errors and its last D
    inputs, with every cross term). Fridman's delay-dependent functionals for
    e(k+1) = A e(k) + A_1 e(k - d_k) are quadratic forms of the same kind of history, and
    their LMIs are sufficient conditions for them to decrease; here the decrease is
    required exactly, mode by mode, which is what the switched model allows. This
    certificate takes their place (it is not claimed to be more or less conservative
    than any particular one of them). What it proves:

    * for any delay sequence d_k in {0..D}, the same for every agent or each channel its
      own, every channel's V_b decays as rho^(2k), and the cascade of channels (the whole
      loop) is exponentially stable: ||xi(k)|| <= c (1 + k^2) rho^k ||xi(0)|| (the
      longest chain is drone axis -> G1 -> G2);
    * for every constant delay d = 0..D, the spectral radius of A_cl(d) is <= rho.

    Nothing is claimed for delays above D, for a delay that differs between the inputs of
    one channel (there is one input per channel), or for the nonlinear plant beyond the
    linear model (14).

    For a fixed T_b the condition is an LMI in K and rho jointly (the Schur form
    [[rho I, M], [M', rho I]] >= 0 with M = T_b Phi_{b,d}(K) T_b^-1 affine in K, as
    :mod:`airground_formation.synthesis.integral` certifies its axes). T_b and K together
    are bilinear, so T_b comes from a gain (:class:`CommonLyapunov`: the best conditioned
    P_b = T_b' T_b with Phi_{b,d}' P_b Phi_{b,d} <= r^2 P_b for every d, at the smallest r
    of a short search above the largest spectral radius) and the problems in K are
    solved in those coordinates.

The selection rule (:func:`synthesize_delay_gains`): the rule of
:mod:`airground_formation.synthesis.lmi` (smallest cost (25)/(36), then fastest certified
decay, then smallest gains) with that rule's certificate replaced by this one.

1. gamma* of (25)/(36), over all block-diagonal gains: a lower bound of every gain's
   worst-case cost. Reference gain: the delay-free rule's (synthesize_gains), K_1 and K_2
   reduced to their diagonals (a no-op for the shipped configs); a channel it cannot
   certify for D at rho_a = 1 - decay_margin has its gain halved until it is (smaller
   gains tolerate longer delays in these integrator loops).
2. The smallest gamma, gamma_D: when the reference needs no halving and its worst-case
   cost is within cost_tolerance of gamma*, gamma_D = gamma*, the optimum itself.
   Otherwise gamma_D = min gamma subject to (25), the structure and the certificate at
   rho_a, T_b renewed from each solution while gamma decreases (the previous gain stays
   feasible in its own coordinates: monotone). The problem is bilinear, so this gamma_D
   is a local optimum, an upper bound of the true smallest gamma; gamma_D = gamma*
   again if it comes within cost_tolerance of it.
3. Fastest certified decay: among the gains with worst-case cost <= (1 + cost_tolerance)
   gamma_D (imposed at half the tolerance) and the structure, rho* = min rho of the
   certificate in the coordinates of the current gain (one LMI problem, rho a variable);
   T_b renewed from the result while a round gains more than decay_margin (at most
   MAX_ROUNDS).
4. At rho_t = min(rho* + decay_margin, (1 + rho*) / 2) the gain of smallest Frobenius norm
   in the last coordinates (unique: strictly convex).

The result is checked in floating point before it is returned: the certificate's norms
||T_b Phi_{b,d} T_b^-1||_2 <= rho_t with NumPy, the worst-case cost, the block structure,
and the spectral radius of the exact augmented model at every constant delay 0..D
(<= rho_t); a gain failing any of them is never returned (:class:`SynthesisError`).
For D = 8 the rule takes about 10 s (docs/study.md, "Delay margins and delay-certified
gains", gives the figures).

Imports rule: as the rest of :mod:`airground_formation.synthesis` (no ROS).
"""

import time
from dataclasses import dataclass, field
from typing import Callable, Dict, List, Optional, Sequence, Tuple

import numpy as np

from airground_formation.core import error_system as es
from airground_formation.errors import ConfigError, SynthesisError
from airground_formation.synthesis.gains import ControllerGains, GainsConfig
from airground_formation.synthesis.lmi import GainReport, evaluate_gains, synthesize_gains
from airground_formation.synthesis.problem import (DRONE_AXES, GROUND_BLOCKS, SynthesisProblem,
                                                   worst_case_cost)

#: Largest delay (samples) :func:`delay_margin` searches by default.
DEFAULT_MAX_DELAY = 50

#: Largest delay (samples) :func:`synthesize_delay_gains` takes: each channel's switched
#: model has up to 2 + D states and D + 1 LMIs, and the solves grow fast with D (about
#: 10 s of CPU at D = 8, a minute at 12; evaluation, :func:`analyse_delay`, has no limit).
MAX_SYNTHESIS_DELAY = 12

#: Largest number of coordinate rounds (a new T_b each) of steps 2 and 3.
MAX_ROUNDS = 6

#: Largest number of halvings of a reference block's gain (step 1).
MAX_DETUNING = 30

#: Tries of the radius of each channel's coordinates T_b (:meth:`CommonLyapunov.search`).
SEARCH_STEPS = 6

#: Tolerance of the floating-point checks of the certificate's norms.
CHECK_TOLERANCE = 1e-6


def check_delay(delay: object, name: str = "delay_steps", maximum: Optional[int] = None) -> int:
    """``delay`` as a number of samples: an integer >= 0 (and <= ``maximum``), or a
    :class:`ConfigError` naming ``name``."""
    if isinstance(delay, bool) or not isinstance(delay, (int, np.integer)):
        raise ConfigError(name, "must be an integer number of samples >= 0, got {!r}".format(
            delay))
    value = int(delay)
    if value < 0:
        raise ConfigError(name, "must be >= 0 samples, got {}".format(value))
    if maximum is not None and value > maximum:
        raise ConfigError(name, "must be <= {} samples, got {}".format(maximum, value))
    return value


# ----------------------------------------------------------------------------------------
# Constant delay: the augmented model

def delay_augmented_system(a_d: np.ndarray, b_d: np.ndarray,
                           delay: int) -> Tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(F_d, G_d, H) of the module docstring for a constant delay of ``delay`` samples:
    xi(k+1) = F_d xi(k) + G_d u(k), e(k) = H xi(k), with xi = [e; u(k-d); ...; u(k-1)]."""
    d = check_delay(delay)
    a_d = np.asarray(a_d, dtype=float)
    b_d = np.asarray(b_d, dtype=float)
    n, m = b_d.shape
    size = n + d * m
    f = np.zeros((size, size))
    g = np.zeros((size, m))
    h = np.zeros((n, size))
    h[:, :n] = np.eye(n)
    f[:n, :n] = a_d
    if d == 0:
        g[:n] = b_d
        return f, g, h
    f[:n, n:n + m] = b_d                      # the oldest held input u(k-d) acts now
    for j in range(d - 1):                   # slot j <- slot j + 1
        f[n + j * m:n + (j + 1) * m, n + (j + 1) * m:n + (j + 2) * m] = np.eye(m)
    g[n + (d - 1) * m:] = np.eye(m)          # u(k) enters the newest slot
    return f, g, h


def delay_closed_loop(a_d: np.ndarray, b_d: np.ndarray, k: np.ndarray, c: np.ndarray,
                      delay: int) -> np.ndarray:
    """A_cl(d) = F_d + G_d K C H: the closed loop at a constant input delay of d samples."""
    f, g, h = delay_augmented_system(a_d, b_d, delay)
    return f + g @ np.asarray(k, dtype=float) @ np.asarray(c, dtype=float) @ h


def delay_spectral_radius(a_d: np.ndarray, b_d: np.ndarray, k: np.ndarray, c: np.ndarray,
                          delay: int) -> float:
    """Spectral radius of :func:`delay_closed_loop`: < 1 exactly when the loop is stable
    at that constant delay."""
    return float(np.abs(np.linalg.eigvals(delay_closed_loop(a_d, b_d, k, c, delay))).max())


@dataclass(frozen=True)
class DelayMargin:
    """The constant delays a closed loop tolerates.

    ``margin_steps``: the largest D with the loop stable at every delay 0..D (None: not
    stable even without delay); ``first_unstable_steps``: margin + 1, or None when every
    delay up to ``searched_steps`` is stable (the margin is then at least that bound);
    ``spectral_radii``: the spectral radius at each delay 0, 1, ... up to the first
    unstable one (or the bound).
    """

    margin_steps: Optional[int]
    first_unstable_steps: Optional[int]
    searched_steps: int
    spectral_radii: Tuple[float, ...]


def delay_margin(a_d: np.ndarray, b_d: np.ndarray, k: np.ndarray, c: np.ndarray,
                 max_delay: int = DEFAULT_MAX_DELAY) -> DelayMargin:
    """The delay margin of u = K C e on (A_d, B_d): constant delays 0, 1, ... tried in turn
    up to the first unstable one or ``max_delay``."""
    bound = check_delay(max_delay, "max_delay")
    radii = []  # type: List[float]
    for d in range(bound + 1):
        radii.append(delay_spectral_radius(a_d, b_d, k, c, d))
        if radii[-1] >= 1.0:
            return DelayMargin(margin_steps=None if d == 0 else d - 1, first_unstable_steps=d,
                               searched_steps=bound, spectral_radii=tuple(radii))
    return DelayMargin(margin_steps=bound, first_unstable_steps=None, searched_steps=bound,
                       spectral_radii=tuple(radii))


def _gains_system(gains: ControllerGains):
    model = gains.model
    integral = gains.has_integral
    a_d, b_d = model.discrete_system(integral)
    return a_d, b_d, gains.stacked(), model.measurement_matrix(integral)


@dataclass(frozen=True)
class DelayAnalysis:
    """What a report of gains says about a delay of ``delay_steps`` samples: the spectral
    radius at each constant delay 0..D, the margin, and (synthesised gains) the rate the
    varying-delay certificate proves."""

    delay_steps: int
    dt: float
    spectral_radii: Tuple[float, ...]
    margin: DelayMargin
    certified_decay: Optional[float] = None

    @property
    def stable_at_every_delay(self) -> bool:
        """Stable at every constant delay 0..delay_steps."""
        return max(self.spectral_radii) < 1.0

    def as_dict(self) -> Dict[str, object]:
        m = self.margin
        return {"delay_steps": self.delay_steps,
                "delay_s": self.delay_steps * self.dt,
                "delay_spectral_radii": [float(r) for r in self.spectral_radii],
                "stable_at_every_delay": self.stable_at_every_delay,
                "delay_margin_steps": m.margin_steps,
                "first_unstable_delay_steps": m.first_unstable_steps,
                "delay_search_steps": m.searched_steps,
                "delay_certified_decay": self.certified_decay}


def analyse_delay(gains: ControllerGains, delay_steps: int,
                  max_delay: int = DEFAULT_MAX_DELAY,
                  certified_decay: Optional[float] = None) -> DelayAnalysis:
    """The :class:`DelayAnalysis` of any gains (with a K_I: on the augmented system of
    :mod:`airground_formation.synthesis.integral`); the margin is searched up to
    max(``max_delay``, ``delay_steps``)."""
    d = check_delay(delay_steps)
    a_d, b_d, k, c = _gains_system(gains)
    margin = delay_margin(a_d, b_d, k, c, max(check_delay(max_delay, "max_delay"), d))
    radii = list(margin.spectral_radii[:d + 1])
    radii += [delay_spectral_radius(a_d, b_d, k, c, j) for j in range(len(radii), d + 1)]
    return DelayAnalysis(delay_steps=d, dt=gains.model.dt, spectral_radii=tuple(radii),
                         margin=margin, certified_decay=certified_decay)


# ----------------------------------------------------------------------------------------
# Delay varying in [0, D]: the switched model and its certificate

def varying_delay_modes(a_d: np.ndarray, b_d: np.ndarray,
                        max_delay: int) -> List[Tuple[np.ndarray, np.ndarray, np.ndarray]]:
    """(F, G, H) of each mode d = 0..D of the switched model (module docstring):
    xi(k+1) = F xi(k) + G u(k), u(k) = K C H xi(k), xi = [e; u(k-D); ...; u(k-1)]; the
    closed loop of mode d is F + G K C H."""
    big_d = check_delay(max_delay, "max_delay")
    a_d = np.asarray(a_d, dtype=float)
    b_d = np.asarray(b_d, dtype=float)
    n, m = b_d.shape
    size = n + big_d * m
    shift = np.zeros((size, size))
    shift[:n, :n] = a_d
    for j in range(big_d - 1):
        shift[n + j * m:n + (j + 1) * m, n + (j + 1) * m:n + (j + 2) * m] = np.eye(m)
    store = np.zeros((size, m))
    if big_d:
        store[n + (big_d - 1) * m:] = np.eye(m)
    h = np.zeros((n, size))
    h[:, :n] = np.eye(n)
    modes = []
    for d in range(big_d + 1):
        f = shift.copy()
        g = store.copy()
        if d == 0:
            g[:n] += b_d
        else:
            slot = n + (big_d - d) * m
            f[:n, slot:slot + m] = b_d
        modes.append((f, g, h))
    return modes


@dataclass(frozen=True)
class Block:
    """A diagonal block of the closed loop: one channel, its error states and the input
    that acts on them and reads them."""

    name: str
    states: Tuple[int, ...]
    inputs: Tuple[int, ...]


def channel_blocks() -> Tuple[Block, ...]:
    """The six channels of the certificate, in the order of the cascade: the drone's y^F
    and x^F axes (roll, pitch; (34)), then G1's x and y channels, then G2's."""
    blocks = tuple(Block(name, tuple(states), (inp,)) for name, (inp, states) in
                   zip(("drone y^F axis", "drone x^F axis"), DRONE_AXES))
    for robot, (col, states) in zip(("G1", "G2"), GROUND_BLOCKS):
        blocks += tuple(Block("{} {} channel".format(robot, axis), (states[j],), (col + j,))
                        for j, axis in enumerate("xy"))
    return blocks


def block_structure(a_d: np.ndarray, b_d: np.ndarray,
                    kc: Optional[np.ndarray] = None) -> Tuple[Block, ...]:
    """:func:`channel_blocks`, once checked: they cover the states and inputs of the model,
    no block is driven by a later one (A_d, B_d), and, for a numeric K C, each input reads
    its own block's states only; otherwise :class:`SynthesisError`."""
    blocks = channel_blocks()
    n, m = b_d.shape
    if sorted(s for b in blocks for s in b.states) != list(range(n)) or \
            sorted(i for b in blocks for i in b.inputs) != list(range(m)):
        raise SynthesisError("delay certificate: the channels do not cover the {} states and "
                             "{} inputs of the model".format(n, m))
    for i, bi in enumerate(blocks):
        rows = list(bi.states)
        for bj in blocks[i + 1:]:
            if np.any(a_d[np.ix_(rows, list(bj.states))] != 0.0) or \
                    np.any(b_d[np.ix_(rows, list(bj.inputs))] != 0.0):
                raise SynthesisError("delay certificate: {} is driven by the later {}; the "
                                     "closed loop is not block lower triangular".format(
                                         bi.name, bj.name))
        if kc is not None:
            others = [s for s in range(n) if s not in bi.states]
            if np.any(kc[np.ix_(list(bi.inputs), others)] != 0.0):
                raise SynthesisError("delay certificate: the input of {} reads other states; "
                                     "the gain must have the per-axis structure (34) and "
                                     "diagonal K_1, K_2".format(bi.name))
    return blocks


def block_modes(a_d: np.ndarray, b_d: np.ndarray, block: Block, max_delay: int):
    """:func:`varying_delay_modes` of one block's own dynamics (A_d[S, S], B_d[S, U])."""
    s, u = list(block.states), list(block.inputs)
    return varying_delay_modes(a_d[np.ix_(s, s)], b_d[np.ix_(s, u)], max_delay)


def block_closed_loops(modes, block: Block, kc: np.ndarray) -> List[np.ndarray]:
    """The numeric closed loops F + G (K C)[U, S] H of a block's modes."""
    gain = kc[np.ix_(list(block.inputs), list(block.states))]
    return [f + g @ gain @ h for f, g, h in modes]


def certificate_norms(loops: Sequence[np.ndarray], t: np.ndarray) -> np.ndarray:
    """||T M T^-1||_2 of each closed loop M: the rate the certificate proves in T."""
    t_inv = np.linalg.inv(t)
    return np.array([np.linalg.norm(t @ m @ t_inv, 2) for m in loops])


def _solved(status: str) -> bool:
    return status in ("optimal", "optimal_inaccurate")


class CommonLyapunov:
    """The common quadratic Lyapunov function of one channel's closed loops, as one
    compiled problem with the radius a parameter: I <= P <= kappa I, M' P M <= r^2 P for
    every loop M, kappa minimised (the best conditioned P). Solved with ``prob``'s solver
    (:meth:`SynthesisProblem.solve`)."""

    def __init__(self, prob: SynthesisProblem, loops: Sequence[np.ndarray]) -> None:
        cp = prob.cp
        self.prob = prob
        self.loops = list(loops)
        n = self.loops[0].shape[0]
        self.rho2 = cp.Parameter(nonneg=True)
        kappa = cp.Variable()
        self.p = cp.Variable((n, n), symmetric=True)
        cons = [self.p >> np.eye(n), self.p << kappa * np.eye(n)]
        for m in self.loops:
            lmi = self.rho2 * self.p - m.T @ self.p @ m
            cons.append(0.5 * (lmi + lmi.T) >> 0)
        self.problem = cp.Problem(cp.Minimize(kappa), cons)
        #: the largest spectral radius of the loops, a lower bound of every radius
        self.lower_bound = max(float(np.abs(np.linalg.eigvals(m)).max()) for m in self.loops)

    def coordinates(self, rho: float) -> Optional[np.ndarray]:
        """T with T' T = P (unit largest singular value) at radius ``rho``, checked in NumPy
        (||T M T^-1|| <= rho (1 + 1e-6) for every loop), or None."""
        if rho <= self.lower_bound:
            return None
        self.rho2.value = rho * rho
        status = self.prob.solve(self.problem, "delay certificate", raise_on_failure=False)
        if not _solved(status) or self.p.value is None:
            return None
        p = 0.5 * (self.p.value + self.p.value.T)
        try:
            t = np.linalg.cholesky(p / np.linalg.eigvalsh(p).max()).T
        except np.linalg.LinAlgError:
            return None
        if np.max(certificate_norms(self.loops, t)) > rho * (1.0 + CHECK_TOLERANCE):
            return None
        return t

    def search(self, top: float, steps: int = 6) -> Tuple[float, Optional[np.ndarray]]:
        """The first radius r_j = lb + (top - lb) 2^-j, j = ``steps``, ..., 0 (lb the lower
        bound), with coordinates, and those coordinates; (inf, None) when there are none up
        to ``top``. The common Lyapunov rate is usually just above the largest spectral
        radius, so the first one or two tries succeed."""
        lo = self.lower_bound
        for j in range(steps, -1, -1):
            r = lo + (top - lo) * 0.5 ** j
            if r <= lo:
                continue
            t = self.coordinates(r)
            if t is not None:
                return r, t
        return float("inf"), None


# ----------------------------------------------------------------------------------------
# Synthesis

@dataclass
class DelaySynthesis:
    """Gains certified for a delay varying in [0, D]: their :class:`GainReport` (gamma,
    gamma* of (25)/(36) without delay, poles without delay, ``certified_decay`` = rho_t of
    the delay certificate), ``gamma_delay`` = gamma_D of step 2, the blocks and their
    coordinates T_b of the certificate, and the :class:`DelayAnalysis`."""

    report: GainReport
    analysis: DelayAnalysis
    gamma_delay: float
    coordinates: Tuple[np.ndarray, ...]
    blocks: Tuple[Block, ...]
    timings: Dict[str, float] = field(default_factory=dict)


class _DelayProblem:
    """The LMIs of steps 2-4 in fixed coordinates T_b: the variables of the structure (34)
    with diagonal K_1, K_2, the cost LMI (25) (gamma a variable when ``gamma_bound`` is
    None) and ||T_b Phi_{b,d}(K) T_b^-1|| <= rho for every block and delay (rho a variable
    when ``objective`` is "rho", a parameter otherwise). ``objective``: "gamma", "rho" or
    "norm" (the Frobenius norm of K)."""

    def __init__(self, prob: SynthesisProblem, blocks, modes, coords,
                 gamma_bound: Optional[float], objective: str) -> None:
        cp = prob.cp
        self.prob = prob
        # The structure (34) and its variables (that rule's own certificate is not used).
        x, basis, k_1, k_2, _, _, _ = prob.structured_problem(
            gamma_bound if gamma_bound is not None else 1.0)
        self.x, self.basis, self.k_1, self.k_2 = x, basis, k_1, k_2
        k_a = sum(x[n] * basis[n] for n in range(len(basis)))
        k = prob.block_gain(k_a, k_1, k_2)
        kc = k @ prob.c
        self.rho = cp.Variable() if objective == "rho" else cp.Parameter(nonneg=True)
        self.gamma = cp.Variable() if gamma_bound is None else None
        level = self.gamma if gamma_bound is None else gamma_bound / prob.scale
        cons = [prob.cost_lmi(k, level), k_1[0, 1] == 0, k_1[1, 0] == 0, k_2[0, 1] == 0,
                k_2[1, 0] == 0]
        n_states, n_inputs = prob.a_d.shape[0], prob.b_d.shape[1]
        for block, block_modes_, t in zip(blocks, modes, coords):
            gain = np.eye(n_inputs)[list(block.inputs)] @ kc @ \
                np.eye(n_states)[:, list(block.states)]
            t_inv = np.linalg.inv(t)
            eye = np.eye(t.shape[0])
            for f, g, h in block_modes_:
                mat = t @ f @ t_inv + (t @ g) @ gain @ (h @ t_inv)
                lmi = cp.bmat([[self.rho * eye, mat], [mat.T, self.rho * eye]])
                cons.append(0.5 * (lmi + lmi.T) >> 0)
        goal = {"gamma": self.gamma, "rho": self.rho, "norm": cp.sum_squares(k)}[objective]
        self.problem = cp.Problem(cp.Minimize(goal), cons)

    def solve(self, stage: str):
        """The solved gains (K_A, K_1, K_2), round-off zeroed, or None."""
        status = self.prob.solve(self.problem, stage, raise_on_failure=False)
        if not _solved(status) or self.x.value is None:
            return None
        return self.prob.gains_from(self.x, self.basis, self.k_1, self.k_2)


def _scaled_inputs(gains_, inputs: Sequence[int], factor: float):
    """(K_A, K_1, K_2) with the rows of ``inputs`` (0-1: K_A, 2-3: K_1, 4-5: K_2)
    multiplied by ``factor``."""
    mats = [np.array(m, dtype=float) for m in gains_]
    for i in inputs:
        which, row = (0, i) if i < 2 else ((1, i - 2) if i < 4 else (2, i - 4))
        mats[which][row, :] *= factor
    return tuple(mats)


def synthesize_delay_gains(config: GainsConfig, delay_steps: int,
                           progress: Optional[Callable[[str], None]] = None) -> DelaySynthesis:
    """Gains certified for an input delay varying in [0, ``delay_steps``]: the rule and the
    certificate of the module docstring. ``progress`` receives a line per stage."""
    big_d = check_delay(delay_steps, maximum=MAX_SYNTHESIS_DELAY)
    say = progress if progress is not None else (lambda line: None)
    opts = config.synthesis
    timings = {}  # type: Dict[str, float]
    t0 = time.perf_counter()
    prob = SynthesisProblem.for_config(config)
    gamma_star = prob.optimal_cost()
    timings["gamma_optimal"] = time.perf_counter() - t0
    blocks = block_structure(prob.a_d, prob.b_d)
    modes = [block_modes(prob.a_d, prob.b_d, b, big_d) for b in blocks]
    rho_a = 1.0 - opts.decay_margin        # the rate "certified for D" asks for at least

    def kc_of(gains_):
        return es.block_diag_gain(*gains_) @ prob.c

    def cost_of(gains_):
        return worst_case_cost(prob.cost, es.block_diag_gain(*gains_), prob.c)

    def search(gains_, n, top):
        """(radius, T) of channel n for numeric gains (:meth:`CommonLyapunov.search`)."""
        loops = block_closed_loops(modes[n], blocks[n], kc_of(gains_))
        return CommonLyapunov(prob, loops).search(top, SEARCH_STEPS)

    def all_coordinates(gains_, top):
        block_structure(prob.a_d, prob.b_d, kc_of(gains_))
        found = [search(gains_, n, top) for n in range(len(blocks))]
        if any(t is None for _, t in found):
            return None
        return [t for _, t in found]

    def certified(gains_, coords, r):
        kc = kc_of(gains_)
        return all(np.max(certificate_norms(block_closed_loops(m, b, kc), t)) <=
                   r + CHECK_TOLERANCE for b, m, t in zip(blocks, modes, coords))

    # Step 1: the reference gain, a channel detuned (halved) until it is certified for D.
    t1 = time.perf_counter()
    say("delay {}: reference gain (the rule without delay)".format(big_d))
    ref = synthesize_gains(config).gains
    current = (ref.k_a, np.diag(np.diag(ref.k_1)), np.diag(np.diag(ref.k_2)))
    block_structure(prob.a_d, prob.b_d, kc_of(current))
    detuned = []
    coords = []  # type: List[np.ndarray]
    for n, block in enumerate(blocks):
        factor = 1.0
        for _ in range(MAX_DETUNING):
            _, t = search(current, n, rho_a)
            if t is not None:
                break
            factor *= 0.5
            current = _scaled_inputs(current, block.inputs, 0.5)
        else:
            raise SynthesisError("delay {}: no scaled reference gain of the {} is certified "
                                 "for a delay varying in [0, {}]".format(big_d, block.name,
                                                                         big_d))
        coords.append(t)
        if factor != 1.0:
            detuned.append("{} x{:g}".format(block.name, factor))
    timings["reference"] = time.perf_counter() - t1
    if detuned:
        say("delay {}: reference detuned: {}".format(big_d, ", ".join(detuned)))

    # Step 2: the smallest gamma, gamma_D.
    t1 = time.perf_counter()
    accept = gamma_star * (1.0 + opts.cost_tolerance)
    gamma_delay = cost_of(current)
    for n_round in range(MAX_ROUNDS if gamma_delay > accept else 0):
        if n_round:
            coords = all_coordinates(current, rho_a)
            if coords is None:
                break
        step = _DelayProblem(prob, blocks, modes, coords, None, "gamma")
        step.rho.value = rho_a
        cand = step.solve("delay: smallest gamma")
        if cand is None or not certified(cand, coords, rho_a) or cost_of(cand) >= gamma_delay:
            break
        improved = cost_of(cand) < gamma_delay - 0.5 * opts.cost_tolerance * gamma_star
        current, gamma_delay = cand, cost_of(cand)
        coords = None
        say("delay {}: smallest gamma, round {}: {:.6f} (gamma* {:.6f})".format(
            big_d, n_round + 1, gamma_delay, gamma_star))
        if gamma_delay <= accept or not improved:
            break
    if gamma_delay <= accept:
        gamma_delay = gamma_star
    timings["smallest_gamma"] = time.perf_counter() - t1

    # Step 3: the fastest certified decay among gains within the cost tolerance.
    t1 = time.perf_counter()
    impose = gamma_delay * (1.0 + 0.5 * opts.cost_tolerance)
    accept = gamma_delay * (1.0 + opts.cost_tolerance)
    best_hi, best_coords, top = None, None, rho_a   # type: Optional[float], Optional[List], float
    for n_round in range(MAX_ROUNDS):
        if coords is None:
            coords = all_coordinates(current, top)
            if coords is None:
                break
        start = max(float(np.max(certificate_norms(block_closed_loops(m, b, kc_of(current)),
                                                     t))) for b, m, t in zip(blocks, modes,
                                                                              coords))
        step = _DelayProblem(prob, blocks, modes, coords, impose, "rho")
        cand = step.solve("delay: fastest decay")
        if cand is None or cost_of(cand) > accept:
            break
        hi = max(float(np.max(certificate_norms(block_closed_loops(m, b, kc_of(cand)), t)))
                 for b, m, t in zip(blocks, modes, coords))
        if hi > max(start, top) + CHECK_TOLERANCE:
            break
        say("delay {}: fastest certified decay, round {}: rho = {:.6f} (from {:.6f})".format(
            big_d, n_round + 1, hi, start))
        best_hi, best_coords, current = hi, coords, cand
        coords = None
        if start - hi <= opts.decay_margin:
            break
        top = hi
    timings["decay"] = time.perf_counter() - t1
    if best_hi is None or best_coords is None:
        raise SynthesisError(
            "delay {}: no gain with the structure (34) and a worst-case cost within {:g} of "
            "gamma_D = {:.6g} is certified stable for a delay varying in [0, {}]".format(
                big_d, opts.cost_tolerance, gamma_delay, big_d))

    # Step 4: the smallest gain at rho_t.
    t1 = time.perf_counter()
    rho_t = min(best_hi + opts.decay_margin, 0.5 * (1.0 + best_hi))
    step = _DelayProblem(prob, blocks, modes, best_coords, impose, "norm")
    step.rho.value = rho_t
    chosen = step.solve("delay: smallest gain")
    if chosen is None or cost_of(chosen) > accept or not certified(chosen, best_coords, rho_t):
        raise SynthesisError("delay {}: smallest gain at decay {:.6f}: solver {} found no "
                             "certified gain".format(big_d, rho_t, opts.solver))
    timings["smallest_gain"] = time.perf_counter() - t1
    gains = ControllerGains(model=config.model, k_a=chosen[0], k_1=chosen[1], k_2=chosen[2],
                            source="synthesised, delay {}".format(big_d))
    report = evaluate_gains(config, gains, gamma_optimal=gamma_star)
    report.certified_decay = rho_t
    timings["total"] = time.perf_counter() - t0
    report.timings = timings
    analysis = analyse_delay(gains, big_d, certified_decay=rho_t)
    # Floating-point checks (module docstring).
    if not analysis.stable_at_every_delay or \
            max(analysis.spectral_radii) > rho_t + CHECK_TOLERANCE:
        raise SynthesisError("delay {}: the chosen gain's spectral radius at a constant delay "
                             "is {:.6f}, above its certificate {:.6f}".format(
                                 big_d, max(analysis.spectral_radii), rho_t))
    if report.gamma > accept * (1.0 + 1e-3 * opts.cost_tolerance):
        raise SynthesisError("delay {}: the chosen gain's worst-case cost {:.6g} is above "
                             "gamma_D = {:.6g} (tolerance {:g})".format(
                                 big_d, report.gamma, gamma_delay, opts.cost_tolerance))
    return DelaySynthesis(report=report, analysis=analysis, gamma_delay=gamma_delay,
                          coordinates=tuple(best_coords), blocks=blocks, timings=timings)
