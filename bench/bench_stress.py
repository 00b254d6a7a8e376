"""Stress campaign of the live graph (issue "timing jitter", item 3): many launches of
sim.launch (the stub standing in for the hardware), each recorded and read back from its
bag, against the offline study of the same shape.

Each run is one of three kinds, in turn: ``clean`` (nothing else running), ``hog`` (a
busy loop pinned to CPU 0 for the whole launch) and ``pause`` (the smallest disturbance
that made the drone wander before the fixes of docs/reliability.md: from a random time
in [5, 30] s, only one drone pose in every 0.1 s for 1.7 s, 17 ``--mocap-pause`` windows
of 0.092 s). Per run, from the bag and the launch's logs:

* t_bar: the formation monitor's t-bar (from the supervisor's start), against the
  offline study's (``simulate --guard``, same shape and gains); ``within`` when
  |t_bar - offline| <= 5 % of offline;
* the smallest G1-G2 centre distance over poses of the same mocap sample (a collision
  at or below 2 d_Safe = 0.26 m);
* stale episodes: gaps in each recorded pose stream (pose stamps, simulated time) longer
  than stale_timeout (0.1 s), the controllers' stale warnings (throttled to one per 2 s,
  so a lower bound), and the relay's rejected poses (its last report per body);
* the load average when it ended.

Prints a row per run and a summary per (shape, kind); --json writes everything, --plot a
figure of the t-bar distributions. Exit 1 when a run collided, could not be read, or a
run without an injected fault (clean or hog) missed the 5 % band.

Usage: python bench/bench_stress.py [--shapes triangle_top,line_segment,triangle_right]
           [--runs 30] [--rate 3] [--seed 0] [--kinds clean,hog,pause] [--duration 150]
           [--json OUT.json] [--plot OUT.png]
Needs the catkin build (make setup) and a free TCP 7410 / UDP 7411 (one launch at a time).
"""

import argparse
import glob
import json
import math
import os
import random
import re
import signal
import subprocess
import sys
import tempfile
import time

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
sys.path.insert(0, os.path.join(ROOT, "src"))
sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))

from airground_formation.ports import free_port  # noqa: E402
from bench_live_skew import COLLISION, SHAPES, read_bag  # noqa: E402

TOLERANCE = 0.05       # t_bar within 5 % of the offline study
STALE_TIMEOUT = 0.1    # s of simulated time, the controllers' default
KINDS = ("clean", "hog", "pause")


def offline_t_bar(shape):
    """The offline study's t-bar of ``shape`` with the guard, as the live graph runs."""
    from dataclasses import replace
    from airground_formation.study.scenario import load_scenario
    from airground_formation.study.simulation import make_setup, simulate
    setup = make_setup(replace(load_scenario(shape), guard=True))
    return simulate(setup)[0].t_bar


def pause_args(start):
    """The stub's options for one drone pose per 0.1 s during 1.7 s from ``start``."""
    args = []
    for k in range(17):
        args += ["--mocap-pause", "drone:{:.3f}:0.092".format(start + 0.1 * k)]
    return args


def read_monitor(path):
    """The last /formation/error message's t_bar (None: never settled)."""
    from airground_formation.live.runs import monitor_t_bar
    return monitor_t_bar(path)


def stale_gaps(poses, start):
    """Per body: the number of gaps between consecutive poses (stamps) after ``start``
    longer than STALE_TIMEOUT, and the longest gap."""
    out = {}
    for body, rows in poses.items():
        stamps = [s for s, _, _ in rows if start is None or s >= start]
        gaps = [b - a for a, b in zip(stamps, stamps[1:])]
        out[body] = {"gaps": sum(1 for g in gaps if g > STALE_TIMEOUT),
                     "longest": round(max(gaps, default=0.0), 3)}
    return out


REJECTED = re.compile(r"mocap_relay: (\w+): (\d+) poses rejected so far .*jump (\d+)")


