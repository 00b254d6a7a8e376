"""Offline Monte Carlo of the avoidance modes (docs/safety.md, 'The safe mode').

The random cases of :mod:`airground_formation.study.safety` (start poses, headings, start
delays, formations), with the robots' spacing |Delta_12| from the feasible minimum
(:func:`airground_formation.core.avoidance.feasible_spacing`, 0.65 m) to 1.5 m, each run in
three configurations: the paper's method (APF, guard off), the paper's APF with the guard,
and the safe mode; noise-free and disturbed.
"""

import time
from dataclasses import dataclass
from typing import Callable, Dict, List, Optional, Sequence, Tuple

import numpy as np

from airground_formation.core.avoidance import feasible_spacing
from airground_formation.study.safety import ARENA, CaseSpec, draw_cases, run_configuration

#: The configurations: label -> (avoidance mode, guard).
CONFIGURATIONS = (("paper", "paper", False), ("paper + guard", "paper", True),
                  ("safe", "safe", True))

#: A deadlock: the guard found no safe command for at least this long (s).
DEADLOCK_S = 2.0

#: Bins of the spacing |Delta_12| (m) for the per-spacing shares (one more, to the largest
#: spacing drawn, when the study goes beyond 1.5 m).
SPACING_BINS = (0.65, 0.75, 1.0, 1.5)


def spacing_bins(delta_max: float) -> Tuple[float, ...]:
    """The bin edges for a study whose spacings go up to ``delta_max``."""
    return SPACING_BINS + ((delta_max,) if delta_max > SPACING_BINS[-1] else ())


@dataclass(frozen=True)
class AvoidanceStudy:
    """What is drawn and run."""

    cases: int = 10000
    seed: int = 2026
    variance: float = 0.01
    arena: Tuple[Tuple[float, float], Tuple[float, float]] = ARENA
    delta_min: float = feasible_spacing(0.13, 0.18)
    delta_max: float = 1.5
    max_delay: float = 2.0


def summarize(runs: Dict[str, np.ndarray], spacing: np.ndarray,
              edges: Sequence[float] = SPACING_BINS) -> Dict[str, object]:
    """One configuration's row: reached, t-bar quantiles, collisions, deadlocks, least
    distance, and the share reached per spacing bin."""
    n = int(runs["t_bar"].shape[0])
    reached = ~np.isnan(runs["t_bar"])
    t = runs["t_bar"][reached]
    quant = {q: (float(np.percentile(t, q)) if t.size else None) for q in (50, 90, 99)}
    bins = []
    for lo, hi in zip(edges[:-1], edges[1:]):
        inside = (spacing >= lo) & (spacing < hi if hi < edges[-1] else spacing <= hi)
        bins.append({"from": lo, "to": hi, "cases": int(inside.sum()),
                     "reached": int((reached & inside).sum())})
    return {
        "runs": n,
        "reached": int(reached.sum()),
        "t_bar_p50": quant[50], "t_bar_p90": quant[90], "t_bar_p99": quant[99],
        "t_bar_max": float(t.max()) if t.size else None,
        "collided": int(runs["collided"].sum()),
        "no_safe_command": int((runs["guard_infeasible_s"] > 0).sum()),
        "deadlocked": int((runs["guard_infeasible_s"] >= DEADLOCK_S).sum()),
        "min_center_distance": float(runs["d_min"].min()),
        "by_spacing": bins,
    }


def median_ratio(runs_a: Dict[str, np.ndarray], runs_b: Dict[str, np.ndarray]
                 ) -> Tuple[int, Optional[float], Optional[float]]:
    """(cases both reach, median t-bar of a, of b) over the cases both reach."""
    both = ~np.isnan(runs_a["t_bar"]) & ~np.isnan(runs_b["t_bar"])
    if not both.any():
        return 0, None, None
    return (int(both.sum()), float(np.median(runs_a["t_bar"][both])),
            float(np.median(runs_b["t_bar"][both])))


def avoidance_monte_carlo(study: AvoidanceStudy = AvoidanceStudy(), processes: int = 2,
                          progress_factory: Optional[Callable[[str], Callable]] = None,
                          settings: Sequence[str] = ("noise-free", "disturbed")
                          ) -> Dict[str, object]:
    """The study: per noise setting, one row per configuration (:func:`summarize`) and the
    median t-bar of the safe mode against each paper configuration over the cases both
    reach. ``result["raw"]`` keeps the per-run arrays (for figures)."""
    spec = CaseSpec(arena=study.arena, max_delay=study.max_delay, delta_min=study.delta_min,
                    delta_max=study.delta_max)
    states, targets, delays = draw_cases(study.cases, study.seed, spec)
    spacing = np.hypot(targets[:, 4], targets[:, 5])
    seeds = [study.seed + i for i in range(study.cases)]
    out = {"study": study.__dict__, "settings": {}, "raw": {}}   # type: Dict[str, object]
    for label in settings:
        mode, var = ("ideal", None) if label == "noise-free" else ("disturbed", study.variance)
        rows, raw = {}, {}
        for name, avoidance, guard in CONFIGURATIONS:
            t0 = time.perf_counter()
            prog = progress_factory("{} {}".format(label, name)) if progress_factory else None
            runs = run_configuration(states, targets, delays, seeds, mode, var, guard,
                                     processes=processes, progress=prog, avoidance=avoidance)
            row = summarize(runs, spacing, spacing_bins(study.delta_max))
            row["wall_s"] = time.perf_counter() - t0
            rows[name], raw[name] = row, runs
        for name in ("paper", "paper + guard"):
            both, med_paper, med_safe = median_ratio(raw[name], raw["safe"])
            rows["safe"]["vs " + name] = {"both_reached": both, "median_paper": med_paper,
                                          "median_safe": med_safe}
        out["settings"][label] = rows
        out["raw"][label] = {"spacing": spacing, "runs": raw}
    return out


