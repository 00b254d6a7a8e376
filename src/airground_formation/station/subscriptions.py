"""When a subscription that lost its publishers should connect to them again.

rospy connects a subscriber to a publisher when the master tells it of the publisher
(publisherUpdate) or when it registers and the master lists the publisher. One failed
attempt is not retried: a publisher that registers in the instant the subscriber does,
or that refuses the first connection on a busy machine, leaves the subscriber
unconnected for good while the master lists both. A fresh-clone CI run saw it: the
supervisor never heard ``/bridge/drone/status`` and held the start for 160 s with the
link up. :class:`ConnectionWatch` decides, from the counts alone, when the adapter
should have rospy connect again to the publishers the master lists. It knows nothing of
ROS; the clock is the caller's.
"""

import math

#: s of wall time a subscription may have fewer connections than the master lists
#: publishers before it connects again: a connection takes milliseconds on one machine,
#: a second or so on a busy one.
DEFAULT_GRACE = 2.0
#: s: the longest wait between two attempts when connecting again does not help (a
#: publisher that died without unregistering stays listed by the master).
MAX_GRACE = 32.0


class ConnectionWatch:
    """One subscription: how many publishers it is connected to, how many the master lists."""

    def __init__(self, grace: float = DEFAULT_GRACE, max_grace: float = MAX_GRACE) -> None:
        if not (math.isfinite(grace) and grace > 0):
            raise ValueError("grace must be a positive number of seconds, got {!r}".format(grace))
        if not (math.isfinite(max_grace) and max_grace >= grace):
            raise ValueError("max_grace must be a number of seconds >= grace, got {!r}".format(
                max_grace))
        self.base_grace = grace
        self.max_grace = max_grace
        self.grace = grace        # the wait now: doubled after each attempt that did not help
        self.attempts = 0         # how many times check() said to connect again
        self._short_since = None  # when connections first fell short of the publishers

    def check(self, now: float, connections: int, publishers: int) -> bool:
        """True when the subscription should connect again: it has had fewer connections
        than the master lists publishers (the node itself too: rospy connects to its own
        publisher through the loopback) for ``grace`` s.
        Counting restarts after a True, with ``grace`` doubled (up to ``max_grace``) until
        the subscription is connected again."""
        if connections >= publishers:
            self._short_since = None
            self.grace = self.base_grace
            return False
        if self._short_since is None:
            self._short_since = now
            return False
        if now - self._short_since < self.grace:
            return False
        self._short_since = None
        self.attempts += 1
        self.grace = min(2.0 * self.grace, self.max_grace)
        return True
