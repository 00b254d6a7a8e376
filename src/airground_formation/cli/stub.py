"""``stub``: the stand-in for FL-AIR, the JetBot drivers and Optitrack (not a ROS node)."""

import argparse
import math
import sys

from airground_formation.errors import AirGroundError
from airground_formation.latency import command_latencies


def _blackout(text: str):
    try:
        body, t0, t1 = text.split(":")
        return body, float(t0), float(t1)
    except ValueError:
        raise argparse.ArgumentTypeError("expected BODY:START:END, got {!r}".format(text)) from None


def _bad_poses(text: str):
    from airground_formation.stub.world import BAD_POSE_KINDS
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


def _port(allow_zero: bool):
    """An argparse type: a port number, 1..65535 (0..65535 with ``allow_zero``: a port to
    listen on, 0 for any free one); anything else is a bad option (exit status 2, argparse
    naming the option)."""
    low = 0 if allow_zero else 1

    def port(text: str) -> int:
        try:
            value = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError("not a port number: {!r}".format(text)) from None
        if not low <= value <= 65535:
            raise argparse.ArgumentTypeError("must be a port in {}..65535, got {}".format(
                low, value))
        return value
    return port


def _stream_window(text: str):
    try:
        body, t0, duration = text.split(":")
        return body, float(t0), float(duration)
    except ValueError:
        raise argparse.ArgumentTypeError("expected BODY|all:START:DURATION, got {!r}".format(
            text)) from None


def _stream_windows(flag: str, windows, starts, scenario_name: str):
    """(body, start, end) of each --mocap-pause/--mocap-burst BODY|all:START:DURATION."""
    from airground_formation.stub.world import ALL_BODIES
    out = []
    for body, t0, duration in windows:
        if body != ALL_BODIES and body not in starts:
            raise AirGroundError("{}: no body {!r} in scenario {} (bodies: {}, or {})".format(
                flag, body, scenario_name, ", ".join(sorted(starts)), ALL_BODIES))
        if not (math.isfinite(t0) and math.isfinite(duration) and t0 >= 0 and duration > 0):
            raise AirGroundError("{}: need START >= 0 and DURATION > 0, got {}:{}".format(
                flag, t0, duration))
        out.append((body, t0, t0 + duration))
    return tuple(out)


#: The fastest real-time factor at which the live graph was measured faithful to the
#: offline study on a 2-core machine (docs/reliability.md, "Timing jitter"): at x3, 20 of
#: 20 skewed launches formed without collision; at x4 and x5 line_segment never settled
#: in 100 s and at x4 G1 and G2 came within 0.215 m (limit 0.26 m).
MAX_FAITHFUL_RATE = 3.0


def rate_warning(rate: float, paced: bool = False) -> str:
    """The warning for a real-time factor beyond MAX_FAITHFUL_RATE without pacing ('' within
    it, or with --max-lag: the world then waits for a station that lags)."""
    if rate <= MAX_FAITHFUL_RATE or paced:
        return ""
    return ("stub: warning: --rate {:g} is beyond x{:g}, the fastest rate measured faithful "
            "on a 2-core machine: the ground station may fall behind the simulated clock, "
            "so poses go stale, the fleet departs from the offline study and robots may "
            "collide (docs/reliability.md); --max-lag (sim.launch: max_lag) holds the clock "
            "back instead".format(rate, MAX_FAITHFUL_RATE))