def plot_study(result: Dict[str, object], path: str) -> None:
    """The figure of docs/safety.md: per noise setting, the share of cases formed per
    spacing bin for each configuration, and the CDF of t-bar."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    settings = list(result["settings"])
    fig, axes = plt.subplots(2, len(settings), figsize=(5.5 * len(settings), 7.5),
                             squeeze=False)
    for col, label in enumerate(settings):
        rows = result["settings"][label]
        ax = axes[0][col]
        width = 0.8 / len(CONFIGURATIONS)
        for k, (name, _, _) in enumerate(CONFIGURATIONS):
            bins = rows[name]["by_spacing"]
            share = [100.0 * b["reached"] / b["cases"] if b["cases"] else np.nan for b in bins]
            ax.bar(np.arange(len(bins)) + (k - 1) * width, share, width, label=name)
        ax.set_xticks(range(len(rows["safe"]["by_spacing"])))
        ax.set_xticklabels(["{:.2f}-{:.2f}".format(b["from"], b["to"])
                            for b in rows["safe"]["by_spacing"]])
        lowest = min([100.0] + [100.0 * b["reached"] / b["cases"] for name, _, _ in
                                CONFIGURATIONS for b in rows[name]["by_spacing"] if b["cases"]])
        ax.set_ylim(min(95.0, lowest - 1.0), 100.2)
        ax.set_xlabel("spacing |Δ12| of the desired points R (m)")
        ax.set_ylabel("formed within 120 s (%)")
        ax.set_title(label)
        ax.legend(loc="lower right")
        ax = axes[1][col]
        raw = result["raw"][label]["runs"]
        for name, _, _ in CONFIGURATIONS:
            t = np.sort(raw[name]["t_bar"][~np.isnan(raw[name]["t_bar"])])
            n = raw[name]["t_bar"].shape[0]
            ax.step(t, np.arange(1, t.size + 1) / n * 100.0, where="post", label=name)
        ax.set_xlabel("t̄ (s)")
        ax.set_ylabel("cases formed by t̄ (%)")
        ax.set_xlim(0.0, 120.0)
        ax.grid(True, alpha=0.3)
        ax.legend(loc="lower right")
    fig.suptitle("Random starts, {} cases: paper APF (guard off / on) and the safe mode".format(
        result["study"]["cases"]))
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    plt.close(fig)


def rows_for_json(result: Dict[str, object]) -> Dict[str, object]:
    """The result without its per-run arrays."""
    return {k: v for k, v in result.items() if k != "raw"}


def table(result: Dict[str, object]) -> List[str]:
    """Markdown lines: one table per noise setting, a column per configuration."""
    lines = []  # type: List[str]

    def s(v):
        return "-" if v is None else "{:.2f}".format(v)
    for label, rows in result["settings"].items():
        names = [c[0] for c in CONFIGURATIONS]
        lines.append("**{}**".format(label))
        lines.append("")
        lines.append("| | " + " | ".join(names) + " |")
        lines.append("|---|" + "---|" * len(names))

        def row(title, fmt):
            lines.append("| {} | {} |".format(title, " | ".join(fmt(rows[n]) for n in names)))
        row("formed within 120 s", lambda r: "{} / {} ({:.2f} %)".format(
            r["reached"], r["runs"], 100.0 * r["reached"] / r["runs"]))
        for k, b in enumerate(rows["safe"]["by_spacing"]):
            row("... spacing {:.2f}-{:.2f} m".format(b["from"], b["to"]),
                lambda r, k=k: "{} / {}".format(r["by_spacing"][k]["reached"],
                                                r["by_spacing"][k]["cases"]))
        row("t̄ p50 / p90 / p99 / max (s)", lambda r: "{} / {} / {} / {}".format(
            s(r["t_bar_p50"]), s(r["t_bar_p90"]), s(r["t_bar_p99"]), s(r["t_bar_max"])))
        row("collisions (centres within 2 d_Safe)", lambda r: str(r["collided"]))
        row("guard found no safe command (any step) / for 2 s or more",
            lambda r: "{} / {}".format(r["no_safe_command"], r["deadlocked"]))
        row("least G1-G2 centre distance (m)", lambda r: "{:.3f}".format(
            r["min_center_distance"]))
        row("wall time", lambda r: "{:.0f} s".format(r["wall_s"]))
        for name in ("paper", "paper + guard"):
            c = rows["safe"]["vs " + name]
            lines.append("")
            lines.append("Median t̄ over the {} cases that {} and safe both form: {} s / {} s "
                         "({:+.2f} %).".format(c["both_reached"], name, s(c["median_paper"]),
                                               s(c["median_safe"]),
                                               100.0 * (c["median_safe"] / c["median_paper"]
                                                        - 1.0)))
        lines.append("")
    return lines
