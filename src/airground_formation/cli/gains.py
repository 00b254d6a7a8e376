"""``gains``: the LMI gain synthesis (25)/(36), or the evaluation of published gains."""

import argparse
import json
import os

from airground_formation.cli.common import check_plot_path
from airground_formation.errors import AirGroundError

GAINS_EPILOG = """\
Without --published the LMI (25) (or (36) for drone_measurement z_A_prime) is
solved and a gain chosen by the rule 'fastest certified decay, then smallest
gains' (docs/study.md, 'The gains tool'); with --published the config's published
gains are evaluated. Either way the report gives the worst-case cost gamma of
the gains, the optimum gamma*, the closed-loop eigenvalues and the spectral
radius. With --integral the drone's error state is augmented with the integrals
of e_Ax, e_Ay (weighted --integral-weight W in Q_e, default 100) and the same rule
synthesises K_I with K_A, K_1, K_2, certified on the augmented system
(synthesis/integral.py); the gains file then carries K_I (files without it: K_I = 0).
With --delay-steps D the input is taken to act D samples (D x dt s) late
(synthesis/delay.py): the report adds the spectral radius at every constant
delay 0..D (exact augmented model, state [e, u(k-d), ..., u(k-1)]), the delay
margin (the largest D' stable at every delay 0..D', searched up to max(50, D))
and the first unstable delay, for the published gains (D <= 100) as for any
gains it reports; without --published the gains are synthesised certified for a
delay varying in [0, D] (D <= 12): a common quadratic Lyapunov function of the
switched delay model for each channel, smallest gamma first, then fastest
certified decay, then smallest gains; not with --integral. JSON keys
delay_steps, delay_margin_steps, first_unstable_delay_steps,
delay_spectral_radii, stable_at_every_delay, delay_certified_decay.
Exit status: 0 on success (a synthesised gain is always Schur-stable),
2 on a bad config or a failed synthesis, 3 on an internal error.

examples:
  %(prog)s --config config/gains_simulation.yaml --published
  %(prog)s --config config/gains_experiment.yaml --json --out my_gains.yaml
  %(prog)s --config config/gains_experiment.yaml --integral \
      --out config/gains_experiment_integral.yaml
  %(prog)s --config config/gains_simulation.yaml --published --delay-steps 8
  %(prog)s --config config/gains_simulation.yaml --delay-steps 8 \
      --out config/gains_delay8.yaml
"""

#: Largest --delay-steps: evaluation (augmented models of 8 + 6 D states) and synthesis.
MAX_EVALUATION_DELAY = 100


def _format_complex(z: complex) -> str:
    if abs(z.imag) < 5e-5:
        return "{:.4f}".format(z.real)
    return "{:.4f} {} {:.4f}i".format(z.real, "+" if z.imag >= 0 else "-", abs(z.imag))


def _gains_text(report, config_path: str) -> str:
    from airground_formation.synthesis.lmi import pole_summary
    g = report.gains
    lines = ["gains: {} ({}, drone measurement {})".format(config_path, g.source,
                                                          g.model.drone_measurement),
             "  gamma* (optimum of the LMI)  = {:.6f}".format(report.gamma_optimal),
             "  gamma  (worst case of gains) = {:.6f}  (relative gap {:.3g})".format(
                 report.gamma, report.relative_gap)]
    mats = [("K_A", g.k_a)] + ([("K_I", g.integral_gain)] if g.has_integral else []) + [
        ("K_1", g.k_1), ("K_2", g.k_2)]
    for name, mat in mats:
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


def delay_steps(text: str) -> int:
    """argparse type of --delay-steps: an integer number of samples >= 0."""
    try:
        value = int(text, 10)
    except ValueError:
        raise argparse.ArgumentTypeError(
            "must be an integer number of samples >= 0, got {!r}".format(text)) from None
    if value < 0:
        raise argparse.ArgumentTypeError("must be >= 0 samples, got {}".format(value))
    if value > MAX_EVALUATION_DELAY:
        raise argparse.ArgumentTypeError("must be <= {} samples, got {}".format(
            MAX_EVALUATION_DELAY, value))
    return value


