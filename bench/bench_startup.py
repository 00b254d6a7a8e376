"""Start-up of the entry points that must not load numba, cvxpy or matplotlib (issue 16).

Whole processes, medians of ``--repeat`` runs each (alternated): wall time, CPU time (user +
system) and peak RSS of ``python -m airground_formation --help``, ``gains --help``,
``analyze --help``, and of importing a node's core (``station.ground_control``), the stub
(``stub.server``) and the bag analysis. ``--src DIR`` times another checkout's sources
instead (e.g. an older commit, for a before/after). The import rule itself is a test
(test/unit/test_imports.py); this prints figures, it has no target.
Usage: python bench/bench_startup.py [--repeat N] [--src DIR]
"""

import argparse
import os
import statistics
import subprocess
import sys
import tempfile
import time

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))

ENTRY_POINTS = (
    ("--help", ["-m", "airground_formation", "--help"]),
    ("gains --help", ["-m", "airground_formation", "gains", "--help"]),
    ("analyze --help", ["-m", "airground_formation", "analyze", "--help"]),
    ("import station.ground_control", ["-c", "import airground_formation.station.ground_control"]),
    ("import stub.server", ["-c", "import airground_formation.stub.server"]),
    ("import analysis.bag_analysis", ["-c", "import airground_formation.analysis.bag_analysis"]),
)


def run(args, env):
    """(wall s, CPU s, peak RSS MB) of one process (Linux: os.wait4, ru_maxrss in kB)."""
    with tempfile.TemporaryFile() as err:
        t0 = time.perf_counter()
        proc = subprocess.Popen([sys.executable] + args, cwd=ROOT, env=env,
                                stdout=subprocess.DEVNULL, stderr=err)
        _, status, usage = os.wait4(proc.pid, 0)
        wall = time.perf_counter() - t0
        proc.returncode = 0  # reaped here
        if status != 0:
            err.seek(0)
            raise SystemExit("bench_startup: {} failed:\n{}".format(
                " ".join(args), err.read().decode("utf-8", "replace")[-2000:]))
    return wall, usage.ru_utime + usage.ru_stime, usage.ru_maxrss / 1024.0


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--repeat", type=int, default=7, help="runs of each process (7)")
    parser.add_argument("--src", default=os.path.join(ROOT, "src"),
                        help="the sources to time (this tree's src)")
    args = parser.parse_args()
    env = dict(os.environ)
    env.pop("PYTHONDONTWRITEBYTECODE", None)  # bytecode caches as in normal use
    env["PYTHONPATH"] = os.path.abspath(args.src) + os.pathsep + env.get("PYTHONPATH", "")
    for _, cmd in ENTRY_POINTS:  # warm-up: .pyc written, numba's cache filled (older trees)
        run(cmd, env)
    runs = {name: [] for name, _ in ENTRY_POINTS}
    for _ in range(args.repeat):
        for name, cmd in ENTRY_POINTS:
            runs[name].append(run(cmd, env))
    print("bench_startup: {}, whole processes, medians of {} runs, {} CPUs at load average "
          "{:.1f}".format(args.src, args.repeat, os.cpu_count(), os.getloadavg()[0]))
    for name, _ in ENTRY_POINTS:
        wall, cpu, rss = (statistics.median(r[i] for r in runs[name]) for i in range(3))
        print("  {:30s} {:.3f} s wall, {:.3f} s CPU, peak RSS {:.0f} MB".format(
            name, wall, cpu, rss))
    return 0


if __name__ == "__main__":
    sys.exit(main())
