"""The loop of a controller node, one for the drone's and the ground robots'.

:class:`ControllerLoop` steps an agent's law when the node's StepSchedule says so
(``~trigger``: at each tick of the 1/dt timer, or on the poses with the timer as their
watchdog: :class:`airground_formation.station.schedule.StepSchedule`), times the library
call, has the agent publish its command, reports the step on ``/<body>/control_step``
(``~publish_steps``) and the agent's readiness to the supervisor. What is the agent's own,
its core's step and its message, is a :class:`ControllerAgent`.
"""

import time

import rospy
from geometry_msgs.msg import PoseStamped

from airground_formation.ros import params
from airground_formation.ros.start_stop import readiness_reporter
from airground_formation.ros.subscriptions import WatchedSubscriber, watch_subscriptions
from airground_formation.ros.wiring import pose_tuple, ros_time, timer, tracker_callback
from airground_formation.station.schedule import TRIGGERS, StepSchedule


def schedule(dt: float) -> StepSchedule:
    """The node's StepSchedule from ~trigger (timer, the default, or pose)."""
    return StepSchedule(dt, params.choice("trigger", "timer", TRIGGERS))


def step_reporter(body: str):
    """``report(own, reference, now, wall, compute, command, ok, trigger)``, publishing a
    ControlStep on /<body>/control_step after each step, when ~publish_steps is true
    (default false: None, the node publishes nothing more). ``own``, ``reference``: the
    samples the step used (or None); ``wall``: time.time() when the step began;
    ``compute``: (perf_counter, thread_time) seconds of the library call."""
    if not params.param("publish_steps", False):
        return None
    from airground_formation.msg import ControlStep
    pub = rospy.Publisher("/{}/control_step".format(body), ControlStep, queue_size=50)

    def report(own, reference, now, wall, compute, command, ok, trigger):
        msg = ControlStep()
        msg.wall_time = wall
        if own is not None:
            msg.header.stamp = ros_time(own.stamp)
        msg.body = body
        msg.reference_stamp = reference.stamp if reference is not None else 0.0
        msg.step_time = now
        msg.compute_time, msg.compute_cpu_time = compute
        msg.command, msg.ok, msg.trigger = list(command), bool(ok), trigger
        pub.publish(msg)
    return report


class ControllerAgent:
    """What a controller node's loop steps. The loop calls :meth:`inputs_ready`,
    :meth:`step`, :meth:`status` and :meth:`samples` under the node's lock, in that order,
    and :meth:`publish` after it."""

    def inputs_ready(self, now: float) -> bool:
        """Whether the inputs the start waits for are fresh (the readiness reported)."""
        raise NotImplementedError

    def step(self, now: float):
        """(command, ok): the core's step at ROS time ``now`` (the call timed)."""
        raise NotImplementedError

    def status(self, now: float):
        """What :meth:`publish` needs of the core's state after the step (default None)."""
        return None

    def samples(self):
        """(own, reference): the samples the step used (each may be None); the pose
        trigger steps on the older of their stamps."""
        raise NotImplementedError

    def publish(self, command, ok, status, now: float) -> bool:
        """Log and publish the command; returns the ok of the step's ControlStep."""
        raise NotImplementedError


class ControllerLoop:
    """The step of one controller node (``body``: drone, g1 or g2), at period ``dt``.

    Reads ~trigger and ~publish_steps when made; :meth:`start` subscribes the agent's
    poses (last, since a pose-triggered step may come at once), watches the node's
    subscriptions and starts the timer. ``lock`` is the node's: every callback that
    touches the core holds it."""

    def __init__(self, body: str, dt: float, lock) -> None:
        self.body, self.dt, self.lock = body, dt, lock
        self.schedule = schedule(dt)
        self.report = step_reporter(body)   # ~publish_steps: /<body>/control_step
        self.agent = None
        self.gate = None
        self.ready = None

    def start(self, agent: ControllerAgent, gate, poses, watched) -> None:
        """Step ``agent`` under ``gate`` (a StartGate); ``poses``: (topic, TrackedBody,
        queue size) of each pose the agent steps on; ``watched``: the node's other
        WatchedSubscribers, watched with the poses (watch_subscriptions)."""
        self.agent, self.gate = agent, gate
        self.ready = readiness_reporter(self.body)
        for topic, track, queue_size in poses:
            watched.append(WatchedSubscriber(topic, PoseStamped, self.pose_callback(track),
                                             queue_size=queue_size))
        watch_subscriptions(watched)
        timer(self.dt, self.tick)

    def pose_callback(self, track):
        """The PoseStamped callback of ``track``: it feeds the track and, with the pose
        trigger, steps once the agent's samples are past the next period boundary."""
        if self.schedule.trigger == "timer":
            return tracker_callback(track, self.lock)

        def on_pose(msg):
            with self.lock:
                sample = track.update(*pose_tuple(msg))
                used = self.agent.samples()
                go = (sample is not None and all(s is not None for s in used)
                      and self.schedule.on_pose(min(s.stamp for s in used), rospy.get_time()))
            if go:
                self.step("pose")
        return on_pose

    def tick(self, _event) -> None:
        with self.lock:
            trigger = self.schedule.on_tick(rospy.get_time())
        if trigger is not None:
            self.step(trigger)

    def step(self, trigger: str) -> None:
        """One step: the core's (timed), the command, the ControlStep, the readiness."""
        now = rospy.get_time()
        wall = time.time()
        agent = self.agent
        with self.lock:
            fresh = agent.inputs_ready(now)
            t0, c0 = time.perf_counter(), time.thread_time()
            command, ok = agent.step(now)
            compute = (time.perf_counter() - t0, time.thread_time() - c0)
            status = agent.status(now)
            own, reference = agent.samples()
        reported = agent.publish(command, ok, status, now)
        if self.report is not None:
            self.report(own, reference, now, wall, compute, command, reported, trigger)
        self.ready(fresh and self.gate.ready_to_start)