def _delay_text(analysis, gamma_delay=None) -> str:
    dt = analysis.dt
    lines = ["  input delay D = {} samples ({:.3f} s): spectral radius at each constant "
             "delay".format(analysis.delay_steps, analysis.delay_steps * dt)]
    for d, radius in enumerate(analysis.spectral_radii):
        lines.append("    d = {:2d} ({:.3f} s): {:.6f}{}".format(
            d, d * dt, radius, "" if radius < 1.0 else "  NOT stable"))
    lines.append("  {} at every constant delay 0..{}".format(
        "stable" if analysis.stable_at_every_delay else "NOT stable", analysis.delay_steps))
    m = analysis.margin
    if m.margin_steps is None:
        lines.append("  delay margin: none (not stable without delay)")
    elif m.first_unstable_steps is None:
        lines.append("  delay margin >= {} samples ({:.3f} s): no unstable constant delay up "
                     "to {}".format(m.margin_steps, m.margin_steps * dt, m.searched_steps))
    else:
        lines.append("  delay margin = {} samples ({:.3f} s); first unstable delay = {} "
                     "samples ({:.3f} s), spectral radius {:.6f}".format(
                         m.margin_steps, m.margin_steps * dt, m.first_unstable_steps,
                         m.first_unstable_steps * dt, m.spectral_radii[-1]))
    if analysis.certified_decay is not None:
        lines.append("  certified for every delay varying in [0, {}]: rate {:.6f} (common "
                     "Lyapunov function per channel)".format(analysis.delay_steps,
                                                              analysis.certified_decay))
    if gamma_delay is not None:
        lines.append("  gamma_D (smallest gamma with the certificate) = {:.6f}".format(
            gamma_delay))
    return "\n".join(lines)