def run(args: argparse.Namespace) -> int:
    import logging

    from airground_formation.cli.common import drone_disturbance_option
    from airground_formation.stub.build import NatNetOptions, StubOptions, build_stub, starts_of
    from airground_formation.stub.pacing import Pacer
    from airground_formation.stub.server import install_signal_handlers
    from airground_formation.stub.world import StubConfig
    from airground_formation.study.scenario import load_scenario
    logging.basicConfig(level=getattr(logging, args.log_level), format="stub: %(message)s")
    scenario = load_scenario(args.scenario)
    checks = (("--rate", args.rate, args.rate > 0), ("--mocap-rate", args.mocap_rate,
                                                     0 < args.mocap_rate <= 1000),
              ("--noise", args.noise, 0 <= args.noise <= 1), ("--latency", args.latency,
                                                             0 <= args.latency <= 1),
              ("--dropout", args.dropout, 0 <= args.dropout < 1),
              ("--watchdog", args.watchdog, args.watchdog > 0),
              ("--mocap-jitter", args.mocap_jitter, 0 <= args.mocap_jitter <= 1),
              ("--max-lag", args.max_lag, 0 <= args.max_lag <= 10))
    for flag, value, ok in checks:
        if not (ok and math.isfinite(value)):
            raise AirGroundError("{} out of range: {}".format(flag, value))
    if rate_warning(args.rate, args.max_lag > 0):
        print(rate_warning(args.rate, args.max_lag > 0), file=sys.stderr, flush=True)
    starts = starts_of(scenario)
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
    latencies = command_latencies(args.command_latency, starts, scenario.name)
    pauses = _stream_windows("--mocap-pause", args.mocap_pause, starts, scenario.name)
    bursts = _stream_windows("--mocap-burst", args.mocap_burst, starts, scenario.name)
    config = StubConfig(mocap_rate=args.mocap_rate, mocap_noise=args.noise,
                        mocap_latency=args.latency, mocap_dropout=args.dropout,
                        blackouts=tuple(args.blackout), bad_poses=tuple(args.bad_poses),
                        link_outages=tuple(args.link_outage), watchdog=args.watchdog,
                        mocap_pauses=pauses, mocap_bursts=bursts,
                        mocap_jitter=args.mocap_jitter, seed=args.seed,
                        drone_bias=drone_disturbance_option("--drone-bias", args.drone_bias,
                                                            scenario.drone_bias),
                        drone_wind=drone_disturbance_option("--drone-wind", args.drone_wind,
                                                            scenario.drone_wind),
                        stream_untracked=args.mocap_format == "natnet",
                        command_latency=latencies)
    pacer = None
    if args.max_lag > 0:
        pacer = Pacer(max_lag=args.max_lag)
    natnet_options = None
    if args.mocap_format == "natnet":
        natnet_options = NatNetOptions(
            args.natnet_version, command_port=args.natnet_command_port,
            data_port=args.natnet_data_port,
            multicast=args.multicast_group if args.multicast else "", up_axis=args.up_axis)
    from airground_formation.station.signing import auth_from, describe
    auth = auth_from(args.key_file, args.insecure)   # neither: MissingKeyError, status 2
    stub = build_stub(StubOptions(starts, config, host=args.host, command_port=args.command_port,
                                  mocap_addr=(args.mocap_host, args.mocap_port), rate=args.rate,
                                  natnet=natnet_options, pacer=pacer, auth=auth))
    world, server, natnet = stub.world, stub.server, stub.natnet
    install_signal_handlers(server)
    natnet_text = "" if natnet is None else (
        " (CLOCK only; NatNet {} on udp {}:{}, frames {} port {}, {} up)".format(
            natnet.version, args.host, natnet.port, "to group " + args.multicast_group
            if args.multicast else "unicast to each client's", args.natnet_data_port,
            args.up_axis))
    print("stub: scenario {}, commands on tcp {}:{}, mocap to udp {}:{}{}, rate x{}".format(
        scenario.name, args.host, server.port, args.mocap_host, args.mocap_port, natnet_text,
        args.rate), flush=True)
    print("stub: {}".format(describe(auth)), flush=True)
    if any(config.drone_bias) or any(config.drone_wind):
        print("stub: drone trim bias (roll, pitch) = ({:g}, {:g}) rad, wind = ({:g}, {:g}) "
              "m/s^2".format(*(config.drone_bias + config.drone_wind)), flush=True)
    if latencies:
        print("stub: command latency {} (s of simulated time after receipt)".format(
            ", ".join("{} {:g}".format(b, v) for b, v in latencies)), flush=True)
    try:
        server.run(duration=args.duration)
    finally:
        c = server.counters
        print("stub: stopped at t = {:.2f} s; links {} opened, {} closed ({} by outages); "
              "frames {} used, {} rejected, {} unexpected; mocap {} sent, {} dropped, {} "
              "blacked out, {} corrupted, {} paused, {} held for a burst; watchdog stops {}".format(
                  world.time, c.links_opened, c.links_closed, c.outage_closes, c.frames,
                  c.frames_rejected, c.unexpected, world.mocap.sent, world.mocap.dropped,
                  world.mocap.blacked_out, world.mocap.corrupted, world.mocap.paused,
                  world.mocap.held,
                  sum(u.watchdog_stops for u in world.unicycles.values())), flush=True)
        print("stub: command links: {}".format(auth.counters.summary()), flush=True)
        if latencies:
            print("stub: command latency: {} commands acted late, {} still in flight".format(
                world.commands_delayed, world.commands_in_flight), flush=True)
        if pacer is not None:
            print("stub: paced: held back in {} passes, {:.2f} s of wall time standing still "
                  "for the station (--max-lag {:g} s)".format(pacer.holds, pacer.held_wall,
                                                             pacer.max_lag), flush=True)
        if natnet is not None:
            n = natnet.counters
            print("stub: NatNet {}: {} frame datagrams sent, {} requests served, {} rejected, "
                  "{} unrecognized; clients {}".format(
                      natnet.version, n.frames_sent, n.requests, n.rejected, n.unrecognized,
                      ", ".join(sorted(natnet.clients)) or "none"), flush=True)
        server.close()
    return 0


