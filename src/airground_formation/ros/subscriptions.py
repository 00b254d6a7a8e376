"""rospy subscriptions that connect again when rospy lost a publisher's connection.

The decision is :class:`airground_formation.station.subscriptions.ConnectionWatch`'s;
this adapter counts the connections (``Subscriber.get_num_connections``) and the
publishers the master lists (one ``getSystemState`` for all the node's watched
subscriptions), and unregisters and subscribes again when told to.
"""

import threading
import time

import rosgraph
import rospy

from airground_formation.station.subscriptions import DEFAULT_GRACE, ConnectionWatch


class WatchedSubscriber:
    """A rospy.Subscriber that :func:`watch_subscriptions` makes again when it stays
    connected to fewer publishers than the master lists. rospy shares one connection per
    topic among a process's subscribers, so every subscription of a watched topic in the
    node must be a WatchedSubscriber in the same watch: they are made again together."""

    def __init__(self, topic, msg_type, callback, queue_size=10, grace=DEFAULT_GRACE):
        self.topic = rospy.resolve_name(topic)
        self._args = (msg_type, callback)
        self._queue_size = queue_size
        self.watch = ConnectionWatch(grace)
        self.subscriber = None
        self.subscribe()

    def subscribe(self):
        self.subscriber = rospy.Subscriber(self.topic, *self._args, queue_size=self._queue_size)

    def due(self, now, publishers):
        """Whether to subscribe again; ``publishers``: the node names the master lists as
        publishing this topic. Returns (due, connections, listed)."""
        listed = len(set(publishers) - {rospy.get_name()})
        connections = self.subscriber.get_num_connections()
        return self.watch.check(now, connections, listed), connections, listed


def watch_subscriptions(subscribers, period=1.0, clock=time.monotonic):
    """Check every ``period`` s of wall time (a daemon thread: the node's ROS clock may be
    a simulated one that stands still) that each of ``subscribers`` (WatchedSubscriber)
    is connected to every publisher the master lists; unregister and subscribe again
    (all of a topic's together) when one has not been for its grace. Returns the thread."""
    master = rosgraph.Master(rospy.get_name())
    stop = threading.Event()
    rospy.on_shutdown(stop.set)
    by_topic = {}
    for sub in subscribers:
        by_topic.setdefault(sub.topic, []).append(sub)

    def loop():
        while not stop.wait(period) and not rospy.is_shutdown():
            try:
                publishers, _, _ = master.getSystemState()
            except Exception:  # the master busy or going down: the next period asks again
                continue
            listed = {topic: nodes for topic, nodes in publishers}
            now = clock()
            for topic, subs in by_topic.items():
                checks = [sub.due(now, listed.get(topic, ())) for sub in subs]
                if not any(due for due, _, _ in checks):
                    continue
                _, connections, count = checks[0]
                rospy.logwarn("%s: %s: connected to %d of the %d publisher(s) the master "
                              "lists: subscribing again (next check in %.0f s)",
                              rospy.get_name(), topic, connections, count,
                              max(sub.watch.grace for sub in subs))
                for sub in subs:   # the shared connection goes with the last of them
                    sub.subscriber.unregister()
                for sub in subs:
                    sub.watch.reset()
                    sub.subscribe()

    thread = threading.Thread(target=loop, name="watch_subscriptions", daemon=True)
    thread.start()
    return thread
