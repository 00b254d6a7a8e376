"""The offline study of Section 4: the fleet in closed loop, one run or a batch.

Modelling choices follow design.md section 3, so that results compare across
tools: plant and controller share the step dt; explicit Euler with a
zero-order hold on the inputs; the drone model (5) from rest (or the full
model (3)-(4) on request); unicycles (1) driven through the FL inverse and
clipping; APF between points R; the collision test on the centres of rotation;
the disturbance d(k) of (15) added to u before the FL inverse, from one seeded
generator per run.

Beyond the paper, all off by default: per-agent start delays (a controller outputs zero
until its delay has passed, as a node starting late would), the collision guard of
:mod:`airground_formation.core.guard` on each robot's command after the paper's law, a
constant disturbance on the drone (an attitude trim bias added to the attitude it flies,
a steady wind acceleration; the scenario's ``drone_bias``, ``drone_wind``), and the
drone's integral action (gains with a K_I: the PI law of
:func:`airground_formation.core.control.drone_attitude_pi`, whose anti-windup acts on the
tilt limit of the inner loop, ``PhysicalParams.tilt_limit``; the paper's PD law is not
clipped, as model (5) is not), and an input delay of D samples on each agent's command
(``SimulationSetup.command_delay``; the plant receives the command sent D steps earlier,
zero before: the augmented model of :mod:`airground_formation.synthesis.delay`, as a
command link of D dt seconds delays it).

The per-step loop (:func:`_run_kernel`) calls the same control-law functions
the controller nodes call (:mod:`airground_formation.core.control`); with numba
installed, :func:`simulate` compiles it together with them on its first call
(:func:`airground_formation.core.compiled.jit`), otherwise it runs as Python.
Batches are processed in chunks of runs, so memory does not grow with the
number of runs when trajectories are not asked for.
"""

import math
from dataclasses import dataclass
from typing import Callable, List, Optional, Sequence, Tuple

import numpy as np

from airground_formation.core import avoidance, compiled, control, guard, models
from airground_formation.core.compiled import elementwise
from airground_formation.core.control import FormationTarget, GroundLimits
from airground_formation.errors import ConfigError
from airground_formation.study.noise import PER_STEP, NoiseReading, check_reading, noise_sequence
from airground_formation.study.results import RunResult, summarize_series
from airground_formation.study.scenario import Scenario
from airground_formation.synthesis.gains import ControllerGains, load_controller_gains

MODES = ("ideal", "no_apf", "disturbed")

#: The agents of a command delay, in the kernel's order.
AGENTS = ("drone", "g1", "g2")

#: Largest command delay (samples) a run takes: 2000 s at dt = 0.02 s, far beyond any run.
MAX_COMMAND_DELAY = 100000

#: Columns of a trajectory array (one row per sample).
TRAJECTORY_COLUMNS = ("drone_x", "drone_y", "drone_vx", "drone_vy",
                      "g1_x", "g1_y", "g1_theta", "g2_x", "g2_y", "g2_theta",
                      "phi", "theta", "g1_v", "g1_omega", "g2_v", "g2_omega")

#: The six errors of (33), in its order: columns of an error series.
ERROR_COLUMNS = ("e_ax", "e_ay", "e_da1x", "e_da1y", "e_d12x", "e_d12y")


@dataclass(frozen=True)
class PhysicalParams:
    """Constants of Section 4 and of the AR.Drone 2.0 (SI units)."""

    d_safe: float = 0.13            # m, Fig. 5: collision when centres are within 2 d_Safe
    drone_mass: float = 0.42        # kg, AR.Drone 2.0 with the indoor hull
    disturbance_variance: float = 0.1   # Sigma = 0.1 I_6 of Section 4
    tilt_limit: float = 0.35        # rad, the inner loop's limit (the stub's); PI law only


