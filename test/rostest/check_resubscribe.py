#!/usr/bin/env python3
"""rostest node: a readiness input whose first connection failed is connected again.

This node publishes /formation/ready/drone (true) and /bridge/drone/status (connected)
for a supervisor that waits for the drone alone. Its own XML-RPC server refuses the
supervisor's first requestTopic for the link status (code 0), which rospy never retries:
the supervisor is left subscribed, unconnected, while the master lists this publisher,
as after the publisherUpdate race a CI run hit. The run must start all the same, after
the supervisor has connected again, and the refusal must have happened (else the test
shows nothing).
"""

import threading
import time
import unittest

import rospy
import rostest
from rospy.impl import masterslave
from std_msgs.msg import Bool

from airground_formation.msg import FormationState, LinkStatus

LINK_TOPIC = "/bridge/drone/status"
_refused = []
_lock = threading.Lock()
_request_topic = masterslave.ROSHandler.requestTopic


def _refuse_first(self, caller_id, topic, protocols):
    """requestTopic, which refuses the supervisor's first request for the link status."""
    with _lock:
        first = (caller_id == "/formation_supervisor" and topic == LINK_TOPIC
                 and not _refused)
        if first:
            _refused.append(time.monotonic())
    if first:
        return 0, "refused once by check_resubscribe", 0
    return _request_topic(self, caller_id, topic, protocols)


masterslave.ROSHandler.requestTopic = _refuse_first


class ResubscribeTest(unittest.TestCase):
    def test_the_start_comes_after_a_refused_connection(self):
        rospy.init_node("check_resubscribe")
        wall_timeout = float(rospy.get_param("~wall_timeout", 60.0))
        states = []
        done = threading.Event()

        def on_state(msg):
            states.append((msg.state, list(msg.not_ready)))
            if msg.state == FormationState.RUNNING:
                done.set()

        rospy.Subscriber("/formation/state", FormationState, on_state, queue_size=20)
        ready = rospy.Publisher("/formation/ready/drone", Bool, queue_size=1)
        link = rospy.Publisher(LINK_TOPIC, LinkStatus, queue_size=1)
        end = time.monotonic() + wall_timeout
        while not done.is_set() and time.monotonic() < end and not rospy.is_shutdown():
            ready.publish(Bool(data=True))
            status = LinkStatus()
            status.header.stamp = rospy.Time.now()
            status.body, status.connected = "drone", True
            link.publish(status)
            done.wait(0.1)   # the publishing period, not a synchronisation
        with _lock:
            refused = list(_refused)
        rospy.loginfo("check_resubscribe: refused %d request(s); states %s; link "
                      "subscribers connected %d", len(refused), states[-3:],
                      link.get_num_connections())
        self.assertEqual(len(refused), 1, "the supervisor's connection was never refused: "
                                          "the test shows nothing")
        self.assertTrue(done.is_set(), "the supervisor never started: it did not connect "
                                       "again to {} (last states {})".format(LINK_TOPIC,
                                                                           states[-3:]))
        self.assertGreaterEqual(link.get_num_connections(), 1)


if __name__ == "__main__":
    rostest.rosrun("airground_formation", "supervisor_resubscribe", ResubscribeTest)
