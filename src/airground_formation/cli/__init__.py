"""Command-line interface: ``python -m airground_formation <command> --help``."""

import argparse
import json
import math
import os
import sys
from typing import List, Optional

from airground_formation import __version__
from airground_formation.errors import AirGroundError

DESCRIPTION = """\
airground_formation: formation control of one quadrotor and two unicycles
(feedback linearisation, LMI gains, artificial potential fields).
Run '%(prog)s COMMAND --help' for the options of a command."""

GAINS_EPILOG = """\
Without --published the LMI (25) (or (36) for drone_measurement z_A_prime) is
solved and a gain chosen by the rule 'fastest certified decay, then smallest
gains' (README, section 'gains'); with --published the config's published
gains are evaluated. Either way the report gives the worst-case cost gamma of
the gains, the optimum gamma*, the closed-loop eigenvalues and the spectral
radius. Exit status: 0 on success (a synthesised gain is always Schur-stable),
2 on a bad config or a failed synthesis, 3 on an internal error.

examples:
  %(prog)s --config config/gains_simulation.yaml --published
  %(prog)s --config config/gains_experiment.yaml --json --out my_gains.yaml
"""


def _format_complex(z: complex) -> str:
    if abs(z.imag) < 5e-5:
        return "{:.4f}".format(z.real)
    return "{:.4f} {} {:.4f}i".format(z.real, "+" if z.imag >= 0 else "-", abs(z.imag))


def _gains_text(report, config_path: str) -> str:
    from airground_formation.synthesis import pole_summary
    g = report.gains
    lines = ["gains: {} ({}, drone measurement {})".format(config_path, g.source,
                                                          g.model.drone_measurement),
             "  gamma* (optimum of the LMI)  = {:.6f}".format(report.gamma_optimal),
             "  gamma  (worst case of gains) = {:.6f}  (relative gap {:.3g})".format(
                 report.gamma, report.relative_gap)]
    for name, mat in (("K_A", g.k_a), ("K_1", g.k_1), ("K_2", g.k_2)):
        rows = ["[" + ", ".join("{:9.4f}".format(x) for x in row) + "]" for row in mat]
        lines.append("  {} = {}".format(name, rows[0]))
        lines.extend("        " + r for r in rows[1:])
    lines.append("  closed-loop eigenvalues (multiplicity):")
    for z, mult in pole_summary(report.eigenvalues):
        lines.append("    {:>20}  mu = {}".format(_format_complex(z), mult))
    lines.append("  spectral radius = {:.6f}: {}".format(
        report.spectral_radius, "Schur-stable" if report.stable else "NOT stable"))
    if report.certified_decay is not None:
        lines.append("  certified decay bound rho_t = {:.6f}".format(report.certified_decay))
    return "\n".join(lines)


PLOT_FORMATS = (".png", ".pdf", ".svg")


def check_plot_path(path: Optional[str]) -> None:
    """Refuse a figure name matplotlib would not write, before any long work."""
    if path and os.path.splitext(path)[1].lower() not in PLOT_FORMATS:
        raise AirGroundError("--plot {}: the file name must end in {}".format(
            path, ", ".join(PLOT_FORMATS)))


def cmd_gains(args: argparse.Namespace) -> int:
    from airground_formation.gains import gains_file_text, load_gains_config
    from airground_formation.synthesis import evaluate_gains, synthesize_gains
    check_plot_path(args.plot)
    config = load_gains_config(args.config)
    if args.published:
        if config.published is None:
            raise AirGroundError("{}: published: missing, nothing to evaluate".format(args.config))
        report = evaluate_gains(config, config.published)
    else:
        report = synthesize_gains(config)
    if args.out:
        summary = {"source": report.gains.source, "config": os.path.basename(args.config),
                   "gamma": report.gamma, "gamma_optimal": report.gamma_optimal,
                   "spectral_radius": report.spectral_radius}
        with open(args.out, "w", encoding="utf-8") as handle:
            handle.write(gains_file_text(report.gains, summary))
    if args.plot:
        from airground_formation.plotting import plot_poles
        from airground_formation.synthesis import closed_loop_eigenvalues
        reference = None
        if not args.published and config.published is not None:
            reference = closed_loop_eigenvalues(config.model, config.published.stacked())
        plot_poles(args.plot, report.eigenvalues, reference=reference,
                   title="poles, {} gains ({})".format(report.gains.source,
                                                       os.path.basename(args.config)))
    if args.json:
        print(json.dumps(report.as_dict(), indent=None if args.compact else 2))
    else:
        print(_gains_text(report, args.config))
        if args.out:
            print("  gains written to {}".format(args.out))
        if args.plot:
            print("  pole plot written to {}".format(args.plot))
    return 0


