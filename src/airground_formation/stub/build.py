"""Building the stub: its world, its sockets and its pacing, from one set of options.

The ``stub`` command (:mod:`airground_formation.cli.stub`), bench/bench_latency.py (the
stub inside the bench's process) and the tests build the stub with :func:`build_stub`, so
all of them run the same assembly: a :class:`~.world.StubWorld` of the start poses, the
NatNet server when Motive is played (:class:`NatNetOptions`), the optional
:class:`~.pacing.Pacer`, and the :class:`~.server.StubServer` around them.
"""

import time
from dataclasses import dataclass, field
from typing import Callable, Dict, Mapping, Optional, Tuple

from airground_formation.errors import AirGroundError
from airground_formation.station.signing import Auth
from airground_formation.stub.natnet_server import NatNetServer
from airground_formation.stub.pacing import Pacer
from airground_formation.stub.server import COMMAND_PORT, IDLE_TIMEOUT, MOCAP_PORT, StubServer
from airground_formation.stub.world import StubConfig, StubWorld


@dataclass(frozen=True)
class NatNetOptions:
    """The stub playing Motive (:class:`~.natnet_server.NatNetServer`), on the stub's host."""
    version: str = "3.1"        # NatNet bitstream version: 3.x as Motive 2.x, 4.x as Motive 3.x
    command_port: int = 1510    # UDP, Motive's command channel (0: any free port)
    data_port: int = 1511       # UDP port the frames are sent to
    multicast: str = ""         # the group frames go to; "": unicast to each client
    up_axis: str = "y"          # Motive's streaming up axis


@dataclass(frozen=True)
class StubOptions:
    """What a stub is built of. ``starts``: body -> start pose ((x, y) for the drone,
    (x, y, theta) for a unicycle); ports 0 are any free port (:attr:`Stub.server`'s
    ``port`` says which); ``natnet`` None: POSE datagrams to ``mocap_addr`` instead of
    NatNet frames (CLOCK datagrams go to ``mocap_addr`` in both); ``pacer`` None: the
    clock follows the wall clock times ``rate``, unpaced."""
    starts: Mapping[str, Tuple[float, ...]]
    config: StubConfig = field(default_factory=StubConfig)
    host: str = "127.0.0.1"
    command_port: int = COMMAND_PORT
    mocap_addr: Tuple[str, int] = ("127.0.0.1", MOCAP_PORT)
    rate: float = 1.0
    natnet: Optional[NatNetOptions] = None
    pacer: Optional[Pacer] = None
    idle_timeout: float = IDLE_TIMEOUT
    wall_clock: Callable[[], float] = time.monotonic
    auth: Optional[Auth] = None     # the command links' key (None: unsigned, no key)


@dataclass(frozen=True)
class Stub:
    """A built stub: run it with ``server.run(duration)``, end it with ``server.close()``
    (which closes the NatNet server too)."""
    world: StubWorld
    server: StubServer
    natnet: Optional[NatNetServer]
    pacer: Optional[Pacer]


def starts_of(scenario) -> Dict[str, Tuple[float, ...]]:
    """The start poses of a scenario (a :class:`airground_formation.study.scenario.Scenario`,
    read by its attributes: the stub does not import the study): the drone, G1, G2 and the
    jammer when the scenario has one."""
    starts = {"drone": scenario.drone_start, "g1": scenario.g1_start, "g2": scenario.g2_start}
    if scenario.jammer_start is not None:
        starts["jammer"] = scenario.jammer_start
    return starts


def build_stub(options: StubOptions, server_class: Callable[..., StubServer] = StubServer) -> Stub:
    """The stub of ``options``, its sockets bound (nothing runs yet). ``server_class``: a
    StubServer or a subclass of it that instruments it (bench/bench_latency.py). A socket
    that cannot be bound raises AirGroundError, with nothing left open."""
    world = StubWorld(options.starts, options.config)
    natnet = None
    if options.natnet is not None:
        nat = options.natnet
        try:
            natnet = NatNetServer(world.bodies, nat.version, host=options.host,
                                  command_port=nat.command_port, data_port=nat.data_port,
                                  multicast=nat.multicast, up_axis=nat.up_axis)
        except OSError as exc:
            raise AirGroundError("cannot listen on udp {}:{} (NatNet command port): {}".format(
                options.host, nat.command_port, exc)) from None
    try:
        server = server_class(world, host=options.host, command_port=options.command_port,
                              mocap_addr=options.mocap_addr, rate=options.rate,
                              wall_clock=options.wall_clock, idle_timeout=options.idle_timeout,
                              natnet=natnet, pacer=options.pacer, auth=options.auth)
    except BaseException as exc:
        if natnet is not None:
            natnet.close()
        if isinstance(exc, OSError):
            raise AirGroundError("cannot listen on {}:{}: {}".format(
                options.host, options.command_port, exc)) from None
        raise
    return Stub(world, server, natnet, options.pacer)