def register(sub) -> None:
    """Add this command's parser to the dispatcher's subparsers."""
    stub = sub.add_parser("stub", help="stand-in for FL-AIR, the JetBot drivers and Optitrack",
                          description="Simulate the drone, the robots and the mocap behind the "
                                      "sockets the real ones use (docs/protocol.md). Not a ROS "
                                      "node.",
                          epilog="exit status: 0 after --duration or SIGINT/SIGTERM; 2 on a "
                                 "bad option: a value out of range (a port outside "
                                 "1..65535, --command-port 0..65535), neither --key-file nor "
                                 "--insecure, a key file that cannot be used, an address it "
                                 "cannot bind; 3 on an internal error (a bug)")
    stub.add_argument("--scenario", required=True, metavar="NAME|FILE", help="start poses")
    stub.add_argument("--host", default="127.0.0.1", help="address of the command server")
    stub.add_argument("--command-port", type=_port(allow_zero=True), default=7410,
                      help="TCP port (7410; 0: any free port, printed)")
    stub.add_argument("--mocap-host", default="127.0.0.1", help="where mocap datagrams go")
    stub.add_argument("--mocap-port", type=_port(allow_zero=False), default=7411,
                      help="UDP port (7411)")
    stub.add_argument("--mocap-format", choices=("natnet", "datagram"), default="natnet",
                      help="natnet: play Motive (NatNet command port, NAT_FRAMEOFDATA); "
                           "datagram: POSE datagrams to --mocap-host:--mocap-port. CLOCK "
                           "datagrams go there in both (natnet)")
    stub.add_argument("--natnet-version", choices=("3.0", "3.1", "4.0", "4.1", "4.2"),
                      default="3.1",
                      help="NatNet bitstream version: 3.x as Motive 2.x, 4.x as Motive 3.x "
                           "(3.1)")
    stub.add_argument("--natnet-command-port", type=_port(allow_zero=False), default=1510,
                      help="UDP port of the NatNet command channel, on --host (1510)")
    stub.add_argument("--natnet-data-port", type=_port(allow_zero=False), default=1511,
                      help="UDP port frames are sent to (1511)")
    stub.add_argument("--multicast", action="store_true",
                      help="send frames to --multicast-group instead of unicast to each "
                           "client's address")
    stub.add_argument("--multicast-group", default="239.255.42.99",
                      help="multicast group of --multicast (239.255.42.99)")
    stub.add_argument("--up-axis", choices=("y", "z"), default="y",
                      help="Motive's streaming up axis: y (Motive's default) or z (y)")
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
    stub.add_argument("--mocap-pause", type=_stream_window, action="append", default=[],
                      metavar="BODY|all:START:DURATION",
                      help="drop the mocap samples of BODY (or of every body) captured in the "
                           "window (sim time), as a sender or network that stalls and loses "
                           "them")
    stub.add_argument("--mocap-burst", type=_stream_window, action="append", default=[],
                      metavar="BODY|all:START:DURATION",
                      help="hold the mocap samples of BODY (or of every body) captured in the "
                           "window and send them all at its end, capture stamps unchanged, as "
                           "a stalled sender that catches up")
    stub.add_argument("--mocap-jitter", type=float, default=0.0, metavar="S",
                      help="delay each mocap datagram by a random 0..S s (sim time), order "
                           "kept: a long delay holds the datagrams behind it (0)")
    stub.add_argument("--drone-bias", metavar="ROLL,PITCH",
                      help="drone attitude trim bias, rad, added to the attitude flown "
                           "(default: the scenario's drone_bias, else 0)")
    stub.add_argument("--drone-wind", metavar="AX,AY",
                      help="steady wind acceleration on the drone, m/s^2, world frame "
                           "(default: the scenario's drone_wind, else 0)")
    stub.add_argument("--command-latency", default="0", metavar="S|BODY=S,...",
                      help="the command link's delay: each command (TWIST, ATTITUDE, "
                           "DRONE_MODE) acts S s of simulated time after the stub received "
                           "it, for every body or per body (e.g. g1=0.12,g2=0.12,drone=0.12; "
                           "a body left out: 0); 0..1 s (0: at once, the default)")
    stub.add_argument("--watchdog", type=float, default=0.25, help="command watchdog, s (0.25)")
    stub.add_argument("--max-lag", type=float, default=0.0, metavar="S",
                      help="pacing: never run more than S s of simulated time ahead of the "
                           "station's newest command stamps (drone, g1, g2; a body whose "
                           "stamps stop advancing for 0.25 s of wall time is not waited for); "
                           "0 (default): no pacing, the clock follows the wall clock times "
                           "--rate; sim.launch gives 0.04, two control periods")
    stub.add_argument("--seed", type=int, default=0, help="seed of the mocap noise (0)")
    stub.add_argument("--log-level", default="WARNING", choices=("DEBUG", "INFO", "WARNING"))
    stub.add_argument("--key-file", metavar="FILE",
                      help="the fleet's key (64 hex digits, mode 0600; 'keygen' writes one): "
                           "the command links are signed. Without it the stub refuses to "
                           "start (status 2) unless --insecure is given")
    stub.add_argument("--insecure", action="store_true",
                      help="accept unsigned frames (old peers; warned); without --key-file "
                           "the links are unsigned, anyone who reaches the port can drive "
                           "the robots")
    stub.set_defaults(func=run)