def read_logs(ros_home):
    """(stale warnings, {body: (rejected, of which jumps)}) from the launch's node logs."""
    warnings, rejected = 0, {}
    for path in glob.glob(os.path.join(ros_home, "log", "*", "*.log")):
        with open(path, encoding="utf-8", errors="replace") as handle:
            for line in handle:
                if "stale, stopping" in line or "pose stale, " in line:
                    warnings += 1
                m = REJECTED.search(line)
                if m:
                    body, total, jump = m.group(1), int(m.group(2)), int(m.group(3))
                    if total >= rejected.get(body, (0, 0))[0]:
                        rejected[body] = (total, jump)
    return warnings, rejected


class Hog:
    """A busy loop pinned to CPU 0 while the context lasts."""

    def __enter__(self):
        self.proc = subprocess.Popen([sys.executable, "-c", "while True: pass"])
        try:
            os.sched_setaffinity(self.proc.pid, {0})
        except (AttributeError, OSError):
            pass
        return self

    def __exit__(self, *exc):
        self.proc.kill()
        self.proc.wait()


def run_one(k, shape, kind, rate, duration, rng, workdir, env, extra=()):
    bag_dir = os.path.join(workdir, "run{}".format(k))
    os.makedirs(bag_dir)
    port = free_port()
    ros_home = os.path.join(bag_dir, "ros_home")
    env = dict(env, ROS_MASTER_URI="http://127.0.0.1:{}".format(port), ROS_HOME=ros_home)
    stub_args = []
    row = {"run": k, "shape": shape, "kind": kind, "rate": rate}
    if kind == "pause":
        row["pause_from"] = round(rng.uniform(5.0, 30.0), 3)
        stub_args = pause_args(row["pause_from"])
    cmd = ["roslaunch", "-p", str(port), "airground_formation", "sim.launch",
           "scenario:=" + shape, "rate:={}".format(rate), "record:=true",
           "bag_dir:=" + bag_dir, "hold_time:=2", "duration:={}".format(duration),
           "update_frequency:=50", "stub_args:=" + " ".join(stub_args)] + list(extra)
    t0 = time.monotonic()
    if kind == "hog":
        with Hog():
            proc = subprocess.run(cmd, env=env, stdout=subprocess.PIPE,
                                  stderr=subprocess.STDOUT, universal_newlines=True,
                                  timeout=60 + 3 * duration / rate)
    else:
        proc = subprocess.run(cmd, env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                              universal_newlines=True, timeout=60 + 3 * duration / rate)
    row["wall_s"] = round(time.monotonic() - t0, 1)
    row["load"] = round(os.getloadavg()[0], 2)
    row["returncode"] = proc.returncode
    paced = re.search(r"paced: held back in (\d+) passes, ([\d.]+) s of wall time", proc.stdout)
    row["paced_wall_s"] = float(paced.group(2)) if paced else None
    stopped = re.search(r"stub: stopped at t = ([\d.]+) s", proc.stdout)
    row["sim_s"] = float(stopped.group(1)) if stopped else None
    bags = glob.glob(os.path.join(bag_dir, "*.bag"))
    if len(bags) != 1:
        row["error"] = "no bag ({})".format(os.listdir(bag_dir))
        return row
    start, poses, _ = read_bag(bags[0])
    g2 = {round(s, 4): (x, y) for s, x, y in poses["g2"]}
    row["min_d12"] = round(min((math.hypot(x - g2[round(s, 4)][0], y - g2[round(s, 4)][1])
                                for s, x, y in poses["g1"] if round(s, 4) in g2),
                               default=math.inf), 4)
    row["collided"] = row["min_d12"] <= COLLISION
    row["t_bar"] = read_monitor(bags[0])
    row["stale_gaps"] = stale_gaps(poses, start)
    row["stale_warnings"], row["rejected"] = read_logs(ros_home)
    return row