SIMULATE_EPILOG = """\
modes (Section 4 of the paper):
  ideal      APF on, no disturbance
  no_apf     no repulsion; when the centres of G1 and G2 come within 2 d_Safe both ground
             robots halt for the rest of the run
  disturbed  APF on, d(k) ~ N(0, variance I_6) added to u (variance 0.1 unless --variance)
A collision (centres within 2 d_Safe = 0.26 m) is reported in every mode.

--runs N simulates the seeds SEED..SEED+N-1 as one batch and prints each run and a summary
(t-bar mean, median, 95th percentile; runs with a collision; runs that never settled).
--bag and --plot take a single run (the series of a batch are not kept).

examples:
  %(prog)s --scenario triangle_top
  %(prog)s --scenario line_segment --mode no_apf --plot line_no_apf.png
  %(prog)s --scenario triangle_right --mode disturbed --runs 1000 --json
  %(prog)s --scenario my_scenario.yaml --gains my_gains.yaml --bag run.bag
"""


def _display_path(path: str) -> str:
    """A path relative to the working directory when it lies below it."""
    rel = os.path.relpath(os.path.realpath(path))
    return path if rel.startswith("..") else rel


def _run_text(setup, res) -> str:
    from airground_formation.simulation import ERROR_COLUMNS

    def t(v):
        return "never" if v is None else "{:.2f} s".format(v)
    lines = ["  t_bar = {}  (t_bar_1 = {}, t_bar_2 = {}; eps = {:.2f} m)".format(
        t(res.t_bar), t(res.t_bar_1), t(res.t_bar_2), setup.scenario.epsilon),
        "  formation reached: {}".format("yes" if res.formation_reached else "no"),
        "  collision: {}; min centre distance G1-G2 = {:.3f} m (limit 2 d_Safe = {:.2f} m)".format(
            "at {:.2f} s".format(res.first_collision_time) if res.collided else "none",
            res.min_center_distance_12, 2 * setup.params.d_safe),
        "  final errors (m): " + ", ".join("{} {:+.4f}".format(n, e) for n, e in
                                           zip(ERROR_COLUMNS, res.final_errors))]
    return "\n".join(lines)


def cmd_simulate(args: argparse.Namespace) -> int:
    from airground_formation.scenario import load_scenario
    from airground_formation.simulation import batch_summary, make_setup, simulate
    from airground_formation.study import Progress, plot_run
    check_plot_path(args.plot)
    if args.runs < 1:
        raise AirGroundError("--runs must be at least 1, got {}".format(args.runs))
    if args.runs > 1 and (args.bag or args.plot):
        raise AirGroundError("--bag and --plot take a single run; drop --runs")
    scenario = load_scenario(args.scenario)
    setup = make_setup(scenario, args.mode, gains_path=args.gains,
                       disturbance_variance=args.variance)
    if args.full_drone:
        from dataclasses import replace
        setup = replace(setup, full_drone_model=True)
    seeds = list(range(args.seed, args.seed + args.runs))
    progress = Progress("simulate") if args.runs >= 50 and not args.quiet else None
    keep = args.runs == 1 and bool(args.bag or args.plot)
    results = simulate(setup, seeds=seeds, keep_series=keep, progress=progress)
    if args.bag:
        from airground_formation.bags import write_simulation_bag
        counts = write_simulation_bag(args.bag, results[0], 2 * setup.params.d_safe,
                                      scenario.epsilon)
    if args.plot:
        plot_run(args.plot, setup, results[0])
    header = "scenario {} ({}), mode {}, gains {}".format(
        scenario.name, _display_path(scenario.source), setup.mode,
        _display_path(args.gains or scenario.gains_path))
    if args.runs == 1:
        if args.json:
            print(json.dumps(results[0].as_dict()))
        else:
            print(header)
            print(_run_text(setup, results[0]))
    else:
        summary = batch_summary(results)
        if args.json:
            print(json.dumps({"scenario": scenario.name, "mode": setup.mode,
                              "runs": [r.as_dict() for r in results], "summary": summary}))
        else:
            print(header)
            print("  {:>8} {:>10} {:>10} {:>10} {:>9}".format("seed", "t_bar", "t_bar_1",
                                                             "t_bar_2", "collided"))
            for r in results:
                print("  {:>8} {:>10} {:>10} {:>10} {:>9}".format(
                    r.seed, *["-" if v is None else "{:.2f}".format(v)
                              for v in (r.t_bar, r.t_bar_1, r.t_bar_2)],
                    "yes" if r.collided else "no"))
            print("  summary: {runs} runs, t_bar mean {m}, median {md}, p95 {p}; {c} with a "
                  "collision; {n} never settled".format(
                      runs=summary["runs"], c=summary["collided"], n=summary["never_settled"],
                      m=_opt(summary["t_bar_mean"]), md=_opt(summary["t_bar_median"]),
                      p=_opt(summary["t_bar_p95"])))
    if not args.json:
        if args.bag:
            print("  bag written to {} ({} messages)".format(args.bag, sum(counts.values())))
        if args.plot:
            print("  figure written to {}".format(args.plot))
    return 0