@dataclass(frozen=True)
class GuardParams:
    """Constants of the collision guard (:mod:`airground_formation.core.guard`)."""

    gain: float = guard.DEFAULT_GAIN                # 1/s, gamma of the barrier condition
    projection: float = 0.0                         # m, l: 0 = on the centres directly
    omega_weight: Optional[float] = None            # m^2; None: R^2 (the change at R)
    priority_margin: float = guard.PRIORITY_MARGIN  # m, G2 keeps it beyond G1's limit
    clearance: float = guard.CLEARANCE              # m, added to every limit


@dataclass(frozen=True)
class SimulationSetup:
    """Everything a run needs besides its seed."""

    scenario: Scenario
    gains: ControllerGains
    mode: str = "ideal"
    limits: GroundLimits = GroundLimits()
    params: PhysicalParams = PhysicalParams()
    full_drone_model: bool = False
    guard: GuardParams = GuardParams()
    noise_reading: NoiseReading = PER_STEP   # how d(k) of (15) is made (study/noise.py)
    # samples by which each agent's command reaches its plant (drone, g1, g2); beyond the
    # paper (its loop has none): the input delay of synthesis/delay.py
    command_delay: Tuple[int, int, int] = (0, 0, 0)
    # the time constant (s) of the drone's inner attitude loop as a first-order lag; beyond
    # the paper (its plant tracks the attitude at once, 0): study/testbed.py
    attitude_tau: float = 0.0
    # the mocap's position noise (m, standard deviation of each coordinate of each body);
    # beyond the paper (0: the true positions): study/testbed.py
    mocap_noise: float = 0.0

    def __post_init__(self) -> None:
        if self.mode not in MODES:
            raise ConfigError("mode", "must be one of {}, got {!r}".format(", ".join(MODES),
                                                                         self.mode))
        check_reading(self.noise_reading, self.dt)
        check_command_delay(self.command_delay)
        if not (math.isfinite(self.attitude_tau) and 0.0 <= self.attitude_tau <= 2.0):
            raise ConfigError("attitude_tau", "must be in 0..2 s, got {!r}".format(
                self.attitude_tau))
        if not (math.isfinite(self.mocap_noise) and 0.0 <= self.mocap_noise <= 0.1):
            raise ConfigError("mocap_noise", "must be in 0..0.1 m, got {!r}".format(
                self.mocap_noise))
        if self.scenario.guard and self.link_clearance > 0:
            # the guard's limits grow with the link's delay, and the tightest shape with them
            avoidance.check_formation(
                avoidance.formation_pairs(self.scenario.target[4:6]), self.params.d_safe,
                self.limits.r, self.scenario.source, link_clearance=self.link_clearance)

    @property
    def dt(self) -> float:
        return self.gains.model.dt

    @property
    def tilt_limit(self) -> float:
        """The clip of the drone's law: the inner loop's limit with integral action (its
        anti-windup needs it), none (inf) for the paper's law (24)."""
        return self.params.tilt_limit if self.gains.has_integral else math.inf

    @property
    def link_clearance(self) -> float:
        """What the guard adds to its limits for the robots' command delay (m,
        core/guard.py:delay_clearance; 0 without one)."""
        return guard.delay_clearance(self.limits.v_max,
                                     max(self.command_delay[1:]) * self.gains.model.dt)

    @property
    def n_steps(self) -> int:
        return int(round(self.scenario.duration / self.dt))


def check_command_delay(delay: Sequence[int], key: str = "command_delay") -> Tuple[int, ...]:
    """``delay`` as (drone, g1, g2) samples, each a whole number in 0..MAX_COMMAND_DELAY;
    otherwise a ConfigError naming ``key``."""
    try:
        items = tuple(delay)
    except TypeError:
        items = ()
    if len(items) != len(AGENTS):
        raise ConfigError(key, "must give {} delays ({}), got {!r}".format(
            len(AGENTS), ", ".join(AGENTS), delay))
    out = []
    for agent, value in zip(AGENTS, items):
        if isinstance(value, bool) or not isinstance(value, (int, np.integer)) \
                or not 0 <= value <= MAX_COMMAND_DELAY:
            raise ConfigError(key, "{}: must be a whole number of samples in 0..{}, got "
                              "{!r}".format(agent, MAX_COMMAND_DELAY, value))
        out.append(int(value))
    return tuple(out)


