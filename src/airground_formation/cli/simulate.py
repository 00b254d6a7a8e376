"""``simulate``: the offline study of Section 4, one run or a Monte Carlo batch."""

import argparse
import json

from airground_formation.cli.common import check_plot_path, display_path, seconds_or_dash
from airground_formation.errors import AirGroundError

SIMULATE_EPILOG = """\
modes (Section 4 of the paper):
  ideal      APF on, no disturbance
  no_apf     no repulsion; when the centres of G1 and G2 come within 2 d_Safe both ground
             robots halt for the rest of the run
  disturbed  APF on, d(k) ~ N(0, variance I_6) added to u (variance 0.1 unless --variance)
A collision (centres within 2 d_Safe = 0.26 m) is reported in every mode.

--start-delay AGENT=SECONDS (drone, g1 or g2; repeatable) holds that agent's controller at
zero output until SECONDS, as a node starting late would (t-bar still counts from t = 0); it
overrides the scenario's start_delay. --guard turns on the collision guard on the robots'
commands (core/guard.py, beyond the paper: off by default, and in the paper's reproduction);
the JSON then gains guard_active_s (time during which the guard changed a command) and
guard_infeasible_s (time during which it found no safe command and stopped a robot).

--avoidance paper|safe (overrides the scenario's avoidance key) chooses what acts between
the ground robots: paper, the APF (26)-(28) (G2 pushed by G1; the default); safe
(core/avoidance.py, beyond the paper), no repulsion between the robots, a circulation about
the other robot while its centre blocks the way to the goal, and the guard in reciprocal
form (it turns the guard on). Either way a formation whose points R are closer than
2 (d_Safe + R) + 0.03 = 0.65 m is refused (docs/safety.md, 'The safe mode').

--delay-steps D (or AGENT=D,... over drone, g1, g2; an agent left out: 0) delays each
agent's command by D samples of dt = 0.02 s (beyond the paper): the plant receives the
command sent D steps earlier, and nothing (zero) before the first arrives, the input delay
of 'gains --delay-steps' (synthesis/delay.py). 6 samples are 120 ms: the paper's simulation
gains are stable up to 4 (docs/study.md, "Delay margins and delay-certified gains").
0 (the default) is the paper's loop; with a delay the JSON also gives command_delay_steps.
With the guard on, its limits grow by 2 v_max x the robots' larger delay, and the feasible
spacing with them (docs/safety.md, "The link's delay").

--testbed FILE applies a model of the Section 5 testbed (study/testbed.py, beyond the
paper): the drone's inner attitude loop as a first-order lag (attitude_tau), a delay on
every agent's command (link_delay, in samples; added to --delay-steps) and the mocap's
position noise (mocap_noise); config/testbed_ardrone.yaml is the one fitted to the three
experiments (docs/reproduction.md, "The testbed model"). Without it, nothing changes.

--drone-bias ROLL,PITCH (rad) adds a constant attitude trim bias to the attitude the drone
flies, --drone-wind AX,AY (m/s^2, world frame) a steady wind's acceleration (beyond the
paper; they override the scenario's drone_bias / drone_wind). With the paper's PD law the
drone then settles off its goal (Fig. 10), by the closed loop's static gain
(docs/reproduction.md, "Integral action"); gains with a K_I ('gains --integral') remove it.

--noise-reading READING says how d(k) is made (study/noise.py; a Simulink model could have
made "gaussian noise with variance V" in any of these ways):
  per-step               N(0, V I_6) drawn every step dt = 0.02 s (the default, design.md)
  held:TS                a Random Number block of variance V and sample time TS: each draw
                         held over TS (a multiple of dt), or, TS dividing dt, the mean of the
                         dt/TS draws of a step (a faster block the continuous plant averages)
  band-limited:POWER,TS  a Band-Limited White Noise block: variance POWER/TS, held over TS
                         (or averaged as above); takes no --variance

--runs N simulates the seeds SEED..SEED+N-1 as one batch and prints each run and a summary
(t-bar mean, median, 95th percentile; runs with a collision; runs that never settled).
--bag and --plot take a single run (the series of a batch are not kept).

examples:
  %(prog)s --scenario triangle_top
  %(prog)s --scenario line_segment --mode no_apf --plot line_no_apf.png
  %(prog)s --scenario triangle_right --mode disturbed --runs 1000 --json
  %(prog)s --scenario my_scenario.yaml --gains my_gains.yaml --bag run.bag
  %(prog)s --scenario line_segment --start-delay g1=1.0 --guard --json
  %(prog)s --scenario line_segment --avoidance safe
  %(prog)s --scenario triangle_top --delay-steps 6 --gains config/gains_delay8.yaml
  %(prog)s --scenario triangle_top --delay-steps drone=6,g1=6,g2=6
  %(prog)s --scenario exp_triangle_top --testbed config/testbed_ardrone.yaml
  %(prog)s --scenario exp_triangle_top --drone-bias 0.02,0.0 --json
  %(prog)s --scenario exp_triangle_top --drone-bias 0.02,0.0 \
      --gains config/gains_experiment_integral.yaml --json
  %(prog)s --scenario line_segment --mode disturbed --runs 400 --noise-reading held:0.004
"""


