"""Free ports on 127.0.0.1, for the processes a run launches (a ROS master, the stub, the
relay): the live runs (:mod:`airground_formation.live.runs`), the benches and the tests
give every launch ports of its own, so that nothing else on the machine is disturbed.

Shared by every layer (the standard library only).
"""

import socket

_KINDS = {"tcp": socket.SOCK_STREAM, "udp": socket.SOCK_DGRAM}


def free_port(kind: str = "tcp") -> int:
    """A ``kind`` ('tcp' or 'udp') port free on 127.0.0.1 now (the OS's choice; free until
    another process takes it)."""
    try:
        sock_type = _KINDS[kind]
    except KeyError:
        raise ValueError("kind must be 'tcp' or 'udp', got {!r}".format(kind)) from None
    with socket.socket(socket.AF_INET, sock_type) as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]