def make_setup(scenario: Scenario, mode: str = "ideal", gains_path: Optional[str] = None,
               disturbance_variance: Optional[float] = None) -> SimulationSetup:
    """A setup from a scenario, with its gains file (or ``gains_path``) and a mode."""
    gains = load_controller_gains(gains_path or scenario.gains_path)
    params = PhysicalParams()
    if disturbance_variance is not None:
        if not (math.isfinite(disturbance_variance) and disturbance_variance >= 0):
            raise ConfigError("disturbance_variance", "must be finite and >= 0, got {!r}".format(
                disturbance_variance))
        params = PhysicalParams(disturbance_variance=disturbance_variance)
    limits = GroundLimits(r=gains.model.r, d_rep=5.0 * gains.model.r)
    avoidance.check_formation(avoidance.formation_pairs(scenario.target[4:6]), params.d_safe,
                              gains.model.r, scenario.source)
    return SimulationSetup(scenario=scenario, gains=gains, mode=mode, limits=limits, params=params)


@elementwise
def _run_kernel(x0, noise, n_steps, dt, g, feedback, integral_feedback, tilt_limit,
                drone_disturbance, k_1, k_2, targets, limits, obs_x, obs_y,
                apf_enabled, halt_on_collision, collision_distance, full_drone, drone_mass,
                delay_steps, guard_enabled, guard_params, safe_avoidance, safe_params,
                command_delay, mocap_noise, errors_out, d12_out, traj_out, guard_out):
    """Step the fleet for each run of the batch; see the module docstring.

    x0[n] = (drone x, y, vx, vy, g1 x, y, theta, g2 x, y, theta), world frame.
    noise: [N, n_steps, 6] input disturbances, or [N, 0, 6] for none.
    feedback, integral_feedback, tilt_limit: the drone's PI law (zero integral_feedback
    and tilt_limit inf: the paper's (24)); drone_disturbance = (roll bias, pitch bias (rad,
    added to the attitude flown), wind x, wind y (m/s^2, world frame), the inner attitude
    loop's lag factor beta = exp(-dt / tau) (0: none, the paper's attitude tracked at once;
    beyond the paper, study/testbed.py)): the attitude flown follows the one the plant
    receives as a first-order lag, phi_f(k) = beta phi_f(k - 1) + (1 - beta) phi(k) (the
    step response of 1 / (tau s + 1) sampled at dt).
    targets[n]: the six numbers of :class:`FormationTarget` of run n.
    delay_steps[n] = (drone, g1, g2): an agent's controller outputs zero before that step.
    guard_params = (gain, projection, omega_weight, G1-G2 limit, G2's priority margin,
    obstacle limit) for :func:`airground_formation.core.guard.guard_command`.
    safe_avoidance: the ``safe`` mode of :mod:`airground_formation.core.avoidance` (no
    repulsion between the robots, the circulation, the reciprocal guard; needs
    guard_enabled); safe_params = (circulation band, the share of the G1-G2 barrier each
    robot keeps in the reciprocal guard).
    command_delay[n] = (drone, g1, g2): an input delay in samples on each agent's command
    (beyond the paper): the plant receives at step k the command sent at step k - D, zero
    for k < D (the augmented model of :mod:`airground_formation.synthesis.delay`); the
    command sent is the controller's, after the guard; a halt acts on the plant at once.
    All zeros: the command of the step, as without a delay (the same numbers).
    mocap_noise: [N, n_steps + 1, 6] noise on the positions the controllers, their guards
    and the errors see (drone x, y, G1 x, y, G2 x, y; the testbed model's mocap, beyond
    the paper), or [N, 0, 6] for none (the true positions); the plant and the collision
    test use the true ones.
    errors_out: [N, n_steps + 1, 6]; d12_out: [N, n_steps + 1]; traj_out:
    [N or 0, n_steps + 1, 16] (columns TRAJECTORY_COLUMNS); guard_out[n] = (steps at
    which a guard changed a command, steps at which a guard found no safe command).
    """
    n_runs = x0.shape[0]
    noisy = noise.shape[1] > 0
    measured = mocap_noise.shape[1] > 0
    record = traj_out.shape[0] > 0
    r = limits.r
    n_obs = obs_x.shape[0]
    # The bodies each robot's guard sees: the other robot first, then the obstacles.
    others_x = np.zeros(n_obs + 1)
    others_y = np.zeros(n_obs + 1)
    others_vx = np.zeros(n_obs + 1)
    others_vy = np.zeros(n_obs + 1)
    others_heading = np.zeros(n_obs + 1)
    speed_1 = np.zeros(n_obs + 1)        # G1 takes G2's estimated velocity
    speed_2 = np.zeros(n_obs + 1)        # G2 takes any command G1 may give: |v| <= v_max
    speed_2[0] = limits.v_max
    others_limit = np.zeros(n_obs + 1)
    margins_1 = np.zeros(n_obs + 1)      # G1 yields to G2 only as a last resort
    margins_2 = np.zeros(n_obs + 1)      # G2 yields first: it keeps a margin beyond G1
    others_limit[0] = guard_params[3]
    margins_2[0] = guard_params[4]
    share = np.ones(n_obs + 1)           # each robot keeps the whole of each barrier ...
    if safe_avoidance:
        # ... but in the reciprocal guard, half of the pair's (the excess of the other's
        # approach beyond its own half too); no worst case over G1's commands, no margin
        share[0] = safe_params[1]
        speed_2[0] = 0.0
        margins_2[0] = 0.0
    for j in range(n_obs):
        others_x[j + 1] = obs_x[j]
        others_y[j + 1] = obs_y[j]
        others_limit[j + 1] = guard_params[5]
    # the circulation's room between the other robot and each obstacle (core/avoidance.py)
    obs_room = guard_params[3] + others_limit[1:]
    # The commands in flight: a ring of the last n_ring sent (phi, theta, v1, w1, v2, w2).
    n_ring = 1
    for n in range(n_runs):
        for a in range(3):
            if command_delay[n, a] + 1 > n_ring:
                n_ring = command_delay[n, a] + 1
    sent = np.zeros((n_ring, 6))
    for n in range(n_runs):
        sent[:, :] = 0.0
        target = FormationTarget(targets[n, 0], targets[n, 1], targets[n, 2], targets[n, 3],
                                 targets[n, 4], targets[n, 5])
        ax, ay, avx, avy = x0[n, 0], x0[n, 1], x0[n, 2], x0[n, 3]
        x1, y1, th1 = x0[n, 4], x0[n, 5], x0[n, 6]
        x2, y2, th2 = x0[n, 7], x0[n, 8], x0[n, 9]
        # Previous centres as measured, for the velocity estimates the guards use (at rest
        # before t=0)
        px1, py1, px2, py2 = x1, y1, x2, y2
        halted = False
        i_ax, i_ay = 0.0, 0.0   # the drone's integrals, from its start
        lag_phi, lag_theta = 0.0, 0.0   # the attitude flown, with the inner loop's lag
        guard_out[n, 0] = 0
        guard_out[n, 1] = 0
        for k in range(n_steps + 1):
            # Measurements and the six errors of (33) at sample k: the positions as the
            # mocap gives them (with its noise in the testbed model; the true ones else)
            max_, may_, mx1, my1, mx2, my2 = ax, ay, x1, y1, x2, y2
            if measured:
                max_ = max_ + mocap_noise[n, k, 0]
                may_ = may_ + mocap_noise[n, k, 1]
                mx1 = mx1 + mocap_noise[n, k, 2]
                my1 = my1 + mocap_noise[n, k, 3]
                mx2 = mx2 + mocap_noise[n, k, 4]
                my2 = my2 + mocap_noise[n, k, 5]
            r1x, r1y = models.point_ahead(mx1, my1, th1, r)
            r2x, r2y = models.point_ahead(mx2, my2, th2, r)
            e_ax, de_ax, e_ay, de_ay = control.drone_errors(max_, may_, avx, avy, target)
            e_1x, e_1y = control.g1_errors(r1x, r1y, max_, may_, target)
            e_2x, e_2y = control.g2_errors(r2x, r2y, r1x, r1y, target)
            errors_out[n, k, 0] = e_ax
            errors_out[n, k, 1] = e_ay
            errors_out[n, k, 2] = e_1x
            errors_out[n, k, 3] = e_1y
            errors_out[n, k, 4] = e_2x
            errors_out[n, k, 5] = e_2y
            d12 = math.hypot(x2 - x1, y2 - y1)
            d12_out[n, k] = d12
            if halt_on_collision and d12 <= collision_distance:
                halted = True
            # Controls (24) with APF (28), FL inverse (2) and clipping.
            d = noise[n, min(k, n_steps - 1)] if noisy else np.zeros(6)
            phi, theta, sat_phi, sat_theta = control.drone_attitude_pi(
                e_ax, de_ax, e_ay, de_ay, i_ax, i_ay, feedback, integral_feedback, tilt_limit)
            if k >= delay_steps[n, 0]:
                i_ax, i_ay = control.drone_integral_step(i_ax, i_ay, e_ax, e_ay, sat_phi,
                                                         sat_theta, dt)
            phi = phi + d[0]
            theta = theta + d[1]
            if safe_avoidance:
                v1, w1, _, _ = control.safe_ground_command(
                    th1, mx1, my1, r1x, r1y, e_1x, e_1y, k_1, obs_x, obs_y, obs_room, mx2, my2,
                    limits, dt, apf_enabled, d[2], d[3], guard_params[3], safe_params[0])
                v2, w2, _, _ = control.safe_ground_command(
                    th2, mx2, my2, r2x, r2y, e_2x, e_2y, k_2, obs_x, obs_y, obs_room, mx1, my1,
                    limits, dt, apf_enabled, d[4], d[5], guard_params[3], safe_params[0])
            else:
                v1, w1, _, _ = control.g1_command(th1, r1x, r1y, max_, may_, target, k_1, obs_x,
                                                  obs_y, limits, dt, apf_enabled, d[2], d[3])
                v2, w2, _, _ = control.g2_command(th2, r2x, r2y, r1x, r1y, target, k_2, obs_x,
                                                  obs_y, limits, dt, apf_enabled, d[4], d[5])
            # A controller that has not started yet outputs zero (a node starting late).
            if k < delay_steps[n, 0]:
                phi, theta = 0.0, 0.0
            started_1 = k >= delay_steps[n, 1]
            started_2 = k >= delay_steps[n, 2]
            if not started_1:
                v1, w1 = 0.0, 0.0
            if not started_2:
                v2, w2 = 0.0, 0.0
            if guard_enabled:
                # Each robot's guard (core/guard.py): the other's centre as the mocap gives
                # it, its velocity estimated from the last two samples and its heading; the
                # obstacles at rest. Paper mode: G1 takes G2 at its estimate, G2 takes G1 at
                # its worst case (any |v| <= v_max along G1's heading) and keeps the priority
                # margin. Safe mode (core/avoidance.py:guarded_command): each keeps its share
                # of the pair's barrier and the other's excess, no worst case, no margin.
                changed = False
                stuck = False
                if started_1:
                    others_x[0], others_y[0] = mx2, my2
                    others_vx[0], others_vy[0] = (mx2 - px2) / dt, (my2 - py2) / dt
                    others_heading[0] = th2
                    v1, w1, act, ok = avoidance.guarded_command(
                        safe_avoidance, mx1, my1, th1, v1, w1, others_x, others_y,
                        others_vx, others_vy, others_heading, speed_1, others_limit,
                        margins_1, share, limits.v_max, limits.omega_max, dt, guard_params[0],
                        guard_params[1], guard_params[2])
                    changed = changed or act
                    stuck = stuck or not ok
                if started_2:
                    others_x[0], others_y[0] = mx1, my1
                    others_vx[0], others_vy[0] = (mx1 - px1) / dt, (my1 - py1) / dt
                    others_heading[0] = th1
                    v2, w2, act, ok = avoidance.guarded_command(
                        safe_avoidance, mx2, my2, th2, v2, w2, others_x, others_y,
                        others_vx, others_vy, others_heading, speed_2, others_limit,
                        margins_2, share, limits.v_max, limits.omega_max, dt, guard_params[0],
                        guard_params[1], guard_params[2])
                    changed = changed or act
                    stuck = stuck or not ok
                if changed:
                    guard_out[n, 0] += 1
                if stuck:
                    guard_out[n, 1] += 1
            if halted:
                v1, w1, v2, w2 = 0.0, 0.0, 0.0, 0.0
            # The commands the plant receives: those sent command_delay steps ago (zero
            # before the first arrives), the robots' stopped at once by a halt.
            slot = k % n_ring
            sent[slot, 0], sent[slot, 1] = phi, theta
            sent[slot, 2], sent[slot, 3] = v1, w1
            sent[slot, 4], sent[slot, 5] = v2, w2
            a_phi, a_theta = phi, theta
            a_v1, a_w1, a_v2, a_w2 = v1, w1, v2, w2
            if command_delay[n, 0] > 0:
                a_phi, a_theta = 0.0, 0.0
                if k >= command_delay[n, 0]:
                    old = (k - command_delay[n, 0]) % n_ring
                    a_phi, a_theta = sent[old, 0], sent[old, 1]
            if command_delay[n, 1] > 0:
                a_v1, a_w1 = 0.0, 0.0
                if k >= command_delay[n, 1] and not halted:
                    old = (k - command_delay[n, 1]) % n_ring
                    a_v1, a_w1 = sent[old, 2], sent[old, 3]
            if command_delay[n, 2] > 0:
                a_v2, a_w2 = 0.0, 0.0
                if k >= command_delay[n, 2] and not halted:
                    old = (k - command_delay[n, 2]) % n_ring
                    a_v2, a_w2 = sent[old, 4], sent[old, 5]
            if record:
                row = traj_out[n, k]
                row[0], row[1], row[2], row[3] = ax, ay, avx, avy
                row[4], row[5], row[6] = x1, y1, th1
                row[7], row[8], row[9] = x2, y2, th2
                row[10], row[11] = phi, theta
                row[12], row[13], row[14], row[15] = v1, w1, v2, w2
            if k == n_steps:
                break
            # Plant: explicit Euler with the inputs held over the step.
            if drone_disturbance[4] > 0.0:       # the inner loop's lag (testbed model)
                beta = drone_disturbance[4]
                lag_phi = beta * lag_phi + (1.0 - beta) * a_phi
                lag_theta = beta * lag_theta + (1.0 - beta) * a_theta
                a_phi, a_theta = lag_phi, lag_theta
            phi_f = a_phi + drone_disturbance[0]    # the attitude flown: trim bias
            theta_f = a_theta + drone_disturbance[1]
            if full_drone:
                thrust = models.z_controller_thrust(phi_f, theta_f, 0.0, drone_mass, g)
                acc_xf, acc_yf, _ = models.drone_acceleration_full(phi_f, theta_f, thrust,
                                                                   drone_mass, g)
            else:
                acc_xf, acc_yf = models.drone_acceleration_small_angle(phi_f, theta_f, g)
            acc_x, acc_y = models.flair_to_world(acc_xf, acc_yf)
            acc_x = acc_x + drone_disturbance[2]    # steady wind
            acc_y = acc_y + drone_disturbance[3]
            ax, ay = ax + dt * avx, ay + dt * avy
            avx, avy = avx + dt * acc_x, avy + dt * acc_y
            px1, py1, px2, py2 = mx1, my1, mx2, my2
            x1, y1, th1 = models.unicycle_step(x1, y1, th1, a_v1, a_w1, dt)
            x2, y2, th2 = models.unicycle_step(x2, y2, th2, a_v2, a_w2, dt)


