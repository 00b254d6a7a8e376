"""Offline Monte Carlo of the avoidance modes (docs/safety.md, 'The safe mode'). Prints its
tables and checks the targets of the safe mode.

N random cases (default 10 000; study/safety.py's generator): start centres uniform in the
arena, every two >= 0.4 m apart, headings uniform, start delays uniform in [0, MAX_DELAY];
formations with |Delta_A1| and |Delta_12| uniform in [DELTA_MIN, DELTA_MAX] (default from the
feasible spacing 0.65 m to 1.5 m). Each case noise-free and disturbed (Sigma = 0.01 I_6), in
three configurations: the paper's APF with the guard off, with it on, and the safe mode.

Targets (safe mode, each noise setting): at least 99.9 % formed within 120 s (disturbed: at
least the paper's share, the noise alone keeping some runs outside epsilon), no collision,
no run with the guard infeasible for 2 s or more, and the median t-bar over the cases that
both the paper's method and the safe mode form within 5 % of the paper's. Exit status 1 when
one is missed.

Usage: python bench/bench_avoidance_mc.py [--cases N] [--seed S] [--arena X0,X1,Y0,Y1]
           [--delta-min M] [--delta-max M] [--max-delay S] [--noise-free-only]
           [--processes P] [--json FILE] [--plot FILE.png]
"""

import argparse
import json
import os
import platform
import sys
import time

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
sys.path.insert(0, os.path.join(ROOT, "src"))


def _arena(text):
    try:
        x0, x1, y0, y1 = (float(v) for v in text.split(","))
    except ValueError:
        raise argparse.ArgumentTypeError("expected X0,X1,Y0,Y1 (m), got {!r}".format(text))
    if not (x0 < x1 and y0 < y1):
        raise argparse.ArgumentTypeError("expected X0 < X1 and Y0 < Y1, got {!r}".format(text))
    return (x0, x1), (y0, y1)


def check_targets(result):
    """(label, met) of each target, per noise setting."""
    out = []
    for label, rows in result["settings"].items():
        safe = rows["safe"]
        share = safe["reached"] / safe["runs"]
        if label == "noise-free":
            out.append(("{}: safe formed {:.2f} % >= 99.9 %".format(label, 100 * share),
                        share >= 0.999))
        else:   # the noise alone keeps some runs outside epsilon, in every mode
            paper = rows["paper"]["reached"] / rows["paper"]["runs"]
            out.append(("{}: safe formed {:.2f} % >= the paper's {:.2f} %".format(
                label, 100 * share, 100 * paper), share >= paper))
        out.append(("{}: safe collisions {} == 0".format(label, safe["collided"]),
                    safe["collided"] == 0))
        out.append(("{}: safe runs infeasible >= 2 s: {} == 0".format(label, safe["deadlocked"]),
                    safe["deadlocked"] == 0))
        c = safe["vs paper"]
        ratio = c["median_safe"] / c["median_paper"] - 1.0
        out.append(("{}: median t-bar safe vs paper {:+.2f} %, within 5 %".format(
            label, 100 * ratio), abs(ratio) <= 0.05))
    return out


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--cases", type=int, default=10000)
    parser.add_argument("--seed", type=int, default=2026)
    parser.add_argument("--arena", type=_arena, default=None, metavar="X0,X1,Y0,Y1")
    parser.add_argument("--delta-min", type=float, default=None, metavar="M",
                        help="least |Delta_A1|, |Delta_12| (m; default the feasible 0.65)")
    parser.add_argument("--delta-max", type=float, default=1.5, metavar="M")
    parser.add_argument("--max-delay", type=float, default=2.0, metavar="S")
    parser.add_argument("--noise-free-only", action="store_true")
    parser.add_argument("--processes", type=int, default=2)
    parser.add_argument("--json", metavar="FILE", help="also write the figures as JSON")
    parser.add_argument("--plot", metavar="FILE.png", help="draw the figure of docs/safety.md")
    args = parser.parse_args()
    from airground_formation.core import compiled
    from airground_formation.core.avoidance import feasible_spacing
    from airground_formation.study.avoidance_study import (AvoidanceStudy, avoidance_monte_carlo,
                                                           plot_study, rows_for_json, table)
    from airground_formation.study.reproduction import Progress
    from airground_formation.study.safety import ARENA
    bound = feasible_spacing(0.13, 0.18)
    delta_min = bound if args.delta_min is None else args.delta_min
    if delta_min < bound - 1e-12:
        parser.error("--delta-min {} is below the feasible spacing {:.2f} m: such shapes are "
                     "refused".format(delta_min, bound))
    if not delta_min <= args.delta_max:
        parser.error("--delta-max must be at least --delta-min")
    study = AvoidanceStudy(cases=args.cases, seed=args.seed, arena=args.arena or ARENA,
                           delta_min=delta_min, delta_max=args.delta_max,
                           max_delay=args.max_delay)
    settings = ("noise-free",) if args.noise_free_only else ("noise-free", "disturbed")
    t0 = time.perf_counter()
    result = avoidance_monte_carlo(study, processes=args.processes, progress_factory=Progress,
                                   settings=settings)
    wall = time.perf_counter() - t0
    print("bench_avoidance_mc: {} cases x {} x 3 configurations, seed {}, arena x {} y {}, "
          "spacing {:.2f}-{:.2f} m, delays 0-{:g} s, {} processes, numba {}, {} ({} cores), "
          "{}: {:.0f} s wall".format(
              args.cases, " / ".join(settings), args.seed, study.arena[0], study.arena[1],
              study.delta_min, study.delta_max, study.max_delay, args.processes,
              "on" if compiled.ENABLED else "OFF", platform.processor() or platform.machine(),
              os.cpu_count(), time.strftime("%Y-%m-%d"), wall))
    print("\n".join(table(result)))
    if args.plot:
        plot_study(result, args.plot)
        print("figure written to {}".format(args.plot))
    if args.json:
        with open(args.json, "w", encoding="utf-8") as handle:
            json.dump({"wall_s": wall, "result": rows_for_json(result)}, handle, indent=1)
    failed = 0
    for label, met in check_targets(result):
        print("target {}: {}".format("met" if met else "MISSED", label))
        failed += not met
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
