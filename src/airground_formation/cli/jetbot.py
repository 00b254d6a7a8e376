"""``jetbot``: the driver that runs on a JetBot, the robot's end of the command link."""

import argparse
import logging
import math


DESCRIPTION = """\
Serve the robot's end of the command link (docs/protocol.md) as the stub does (HELLO,
TWIST, KEEPALIVE; one link drives the body, a new HELLO supersedes the old link) and turn
each TWIST (v, omega) into the two motor commands by the differential-drive inverse
kinematics, in [-1, 1]: a wheel that would exceed 1 scales both, keeping the curvature.
The motors go to zero after --watchdog s without a TWIST, when the link closes, after a
run of undecodable input, on SIGINT/SIGTERM and at exit. A status line goes to standard
error each second; the first line says the address it listens on (with port 0, the port
the system chose). Not a ROS node (except with --backend ros)."""

EPILOG = """\
defaults (NVIDIA JetBot; measure your own robot):
  --wheel-separation 0.1016 m: 4 in, dusty-nv/jetbot_ros, jetbot_ros/motors.py
      (github.com/dusty-nv/jetbot_ros), the JetBot motor controller's wheel_separation
  --wheel-radius 0.030 m: the 60 mm wheel of NVIDIA's bill of materials
      (github.com/NVIDIA-AI-IOT/jetbot, docs/bill_of_materials.md, Wheels option 1,
      Adafruit 3757); 0.0325 for the 65 mm option (Adafruit 3763, Waveshare's kit)
  --wheel-speed 20.94 rad/s: 200 rpm, the "TT" gear motor of the same bill of materials
      (Adafruit 3777, "DC Gearbox Motor - TT Motor - 200RPM"), max_rpm in jetbot_ros
  --v-max 0.5 m/s, --omega-max 0.5 rad/s: the limits of Section 4 of the paper (as the
      stub and the controllers)

backends:
  fake    a simulated unicycle; each motor command as a JSON line on standard output:
          {"t": seconds since start, "left": value, "right": value}
  jetbot  NVIDIA's jetbot package: Robot().set_motors(left, right)
  ros     geometry_msgs/Twist on --topic (a cmd_vel driver such as Waveshare's jetbot_pro)

motor bus (--backend jetbot): a failed motor write (errno 121, "Remote I/O error", on a
noisy I2C bus) zeroes the motors, each on its own, and leaves the bus alone for 0.01 s,
doubled after each failed attempt in a row up to 0.5 s (commands meanwhile are dropped);
the first command written in full drives again. After 10 failed attempts in a row (at
least 2.13 s of failing) the driver gives up: it zeroes and releases the motors and exits
with status 4. The status line counts the bus errors, stops, dropped commands and
recoveries.

signing: every frame of the link is signed and checked with the fleet's key (--key-file;
docs/protocol.md, "Signed frames"). Without --key-file the driver refuses to start
(status 2) unless --insecure is given: then the link is unsigned and anyone who reaches
the port can drive the robot.

exit status: 0 after SIGINT/SIGTERM, 2 on a bad option (a --listen port outside 0..65535,
neither --key-file nor --insecure, a key file that cannot be used), an address it cannot
listen on or a missing back end, 4 when the motor bus failed: at start, persistently while
running (the message names the bus and the error), or when the motors could not be zeroed
at exit (systemd's Restart=on-failure restarts the driver)."""