def initial_state(scenario: Scenario) -> np.ndarray:
    """x0 of the kernel for a scenario: the drone at rest (design.md section 3)."""
    return np.array([scenario.drone_start[0], scenario.drone_start[1], 0.0, 0.0]
                    + list(scenario.g1_start) + list(scenario.g2_start), dtype=float)


def disturbance(seed: int, n_steps: int, variance: float) -> np.ndarray:
    """d(k) ~ N(0, variance I_6) for one run, from its own seeded generator."""
    rng = np.random.default_rng(seed)
    return rng.normal(0.0, math.sqrt(variance), size=(n_steps, 6))


def mocap_noise_sequence(seed: Optional[int], n_steps: int, sigma: float) -> np.ndarray:
    """[n_steps + 1, 6] position noise of the mocap (m, each component N(0, sigma^2)) for
    the run of ``seed`` (None: 0), a stream of its own beside the input disturbance's."""
    rng = np.random.default_rng(np.random.SeedSequence([0 if seed is None else seed, 1]))
    return rng.normal(0.0, sigma, size=(n_steps + 1, 6))


def delay_steps(delays, dt: float) -> np.ndarray:
    """Start delays (s) as the first step at which each controller runs: ceil(delay / dt)."""
    arr = np.asarray(delays, dtype=float)
    return np.ceil(arr / dt - 1e-9).astype(np.int64).clip(min=0)


