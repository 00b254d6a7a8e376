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
Exit status: 0 on success (a synthesised gain is always Schur-stable),
2 on a bad config or a failed synthesis, 3 on an internal error.

examples:
  %(prog)s --config config/gains_simulation.yaml --published
  %(prog)s --config config/gains_experiment.yaml --json --out my_gains.yaml
  %(prog)s --config config/gains_experiment.yaml --integral \
      --out config/gains_experiment_integral.yaml
"""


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


def run(args: argparse.Namespace) -> int:
    from airground_formation.synthesis.gains import gains_file_text, load_gains_config
    from airground_formation.synthesis.lmi import evaluate_gains, synthesize_gains
    check_plot_path(args.plot)
    config = load_gains_config(args.config)
    if args.integral_weight is not None and not args.integral:
        raise AirGroundError("--integral-weight needs --integral")
    if args.integral and args.published:
        raise AirGroundError("--integral synthesises gains: drop --published")
    weight = None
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
    else:
        report = synthesize_gains(config)
    if args.out:
        summary = {"source": report.gains.source, "config": os.path.basename(args.config),
                   "gamma": report.gamma, "gamma_optimal": report.gamma_optimal,
                   "spectral_radius": report.spectral_radius}
        if weight is not None:
            summary["integral_weight"] = weight
            summary["certified_decay"] = report.certified_decay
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
        print(json.dumps(out, indent=None if args.compact else 2))
    else:
        print(_gains_text(report, args.config))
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
    gains.add_argument("--json", action="store_true", help="print one JSON object on stdout")
    gains.add_argument("--compact", action="store_true", help="with --json: on one line")
    gains.add_argument("--plot", metavar="OUT.png", help="draw the poles and the unit circle")
    gains.add_argument("--out", metavar="GAINS.yaml",
                       help="write the gains in the form the controllers load")
    gains.set_defaults(func=run)
