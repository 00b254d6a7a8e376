"""``reproduce``: regenerate docs/reproduction.md and its figures."""

import argparse

from airground_formation.errors import AirGroundError


def run(args: argparse.Namespace) -> int:
    from airground_formation.study.reproduction import write_reproduction
    if args.runs < 1:
        raise AirGroundError("--runs must be at least 1, got {}".format(args.runs))
    write_reproduction(args.out, args.figures, runs=args.runs, seed=args.seed,
                       progress=not args.quiet)
    print("wrote {} (figures in {})".format(args.out, args.figures))
    return 0


def register(sub) -> None:
    """Add this command's parser to the dispatcher's subparsers."""
    rep = sub.add_parser("reproduce", help="regenerate docs/reproduction.md and its figures",
                         description="Run the 3 shapes x 3 modes of Section 4 and write the "
                                     "table beside the paper's t-bar.")
    rep.add_argument("--out", default="docs/reproduction.md", help="(docs/reproduction.md)")
    rep.add_argument("--figures", default="docs/figures", help="(docs/figures)")
    rep.add_argument("--runs", type=int, default=200, help="Monte Carlo runs per disturbed case")
    rep.add_argument("--seed", type=int, default=0, help="first seed (0)")
    rep.add_argument("--quiet", action="store_true", help="no progress bar")
    rep.set_defaults(func=run)