def guard_parameters(setup: SimulationSetup) -> np.ndarray:
    """The kernel's ``guard_params`` (see :func:`_run_kernel`)."""
    gp = setup.guard
    weight = setup.limits.r ** 2 if gp.omega_weight is None else gp.omega_weight
    d_safe = setup.params.d_safe
    clearance = gp.clearance + setup.link_clearance   # the link's delay: beyond the paper
    return np.array([gp.gain, gp.projection, weight, 2.0 * d_safe + clearance,
                     gp.priority_margin, setup.scenario.obstacle_radius + d_safe + clearance],
                    dtype=float)


def simulate(setup: SimulationSetup, seeds: Optional[List[Optional[int]]] = None,
             keep_series: bool = False, chunk: int = 64,
             progress: Optional[Callable[[int, int], None]] = None,
             kernel=None, initial_states: Optional[np.ndarray] = None,
             targets: Optional[np.ndarray] = None,
             start_delays: Optional[np.ndarray] = None) -> List[RunResult]:
    """Run the scenario once per seed (``[None]``: one run; seeds matter only when disturbed).

    ``keep_series`` keeps the time series and trajectories of every run
    (memory grows with the number of runs); without it only the summaries are
    kept and the batch is processed ``chunk`` runs at a time. ``kernel``
    replaces the stepping loop (the benchmark passes the plain-Python one).

    The start delays and the guard are the scenario's (``start_delay``, ``guard``).
    A batch may vary the runs: ``initial_states`` [N, 10] (as :func:`initial_state`),
    ``targets`` [N, 6] (the fields of :class:`FormationTarget`) and ``start_delays``
    [N, 3] (s: drone, g1, g2), one row per seed, replace the scenario's. The command delay
    (``setup.command_delay``) is the same for every run of the batch.
    """
    seeds = [None] if seeds is None else list(seeds)
    n_steps = setup.n_steps
    if n_steps < 1:
        raise ConfigError("duration", "shorter than one step of {} s".format(setup.dt))
    dt = setup.dt
    disturbed = setup.mode == "disturbed" and setup.params.disturbance_variance > 0
    if disturbed and any(s is None for s in seeds):
        raise ConfigError("seed", "a disturbed run needs a seed")
    sc = setup.scenario
    n_runs = len(seeds)

    def per_run(given, default, width, name):
        if given is None:
            return np.tile(np.asarray(default, dtype=float), (n_runs, 1))
        arr = np.asarray(given, dtype=float)
        if arr.shape != (n_runs, width):
            raise ValueError("{} must be [{}, {}], got {}".format(name, n_runs, width, arr.shape))
        return arr
    all_x0 = per_run(initial_states, initial_state(sc), 10, "initial_states")
    all_targets = per_run(targets, tuple(sc.target), 6, "targets")
    # every target against the feasible spacing where the guard needs it (the scenario's own
    # target: make_setup, and SimulationSetup with the link's delay)
    if sc.avoidance == "safe" or (sc.guard and setup.link_clearance > 0):
        for row in all_targets:
            avoidance.check_formation(avoidance.formation_pairs(row[4:6]),
                                      setup.params.d_safe, setup.limits.r, sc.source,
                                      link_clearance=setup.link_clearance)
    all_delays = delay_steps(per_run(start_delays, sc.start_delay, 3, "start_delays"), dt)
    obs_x, obs_y = control.obstacle_arrays(sc.obstacles)
    feedback = control.drone_feedback_matrix(setup.gains)
    integral_feedback = control.drone_integral_matrix(setup.gains)
    lag = math.exp(-dt / setup.attitude_tau) if setup.attitude_tau > 0 else 0.0
    drone_disturbance = np.array(tuple(sc.drone_bias) + tuple(sc.drone_wind) + (lag,),
                                 dtype=float)
    k_1 = np.ascontiguousarray(setup.gains.k_1)
    k_2 = np.ascontiguousarray(setup.gains.k_2)
    times = np.arange(n_steps + 1) * dt
    collision_distance = 2.0 * setup.params.d_safe
    guard_params = guard_parameters(setup)
    safe = sc.avoidance == "safe"
    safe_params = np.array([avoidance.CIRCULATION_BAND, avoidance.RECIPROCAL_SHARE],
                           dtype=float)
    command_delay = np.ascontiguousarray(
        np.tile(np.asarray(setup.command_delay, dtype=np.int64), (n_runs, 1)))
    run = kernel or compiled.jit(_run_kernel)
    results = []  # type: List[RunResult]
    for start in range(0, n_runs, chunk):
        part = seeds[start:start + chunk]
        m = len(part)
        x0 = np.ascontiguousarray(all_x0[start:start + m])
        tg = np.ascontiguousarray(all_targets[start:start + m])
        dl = np.ascontiguousarray(all_delays[start:start + m])
        cd = np.ascontiguousarray(command_delay[start:start + m])
        if disturbed:
            noise = np.stack([noise_sequence(s, n_steps, dt, setup.params.disturbance_variance,
                                             setup.noise_reading) for s in part])
        else:
            noise = np.zeros((m, 0, 6))
        if setup.mocap_noise > 0:   # per run, from its seed (0 for an ideal run)
            mocap = np.stack([mocap_noise_sequence(s, n_steps, setup.mocap_noise) for s in part])
        else:
            mocap = np.zeros((m, 0, 6))
        errors = np.empty((m, n_steps + 1, 6))
        d12 = np.empty((m, n_steps + 1))
        traj = np.empty((m if keep_series else 0, n_steps + 1, len(TRAJECTORY_COLUMNS)))
        guard_counts = np.zeros((m, 2), dtype=np.int64)
        run(x0, noise, n_steps, dt, setup.gains.model.g, feedback, integral_feedback,
            setup.tilt_limit, drone_disturbance, k_1, k_2, tg,
            setup.limits, obs_x, obs_y, setup.mode != "no_apf", setup.mode == "no_apf",
            collision_distance, setup.full_drone_model, setup.params.drone_mass,
            dl, sc.guard or safe, guard_params, safe, safe_params, cd, mocap, errors, d12,
            traj, guard_counts)
        chunk_results = summarize_series(times, errors, d12, sc.epsilon, collision_distance, part)
        for n, res in enumerate(chunk_results):
            if sc.guard or safe:
                res.guard_active_s = float(guard_counts[n, 0] * dt)
                res.guard_infeasible_s = float(guard_counts[n, 1] * dt)
            if keep_series:
                res.times, res.errors, res.center_distance_12 = times, errors[n], d12[n]
                res.trajectory = traj[n]
        results.extend(chunk_results)
        if progress is not None:
            progress(start + m, n_runs)
    return results


def plain_python_kernel(compiled_callees: bool = False):
    """The stepping loop as plain Python over the same library functions (benchmarks);
    with ``compiled_callees``, over their numba-compiled copies (plain ones without numba)."""
    if compiled_callees:
        return compiled.with_compiled_callees(_run_kernel)
    return _run_kernel