def _run_text(setup, res) -> str:
    from airground_formation.study.simulation import ERROR_COLUMNS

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
    if res.guard_active_s is not None:
        lines.append("  guard: changed a command during {:.2f} s, no safe command during {:.2f} s"
                     .format(res.guard_active_s, res.guard_infeasible_s))
    return "\n".join(lines)


def parse_start_delays(items, base):
    """``--start-delay AGENT=SECONDS`` items over the scenario's delays ``base``."""
    from airground_formation.errors import ConfigError
    from airground_formation.study.scenario import parse_start_delay
    mapping = {}
    for item in items or ():
        agent, sep, seconds = item.partition("=")
        if not sep:
            raise AirGroundError("--start-delay {}: expected AGENT=SECONDS (agents: drone, g1, "
                                 "g2)".format(item))
        mapping[agent.strip()] = seconds.strip()
    try:
        return parse_start_delay(mapping, base=base)
    except ConfigError as exc:
        raise AirGroundError("--start-delay: {}: {}".format(exc.key, exc.message)) from None


def parse_delay_steps(text):
    """``--delay-steps D`` (every agent) or ``AGENT=D,...`` (drone, g1, g2; an agent left
    out: 0) as (drone, g1, g2) samples; a bad value is an AirGroundError naming the option."""
    from airground_formation.errors import ConfigError
    from airground_formation.study.simulation import (AGENTS, MAX_COMMAND_DELAY,
                                                      check_command_delay)

    def samples(item, value):
        try:
            return int(value.strip(), 10)
        except ValueError:
            raise AirGroundError("--delay-steps {}: {!r} is not a whole number of samples "
                                 "(D, or AGENT=D,... over {})".format(
                                     text, item, ", ".join(AGENTS))) from None
    text = text.strip()
    if "=" not in text:
        value = samples(text, text)
        if not 0 <= value <= MAX_COMMAND_DELAY:
            raise AirGroundError("--delay-steps {}: must be a whole number of samples in "
                                 "0..{}".format(text, MAX_COMMAND_DELAY))
        delays = (value,) * len(AGENTS)
    else:
        mapping = {}
        for item in text.split(","):
            agent, sep, value = item.partition("=")
            agent = agent.strip()
            if not sep or agent not in AGENTS:
                raise AirGroundError("--delay-steps {}: expected AGENT=D with AGENT one of {}, "
                                     "got {!r}".format(text, ", ".join(AGENTS), item))
            if agent in mapping:
                raise AirGroundError("--delay-steps {}: {} given twice".format(text, agent))
            mapping[agent] = samples(item, value)
        delays = tuple(mapping.get(a, 0) for a in AGENTS)
    try:
        return check_command_delay(delays)
    except ConfigError as exc:
        raise AirGroundError("--delay-steps {}: {}".format(text, exc.message)) from None