def _positive(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError("not a number: {!r}".format(text)) from None
    if not (math.isfinite(value) and value > 0):
        raise argparse.ArgumentTypeError("must be a positive number, got {!r}".format(text))
    return value


def add_link_options(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--listen", default="127.0.0.1:7410", metavar="HOST:PORT",
                        help="address to listen on (127.0.0.1:7410; a lab gives the robot's "
                             "address, or 0.0.0.0; port 0: any free port, printed)")
    parser.add_argument("--watchdog", type=_positive, default=0.25, metavar="S",
                        help="s without a command before the safe stop (0.25)")
    parser.add_argument("--log-level", default="WARNING", choices=("DEBUG", "INFO", "WARNING"))
    parser.add_argument("--key-file", metavar="FILE",
                        help="the fleet's key (64 hex digits, mode 0600; 'keygen' writes one): "
                             "every frame is signed and checked. Without it the program "
                             "refuses to start (status 2) unless --insecure is given")
    parser.add_argument("--insecure", action="store_true",
                        help="accept unsigned frames (old peers; warned); without --key-file "
                             "the link is unsigned, anyone who reaches the port can send "
                             "commands")


def run(args: argparse.Namespace) -> int:
    from airground_formation.robot.backends import load_backend
    from airground_formation.robot.jetbot import JetbotDriver, unicycle_server
    from airground_formation.robot.kinematics import DriveGeometry
    from airground_formation.robot.link import parse_listen
    logging.basicConfig(level=getattr(logging, args.log_level), format="jetbot: %(message)s")
    host, port = parse_listen(args.listen)
    geometry = DriveGeometry(wheel_separation=args.wheel_separation,
                             wheel_radius=args.wheel_radius, wheel_speed=args.wheel_speed,
                             trim_left=args.trim_left, trim_right=args.trim_right,
                             v_max=args.v_max, omega_max=args.omega_max)
    from airground_formation.station.signing import auth_from, describe
    auth = auth_from(args.key_file, args.insecure)   # neither: MissingKeyError, status 2
    server = unicycle_server(args.body, host, port, auth=auth)
    try:
        backend = load_backend(args.backend, geometry, args.body, topic=args.topic)
    except BaseException:
        server.close()
        raise
    driver = JetbotDriver(server, backend, geometry, watchdog=args.watchdog)
    driver.install_signal_handlers()
    driver.say("{} listening on {}:{}, backend {}, watchdog {:g} s, wheels {:g} m apart, "
               "radius {:g} m, {:g} rad/s at 1.0 ({:.3f} m/s)".format(
                   args.body, server.address[0], server.address[1], args.backend,
                   args.watchdog, geometry.wheel_separation, geometry.wheel_radius,
                   geometry.wheel_speed, geometry.rim_speed))
    driver.say(describe(auth))
    driver.run()
    return 0


def register(sub) -> None:
    """Add this command's parser to the dispatcher's subparsers."""
    from airground_formation.robot.kinematics import (OMEGA_MAX, V_MAX, WHEEL_RADIUS,
                                                      WHEEL_SEPARATION, WHEEL_SPEED)
    parser = sub.add_parser("jetbot", help="the driver on a JetBot: command link to motors",
                            description=DESCRIPTION, epilog=EPILOG,
                            formatter_class=argparse.RawDescriptionHelpFormatter)
    add_link_options(parser)
    parser.add_argument("--body", default="g1", choices=("g1", "g2", "jammer"),
                        help="the body this robot is (g1)")
    parser.add_argument("--backend", default="fake", choices=("fake", "jetbot", "ros"),
                        help="where motor commands go (fake)")
    parser.add_argument("--topic", default="/cmd_vel", help="--backend ros: Twist topic (/cmd_vel)")
    parser.add_argument("--wheel-separation", type=_positive, default=WHEEL_SEPARATION,
                        metavar="M", help="m between the wheels (0.1016)")
    parser.add_argument("--wheel-radius", type=_positive, default=WHEEL_RADIUS, metavar="M",
                        help="m (0.030)")
    parser.add_argument("--wheel-speed", type=_positive, default=WHEEL_SPEED, metavar="RAD_S",
                        help="rad/s of a wheel at motor command 1.0 ({:.2f}: 200 rpm)".format(
                            WHEEL_SPEED))
    parser.add_argument("--trim-left", type=_positive, default=1.0, metavar="K",
                        help="factor on the left motor command, in (0, 2] (1.0)")
    parser.add_argument("--trim-right", type=_positive, default=1.0, metavar="K",
                        help="factor on the right motor command, in (0, 2] (1.0)")
    parser.add_argument("--v-max", type=_positive, default=V_MAX, metavar="M_S",
                        help="|v| limit, m/s (0.5)")
    parser.add_argument("--omega-max", type=_positive, default=OMEGA_MAX, metavar="RAD_S",
                        help="|omega| limit, rad/s (0.5)")
    parser.set_defaults(func=run)

