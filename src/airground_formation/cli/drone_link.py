"""``drone-link``: a reference of the drone's end of the command link (FL-AIR's side)."""

import argparse
import logging

from airground_formation.cli.jetbot import _positive, add_link_options

DESCRIPTION = """\
A small Python reference of what the program on the drone's side (an FL-AIR application)
does with the command link (docs/protocol.md, "The drone's end (FL-AIR)"): HELLO
"drone", ATTITUDE set points (roll, pitch in rad) and DRONE_MODE (take off, land,
emergency). When no ATTITUDE has come for --watchdog s, the link closes, or a run of
undecodable input arrives, a flying drone hovers (level, altitude held), and lands if
commands have not resumed --land-after s later; it lands on SIGINT/SIGTERM and at exit.
The stub stays the full reference (it also flies the drone)."""

EPILOG = """\
backends:
  fake  each set point as a JSON line on standard output:
        {"t": seconds since start, "roll": rad, "pitch": rad,
         "mode": "landed"|"flying"|"hover"|"landing"|"emergency"}

signing: every frame of the link is signed and checked with the fleet's key (--key-file;
docs/protocol.md, "Signed frames"). Without --key-file the program refuses to start
(status 2) unless --insecure is given: then the link is unsigned and anyone who reaches
the port can command the drone.

exit status: 0 after SIGINT/SIGTERM, 2 on a bad option (a --listen port outside 0..65535,
neither --key-file nor --insecure, a key file that cannot be used) or an address it
cannot listen on."""


def run(args: argparse.Namespace) -> int:
    from airground_formation.robot.drone import DroneLink, FakeDroneBackend, drone_server
    from airground_formation.robot.link import parse_listen
    logging.basicConfig(level=getattr(logging, args.log_level), format="drone-link: %(message)s")
    host, port = parse_listen(args.listen)
    from airground_formation.station.signing import auth_from, describe
    auth = auth_from(args.key_file, args.insecure)   # neither: MissingKeyError, status 2
    server = drone_server(host, port, auth=auth)
    link = DroneLink(server, FakeDroneBackend(), watchdog=args.watchdog,
                     land_after=args.land_after, tilt_max=args.tilt_max, start=args.start)
    link.install_signal_handlers()
    link.say("drone listening on {}:{}, backend {}, watchdog {:g} s, land after {:g} s, "
             "start {}".format(server.address[0], server.address[1], args.backend,
                               args.watchdog, args.land_after, args.start))
    link.say(describe(auth))
    link.run()
    return 0


def register(sub) -> None:
    """Add this command's parser to the dispatcher's subparsers."""
    parser = sub.add_parser("drone-link", help="reference of the drone's end of the link",
                            description=DESCRIPTION, epilog=EPILOG,
                            formatter_class=argparse.RawDescriptionHelpFormatter)
    add_link_options(parser)
    parser.add_argument("--backend", default="fake", choices=("fake",),
                        help="where set points go (fake)")
    parser.add_argument("--land-after", type=_positive, default=2.0, metavar="S",
                        help="s of hover without commands before landing (2.0)")
    parser.add_argument("--tilt-max", type=_positive, default=0.35, metavar="RAD",
                        help="roll and pitch limit, rad (0.35, the stub's)")
    parser.add_argument("--start", default="landed", choices=("landed", "flying"),
                        help="state at start (landed; flying: already in the air, a dry run)")
    parser.set_defaults(func=run)
