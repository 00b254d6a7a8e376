"""The synchronised start and the emergency stop, without ROS.

The paper's safety rests on every agent starting at once; a real graph never does (a
controller whose process starts 0.7 s late let G1 and G2 collide, design.md section 6).
So no agent is commanded to move until every controller is up with fresh inputs, the
bridge's link to every agent's robot is up (a command a controller sends while the link is
down reaches no robot: that robot would start late however well the controllers agree),
and, when a run is recorded, the recorder has subscribed: then all start at one start time.

* :class:`StartSupervisor` is the supervisor node's logic: it collects each agent's
  readiness, starts the run (at once with ``auto_start``, else on the operator's request),
  and stops it on an emergency stop until it is started again.
* :class:`StartGate` is what each controller and the bridge keep: the supervisor's last
  word, and whether the agent may move at a given time.

Time is always passed in (seconds, the clock the nodes run on).
"""

import enum
import math
from typing import Dict, List, Optional, Sequence, Tuple


class RunState(enum.IntEnum):
    """Values of FormationState.state."""

    WAITING = 0   # not started yet: robots still, the drone holds its start position
    RUNNING = 1   # started at start_time: every agent runs the formation law
    STOPPED = 2   # emergency stop: robots still, the drone hovers (or lands)


#: The agents whose controllers must be ready before a start.
AGENTS = ("drone", "g1", "g2")

#: A readiness report older than this (s) no longer counts: its controller may be dead.
READY_TIMEOUT = 1.0

#: A link report of the bridge older than this (s) no longer counts (it reports every
#: 0.5 s, and at once when a link goes up or down).
LINK_TIMEOUT = 2.0

#: The start time lies this far (s) after the decision, so that every controller has the
#: latched state before it: their first commands then fall within one control period.
START_LEAD = 0.2