def summarise(rows, offline):
    groups = {}
    for r in rows:
        groups.setdefault((r["shape"], r["kind"]), []).append(r)
    out = []
    for (shape, kind), rs in sorted(groups.items()):
        ok = [r for r in rs if "error" not in r]
        t_bars = sorted(r["t_bar"] for r in ok if r["t_bar"] is not None)
        ref = offline[shape]
        out.append({
            "shape": shape, "kind": kind, "runs": len(rs), "read": len(ok),
            "offline_t_bar": ref, "settled": len(t_bars),
            "within_5pct": sum(1 for t in t_bars if abs(t - ref) <= TOLERANCE * ref),
            "t_bar_min": t_bars[0] if t_bars else None,
            "t_bar_median": t_bars[len(t_bars) // 2] if t_bars else None,
            "t_bar_max": t_bars[-1] if t_bars else None,
            "collided": sum(1 for r in ok if r["collided"]),
            "min_d12": min((r["min_d12"] for r in ok), default=None),
            "stale_gaps_total": sum(sum(g["gaps"] for g in r["stale_gaps"].values())
                                    for r in ok),
            "stale_gaps_max_run": max((sum(g["gaps"] for g in r["stale_gaps"].values())
                                       for r in ok), default=None),
            "stale_warnings_max_run": max((r["stale_warnings"] for r in ok), default=None),
            "rejected_total": sum(sum(v[0] for v in r["rejected"].values()) for r in ok),
        })
    return out


def plot(rows, offline, path):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    shapes = sorted(offline)
    fig, axes = plt.subplots(1, len(shapes), figsize=(4.2 * len(shapes), 3.8), squeeze=False)
    for ax, shape in zip(axes[0], shapes):
        ref = offline[shape]
        ax.axhspan(ref * (1 - TOLERANCE), ref * (1 + TOLERANCE), color="0.9",
                   label="offline ±5 %")
        ax.axhline(ref, color="0.4", lw=1)
        rates = sorted({r["rate"] for r in rows})
        for j, kind in enumerate(KINDS):
            for m, rate in enumerate(rates):   # one colour per rate, side by side
                mine = [r for r in rows if r["shape"] == shape and r["kind"] == kind
                        and r["rate"] == rate]
                ts = [r["t_bar"] for r in mine if r.get("t_bar") is not None]
                never = sum(1 for r in mine if "error" not in r and r.get("t_bar") is None)
                centre = j + 0.25 * (m - (len(rates) - 1) / 2)
                xs = [centre + 0.05 * ((i % 5) - 2) / 2 for i in range(len(ts))]
                ax.plot(xs, ts, "o", ms=4, alpha=0.7, color="C{}".format(m),
                        label="rate {:g}".format(rate) if j == 0 else None)
                if never:
                    ax.annotate("{} never".format(never), (centre, ref * 1.12), ha="center")
        ax.set_xticks(range(len(KINDS)))
        ax.set_xticklabels(KINDS)
        ax.set_title(shape)
        ax.set_ylabel("t-bar (s)")
        ax.legend(loc="lower right", fontsize=8)
    fig.suptitle("live t-bar per run (rate {})".format(
        ",".join(sorted({str(r["rate"]) for r in rows}))))
    fig.tight_layout()
    fig.savefig(path, dpi=110)


def markdown(summary):
    """The summary rows as a Markdown table."""
    head = ("| rate | shape | kind | runs | settled | within 5 % | t̄ min / median / max (s) | "
            "offline t̄ (s) | collisions | min G1-G2 (m) | stale gaps (total, worst run) | "
            "rejected poses |")
    lines = [head, "|" + "---|" * 12]
    for s in summary:
        lines.append("| {} | {} | {} | {} | {} | {} | {} / {} / {} | {} | {} | {} | {}, {} | {} |"
                     .format(s.get("rate", ""), s["shape"], s["kind"], s["runs"], s["settled"],
                             s["within_5pct"], *("{:.2f}".format(v) if v is not None else "-"
                                                 for v in (s["t_bar_min"], s["t_bar_median"],
                                                           s["t_bar_max"])),
                             s["offline_t_bar"], s["collided"],
                             "{:.3f}".format(s["min_d12"]) if s["min_d12"] is not None else "-",
                             s["stale_gaps_total"], s["stale_gaps_max_run"],
                             s["rejected_total"]))
    return "\n".join(lines)


def report(paths, plot_path):
    """Summarise saved campaigns (one table, rows per rate, shape and kind)."""
    rows, offline, summary = [], {}, []
    for path in paths:
        with open(path, encoding="utf-8") as handle:
            data = json.load(handle)
        offline.update(data["offline"])
        rows += data["rows"]
        for s in summarise(data["rows"], data["offline"]):
            s["rate"] = data["args"]["rate"]
            summary.append(s)
    print(markdown(summary))
    loads = sorted(r["load"] for r in rows)
    print("\nruns {}, load average at the end of a run: median {}, max {}".format(
        len(rows), loads[len(loads) // 2], loads[-1]))
    if plot_path:
        plot(rows, offline, plot_path)
    return 0


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0],
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--shapes", default=",".join(SHAPES),
                        help="comma-separated shipped shapes (default: %(default)s)")
    parser.add_argument("--runs", type=int, default=30, help="runs per shape (30)")
    parser.add_argument("--rate", type=float, default=3.0, help="real-time factor (3)")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--kinds", default=",".join(KINDS),
                        help="run kinds taken in turn (default: %(default)s)")
    parser.add_argument("--duration", type=float, default=150.0,
                        help="end a launch after this many s of formation data (150)")
    parser.add_argument("--launch-args", default="",
                        help="more sim.launch args, space-separated (e.g. max_lag:=0, or "
                             "ports: command_port:=7800 mocap_port:=7801 ...)")
    parser.add_argument("--json", metavar="OUT.json")
    parser.add_argument("--plot", metavar="OUT.png")
    parser.add_argument("--from-json", metavar="IN.json", nargs="+",
                        help="no launch: summarise (and plot) the rows of earlier --json files")
    args = parser.parse_args(argv)
    # a SIGTERM unwinds like CTRL-C, so that a run's CPU hog is killed with the campaign
    signal.signal(signal.SIGTERM, lambda *_: sys.exit(143))
    if args.from_json:
        return report(args.from_json, args.plot)
    shapes = [s for s in args.shapes.split(",") if s]
    kinds = [k for k in args.kinds.split(",") if k]
    bad = [k for k in kinds if k not in KINDS]
    if bad:
        parser.error("--kinds: unknown {} (choose from {})".format(bad, ", ".join(KINDS)))
    rng = random.Random(args.seed)
    offline = {s: offline_t_bar(s) for s in shapes}
    print("offline t_bar: " + json.dumps(offline), flush=True)
    env = dict(os.environ)
    rows = []
    with tempfile.TemporaryDirectory() as workdir:
        # the command links signed, as make run's: sim.launch's key_file defaults to
        # AIRGROUND_KEY_FILE (a peer without a key would refuse to start)
        if not env.get("AIRGROUND_KEY_FILE"):
            from airground_formation.station.signing import write_key
            env["AIRGROUND_KEY_FILE"] = os.path.join(workdir, "links.key")
            write_key(env["AIRGROUND_KEY_FILE"])
        k = 0
        for i in range(args.runs):
            for shape in shapes:
                kind = kinds[i % len(kinds)]
                row = run_one(k, shape, kind, args.rate, args.duration, rng, workdir, env,
                              args.launch_args.split())
                k += 1
                rows.append(row)
                print("run {:3d} {:15s} {:5s} t_bar {} (offline {}) min d12 {} stale gaps {} "
                      "warnings {} rejected {} load {} ({} s wall, {} s sim, held {} s){}".format(
                          row["run"], shape, kind, row.get("t_bar"), offline[shape],
                          row.get("min_d12"),
                          {b: g["gaps"] for b, g in row.get("stale_gaps", {}).items()},
                          row.get("stale_warnings"), row.get("rejected"), row["load"],
                          row["wall_s"], row.get("sim_s"), row.get("paced_wall_s"), " ERROR " + row["error"] if "error" in row else ""),
                      flush=True)
                if args.json:   # keep what was measured if the campaign is cut short
                    with open(args.json, "w", encoding="utf-8") as handle:
                        json.dump({"args": vars(args), "offline": offline, "rows": rows},
                                  handle, indent=1)
    summary = summarise(rows, offline)
    for s in summary:
        print("summary: " + json.dumps(s))
    if args.json:
        with open(args.json, "w", encoding="utf-8") as handle:
            json.dump({"args": vars(args), "offline": offline, "rows": rows,
                       "summary": summary}, handle, indent=1)
    if args.plot:
        plot(rows, offline, args.plot)
    failed = [r for r in rows if "error" in r or r["collided"]
              or (r["kind"] != "pause" and (r["t_bar"] is None or abs(
                  r["t_bar"] - offline[r["shape"]]) > TOLERANCE * offline[r["shape"]]))]
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
