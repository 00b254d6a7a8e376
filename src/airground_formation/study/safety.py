"""Offline Monte Carlo of the collision guard (docs/safety.md).

Randomised cases on the arena of the paper's simulation scenarios: start poses, headings,
formations and start delays drawn from one seeded generator; each case is run with the
guard off and on, noise-free and disturbed, by the batch machinery of
:mod:`airground_formation.study.simulation` (per-run initial states, targets and delays).
"""

import math
import multiprocessing
import time
from dataclasses import dataclass, replace
from typing import Callable, Dict, List, Optional, Tuple

import numpy as np

from airground_formation.study.scenario import load_scenario, with_avoidance
from airground_formation.study.simulation import make_setup, simulate

#: The arena: the bounding box of the starts and goals (drone, and the points R of G1 and
#: G2 in the formation) of the three shapes of Section 4 (triangle_top, line_segment,
#: triangle_right): x in [-2.0, 1.5] m, y in [-2.5, 1.0] m.
ARENA = ((-2.0, 1.5), (-2.5, 1.0))


@dataclass(frozen=True)
class CaseSpec:
    """How the random cases are drawn."""

    arena: Tuple[Tuple[float, float], Tuple[float, float]] = ARENA
    min_start_separation: float = 0.4     # m, between every two of the three start centres
    max_delay: float = 2.0                # s, each agent's delay uniform in [0, max_delay]
    delta_min: float = 0.5                # m, |Delta_A1| and |Delta_12| at least this ...
    delta_max: float = 1.5                # ... and at most this


def draw_cases(n: int, seed: int, spec: CaseSpec = CaseSpec()):
    """n random cases: (initial_states [n, 10], targets [n, 6], start_delays [n, 3]).

    Start centres (drone, G1, G2) uniform in the arena, every two >= min_start_separation
    apart (rejection), headings uniform, the drone at rest. Formations: x_A^d uniform in
    the arena, Delta_A1 and Delta_12 of uniform direction and length in [delta_min,
    delta_max], redrawn until the robots' desired points R lie in the arena too. Delays
    uniform in [0, max_delay] for each agent.
    """
    rng = np.random.default_rng(seed)
    (x0, x1), (y0, y1) = spec.arena

    def inside(p):
        return x0 <= p[0] <= x1 and y0 <= p[1] <= y1

    def point():
        return np.array([rng.uniform(x0, x1), rng.uniform(y0, y1)])

    states = np.zeros((n, 10))
    targets = np.zeros((n, 6))
    delays = rng.uniform(0.0, spec.max_delay, size=(n, 3))
    for i in range(n):
        while True:
            c = [point() for _ in range(3)]
            if all(np.hypot(*(c[a] - c[b])) >= spec.min_start_separation
                   for a, b in ((0, 1), (0, 2), (1, 2))):
                break
        states[i] = [c[0][0], c[0][1], 0.0, 0.0, c[1][0], c[1][1],
                     rng.uniform(-math.pi, math.pi), c[2][0], c[2][1],
                     rng.uniform(-math.pi, math.pi)]
        while True:
            drone = point()
            deltas = []
            for _ in range(2):
                ang = rng.uniform(-math.pi, math.pi)
                length = rng.uniform(spec.delta_min, spec.delta_max)
                deltas.append(length * np.array([math.cos(ang), math.sin(ang)]))
            r1 = drone + deltas[0]
            r2 = r1 + deltas[1]
            if inside(r1) and inside(r2):
                break
        targets[i] = [drone[0], drone[1], deltas[0][0], deltas[0][1], deltas[1][0],
                      deltas[1][1]]
    return states, targets, delays


def _worker(job):
    """One chunk of cases in one configuration: arrays of the summaries."""
    (scenario_name, mode, variance, guard, states, targets, delays, seeds, avoidance) = job
    sc = with_avoidance(replace(load_scenario(scenario_name), guard=guard, obstacles=()),
                        avoidance)
    setup = make_setup(sc, mode, disturbance_variance=variance)
    res = simulate(setup, seeds=list(seeds), initial_states=states, targets=targets,
                   start_delays=delays)
    def opt(values):
        return np.array([np.nan if v is None else v for v in values], dtype=float)
    t_bar = opt(r.t_bar for r in res)
    t_bar_1 = opt(r.t_bar_1 for r in res)
    t_bar_2 = opt(r.t_bar_2 for r in res)
    collided = np.array([r.collided for r in res])
    d_min = np.array([r.min_center_distance_12 for r in res])
    infeasible = np.array([r.guard_infeasible_s or 0.0 for r in res])
    active = np.array([r.guard_active_s or 0.0 for r in res])
    return t_bar, t_bar_1, t_bar_2, collided, d_min, infeasible, active


