"""The formation_supervisor node: the synchronised start and the emergency stop.

Collects each controller's readiness (``/formation/ready/<agent>``), with
``~wait_for_links`` (default true) the bridge's link to each agent's robot
(``/bridge/<agent>/status``, LinkStatus: connected; each of these connects again should
rospy lose its connection to a publisher the master lists), and with
``~recorder`` set, waits until that node has subscribed to every topic of
``~record_topics`` and is connected to each topic's publishers; publishes the run's
state, latched, on ``/formation/state`` (FormationState). ``~auto_start`` starts as soon
as all are ready; otherwise the operator starts with ``/formation/start``
(std_srvs/Trigger), refused with the reason while something is not ready.
``/formation/stop`` (Trigger) is the emergency stop.
"""

import threading
import xmlrpc.client

import rosgraph
import rospy
from std_msgs.msg import Bool
from std_srvs.srv import Trigger, TriggerResponse

from airground_formation.msg import FormationState, LinkStatus
from airground_formation.ros import params
from airground_formation.ros.subscriptions import WatchedSubscriber, watch_subscriptions
from airground_formation.station.start import AGENTS, RunState, StartSupervisor


def _recording(master, node, topics):
    """True when ``node`` (the recorder) subscribes to every one of ``topics`` and is
    connected to every publisher each has now: the master's view of the subscriptions,
    and the recorder's own bus information (getBusInfo) for the connections, so that
    the first message after the start reaches the bag (a subscription the master knows
    of may not be connected yet)."""
    try:
        publishers, subscribers, _ = master.getSystemState()
        subs = {topic: set(nodes) for topic, nodes in subscribers}
        if not all(node in subs.get(topic, ()) for topic in topics):
            return False
        pubs = {topic: set(nodes) for topic, nodes in publishers}
        code, _, bus = xmlrpc.client.ServerProxy(master.lookupNode(node)).getBusInfo(
            rospy.get_name())
    except Exception:  # the master or the recorder is busy, starting or going down
        return False
    if code != 1:
        return False
    connected = {}
    for row in bus:   # [id, peer, direction, transport, topic, connected, ...]
        if len(row) >= 6 and row[2] == "i" and row[5]:
            connected[row[4]] = connected.get(row[4], 0) + 1
    return all(connected.get(topic, 0) >= len(pubs.get(topic, set()) - {node})
               for topic in topics)


def main() -> None:
    rospy.init_node("formation_supervisor")
    agents = params.param("agents", list(AGENTS))
    if not isinstance(agents, list) or not agents or any(a not in AGENTS for a in agents):
        params.fatal(rospy.get_name(), ValueError("~agents: must be a non-empty list of {}, "
                                                  "got {!r}".format(", ".join(AGENTS), agents)))
    recorder = str(params.param("recorder", "") or "")
    topics = params.param("record_topics", [])
    if not isinstance(topics, list) or any(not isinstance(t, str) for t in topics):
        params.fatal(rospy.get_name(), ValueError("~record_topics: must be a list of topic "
                                                  "names, got {!r}".format(topics)))
    try:
        core = StartSupervisor(agents, auto_start=bool(params.param("auto_start", True)),
                               wait_for_recorder=bool(recorder),
                               start_lead=params.number("start_lead", 0.2, nonnegative=True),
                               wait_for_links=bool(params.param("wait_for_links", True)))
    except ValueError as exc:
        params.fatal(rospy.get_name(), exc)
    lock = threading.Lock()
    pub = rospy.Publisher(params.STATE_TOPIC, FormationState, queue_size=1, latch=True)
    last = {"sent": None}

    def publish(now, force=False):
        missing = core.not_ready(now) if core.state == RunState.WAITING else []
        key = (core.state, core.start_time, core.resume_time, core.reason, tuple(missing))
        if key == last["sent"] and not force:
            return
        last["sent"] = key
        msg = FormationState()
        msg.header.stamp = params.ros_time(now)
        msg.state = int(core.state)
        if core.start_time is not None:
            msg.start_time = params.ros_time(core.start_time)
            msg.resume_time = params.ros_time(core.resume_time)
        msg.reason, msg.not_ready = core.reason, missing
        pub.publish(msg)
        rospy.loginfo("formation_supervisor: %s (%s)%s", core.state.name.lower(), core.reason,
                      "; not ready: " + ", ".join(missing) if missing else "")

    def reported(agent):
        def callback(msg):
            with lock:
                core.report(agent, msg.data, rospy.get_time())
        return callback

    def linked(agent):
        def callback(msg):
            with lock:
                core.link_status(agent, msg.connected, rospy.get_time())
        return callback

    # every input the start waits for, connected again should rospy lose a publisher
    inputs = []
    for agent in agents:
        inputs.append(WatchedSubscriber("/formation/ready/" + agent, Bool, reported(agent)))
        if core.wait_for_links:
            inputs.append(WatchedSubscriber("/bridge/{}/status".format(agent), LinkStatus,
                                            linked(agent)))
    watch_subscriptions(inputs)

    def on_start(_req):
        with lock:
            ok, text = core.request_start(rospy.get_time())
            publish(rospy.get_time())
        (rospy.loginfo if ok else rospy.logwarn)("formation_supervisor: start: %s", text)
        return TriggerResponse(success=ok, message=text)

    def on_stop(_req):
        with lock:
            ok, text = core.request_stop(rospy.get_time())
            publish(rospy.get_time())
        rospy.logwarn("formation_supervisor: %s", text)
        return TriggerResponse(success=ok, message=text)

    rospy.Service("/formation/start", Trigger, on_start)
    rospy.Service("/formation/stop", Trigger, on_stop)
    master = rosgraph.Master(rospy.get_name())

    def tick(_event):
        waiting = core.state == RunState.WAITING
        recorded = bool(recorder) and waiting and _recording(master, recorder, topics)
        with lock:
            if recorder and waiting:   # once it has subscribed, it stays (and a resume
                core.recorder_ready(recorded)  # after a stop does not wait for it again)
            core.step(rospy.get_time())
            publish(rospy.get_time())

    params.timer(0.05, tick)
    rospy.spin()
