"""``reproduce``: regenerate docs/reproduction.md and its figures."""

import argparse
import json
import math
import sys

from airground_formation.errors import AirGroundError


def _live_runs(args: argparse.Namespace, report):
    """(runs as dicts, why not) of Section 5 on the live graph."""
    import shutil
    import tempfile
    from airground_formation.live.runs import LIVE_SCENARIOS, run_campaign
    if args.live_seeds == 0:
        return None, "--live-seeds 0"
    if shutil.which("roslaunch") is None:
        print("reproduce: roslaunch is not on PATH (source scripts/env.sh after make setup): "
              "the live graph's section is left out", file=sys.stderr)
        return None, "no roslaunch on this machine"
    workdir = tempfile.mkdtemp(prefix="airground_live_")
    try:
        runs = run_campaign(LIVE_SCENARIOS, range(args.seed, args.seed + args.live_seeds),
                            args.live_rate, workdir, report=report, jobs=args.live_jobs)
    finally:
        shutil.rmtree(workdir, ignore_errors=True)
    rows = [r.as_dict() for r in runs]
    if args.live_json:
        with open(args.live_json, "w", encoding="utf-8") as handle:
            json.dump(rows, handle, indent=1)
    return rows, ""


def _fit_testbed(args: argparse.Namespace) -> int:
    """--fit-testbed OUT: the grid search of study/testbed.py, written as a testbed file."""
    from airground_formation.study.reproduction import Progress
    from airground_formation.study.testbed import fit_testbed, testbed_yaml
    fit = fit_testbed(progress=None if args.quiet else Progress("fit-testbed"))
    with open(args.fit_testbed, "w", encoding="utf-8") as handle:
        handle.write(testbed_yaml(fit))
    print("fit-testbed: attitude_tau {:g} s, link_delay {:g} s, largest t-bar error {:.1f} % "
          "({}); wrote {}".format(fit.model.attitude_tau, fit.model.link_delay,
                                  100 * fit.max_error, ", ".join(
                                      "{} {:.2f} s".format(n, t) for n, t in fit.t_bars.items()),
                                  args.fit_testbed))
    return 0


def _existing_section(path: str, heading: str, option: str, what: str) -> str:
    """The text of the existing document at ``path``, which must hold ``heading`` (the
    section ``option`` rewrites); AirGroundError naming the option otherwise."""
    try:
        with open(path, encoding="utf-8") as handle:
            text = handle.read()
    except OSError as exc:
        raise AirGroundError("{} rewrites the {} section of an existing {}: {}".format(
            option, what, path, exc))
    if heading not in text:
        raise AirGroundError("{} has no '{}' section to rewrite".format(path, heading.strip()))
    return text


def _testbed_only(args: argparse.Namespace) -> int:
    """--testbed-only: rewrite the testbed section of an existing --out."""
    from airground_formation.study.reproduction import experiments_testbed_section
    from airground_formation.study.testbed import TESTBED_HEADING
    text = _existing_section(args.out, TESTBED_HEADING, "--testbed-only", "testbed")
    start = text.index(TESTBED_HEADING)
    end = text.find("\n## ", start + len(TESTBED_HEADING))
    end = len(text) if end < 0 else end
    text = text[:start] + experiments_testbed_section(args.testbed) + text[end:]
    with open(args.out, "w", encoding="utf-8") as handle:
        handle.write(text)
    print("wrote the testbed section of {}".format(args.out))
    return 0


