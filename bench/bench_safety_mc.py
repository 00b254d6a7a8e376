"""Offline Monte Carlo of the collision guard (docs/safety.md). Prints its table.

N randomised cases (default 10 000) on the arena of the paper's simulation scenarios
(:data:`airground_formation.study.safety.ARENA`): start centres uniform, every two >= 0.4 m
apart, headings uniform, each agent's start delay uniform in [0, 2] s, random formations
(|Delta_A1|, |Delta_12| in [0.5, 1.5] m, desired points in the arena), 120 s, eps = 0.10 m,
the published gains (29)-(31), APF on; noise-free and disturbed (Sigma = 0.01 I_6), each with
the guard off and on (4 N runs). Runs in 2 worker processes by default.
Usage: python bench/bench_safety_mc.py [--cases N] [--seed S] [--processes P] [--json FILE]
"""

import argparse
import json
import os
import platform
import sys
import time

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
sys.path.insert(0, os.path.join(ROOT, "src"))


def _s(v):
    return "-" if v is None else "{:+.2f} s".format(v)


def table(result, n):
    lines = ["| | noise-free | disturbed (Sigma = 0.01 I_6) |", "|---|---|---|"]

    def row(label, fmt):
        lines.append("| {} | {} | {} |".format(label, fmt(result["noise-free"]),
                                               fmt(result["disturbed"])))
    pct = lambda k: lambda r: "{} ({:.2f} %)".format(r[k], 100.0 * r[k] / n)  # noqa: E731
    row("runs", lambda r: str(r["runs"]))
    row("runs with a G1-G2 collision, guard off", pct("collided_without"))
    row("runs with a G1-G2 collision, guard on", pct("collided_with"))
    row("runs where the guard found no safe command (at least one step)", pct("no_safe_command"))
    row("... for 10 s or more (a deadlock: both robots held at the limit)",
        pct("no_safe_command_10s"))
    row("... runs with no safe command that collided", lambda r: str(
        r["collided_with_no_safe_command"]))
    row("runs where the guard changed a command", pct("guard_engaged"))
    row("formation reached (33), guard off / on", lambda r: "{} / {}".format(
        r["reached_without"], r["reached_with"]))
    row("reached only with the guard off (of which collided with it off) / only with it on",
        lambda r: "{} ({}) / {}".format(r["reached_only_without"],
                                        r["reached_only_without_collided_without"],
                                        r["reached_only_with"]))
    for key, label in (("t_bar", "t̄"), ("t_bar_1", "t̄₁"), ("t_bar_2", "t̄₂")):
        row("{} change (on - off), runs settling in both: median / p95".format(label),
            lambda r, k=key: "{} / {}".format(_s(r[k + "_change_median"]),
                                              _s(r[k + "_change_p95"])))
        row("{} change, only runs where the guard engaged: median / p95".format(label),
            lambda r, k=key: "{} / {}".format(_s(r[k + "_change_engaged_median"]),
                                              _s(r[k + "_change_engaged_p95"])))
    row("least G1-G2 centre distance, guard on (m)",
        lambda r: "{:.3f}".format(r["min_center_distance_with"]))
    row("wall time, guard off / on", lambda r: "{:.0f} s / {:.0f} s".format(
        r["wall_s_without"], r["wall_s_with"]))
    return "\n".join(lines)


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--cases", type=int, default=10000)
    parser.add_argument("--seed", type=int, default=2026)
    parser.add_argument("--processes", type=int, default=2)
    parser.add_argument("--json", metavar="FILE", help="also write the figures as JSON")
    args = parser.parse_args()
    from airground_formation.core import compiled
    from airground_formation.study.reproduction import Progress
    from airground_formation.study.safety import ARENA, safety_monte_carlo
    t0 = time.perf_counter()
    result = safety_monte_carlo(args.cases, args.seed, processes=args.processes,
                                progress_factory=Progress)
    wall = time.perf_counter() - t0
    print("bench_safety_mc: {} cases x 2 noise settings x guard off/on, seed {}, arena x {} "
          "y {}, {} processes, numba {}, {} ({} cores): {:.0f} s wall".format(
              args.cases, args.seed, ARENA[0], ARENA[1], args.processes,
              "on" if compiled.ENABLED else "OFF", platform.processor() or platform.machine(),
              os.cpu_count(), wall))
    print(table(result, args.cases))
    if args.json:
        with open(args.json, "w", encoding="utf-8") as handle:
            json.dump({"cases": args.cases, "seed": args.seed, "wall_s": wall,
                       "result": result}, handle, indent=1)
    return 0


if __name__ == "__main__":
    sys.exit(main())