class StartSupervisor:
    """Readiness in, the run's state out.

    ``agents`` are the controllers to wait for; ``wait_for_links`` adds the bridge's link
    to each agent's robot (:meth:`link_status`, "<agent> link" while it is not up);
    ``wait_for_recorder`` adds the recorder (reported through :meth:`recorder_ready`). ``auto_start`` starts as soon as all are
    ready; otherwise :meth:`request_start` does, and is refused while some are not.
    """

    def __init__(self, agents: Sequence[str] = AGENTS, auto_start: bool = True,
                 wait_for_recorder: bool = False, ready_timeout: float = READY_TIMEOUT,
                 start_lead: float = START_LEAD, wait_for_links: bool = False,
                 link_timeout: float = LINK_TIMEOUT) -> None:
        if not agents:
            raise ValueError("agents: need at least one agent to start")
        for name, value in (("ready_timeout", ready_timeout), ("start_lead", start_lead),
                            ("link_timeout", link_timeout)):
            if not (math.isfinite(value) and value >= 0):
                raise ValueError("{} must be finite and >= 0, got {!r}".format(name, value))
        self.agents = tuple(agents)
        self.auto_start = auto_start
        self.wait_for_recorder = wait_for_recorder
        self.wait_for_links = wait_for_links
        self.ready_timeout = ready_timeout
        self.link_timeout = link_timeout
        self.start_lead = start_lead
        self.state = RunState.WAITING
        self.start_time = None  # type: Optional[float]
        self.resume_time = None  # type: Optional[float]
        self.reason = "waiting for {}".format(", ".join(self.agents))
        self.starts = 0
        self.stops = 0
        self._ready = {}  # type: Dict[str, Tuple[bool, float]]
        self._links = {}  # type: Dict[str, Tuple[bool, float]]
        self._recorder = False

    def report(self, agent: str, ready: bool, now: float) -> None:
        """An agent's readiness (its controller is up and every input it needs is fresh)."""
        if agent in self.agents:
            self._ready[agent] = (bool(ready), now)

    def link_status(self, agent: str, connected: bool, now: float) -> None:
        """The bridge's word on its link to ``agent``'s robot (LinkStatus.connected)."""
        if agent in self.agents:
            self._links[agent] = (bool(connected), now)

    def recorder_ready(self, ready: bool) -> None:
        self._recorder = bool(ready)

    def not_ready(self, now: float) -> List[str]:
        """The agents, their links ("g1 link") and "recorder" that hold the start back,
        in a fixed order."""
        missing = []
        for agent in self.agents:
            ready, when = self._ready.get(agent, (False, -math.inf))
            if not ready or not 0.0 <= now - when <= self.ready_timeout:
                missing.append(agent)
        if self.wait_for_links:
            for agent in self.agents:
                up, when = self._links.get(agent, (False, -math.inf))
                if not up or not 0.0 <= now - when <= self.link_timeout:
                    missing.append(agent + " link")
        if self.wait_for_recorder and not self._recorder:
            missing.append("recorder")
        return missing

    def step(self, now: float) -> bool:
        """Start on its own when auto_start and all are ready; True when the state changed."""
        if self.auto_start and self.state == RunState.WAITING and not self.not_ready(now):
            self._start(now, "all agents ready")
            return True
        return False

    def request_start(self, now: float) -> Tuple[bool, str]:
        """The operator's start (or resume after a stop): (accepted, message)."""
        if self.state == RunState.RUNNING:
            return True, "already running since t = {:.2f} s".format(self.start_time)
        missing = self.not_ready(now)
        if missing:
            return False, "not ready: {}".format(", ".join(missing))
        self._start(now, "started by request" if self.state == RunState.WAITING else "resumed")
        return True, "starting at t = {:.2f} s".format(self.start_time)

    def request_stop(self, now: float, why: str = "emergency stop") -> Tuple[bool, str]:
        """The emergency stop: always accepted, whatever the agents' state."""
        self.state = RunState.STOPPED
        self.reason = why
        self.stops += 1
        return True, "stopped at t = {:.2f} s: {}".format(now, why)

    def _start(self, now: float, why: str) -> None:
        first = self.start_time is None
        self.state = RunState.RUNNING
        if first:
            # t = 0 of t-bar: the one start time of every agent (kept across a resume)
            self.start_time = now + self.start_lead
        self.resume_time = now + self.start_lead
        self.reason = why
        self.starts += 1


class StartGate:
    """A controller's (or the bridge's) view of the supervisor: may the agent move now?

    Before the first word of the supervisor the agent waits, as it does after a stop.
    With ``enabled`` False the gate is always open (the barrier is off: for tests that
    show what happens without it)."""

    def __init__(self, enabled: bool = True) -> None:
        self.enabled = enabled
        self.state = RunState.WAITING
        self.start_time = None  # type: Optional[float]
        self.resume_time = None  # type: Optional[float]
        self.heard = False   # a word of the supervisor has arrived (the link to it is up)

    @property
    def ready_to_start(self) -> bool:
        """Whether this agent can take a start now: it hears the supervisor, so the start
        time reaches it in time (START_LEAD) and not when a late link connects. An agent
        reports itself ready only then."""
        return self.heard or not self.enabled

    def update(self, state: int, start_time: float, resume_time: Optional[float] = None) -> None:
        self.heard = True
        self.state = RunState(state)
        self.start_time = start_time if self.state != RunState.WAITING else None
        self.resume_time = resume_time if resume_time is not None else self.start_time

    def running(self, now: float) -> bool:
        if not self.enabled:
            return True
        return (self.state == RunState.RUNNING and self.resume_time is not None
                and now >= self.resume_time)

    @property
    def stopped(self) -> bool:
        return self.enabled and self.state == RunState.STOPPED


def hold_target(target, x: float, y: float):
    """The formation target with the drone's desired position moved to (x, y): the drone
    law (24) about it holds the drone there, braking any velocity (before the start, and
    in hover after an emergency stop). The ground robots' part of the target is unused."""
    return target._replace(drone_x=float(x), drone_y=float(y))
