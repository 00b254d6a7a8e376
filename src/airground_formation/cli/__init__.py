"""Command-line interface: ``python -m airground_formation <command> --help``.

A thin dispatcher: each command is a module of this package with ``register(sub)``,
which adds its parser, and ``run(args)``, which does the work and returns the exit
status (0 success, 2 a user's error, 3 an internal one). An error of the library that
carries an ``exit_status`` of its own ends with it: the JetBot driver's motor bus failing
(robot.backends.MotorBusError) is 4, not a user's error.
"""

import argparse
import os
import sys
from typing import List, Optional

from airground_formation import __version__
from airground_formation.cli import (analyze, drone_link, gains, jetbot, keygen, reproduce,
                                     simulate, stub)
from airground_formation.errors import AirGroundError

DESCRIPTION = """\
airground_formation: formation control of one quadrotor and two unicycles
(feedback linearisation, LMI gains, artificial potential fields).
Run '%(prog)s COMMAND --help' for the options of a command."""

#: The commands in the order ``--help`` lists them.
COMMANDS = (gains, simulate, stub, analyze, reproduce, jetbot, drone_link, keygen)


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="python -m airground_formation", description=DESCRIPTION,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--version", action="version", version="%(prog)s " + __version__)
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    sub.required = True
    for command in COMMANDS:
        command.register(sub)
    return parser


def main(argv: Optional[List[str]] = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return args.func(args)
    except AirGroundError as exc:
        print("error: {}".format(exc), file=sys.stderr)
        return getattr(exc, "exit_status", 2)
    except OSError as exc:
        # a file or an address of the user's (the JetBot driver's motor bus errors are
        # handled in the driver, and reach here as MotorBusError, never as OSError)
        print("error: {}".format(exc), file=sys.stderr)
        return 2
    except Exception as exc:  # a bug, not a user error: say so without a traceback
        if os.environ.get("AIRGROUND_DEBUG"):
            raise
        print("error: unexpected {}: {} (set AIRGROUND_DEBUG=1 for the traceback)".format(
            type(exc).__name__, exc), file=sys.stderr)
        return 3
