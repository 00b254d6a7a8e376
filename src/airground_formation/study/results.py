"""The figures of one run of the offline study, and of a batch (Section 4)."""

from dataclasses import dataclass
from typing import Dict, List, Optional

import numpy as np

from airground_formation.core.settling import settling_index


@dataclass
class RunResult:
    """What one run gives: the figures of Section 4 and, optionally, its series."""

    seed: Optional[int]
    t_bar: Optional[float]
    t_bar_1: Optional[float]
    t_bar_2: Optional[float]
    collided: bool
    first_collision_time: Optional[float]
    min_center_distance_12: float
    final_errors: List[float]
    times: Optional[np.ndarray] = None
    errors: Optional[np.ndarray] = None
    center_distance_12: Optional[np.ndarray] = None
    trajectory: Optional[np.ndarray] = None
    guard_active_s: Optional[float] = None       # None: the guard was off
    guard_infeasible_s: Optional[float] = None

    @property
    def formation_reached(self) -> bool:
        return self.t_bar is not None

    def as_dict(self) -> Dict[str, object]:
        out = {"seed": self.seed, "t_bar": self.t_bar, "t_bar_1": self.t_bar_1,
               "t_bar_2": self.t_bar_2, "formation_reached": self.formation_reached,
               "collided": self.collided, "first_collision_time": self.first_collision_time,
               "min_center_distance_12": self.min_center_distance_12,
               "final_errors": self.final_errors}  # type: Dict[str, object]
        if self.guard_active_s is not None:
            out["guard_active_s"] = self.guard_active_s
            out["guard_infeasible_s"] = self.guard_infeasible_s
        return out


def _opt_time(times: np.ndarray, index: int) -> Optional[float]:
    return None if index < 0 else float(times[index])


def summarize_series(times: np.ndarray, errors: np.ndarray, d12: np.ndarray, eps: float,
                     collision_distance: float, seeds) -> List[RunResult]:
    """t-bar (33), t-bar_1, t-bar_2 and collisions of a batch of error series."""
    idx_all = np.atleast_1d(settling_index(errors, eps))
    idx_1 = np.atleast_1d(settling_index(errors[..., 2:4], eps))
    idx_2 = np.atleast_1d(settling_index(errors[..., 4:6], eps))
    below = d12 <= collision_distance
    results = []
    for n in range(errors.shape[0]):
        hits = np.flatnonzero(below[n])
        results.append(RunResult(
            seed=seeds[n], t_bar=_opt_time(times, int(idx_all[n])),
            t_bar_1=_opt_time(times, int(idx_1[n])), t_bar_2=_opt_time(times, int(idx_2[n])),
            collided=bool(hits.size), first_collision_time=float(times[hits[0]]) if hits.size else None,
            min_center_distance_12=float(d12[n].min()),
            final_errors=[float(x) for x in errors[n, -1]]))
    return results


def batch_summary(results: List[RunResult]) -> Dict[str, object]:
    """Summary of a Monte Carlo batch: t-bar statistics, collisions, unsettled runs."""
    t = np.array([r.t_bar for r in results if r.t_bar is not None], dtype=float)
    out = {"runs": len(results), "collided": sum(r.collided for r in results),
           "never_settled": sum(r.t_bar is None for r in results)}  # type: Dict[str, object]
    if t.size:
        out.update({"t_bar_mean": float(t.mean()), "t_bar_median": float(np.median(t)),
                    "t_bar_p95": float(np.percentile(t, 95))})
    else:
        out.update({"t_bar_mean": None, "t_bar_median": None, "t_bar_p95": None})
    return out