def _with_noise_reading(setup, args):
    """The setup with ``--noise-reading`` (band-limited takes no --variance)."""
    from dataclasses import replace
    from airground_formation.errors import ConfigError
    from airground_formation.study.noise import parse_noise_reading
    try:
        reading = parse_noise_reading(args.noise_reading)
        if reading.kind == "band-limited" and args.variance is not None:
            raise ConfigError("noise_reading", "band-limited:POWER,TS sets the variance "
                              "(POWER/TS): drop --variance")
        return replace(setup, noise_reading=reading)
    except ConfigError as exc:
        raise AirGroundError("--noise-reading: {}".format(exc.message)) from None


def run(args: argparse.Namespace) -> int:
    from airground_formation.cli.common import drone_disturbance_option
    from airground_formation.study.reproduction import Progress, plot_run
    from airground_formation.study.scenario import load_scenario
    from airground_formation.study.results import batch_summary
    from airground_formation.study.simulation import make_setup, simulate
    check_plot_path(args.plot)
    if args.runs < 1:
        raise AirGroundError("--runs must be at least 1, got {}".format(args.runs))
    if args.runs > 1 and (args.bag or args.plot):
        raise AirGroundError("--bag and --plot take a single run; drop --runs")
    scenario = load_scenario(args.scenario)
    if args.drone_bias is not None or args.drone_wind is not None:
        from dataclasses import replace
        scenario = replace(
            scenario,
            drone_bias=drone_disturbance_option("--drone-bias", args.drone_bias,
                                                scenario.drone_bias),
            drone_wind=drone_disturbance_option("--drone-wind", args.drone_wind,
                                                scenario.drone_wind))
    if args.avoidance is not None:
        from airground_formation.study.scenario import with_avoidance
        scenario = with_avoidance(scenario, args.avoidance)
    if args.start_delay or args.guard:
        from dataclasses import replace
        scenario = replace(scenario, guard=scenario.guard or args.guard,
                           guard_implied=scenario.guard_implied and not args.guard,
                           start_delay=parse_start_delays(args.start_delay, scenario.start_delay))
    setup = make_setup(scenario, args.mode, gains_path=args.gains,
                       disturbance_variance=args.variance)
    if args.full_drone:
        from dataclasses import replace
        setup = replace(setup, full_drone_model=True)
    setup = _with_noise_reading(setup, args)
    if args.delay_steps is not None:
        from dataclasses import replace
        setup = replace(setup, command_delay=parse_delay_steps(args.delay_steps))
    testbed = None
    if args.testbed is not None:
        from airground_formation.study.testbed import apply_testbed, load_testbed
        testbed = load_testbed(args.testbed)
        setup = apply_testbed(setup, testbed)
    delayed = any(setup.command_delay)
    seeds = list(range(args.seed, args.seed + args.runs))
    progress = Progress("simulate") if args.runs >= 50 and not args.quiet else None
    keep = args.runs == 1 and bool(args.bag or args.plot)
    results = simulate(setup, seeds=seeds, keep_series=keep, progress=progress)
    if args.bag:
        from airground_formation.study.bags import write_simulation_bag
        counts = write_simulation_bag(args.bag, results[0], 2 * setup.params.d_safe,
                                      scenario.epsilon)
    if args.plot:
        plot_run(args.plot, setup, results[0])
    header = "scenario {} ({}), mode {}, gains {}".format(
        scenario.name, display_path(scenario.source), setup.mode,
        display_path(args.gains or scenario.gains_path))
    if scenario.avoidance != "paper":
        header += ", avoidance {}".format(scenario.avoidance)
    if testbed is not None:
        header += ", testbed {} ({}: attitude lag {:g} s, link delay {} samples, mocap " \
            "noise {:g} m)".format(testbed.name, display_path(args.testbed),
                                   testbed.attitude_tau, testbed.delay_steps(setup.dt),
                                   testbed.mocap_noise)
    if delayed:
        header += ", command delay {} samples (dt {:g} s)".format(
            ", ".join("{} {}".format(a, d) for a, d in zip(("drone", "g1", "g2"),
                                                          setup.command_delay)), setup.dt)
    if setup.mode == "disturbed":
        header += ", noise {} (V = {:g})".format(
            setup.noise_reading.label,
            setup.noise_reading.block_variance(setup.params.disturbance_variance))
    delay_key = {"command_delay_steps": dict(zip(("drone", "g1", "g2"), setup.command_delay))
                 } if delayed else {}
    if testbed is not None:
        delay_key["testbed"] = {"name": testbed.name, "attitude_tau": testbed.attitude_tau,
                                "link_delay_steps": testbed.delay_steps(setup.dt),
                                "mocap_noise": testbed.mocap_noise}
    if args.runs == 1:
        if args.json:
            print(json.dumps(dict(results[0].as_dict(), **delay_key)))
        else:
            print(header)
            print(_run_text(setup, results[0]))
    else:
        summary = batch_summary(results)
        if args.json:
            print(json.dumps(dict({"scenario": scenario.name, "mode": setup.mode,
                                   "runs": [r.as_dict() for r in results],
                                   "summary": summary}, **delay_key)))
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
                      m=seconds_or_dash(summary["t_bar_mean"]), md=seconds_or_dash(summary["t_bar_median"]),
                      p=seconds_or_dash(summary["t_bar_p95"])))
    if not args.json:
        if args.bag:
            print("  bag written to {} ({} messages)".format(args.bag, sum(counts.values())))
        if args.plot:
            print("  figure written to {}".format(args.plot))
    return 0


