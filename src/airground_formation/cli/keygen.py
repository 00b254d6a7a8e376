"""``keygen``: a new key for the signed command links (docs/protocol.md, "Keys")."""

import argparse

DESCRIPTION = """\
Write a new random 32-byte key for the signed command links (docs/protocol.md, "Signed
frames") into FILE: 64 hex digits and a newline, mode 0600. Give the same file to the
station (the bridge's ~key_file, sim.launch and lab.launch key_file:=) and to each robot
(jetbot, drone-link, stub --key-file); the key itself never goes on a command line."""

EPILOG = """\
exit status: 0 written, 2 when FILE exists (without --force) or cannot be written."""


def run(args: argparse.Namespace) -> int:
    from airground_formation.station.signing import write_key
    write_key(args.out, force=args.force)
    print("keygen: a new key in {} (mode 0600)".format(args.out))
    return 0


def register(sub) -> None:
    """Add this command's parser to the dispatcher's subparsers."""
    parser = sub.add_parser("keygen", help="a new key for the signed command links",
                            description=DESCRIPTION, epilog=EPILOG,
                            formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--out", required=True, metavar="FILE", help="the key file to write")
    parser.add_argument("--force", action="store_true", help="replace an existing FILE")
    parser.set_defaults(func=run)
