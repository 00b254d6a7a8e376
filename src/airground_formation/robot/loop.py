"""The loop both robot-end drivers share: the link server, a watchdog clock, signals, and
the status line each second on standard error.

A driver subclasses :class:`DriverLoop` and says what a command, a lost link, a run of
bad input, the watchdog and the exit do to its actuators. The loop never blocks longer
than ``TICK`` (nor past the watchdog's deadline), so the watchdog acts within ``TICK``
of its period whatever arrives.
"""

import signal
import sys
import time
from typing import Callable, List, Optional, TextIO

from airground_formation.robot.link import Event, LinkServer

#: s: the longest the loop waits for input before checking its clocks again.
TICK = 0.01
#: s between status lines.
STATUS_PERIOD = 1.0


class DriverLoop:
    """The common part of the JetBot driver and the drone's end."""

    program = "driver"

    def __init__(self, server: LinkServer, watchdog: float,
                 clock: Callable[[], float] = time.monotonic,
                 status_stream: Optional[TextIO] = None) -> None:
        if not watchdog > 0:
            raise ValueError("watchdog must be positive, got {!r}".format(watchdog))
        self.server = server
        self.watchdog = watchdog
        self.clock = clock
        self.status_stream = status_stream if status_stream is not None else sys.stderr
        self.last_command = -float("inf")
        self.watchdog_stops = 0
        self.link_stops = 0
        self.bad_input_stops = 0
        self._stop = False
        self._stop_reason = ""
        self._window_commands = 0
        self._next_status = clock() + STATUS_PERIOD
        self._window_start = clock()

    # --- what a driver says -------------------------------------------------------------
    def on_command(self, event: Event, now: float) -> bool:
        """Act on a command; True when it feeds the watchdog."""
        raise NotImplementedError

    def on_link_down(self, why: str, now: float) -> None:
        raise NotImplementedError

    def on_bad_input(self, now: float) -> None:
        raise NotImplementedError

    def on_tick(self, now: float) -> None:
        """The watchdog: called every pass with the time of the last command."""
        raise NotImplementedError

    def on_exit(self) -> None:
        raise NotImplementedError

    def status_extra(self) -> str:
        return ""

    # --- the loop -----------------------------------------------------------------------
    def stop(self, signum=None, _frame=None) -> None:
        self._stop = True
        if signum is not None:
            self._stop_reason = signal.Signals(signum).name

    def install_signal_handlers(self) -> None:
        signal.signal(signal.SIGINT, self.stop)
        signal.signal(signal.SIGTERM, self.stop)

    def say(self, text: str) -> None:
        try:
            print("{}: {}".format(self.program, text), file=self.status_stream, flush=True)
        except (OSError, ValueError):
            pass

    def _status(self, now: float) -> None:
        span = max(now - self._window_start, 1e-9)
        rate = self._window_commands / span
        self._window_commands, self._window_start = 0, now
        c = self.server.counters
        link = "link up from {}".format(self.server.peer) if self.server.peer else "no link"
        self.say("{} {}, {:.1f} commands/s, watchdog stops {}, link-loss stops {}, "
                 "bad-input stops {}; connections {} ({} refused), frames rejected {}, "
                 "unexpected {}, {}{}".format(
                     self.server.body, link, rate, self.watchdog_stops, self.link_stops,
                     self.bad_input_stops, c.opened, c.refused, c.rejected, c.unexpected,
                     self.server.auth.counters.summary(), self.status_extra()))

    def _dispatch(self, events: List[Event], now: float) -> None:
        for event in events:
            if event.kind == "command":
                if self.on_command(event, now):
                    self.last_command = now
                    self._window_commands += 1
            elif event.kind == "down":
                self.on_link_down(event.detail, now)
            elif event.kind == "bad_input":
                self.on_bad_input(now)
            elif event.kind == "up":
                self.say("{} HELLO from {}: the link drives the body".format(self.server.body,
                                                                          event.detail))

    def run(self, duration: Optional[float] = None) -> None:
        """Serve until stop() (a signal), or ``duration`` s; the exit action always runs."""
        start = self.clock()
        failure = None
        try:
            while not self._stop and (duration is None or self.clock() - start < duration):
                now = self.clock()
                deadline = self.last_command + self.watchdog
                wait = min(TICK, deadline - now) if now < deadline else TICK
                self._dispatch(self.server.poll(wait), self.clock())
                now = self.clock()
                self.on_tick(now)
                if now >= self._next_status:
                    self._next_status = now + STATUS_PERIOD
                    self._status(now)
        except BaseException as exc:
            failure = exc
            raise
        finally:
            self._finish(failure)

    def _finish(self, failure: Optional[BaseException]) -> None:
        """The exit: the link closed (its 'down' dispatched), the exit action, the last
        status line. Every step runs whatever the one before did. An error in them is
        raised only when nothing ended the loop: an error at exit (the motors' zeroing on
        a failing bus) must not replace the one that did; it is said instead."""
        errors = []  # type: List[Exception]
        for step in (lambda: self._dispatch(self.server.close(), self.clock()), self.on_exit):
            try:
                step()
            except Exception as exc:  # noqa: BLE001 - kept, said or raised below
                errors.append(exc)
        self._status(self.clock())
        if failure is not None:
            for exc in errors:
                self.say("at exit, after {}: {}".format(type(failure).__name__, exc))
        self.say("stopped{}".format(" on " + self._stop_reason if self._stop_reason else ""))
        if errors and failure is None:
            for exc in errors[1:]:
                self.say("at exit, also: {}".format(exc))
            raise errors[0]