def run(args: argparse.Namespace) -> int:
    from airground_formation.synthesis.gains import gains_file_text, load_gains_config
    from airground_formation.synthesis.lmi import evaluate_gains, synthesize_gains
    check_plot_path(args.plot)
    config = load_gains_config(args.config)
    if args.integral_weight is not None and not args.integral:
        raise AirGroundError("--integral-weight needs --integral")
    if args.integral and args.published:
        raise AirGroundError("--integral synthesises gains: drop --published")
    delay = args.delay_steps
    if delay is not None and args.integral:
        raise AirGroundError("--delay-steps with --integral: the delay-certified synthesis "
                             "has no integral action; drop one of them")
    weight = None
    analysis = None
    gamma_delay = None
    if args.integral:
        import math
        from airground_formation.synthesis.integral import (DEFAULT_INTEGRAL_WEIGHT,
                                                            synthesize_integral_gains)
        weight = DEFAULT_INTEGRAL_WEIGHT if args.integral_weight is None else args.integral_weight
        if not (math.isfinite(weight) and weight >= 0):
            raise AirGroundError("--integral-weight must be finite and >= 0, got {}".format(
                weight))
        report = synthesize_integral_gains(config, weight)
    elif args.published:
        if config.published is None:
            raise AirGroundError("{}: published: missing, nothing to evaluate".format(args.config))
        report = evaluate_gains(config, config.published)
    elif delay is not None:
        import sys
        from airground_formation.synthesis.delay import (MAX_SYNTHESIS_DELAY,
                                                          synthesize_delay_gains)
        if delay > MAX_SYNTHESIS_DELAY:
            raise AirGroundError("--delay-steps: the synthesis takes at most {} samples, "
                                 "got {}".format(MAX_SYNTHESIS_DELAY, delay))

        def progress(line):
            print("gains: " + line, file=sys.stderr, flush=True)

        progress("synthesising gains certified for a delay varying in [0, {}] samples (LMI "
                 "rounds: about 10 s at D = 8, a minute at 12)".format(delay))
        result = synthesize_delay_gains(config, delay, progress=progress)
        report, analysis, gamma_delay = result.report, result.analysis, result.gamma_delay
    else:
        report = synthesize_gains(config)
    if delay is not None and analysis is None:
        from airground_formation.synthesis.delay import analyse_delay
        analysis = analyse_delay(report.gains, delay)
    if args.out:
        summary = {"source": report.gains.source, "config": os.path.basename(args.config),
                   "gamma": report.gamma, "gamma_optimal": report.gamma_optimal,
                   "spectral_radius": report.spectral_radius}
        if weight is not None:
            summary["integral_weight"] = weight
            summary["certified_decay"] = report.certified_decay
        if analysis is not None:
            summary["delay_steps"] = analysis.delay_steps
            summary["delay_margin_steps"] = analysis.margin.margin_steps
            summary["first_unstable_delay_steps"] = analysis.margin.first_unstable_steps
            if analysis.certified_decay is not None:
                summary["certified_decay"] = report.certified_decay
                summary["gamma_delay"] = gamma_delay
        with open(args.out, "w", encoding="utf-8") as handle:
            handle.write(gains_file_text(report.gains, summary))
    if args.plot:
        from airground_formation.study.figures import plot_poles
        from airground_formation.synthesis.lmi import closed_loop_eigenvalues
        reference = None
        if not args.published and config.published is not None:
            reference = closed_loop_eigenvalues(config.model, config.published.stacked())
        plot_poles(args.plot, report.eigenvalues, reference=reference,
                   title="poles, {} gains ({})".format(report.gains.source,
                                                       os.path.basename(args.config)))
    if args.json:
        out = report.as_dict()
        if weight is not None:
            out["integral_weight"] = weight
        if analysis is not None:
            out.update(analysis.as_dict())
            if gamma_delay is not None:
                out["gamma_delay"] = gamma_delay
        print(json.dumps(out, indent=None if args.compact else 2))
    else:
        print(_gains_text(report, args.config))
        if analysis is not None:
            print(_delay_text(analysis, gamma_delay))
        if args.out:
            print("  gains written to {}".format(args.out))
        if args.plot:
            print("  pole plot written to {}".format(args.plot))
    return 0


def register(sub) -> None:
    """Add this command's parser to the dispatcher's subparsers."""
    gains = sub.add_parser("gains", help="LMI gain synthesis (25)/(36) or evaluation of gains",
                           description="Synthesise or evaluate the formation gains "
                                       "K = diag(K_A, K_1, K_2).",
                           epilog=GAINS_EPILOG,
                           formatter_class=argparse.RawDescriptionHelpFormatter)
    gains.add_argument("--config", required=True, metavar="FILE",
                       help="gains config (e.g. config/gains_simulation.yaml)")
    gains.add_argument("--published", action="store_true",
                       help="evaluate the config's published gains instead of solving the LMI")
    gains.add_argument("--integral", action="store_true",
                       help="integral action for the drone: synthesise K_I with the rest "
                            "(augmented error system, beyond the paper)")
    gains.add_argument("--integral-weight", type=float, default=None, metavar="W",
                       help="with --integral: weight of the integrals in Q_e (100)")
    gains.add_argument("--delay-steps", type=delay_steps, default=None, metavar="D",
                       help="input delay of D samples (integer >= 0): report the spectral "
                            "radius at every constant delay 0..D, the delay margin and the "
                            "first unstable delay; without --published, synthesise gains "
                            "certified for a delay varying in [0, D] (D <= 12)")
    gains.add_argument("--json", action="store_true", help="print one JSON object on stdout")
    gains.add_argument("--compact", action="store_true", help="with --json: on one line")
    gains.add_argument("--plot", metavar="OUT.png", help="draw the poles and the unit circle")
    gains.add_argument("--out", metavar="GAINS.yaml",
                       help="write the gains in the form the controllers load")
    gains.set_defaults(func=run)
