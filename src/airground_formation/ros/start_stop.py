"""The ROS end of the synchronised start and the emergency stop, for the nodes that follow
the supervisor (:mod:`.supervisor`): its state in, the agents' readiness out, its stop
service called."""

import rospy
from std_msgs.msg import Bool
from std_srvs.srv import Trigger

from airground_formation.msg import FormationState
from airground_formation.ros import params
from airground_formation.ros.subscriptions import WatchedSubscriber
from airground_formation.station.start import StartGate

#: The supervisor's state, latched (FormationState).
STATE_TOPIC = "/formation/state"


def start_gate(lock, on_change=None, watched=None):
    """A StartGate fed by the supervisor's latched /formation/state (~start_barrier false:
    always open, for tests that show the graph without the barrier). ``on_change(gate)``
    is called, under ``lock``, when the state changes. ``watched``: a list the
    subscription is appended to (a WatchedSubscriber, for watch_subscriptions)."""
    gate = StartGate(enabled=bool(params.param("start_barrier",
                                               rospy.get_param("/start_barrier", True))))

    def callback(msg):
        with lock:
            before = (gate.state, gate.resume_time)
            gate.update(msg.state, msg.start_time.to_sec(), msg.resume_time.to_sec())
            if on_change is not None and (gate.state, gate.resume_time) != before:
                on_change(gate)
    sub = WatchedSubscriber(STATE_TOPIC, FormationState, callback, queue_size=10)
    if watched is not None:
        watched.append(sub)
    return gate


def readiness_reporter(agent, every=5):
    """report(ready), to call at every control tick: the agent's readiness on
    /formation/ready/<agent> (std_msgs/Bool) at every ``every``-th call, which the
    supervisor counts only while it keeps coming (READY_TIMEOUT)."""
    pub = rospy.Publisher("/formation/ready/" + agent, Bool, queue_size=1)
    calls = [0]

    def report(ready):
        calls[0] += 1
        if calls[0] % every == 0:
            pub.publish(Bool(data=bool(ready)))
    return report


def fleet_stop(who):
    """Call the supervisor's /formation/stop (std_srvs/Trigger) for ``who``; a failure is
    logged, never raised (the robots' watchdogs stop them if the station is gone)."""
    try:
        rospy.wait_for_service("/formation/stop", timeout=1.0)
        answer = rospy.ServiceProxy("/formation/stop", Trigger)()
        rospy.logwarn("%s: emergency stop: %s", who, answer.message)
    except (rospy.ROSException, rospy.ServiceException) as exc:
        rospy.logerr("%s: emergency stop failed: %s", who, exc)