def run_configuration(states, targets, delays, seeds, mode: str, variance: Optional[float],
                      guard: bool, processes: int = 2, chunk: int = 250,
                      progress: Optional[Callable[[int, int], None]] = None,
                      scenario_name: str = "line_segment", avoidance: str = "paper"
                      ) -> Dict[str, np.ndarray]:
    """Every case in one configuration (mode, variance, guard), in ``processes`` workers.

    The scenario only lends its duration (120 s), epsilon (0.10 m) and gains (the
    published (29)-(31)); its starts, formation and delays are replaced by the cases'.
    """
    n = states.shape[0]
    jobs = [(scenario_name, mode, variance, guard, states[i:i + chunk], targets[i:i + chunk],
             delays[i:i + chunk], seeds[i:i + chunk], avoidance) for i in range(0, n, chunk)]
    parts = []  # type: List[tuple]
    done = 0
    if processes > 1:
        with multiprocessing.get_context("spawn").Pool(processes) as pool:
            for part in pool.imap(_worker, jobs):
                parts.append(part)
                done += part[0].shape[0]
                if progress is not None:
                    progress(done, n)
    else:
        for job in jobs:
            parts.append(_worker(job))
            done += parts[-1][0].shape[0]
            if progress is not None:
                progress(done, n)
    names = ("t_bar", "t_bar_1", "t_bar_2", "collided", "d_min", "guard_infeasible_s",
             "guard_active_s")
    return {name: np.concatenate([p[k] for p in parts]) for k, name in enumerate(names)}


def _change(off, on, key, mask=None):
    """Median and p95 of on - off of one settling time, over the runs settling in both
    (and in ``mask``)."""
    both = ~np.isnan(off[key]) & ~np.isnan(on[key])
    if mask is not None:
        both &= mask
    change = on[key][both] - off[key][both]
    if not change.size:
        return None, None
    return float(np.median(change)), float(np.percentile(change, 95))


def compare(off: Dict[str, np.ndarray], on: Dict[str, np.ndarray]) -> Dict[str, object]:
    """The table's row: collisions with and without the guard, and what it costs in t-bar."""
    n = off["t_bar"].shape[0]
    stuck = on["guard_infeasible_s"] > 0
    engaged = on["guard_active_s"] > 0
    reached_off, reached_on = ~np.isnan(off["t_bar"]), ~np.isnan(on["t_bar"])
    out = {
        "runs": int(n),
        "collided_without": int(off["collided"].sum()),
        "collided_with": int(on["collided"].sum()),
        "no_safe_command": int(stuck.sum()),
        "no_safe_command_10s": int((on["guard_infeasible_s"] >= 10.0).sum()),
        "collided_with_no_safe_command": int((on["collided"] & stuck).sum()),
        "guard_engaged": int(engaged.sum()),
        "reached_without": int(reached_off.sum()),
        "reached_with": int(reached_on.sum()),
        "reached_only_without": int((reached_off & ~reached_on).sum()),
        "reached_only_without_collided_without": int((reached_off & ~reached_on
                                                      & off["collided"]).sum()),
        "reached_only_with": int((~reached_off & reached_on).sum()),
        "min_center_distance_with": float(on["d_min"].min()),
    }  # type: Dict[str, object]
    for key in ("t_bar", "t_bar_1", "t_bar_2"):
        out[key + "_change_median"], out[key + "_change_p95"] = _change(off, on, key)
        out[key + "_change_engaged_median"], out[key + "_change_engaged_p95"] = _change(
            off, on, key, engaged)
    return out


def safety_monte_carlo(n: int, seed: int, variance: float = 0.01, processes: int = 2,
                       progress_factory=None) -> Dict[str, Dict[str, object]]:
    """The Monte Carlo of docs/safety.md: n cases, noise-free ("ideal") and disturbed
    (Sigma = variance I_6, the case's seed seed + i), each with the guard off and on."""
    states, targets, delays = draw_cases(n, seed)
    seeds = [seed + i for i in range(n)]
    out = {}  # type: Dict[str, Dict[str, object]]
    for label, mode, var in (("noise-free", "ideal", None), ("disturbed", "disturbed",
                                                            variance)):
        runs = {}
        for guard in (False, True):
            t0 = time.perf_counter()
            prog = progress_factory("{} guard {}".format(label, "on" if guard else "off")) \
                if progress_factory else None
            runs[guard] = run_configuration(states, targets, delays, seeds, mode, var, guard,
                                            processes=processes, progress=prog)
            runs[guard]["wall_s"] = np.array(time.perf_counter() - t0)
        row = compare(runs[False], runs[True])
        row["wall_s_without"] = float(runs[False]["wall_s"])
        row["wall_s_with"] = float(runs[True]["wall_s"])
        out[label] = row
    return out
