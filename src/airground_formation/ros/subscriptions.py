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
    connected to fewer publishers than the master lists."""

    def __init__(self, topic, msg_type, callback, queue_size=10, grace=DEFAULT_GRACE):
        self.topic = rospy.resolve_name(topic)
        self._args = (msg_type, callback)
        self._queue_size = queue_size
        self.watch = ConnectionWatch(grace)
        self.subscriber = rospy.Subscriber(self.topic, msg_type, callback,
                                           queue_size=queue_size)

    def check(self, now, publishers):
        """``publishers``: the node names the master lists as publishing this topic."""
        listed = len(set(publishers) - {rospy.get_name()})
        connections = self.subscriber.get_num_connections()
        if not self.watch.check(now, connections, listed):
            return
        rospy.logwarn("%s: %s: connected to %d of the %d publisher(s) the master lists for "
                      "%.1f s: subscribing again", rospy.get_name(), self.topic, connections,
                      listed, self.watch.grace)
        self.subscriber.unregister()
        self.subscriber = rospy.Subscriber(self.topic, *self._args, queue_size=self._queue_size)


def watch_subscriptions(subscribers, period=1.0, clock=time.monotonic):
    """Check every ``period`` s of wall time (a daemon thread: the node's ROS clock may be
    a simulated one that stands still) that each of ``subscribers`` (WatchedSubscriber)
    is connected to every publisher the master lists. Returns the thread."""
    master = rosgraph.Master(rospy.get_name())
    stop = threading.Event()
    rospy.on_shutdown(stop.set)

    def loop():
        while not stop.wait(period) and not rospy.is_shutdown():
            try:
                publishers, _, _ = master.getSystemState()
            except Exception:  # the master busy or going down: the next period asks again
                continue
            listed = {topic: nodes for topic, nodes in publishers}
            now = clock()
            for sub in subscribers:
                sub.check(now, listed.get(sub.topic, ()))

    thread = threading.Thread(target=loop, name="watch_subscriptions", daemon=True)
    thread.start()
    return thread
