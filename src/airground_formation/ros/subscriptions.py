"""rospy subscriptions that connect again when rospy lost a publisher's connection.

The decision is :class:`airground_formation.station.subscriptions.ConnectionWatch`'s;
this adapter counts the subscriber's live connections and the
publishers the master lists (one ``getSystemState`` for all the node's watched
topics). When a topic is due it does what the master does when a publisher registers:
it calls the node's own slave API, ``publisherUpdate(topic, uris)``, with the URIs of
every publisher the master lists, and rospy connects to each one it is not connected to
(``_connect_topic`` skips the connected ones). Nothing is torn down: connections that
work keep their messages, latched or not.
"""

import threading
import time
import xmlrpc.client

import rosgraph
import rospy

from airground_formation.station.subscriptions import DEFAULT_GRACE, ConnectionWatch


class WatchedSubscriber:
    """A rospy.Subscriber whose topic :func:`watch_subscriptions` watches."""

    def __init__(self, topic, msg_type, callback, queue_size=10, grace=DEFAULT_GRACE):
        self.topic = rospy.resolve_name(topic)
        self.grace = grace
        self.subscriber = rospy.Subscriber(self.topic, msg_type, callback,
                                           queue_size=queue_size)


def _live_connections(subscriber):
    """The subscriber's connections that rospy has not given up on. rospy counts a
    connection from before its socket is up (it retries) and may give one up without
    removing it (``done`` set after a failed handshake): such a one is dropped here, so
    that it neither hides a missing publisher nor makes rospy skip that publisher's URI
    when it connects again."""
    impl = getattr(subscriber, "impl", None)
    if impl is None:
        return 0
    live = 0
    for conn in list(getattr(impl, "connections", [])):
        if getattr(conn, "done", False):
            impl.remove_connection(conn)
        else:
            live += 1
    return live


def _connect_again(master, topic, nodes):
    """Tell this node's rospy of the publishers ``nodes`` of ``topic`` (their URIs from
    the master), as the master's publisherUpdate does. Returns the URIs."""
    uris = []
    for node in nodes:
        try:
            uris.append(master.lookupNode(node))
        except Exception:  # unregistered meanwhile: nothing to connect to
            continue
    me = xmlrpc.client.ServerProxy(rospy.get_node_uri())
    me.publisherUpdate("/master", topic, uris)
    return uris


def watch_subscriptions(subscribers, period=1.0, clock=time.monotonic):
    """Check every ``period`` s of wall time (a daemon thread: the node's ROS clock may be
    a simulated one that stands still) that each topic of ``subscribers``
    (WatchedSubscriber) is connected to every publisher the master lists; when one has
    not been for its grace, connect again to the missing ones. Returns the thread."""
    master = rosgraph.Master(rospy.get_name())
    stop = threading.Event()
    rospy.on_shutdown(stop.set)
    # one watch per topic: rospy shares a topic's connections among a node's subscribers
    topics = {}
    for sub in subscribers:
        if sub.topic not in topics:
            topics[sub.topic] = (sub, ConnectionWatch(sub.grace))

    def check(publishers):
        listed = {topic: nodes for topic, nodes in publishers}
        now = clock()
        for topic, (sub, watch) in topics.items():
            # every publisher counts, the node itself too: rospy connects to its own
            # publisher through the loopback like to any other
            nodes = listed.get(topic, [])
            connections = _live_connections(sub.subscriber)
            if not watch.check(now, connections, len(nodes)):
                continue
            try:
                uris = _connect_again(master, topic, nodes)
            except Exception as exc:  # the master or this node busy: the next attempt
                rospy.logwarn("%s: %s: connecting again failed: %s", rospy.get_name(),
                              topic, exc)
                continue
            rospy.logwarn("%s: %s: connected to %d of the %d publisher(s) the master lists: "
                          "connecting again to %s (next check in %.0f s)", rospy.get_name(),
                          topic, connections, len(nodes), ", ".join(uris), watch.grace)

    def loop():
        while not stop.wait(period) and not rospy.is_shutdown():
            try:
                publishers, _, _ = master.getSystemState()
                check(publishers)
            except Exception as exc:  # the master or the node busy or going down: the
                if not rospy.is_shutdown():   # next period tries again
                    rospy.logdebug("%s: watch_subscriptions: %s", rospy.get_name(), exc)

    thread = threading.Thread(target=loop, name="watch_subscriptions", daemon=True)
    thread.start()
    return thread
