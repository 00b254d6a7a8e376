"""Pacing: the stub's simulated clock held back while the station lags behind it.

At a real-time factor above 1 on a busy machine the ground station can fall behind the
stub: a controller's tick comes late in simulated time, its command reaches the world
after the plant has run on, and the closed loop is no longer the one the offline study
(and the guard's delay allowance of two control periods) assumes. docs/reliability.md
measured it: at x4 on two cores G1 and G2 came within 0.215 m.

:class:`Pacer` is a bounded lock-step. Every command frame (TWIST, ATTITUDE) carries the
station's clock when the bridge sent it; the station's clock is the stub's own (CLOCK
datagrams published as /clock), so ``world time - stamp`` is how far the world has run
ahead of the station. The world may not run more than ``max_lag`` past the oldest newest
stamp of the bodies that are being commanded. A body counts while its stamps advance:
one whose stamps have not advanced for ``timeout`` s of wall time (a controller killed, a
link lost, a station on another clock, commands that stopped before the start) is
ignored while another body's stamps advance, so a fault is simulated as it would happen,
and the robot's watchdog acts in simulated time as before. When every body's stamps stop
at once, the station itself has stalled (the one bridge sends every command): the world
waits for the bodies that went quiet last, up to ``stall_limit`` s of wall time, instead of
running on unpaced through the stall. No hidden state: the server owns one Pacer per run.
"""

import math
from typing import Dict, Iterable, Tuple

#: s of simulated time: two control periods at 50 Hz, the delay the guard allows for.
DEFAULT_MAX_LAG = 0.04
#: s of wall time after which a body whose command stamps stopped advancing is not waited
#: for (while another body's advance).
DEFAULT_TIMEOUT = 0.25
#: s of wall time the world still waits when every paced body's stamps stopped together
#: (the whole station stalled: the bridge, which sends every command, descheduled on a busy
#: machine), before it runs free (the station is gone).
DEFAULT_STALL_LIMIT = 2.0
#: s of simulated time the world may run past :meth:`Pacer.limit`: a stamp that went
#: through a ROS time is whole nanoseconds, so a limit can fall just short of the control
#: grid point (a CLOCK tick) the controllers wait for; held a nanosecond before that tick,
#: the world would wait for commands that wait for it, until ``timeout``.
PACE_TOLERANCE = 1e-6
#: The bodies whose controllers the world waits for (the jammer's teleop is not paced).
PACED_BODIES = ("drone", "g1", "g2")


class Pacer:
    """Where the world may run to, given the stamps of the commands received."""

    def __init__(self, max_lag: float = DEFAULT_MAX_LAG, timeout: float = DEFAULT_TIMEOUT,
                 bodies: Iterable[str] = PACED_BODIES,
                 stall_limit: float = DEFAULT_STALL_LIMIT) -> None:
        if not (math.isfinite(max_lag) and max_lag > 0):
            raise ValueError("max_lag must be a positive number of seconds, got {!r}".format(
                max_lag))
        if not (math.isfinite(timeout) and timeout > 0):
            raise ValueError("timeout must be a positive number of seconds, got {!r}".format(
                timeout))
        if not (math.isfinite(stall_limit) and stall_limit >= 0):
            raise ValueError("stall_limit must be a finite number of seconds >= 0, got "
                             "{!r}".format(stall_limit))
        self.max_lag = max_lag
        self.timeout = timeout
        self.stall_limit = stall_limit
        self.bodies = frozenset(bodies)
        self._newest = {}  # type: Dict[str, Tuple[float, float]]  # body: (stamp, wall)
        self._activity = -math.inf  # wall time of the last stamp that advanced, any body
        self.holds = 0          # passes of the loop in which the world was held back
        self.held_wall = 0.0    # s of wall time the world stood still waiting

    def command(self, body: str, stamp: float, wall: float) -> None:
        """A command frame of ``body`` sent at station time ``stamp``, received at ``wall``."""
        if body not in self.bodies or not math.isfinite(stamp):
            return
        newest = self._newest.get(body)
        if newest is None or stamp > newest[0]:
            self._newest[body] = (stamp, wall)
            self._activity = max(self._activity, wall)

    def forget(self, body: str) -> None:
        """``body``'s link closed: wait for it again only once it commands again."""
        self._newest.pop(body, None)

    def limit(self, wall: float) -> float:
        """The simulated time the world may run to now (inf: not held)."""
        live = [stamp for stamp, seen in self._newest.values() if wall - seen <= self.timeout]
        if live:
            return min(live) + self.max_lag
        if not self._newest:
            return math.inf
        last = max(seen for _, seen in self._newest.values())
        if self._activity - last > self.timeout or wall - last > self.timeout + self.stall_limit:
            # some body went on after these went quiet (faults of their own, then a link
            # that closed), or the station is gone, not stalled
            return math.inf
        # all quiet: the bodies that were live when the last of them went quiet
        together = [stamp for stamp, seen in self._newest.values()
                    if last - seen <= self.timeout]
        return min(together) + self.max_lag