def register(sub) -> None:
    """Add this command's parser to the dispatcher's subparsers."""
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
    # -- the noise of (15): its reading (study/noise.py) --
    sim.add_argument("--noise-reading", default="per-step", metavar="READING",
                     help="per-step (default), held:TS or band-limited:POWER,TS (see below)")
    sim.add_argument("--gains", metavar="FILE",
                     help="gains file from 'gains --out' (default: the scenario's, published)")
    sim.add_argument("--full-drone", action="store_true",
                     help="drone model (3)-(4) with the Z-controller instead of (5)")
    sim.add_argument("--start-delay", action="append", metavar="AGENT=SECONDS",
                     help="start that agent's controller late (drone, g1, g2; repeatable)")
    sim.add_argument("--guard", action="store_true",
                     help="collision guard on the robots' commands (beyond the paper)")
    sim.add_argument("--avoidance", choices=("paper", "safe"), default=None,
                     help="between the robots: paper (the APF; default: the scenario's) or "
                          "safe (no repulsion, circulation, reciprocal guard)")
    sim.add_argument("--delay-steps", metavar="D|AGENT=D,...",
                     help="input delay of D samples on each agent's command (drone, g1, g2; "
                          "e.g. 6, or drone=6,g1=6,g2=6; 0: none, the default)")
    sim.add_argument("--testbed", metavar="FILE",
                     help="the Section 5 testbed model (config/testbed_ardrone.yaml: the "
                          "drone's attitude lag, the link's delay, the mocap's noise; beyond "
                          "the paper)")
    sim.add_argument("--drone-bias", metavar="ROLL,PITCH",
                     help="drone attitude trim bias, rad (beyond the paper)")
    sim.add_argument("--drone-wind", metavar="AX,AY",
                     help="steady wind acceleration on the drone, m/s^2, world frame")
    sim.add_argument("--json", action="store_true", help="print JSON on stdout")
    sim.add_argument("--bag", metavar="OUT.bag", help="write a ROS 1 bag of the run")
    sim.add_argument("--plot", metavar="OUT.png", help="draw the trajectories (Figs. 6-8)")
    sim.add_argument("--quiet", action="store_true", help="no progress bar")
    sim.set_defaults(func=run)
