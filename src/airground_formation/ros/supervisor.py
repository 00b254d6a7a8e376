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
from airground_formation.ros.start_stop import STATE_TOPIC
from airground_formation.ros.subscriptions import WatchedSubscriber, watch_subscriptions
from airground_formation.ros.wiring import fatal, ros_time, timer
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


def supervisor_core():
    """(StartSupervisor, recorder, record topics) from ~agents, ~recorder, ~record_topics,
    ~auto_start, ~start_lead and ~wait_for_links; a bad value ends the node naming it."""
    agents = params.param("agents", list(AGENTS))
    if not isinstance(agents, list) or not agents or any(a not in AGENTS for a in agents):
        fatal(rospy.get_name(), ValueError("~agents: must be a non-empty list of {}, "
                                           "got {!r}".format(", ".join(AGENTS), agents)))
    recorder = str(params.param("recorder", "") or "")
    topics = params.param("record_topics", [])
    if not isinstance(topics, list) or any(not isinstance(t, str) for t in topics):
        fatal(rospy.get_name(), ValueError("~record_topics: must be a list of topic "
                                           "names, got {!r}".format(topics)))
    try:
        core = StartSupervisor(agents, auto_start=bool(params.param("auto_start", True)),
                               wait_for_recorder=bool(recorder),
                               start_lead=params.number("start_lead", 0.2, nonnegative=True),
                               wait_for_links=bool(params.param("wait_for_links", True)))
    except ValueError as exc:
        fatal(rospy.get_name(), exc)
    return core, recorder, topics


class Supervisor:
    """The supervisor's topics and services around StartSupervisor: the readiness and
    link status in, the state out (latched, when it changes), /formation/start and
    /formation/stop, the recorder's subscriptions checked while waiting."""

    def __init__(self, core: StartSupervisor, recorder, topics) -> None:
        self.core, self.recorder, self.topics = core, recorder, topics
        self.lock = threading.Lock()
        self.pub = rospy.Publisher(STATE_TOPIC, FormationState, queue_size=1, latch=True)
        self.sent = None
        self.master = None

    def publish(self, now, force=False):
        core = self.core
        missing = core.not_ready(now) if core.state == RunState.WAITING else []
        key = (core.state, core.start_time, core.resume_time, core.reason, tuple(missing))
        if key == self.sent and not force:
            return
        self.sent = key
        msg = FormationState()
        msg.header.stamp = ros_time(now)
        msg.state = int(core.state)
        if core.start_time is not None:
            msg.start_time = ros_time(core.start_time)
            msg.resume_time = ros_time(core.resume_time)
        msg.reason, msg.not_ready = core.reason, missing
        self.pub.publish(msg)
        rospy.loginfo("formation_supervisor: %s (%s)%s", core.state.name.lower(), core.reason,
                      "; not ready: " + ", ".join(missing) if missing else "")

    def reported(self, agent):
        def callback(msg):
            with self.lock:
                self.core.report(agent, msg.data, rospy.get_time())
        return callback

    def linked(self, agent):
        def callback(msg):
            with self.lock:
                self.core.link_status(agent, msg.connected, rospy.get_time())
        return callback

    def subscribe(self):
        """Every input the start waits for, connected again should rospy lose a
        publisher."""
        inputs = []
        for agent in self.core.agents:
            inputs.append(WatchedSubscriber("/formation/ready/" + agent, Bool,
                                            self.reported(agent)))
            if self.core.wait_for_links:
                inputs.append(WatchedSubscriber("/bridge/{}/status".format(agent), LinkStatus,
                                                self.linked(agent)))
        watch_subscriptions(inputs)

    def on_start(self, _req):
        with self.lock:
            ok, text = self.core.request_start(rospy.get_time())
            self.publish(rospy.get_time())
        (rospy.loginfo if ok else rospy.logwarn)("formation_supervisor: start: %s", text)
        return TriggerResponse(success=ok, message=text)

    def on_stop(self, _req):
        with self.lock:
            ok, text = self.core.request_stop(rospy.get_time())
            self.publish(rospy.get_time())
        rospy.logwarn("formation_supervisor: %s", text)
        return TriggerResponse(success=ok, message=text)

    def serve(self):
        """The start and stop services, and the master the recorder is looked up on."""
        rospy.Service("/formation/start", Trigger, self.on_start)
        rospy.Service("/formation/stop", Trigger, self.on_stop)
        self.master = rosgraph.Master(rospy.get_name())

    def tick(self, _event):
        core, recorder = self.core, self.recorder
        waiting = core.state == RunState.WAITING
        recorded = bool(recorder) and waiting and _recording(self.master, recorder,
                                                             self.topics)
        with self.lock:
            if recorder and waiting:   # once it has subscribed, it stays (and a resume
                core.recorder_ready(recorded)  # after a stop does not wait for it again)
            core.step(rospy.get_time())
            self.publish(rospy.get_time())


def main() -> None:
    """The start barrier and the emergency stop of the graph (see the module)."""
    rospy.init_node("formation_supervisor")
    core, recorder, topics = supervisor_core()
    supervisor = Supervisor(core, recorder, topics)
    supervisor.subscribe()
    supervisor.serve()
    timer(0.05, supervisor.tick)
    rospy.spin()