def _opt(v) -> str:
    return "-" if v is None else "{:.2f} s".format(v)


def cmd_reproduce(args: argparse.Namespace) -> int:
    from airground_formation.study import write_reproduction
    if args.runs < 1:
        raise AirGroundError("--runs must be at least 1, got {}".format(args.runs))
    write_reproduction(args.out, args.figures, runs=args.runs, seed=args.seed,
                       progress=not args.quiet)
    print("wrote {} (figures in {})".format(args.out, args.figures))
    return 0


def _blackout(text: str):
    try:
        body, t0, t1 = text.split(":")
        return body, float(t0), float(t1)
    except ValueError:
        raise argparse.ArgumentTypeError("expected BODY:START:END, got {!r}".format(text)) from None


def _bad_poses(text: str):
    from airground_formation.stubworld import BAD_POSE_KINDS
    try:
        body, t0, t1, kind = text.split(":")
        window = body, float(t0), float(t1), kind
    except ValueError:
        raise argparse.ArgumentTypeError("expected BODY:START:END:KIND, got {!r}".format(
            text)) from None
    if kind not in BAD_POSE_KINDS:
        raise argparse.ArgumentTypeError("KIND must be one of {}, got {!r}".format(
            ", ".join(BAD_POSE_KINDS), kind))
    return window


def cmd_stub(args: argparse.Namespace) -> int:
    import logging
    from airground_formation.scenario import load_scenario
    from airground_formation.stub import StubServer, install_signal_handlers
    from airground_formation.stubworld import StubConfig, StubWorld
    logging.basicConfig(level=getattr(logging, args.log_level), format="stub: %(message)s")
    scenario = load_scenario(args.scenario)
    checks = (("--rate", args.rate, args.rate > 0), ("--mocap-rate", args.mocap_rate,
                                                     0 < args.mocap_rate <= 1000),
              ("--noise", args.noise, 0 <= args.noise <= 1), ("--latency", args.latency,
                                                             0 <= args.latency <= 1),
              ("--dropout", args.dropout, 0 <= args.dropout < 1),
              ("--watchdog", args.watchdog, args.watchdog > 0))
    for flag, value, ok in checks:
        if not (ok and math.isfinite(value)):
            raise AirGroundError("{} out of range: {}".format(flag, value))
    starts = {"drone": scenario.drone_start, "g1": scenario.g1_start, "g2": scenario.g2_start}
    if scenario.jammer_start is not None:
        starts["jammer"] = scenario.jammer_start
    for flag, windows in (("--blackout", args.blackout), ("--bad-poses", args.bad_poses),
                          ("--link-outage", args.link_outage)):
        for window in windows:
            if window[0] not in starts:
                raise AirGroundError("{}: no body {!r} in scenario {} (bodies: {})".format(
                    flag, window[0], scenario.name, ", ".join(sorted(starts))))
            if not (math.isfinite(window[1]) and math.isfinite(window[2])
                    and 0 <= window[1] < window[2]):
                raise AirGroundError("{}: need 0 <= START < END, got {}:{}".format(
                    flag, window[1], window[2]))
    config = StubConfig(mocap_rate=args.mocap_rate, mocap_noise=args.noise,
                        mocap_latency=args.latency, mocap_dropout=args.dropout,
                        blackouts=tuple(args.blackout), bad_poses=tuple(args.bad_poses),
                        link_outages=tuple(args.link_outage), watchdog=args.watchdog,
                        seed=args.seed)
    world = StubWorld(starts, config)
    try:
        server = StubServer(world, host=args.host, command_port=args.command_port,
                            mocap_addr=(args.mocap_host, args.mocap_port), rate=args.rate)
    except OSError as exc:
        raise AirGroundError("cannot listen on {}:{}: {}".format(args.host, args.command_port,
                                                                exc)) from None
    install_signal_handlers(server)
    print("stub: scenario {}, commands on tcp {}:{}, mocap to udp {}:{}, rate x{}".format(
        scenario.name, args.host, server.port, args.mocap_host, args.mocap_port, args.rate),
        flush=True)
    try:
        server.run(duration=args.duration)
    finally:
        c = server.counters
        print("stub: stopped at t = {:.2f} s; links {} opened, {} closed ({} by outages); "
              "frames {} used, {} rejected, {} unexpected; mocap {} sent, {} dropped, {} "
              "blacked out, {} corrupted; watchdog stops {}".format(
                  world.time, c.links_opened, c.links_closed, c.outage_closes, c.frames,
                  c.frames_rejected, c.unexpected, world.mocap.sent, world.mocap.dropped,
                  world.mocap.blacked_out, world.mocap.corrupted,
                  sum(u.watchdog_stops for u in world.unicycles.values())), flush=True)
        server.close()
    return 0


