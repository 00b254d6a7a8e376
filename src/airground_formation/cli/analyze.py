"""``analyze``: formation errors, t-bar, collisions and distances from bags, without ROS."""

import argparse
import json
import os

from airground_formation.cli.common import check_plot_path, seconds_or_dash
from airground_formation.errors import AirGroundError


def _analysis_text(r) -> str:
    rep = r.report
    lines = ["bag {}: {} drone samples, {:.2f} to {:.2f} s".format(r.path, r.samples,
                                                                r.start, r.end)]
    if rep.damaged:
        lines.append("  damaged bag: {} whole messages recovered from {} chunks ({})".format(
            rep.messages, rep.chunks, "; ".join(rep.problems) or "truncated"))
    lines.append("  t_bar = {}  (t_bar_1 = {}, t_bar_2 = {}; eps = {:.2f} m)".format(
        seconds_or_dash(r.t_bar), seconds_or_dash(r.t_bar_1), seconds_or_dash(r.t_bar_2), r.epsilon))
    lines.append("  formation reached: {}; broken after reached: {}".format(
        "yes" if r.formation_reached else "no",
        ", ".join(_span(i) for i in r.broken_intervals) or "never"))
    lines.append("  collision: {} (min centre distance G1-G2 {:.3f} m)".format(
        ", ".join(_span(i) for i in r.collision_intervals) or "none", r.min_center_distance_12))
    for robot, dists in sorted(r.min_obstacle_distance.items()):
        if dists:
            clear = r.min_obstacle_clearance[robot]
            lines.append("  {} closest to: {}".format(robot, ", ".join(
                "{} {:.3f} m (clearance {:+.3f} m)".format(k, v, clear[k])
                for k, v in sorted(dists.items()))))
    if r.guard_active_s is not None:
        lines.append("  collision guard changed a command during {:.2f} s".format(
            r.guard_active_s))
    lines.append("  final errors (m): " + ", ".join("{:+.4f}".format(e) for e in r.final_errors))
    return "\n".join(lines)


def _span(interval) -> str:
    a, b = interval
    return "{:.2f}-{} s".format(a, "end" if b is None else "{:.2f}".format(b))


def _numbered(path: str, n: int, total: int) -> str:
    if total == 1:
        return path
    root, ext = os.path.splitext(path)
    return "{}_{}{}".format(root, n, ext)


def run(args: argparse.Namespace) -> int:
    from airground_formation.analysis.bag_analysis import analyze_bag, load_topic_map
    from airground_formation.study.scenario import load_scenario
    from airground_formation.synthesis.gains import load_controller_gains
    check_plot_path(args.plot)
    scenario = load_scenario(args.scenario)
    topics = load_topic_map(args.topics)
    r_ahead = load_controller_gains(scenario.gains_path).model.r
    if args.start is not None and args.end is not None and args.end <= args.start:
        raise AirGroundError("--end must be after --start")
    results = []
    for n, path in enumerate(args.bags, 1):
        if not os.path.isfile(path):
            raise AirGroundError("{}: no such bag".format(path))
        res = analyze_bag(path, scenario, topics=topics, epsilon=args.eps, start=args.start,
                          end=args.end, time_source=args.time, r=r_ahead,
                          csv_path=_numbered(args.csv, n, len(args.bags)) if args.csv else None)
        results.append(res)
        if args.plot:
            from airground_formation.study.figures import plot_formation
            window = "" if args.start is None and args.end is None else ", {}-{} s".format(
                args.start if args.start is not None else 0,
                args.end if args.end is not None else "end")
            plot_formation(_numbered(args.plot, n, len(args.bags)), scenario.target, r_ahead,
                           res.plot_drone_xy, res.plot_g1_pose, res.plot_g2_pose,
                           obstacles=scenario.obstacles, jammer_xy=res.plot_jammer_xy,
                           title="{} ({}{})".format(scenario.name, res.path, window))
    if args.json:
        data = [r.as_dict() for r in results]
        print(json.dumps(data[0] if len(data) == 1 else data))
        return 0
    for res in results:
        print(_analysis_text(res))
    if len(results) > 1:
        print("\n{:40s} {:>9} {:>9} {:>9} {:>9} {:>9}".format("bag", "t_bar", "t_bar_1",
                                                           "t_bar_2", "collided", "min d12"))
        for res in results:
            print("{:40s} {:>9} {:>9} {:>9} {:>9} {:>9.3f}".format(
                res.path[:40], *["-" if v is None else "{:.2f}".format(v)
                                 for v in (res.t_bar, res.t_bar_1, res.t_bar_2)],
                "yes" if res.collided else "no", res.min_center_distance_12))
    if args.csv:
        print("error series written to {}".format(args.csv if len(results) == 1 else
                                                   _numbered(args.csv, "N", 2)))
    if args.plot:
        print("figure written to {}".format(args.plot if len(results) == 1 else
                                            _numbered(args.plot, "N", 2)))
    return 0


def register(sub) -> None:
    """Add this command's parser to the dispatcher's subparsers."""
    ana = sub.add_parser("analyze", help="formation errors, t-bar and collisions from bags",
                         description="Analyse recorded or simulated bags (rosbags; no ROS needed).")
    ana.add_argument("bags", nargs="+", metavar="BAG")
    ana.add_argument("--scenario", required=True, metavar="NAME|FILE",
                     help="the scenario the bag ran (desired formation, epsilon)")
    ana.add_argument("--eps", type=float, default=None, help="epsilon of (33) (the scenario's)")
    ana.add_argument("--start", type=float, default=None, metavar="S",
                     help="window start, s from the first message")
    ana.add_argument("--end", type=float, default=None, metavar="S",
                     help="window end, s from the first message")
    ana.add_argument("--topics", metavar="FILE",
                     help="YAML {drone: /topic, g1: ..., g2: ..., jammer: ...} for other recordings")
    ana.add_argument("--time", choices=("header", "bag"), default="header",
                     help="header stamps (default) or bag record time")
    ana.add_argument("--json", action="store_true", help="print JSON on stdout (a list for several)")
    ana.add_argument("--csv", metavar="OUT.csv", help="write the error series")
    ana.add_argument("--plot", metavar="OUT.png", help="draw the trajectories (Figs. 6, 10-12)")
    ana.set_defaults(func=run)