def run(args: argparse.Namespace) -> int:
    from airground_formation.study.reproduction import (LIVE_HEADING, live_graph_section,
                                                        write_reproduction)
    for name in ("runs", "sweep_runs", "cone_draws"):
        if getattr(args, name) < 1:
            raise AirGroundError("--{} must be at least 1, got {}".format(
                name.replace("_", "-"), getattr(args, name)))
    if args.live_jobs < 1:
        raise AirGroundError("--live-jobs must be at least 1, got {}".format(args.live_jobs))
    if args.live_seeds < 0:
        raise AirGroundError("--live-seeds must be 0 or more, got {}".format(args.live_seeds))
    if not (math.isfinite(args.live_rate) and 0 < args.live_rate <= 10):
        raise AirGroundError("--live-rate must be in (0, 10], got {}".format(args.live_rate))
    report = None if args.quiet else (lambda line: print(line, file=sys.stderr, flush=True))
    if sum(bool(x) for x in (args.fit_testbed, args.testbed_only, args.live_only)) > 1:
        raise AirGroundError("--fit-testbed, --testbed-only and --live-only each do one job: "
                             "give one of them")
    if args.testbed:   # read before the long work, so that a typo costs nothing
        from airground_formation.study.testbed import load_testbed
        load_testbed(args.testbed)
    if args.fit_testbed:
        return _fit_testbed(args)
    if args.testbed_only:
        return _testbed_only(args)
    if args.live_only:
        text = _existing_section(args.out, LIVE_HEADING, "--live-only", "live")
        live_results, why = _live_runs(args, report)
        text = text[:text.index(LIVE_HEADING)] + live_graph_section(live_results, why)
        with open(args.out, "w", encoding="utf-8") as handle:
            handle.write(text)
        print("wrote the live section of {}".format(args.out))
        return 0
    live_results, why = _live_runs(args, report)
    write_reproduction(args.out, args.figures, runs=args.runs, seed=args.seed,
                       progress=not args.quiet, sweep_runs=args.sweep_runs,
                       cone_draws=args.cone_draws, live_results=live_results,
                       live_missing=why, testbed_path=args.testbed)
    print("wrote {} (figures in {})".format(args.out, args.figures))
    return 0


def register(sub) -> None:
    """Add this command's parser to the dispatcher's subparsers."""
    rep = sub.add_parser("reproduce", help="regenerate docs/reproduction.md and its figures",
                         description="Run the 3 shapes x 3 modes of Section 4, the disturbed "
                                     "study as a distribution (Sigma = 0.1 I_6, a variance "
                                     "sweep, the likelihood of the paper's t-bar, the noise "
                                     "readings), Section 5 offline and the cones' order, "
                                     "Section 5 on the live graph (the stub-backed ROS "
                                     "graph, several seeds), and write them beside the "
                                     "paper's numbers.")
    rep.add_argument("--out", default="docs/reproduction.md", help="(docs/reproduction.md)")
    rep.add_argument("--figures", default="docs/figures", help="(docs/figures)")
    rep.add_argument("--runs", type=int, default=1000,
                     help="disturbed runs per shape at Sigma = 0.1 I_6 (1000)")
    rep.add_argument("--sweep-runs", type=int, default=600,
                     help="runs per shape and variance of the sweep, and per noise reading (600)")
    rep.add_argument("--cone-draws", type=int, default=40,
                     help="draws per cone layout of the cones' order study (40)")
    rep.add_argument("--seed", type=int, default=0, help="first seed (0)")
    rep.add_argument("--live-seeds", type=int, default=5, metavar="N",
                     help="stub seeds per scenario of Section 5 on the live graph (sim.launch "
                          "launches, needs the catkin build sourced); 0: "
                          "leave the live section out (5)")
    rep.add_argument("--live-rate", type=float, default=3.0, metavar="R",
                     help="real-time factor of the live runs, paced (3)")
    rep.add_argument("--live-jobs", type=int, default=2, metavar="J",
                     help="live launches side by side, each on its own ports (2)")
    rep.add_argument("--live-json", metavar="OUT.json", help="also write the live runs here")
    rep.add_argument("--live-only", action="store_true",
                     help="run only the live graph and rewrite only its section of --out")
    rep.add_argument("--testbed", metavar="FILE",
                     help="the testbed file of Section 5's testbed section "
                          "(config/testbed_ardrone.yaml)")
    rep.add_argument("--testbed-only", action="store_true",
                     help="rewrite only the testbed section of --out")
    rep.add_argument("--fit-testbed", metavar="OUT.yaml",
                     help="fit the testbed model to the three experiments' t-bar (a grid "
                          "search, 15 s here) and write it as a testbed file; nothing else")
    rep.add_argument("--quiet", action="store_true", help="no progress lines on stderr")
    rep.set_defaults(func=run)
