"""When a controller node steps its law (its ``~trigger``), without ROS: the node's timer,
or the poses with the timer as their watchdog (docs/protocol.md, "The loop's latency")."""

import math
from typing import Optional


#: The triggers a controller node's step may have (its ``~trigger``).
TRIGGERS = ("timer", "pose")


class StepSchedule:
    """When a controller node steps its law.

    ``timer`` (the default, the paper's loop): at every tick of the node's timer of period
    ``dt``; the pose it uses is the newest one, which waits for the tick (up to one mocap
    period, or more when the two clocks beat).

    ``pose`` (event-driven): on the first accepted own pose whose capture stamp is at or
    after the next period boundary k dt, so the law still runs once per period on average
    and its dt (the gains' discretisation step) stays honest: with 120 Hz mocap and
    dt = 0.02 s the steps are 16.7 or 25 ms apart, 20 ms on average, never two in a
    period. A node with more than one input (G1, G2: own and reference pose) passes the
    older of their stamps, so it steps once both come from a frame past the boundary. The
    timer stays as the watchdog: a tick steps only when no step has come for ``watchdog``
    periods of ROS time (default 3: under /use_sim_time the ROS clock moves in steps of
    the stub's 50 Hz CLOCK, so two pose steps 25 ms apart can read 45 ms apart; poses that
    stop are stale after 0.1 s, and the watchdog's steps then stop the robot, as in timer
    mode). A stamp that goes back by more than three periods (the source restarted)
    restarts the boundaries from it.
    """

    def __init__(self, dt: float, trigger: str = "timer", watchdog: float = 3.0) -> None:
        if trigger not in TRIGGERS:
            raise ValueError("trigger must be one of {}, got {!r}".format(", ".join(TRIGGERS),
                                                                       trigger))
        if not (math.isfinite(dt) and dt > 0 and math.isfinite(watchdog) and watchdog >= 1):
            raise ValueError("need dt > 0 and watchdog >= 1, got {!r}, {!r}".format(dt, watchdog))
        self.dt, self.trigger, self.watchdog = dt, trigger, watchdog
        self._next = -math.inf    # the next period boundary (capture stamps)
        self._last = None         # ROS time of the last step

    def on_pose(self, stamp: float, now: float) -> bool:
        """An own pose of capture ``stamp`` was accepted at ROS time ``now``: step now?"""
        if self.trigger != "pose":
            return False
        # 1 µs of slack: ROS stamps are whole ns, a frame on a boundary may read just before it
        if stamp >= self._next - 1e-6 or stamp < self._next - 3 * self.dt:
            self._next = (math.floor(stamp / self.dt + 1e-6) + 1) * self.dt
            self._last = now
            return True
        return False

    def on_tick(self, now: float) -> Optional[str]:
        """The timer ticked at ROS time ``now``: None (no step), or what steps ("timer",
        or "watchdog" when the pose trigger has not stepped for ``watchdog`` periods)."""
        if self.trigger == "timer":
            return "timer"
        last = self._last
        if last is None or now < last or now - last >= self.watchdog * self.dt - 1e-9:
            self._last = now
            return "watchdog"
        return None