def _analysis_text(r) -> str:
    rep = r.report
    lines = ["bag {}: {} drone samples, {:.2f} to {:.2f} s".format(r.path, r.samples,
                                                                r.start, r.end)]
    if rep.damaged:
        lines.append("  damaged bag: {} whole messages recovered from {} chunks ({})".format(
            rep.messages, rep.chunks, "; ".join(rep.problems) or "truncated"))
    lines.append("  t_bar = {}  (t_bar_1 = {}, t_bar_2 = {}; eps = {:.2f} m)".format(
        _opt(r.t_bar), _opt(r.t_bar_1), _opt(r.t_bar_2), r.epsilon))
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


def cmd_analyze(args: argparse.Namespace) -> int:
    from airground_formation.analysis import analyze_bag, load_topic_map
    from airground_formation.gains import load_controller_gains
    from airground_formation.scenario import load_scenario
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
            from airground_formation.plotting import plot_formation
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


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="python -m airground_formation", description=DESCRIPTION,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--version", action="version", version="%(prog)s " + __version__)
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    sub.required = True
    gains = sub.add_parser("gains", help="LMI gain synthesis (25)/(36) or evaluation of gains",
                           description="Synthesise or evaluate the formation gains "
                                       "K = diag(K_A, K_1, K_2).",
                           epilog=GAINS_EPILOG,
                           formatter_class=argparse.RawDescriptionHelpFormatter)
    gains.add_argument("--config", required=True, metavar="FILE",
                       help="gains config (e.g. config/gains_simulation.yaml)")
    gains.add_argument("--published", action="store_true",
                       help="evaluate the config's published gains instead of solving the LMI")
    gains.add_argument("--json", action="store_true", help="print one JSON object on stdout")
    gains.add_argument("--compact", action="store_true", help="with --json: on one line")
    gains.add_argument("--plot", metavar="OUT.png", help="draw the poles and the unit circle")
    gains.add_argument("--out", metavar="GAINS.yaml",
                       help="write the gains in the form the controllers load")
    gains.set_defaults(func=cmd_gains)

    sim = sub.add_parser("simulate", help="offline study of Section 4: one run or a batch",
                         description="Simulate a scenario in closed loop (design.md section 3).",
                         epilog=SIMULATE_EPILOG, formatter_class=argparse.RawDescriptionHelpFormatter)
    sim.add_argument("--scenario", required=True, metavar="NAME|FILE",
                     help="a shipped scenario (triangle_top, line_segment, triangle_right) or a file")
    sim.add_argument("--mode", choices=("ideal", "no_apf", "disturbed"), default="ideal",
                     help="ideal (default), no_apf or disturbed")
    sim.add_argument("--seed", type=int, default=0, help="seed of the disturbance (0)")
    sim.add_argument("--runs", type=int, default=1, metavar="N", help="runs of seeds SEED.. (1)")
    sim.add_argument("--variance", type=float, default=None, metavar="V",
                     help="variance of each channel of d(k) in disturbed mode (0.1)")
    sim.add_argument("--gains", metavar="FILE",
                     help="gains file from 'gains --out' (default: the scenario's, published)")
    sim.add_argument("--full-drone", action="store_true",
                     help="drone model (3)-(4) with the Z-controller instead of (5)")
    sim.add_argument("--json", action="store_true", help="print JSON on stdout")
    sim.add_argument("--bag", metavar="OUT.bag", help="write a ROS 1 bag of the run")
    sim.add_argument("--plot", metavar="OUT.png", help="draw the trajectories (Figs. 6-8)")
    sim.add_argument("--quiet", action="store_true", help="no progress bar")
    sim.set_defaults(func=cmd_simulate)

    stub = sub.add_parser("stub", help="stand-in for FL-AIR, the JetBot drivers and Optitrack",
                          description="Simulate the drone, the robots and the mocap behind the "
                                      "sockets the real ones use (docs/protocol.md). Not a ROS "
                                      "node.")
    stub.add_argument("--scenario", required=True, metavar="NAME|FILE", help="start poses")
    stub.add_argument("--host", default="127.0.0.1", help="address of the command server")
    stub.add_argument("--command-port", type=int, default=7410, help="TCP port (7410)")
    stub.add_argument("--mocap-host", default="127.0.0.1", help="where mocap datagrams go")
    stub.add_argument("--mocap-port", type=int, default=7411, help="UDP port (7411)")
    stub.add_argument("--rate", type=float, default=1.0, help="real-time factor (1.0)")
    stub.add_argument("--duration", type=float, default=None, help="simulated seconds, then stop")
    stub.add_argument("--mocap-rate", type=float, default=120.0, help="Hz (120)")
    stub.add_argument("--noise", type=float, default=0.0002, help="mocap position noise, m (2e-4)")
    stub.add_argument("--latency", type=float, default=0.0, help="mocap latency, s (0)")
    stub.add_argument("--dropout", type=float, default=0.0, help="probability a sample is lost")
    stub.add_argument("--blackout", type=_blackout, action="append", default=[],
                      metavar="BODY:START:END", help="no mocap for BODY between two sim times")
    stub.add_argument("--bad-poses", type=_bad_poses, action="append", default=[],
                      metavar="BODY:START:END:KIND",
                      help="send bad poses of BODY between two sim times; KIND nan, inf, arena "
                           "(50 m out) or jump (2 m off)")
    stub.add_argument("--link-outage", type=_blackout, action="append", default=[],
                      metavar="BODY:START:END",
                      help="close BODY's command link at START and refuse it until END")
    stub.add_argument("--watchdog", type=float, default=0.25, help="command watchdog, s (0.25)")
    stub.add_argument("--seed", type=int, default=0, help="seed of the mocap noise (0)")
    stub.add_argument("--log-level", default="WARNING", choices=("DEBUG", "INFO", "WARNING"))
    stub.set_defaults(func=cmd_stub)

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
    ana.set_defaults(func=cmd_analyze)

    rep = sub.add_parser("reproduce", help="regenerate docs/reproduction.md and its figures",
                         description="Run the 3 shapes x 3 modes of Section 4 and write the "
                                     "table beside the paper's t-bar.")
    rep.add_argument("--out", default="docs/reproduction.md", help="(docs/reproduction.md)")
    rep.add_argument("--figures", default="docs/figures", help="(docs/figures)")
    rep.add_argument("--runs", type=int, default=200, help="Monte Carlo runs per disturbed case")
    rep.add_argument("--seed", type=int, default=0, help="first seed (0)")
    rep.add_argument("--quiet", action="store_true", help="no progress bar")
    rep.set_defaults(func=cmd_reproduce)
    return parser


def main(argv: Optional[List[str]] = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return args.func(args)
    except AirGroundError as exc:
        print("error: {}".format(exc), file=sys.stderr)
        return 2
    except OSError as exc:
        print("error: {}".format(exc), file=sys.stderr)
        return 2
    except Exception as exc:  # a bug, not a user error: say so without a traceback
        if os.environ.get("AIRGROUND_DEBUG"):
            raise
        print("error: unexpected {}: {} (set AIRGROUND_DEBUG=1 for the traceback)".format(
            type(exc).__name__, exc), file=sys.stderr)
        return 3
