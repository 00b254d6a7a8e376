"""The controller nodes' shared loop (ros/controller_loop.py) without a ROS master: the
order in which it calls its agent, what it reports (the ControlStep's arguments, the
readiness), and the pose trigger's step once every sample the agent uses is past the
period boundary. rospy's clock and parameters are stubbed; skipped where rospy or the
generated messages are not importable."""

import threading

import pytest

pytest.importorskip("rospy")
pytest.importorskip("airground_formation.msg")

import rospy  # noqa: E402
from geometry_msgs.msg import PoseStamped  # noqa: E402

from airground_formation.ros import controller_loop  # noqa: E402
from airground_formation.ros.controller_loop import ControllerAgent, ControllerLoop  # noqa: E402
from airground_formation.station.tracking import PoseLimits, TrackedBody  # noqa: E402


class FakeAgent(ControllerAgent):
    def __init__(self, lock, tracks, ok=True):
        self.lock, self.tracks, self.ok, self.calls = lock, tracks, ok, []

    def inputs_ready(self, now):
        assert self.lock.locked()
        self.calls.append(("inputs_ready", now))
        return True

    def step(self, now):
        assert self.lock.locked()
        self.calls.append(("step", now))
        return (0.1, -0.2), self.ok

    def status(self, now):
        assert self.lock.locked()
        self.calls.append(("status", now))
        return "brake"

    def samples(self):
        return tuple(t.last for t in self.tracks)

    def publish(self, command, ok, status, now):
        assert not self.lock.locked()
        self.calls.append(("publish", command, ok, status, now))
        return ok and now > 0


class Gate:
    ready_to_start = True


@pytest.fixture
def loop(monkeypatch):
    """A ControllerLoop with ~trigger pose at dt 0.02, its ROS time 5.0, its ControlSteps
    and readiness recorded instead of published."""
    values = {"~trigger": "pose", "~publish_steps": False}
    monkeypatch.setattr(rospy, "get_param", lambda name, default=None: values.get(name, default))
    monkeypatch.setattr(rospy, "get_time", lambda: 5.0)
    made = ControllerLoop("g1", 0.02, threading.Lock())
    assert made.schedule.trigger == "pose" and made.report is None
    made.reports, made.readiness = [], []
    made.report = lambda *args: made.reports.append(args)
    made.ready = made.readiness.append
    made.gate = Gate()
    return made


def _pose(stamp, x=0.0):
    msg = PoseStamped()
    msg.header.stamp = rospy.Time.from_sec(stamp)
    msg.pose.position.x = x
    msg.pose.orientation.w = 1.0
    return msg


def test_a_step_calls_the_agent_in_order_and_reports_what_it_used(loop):
    own, ref = TrackedBody(PoseLimits()), TrackedBody(PoseLimits())
    own.update(4.99, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0)
    loop.agent = FakeAgent(loop.lock, (own, ref))
    loop.step("timer")
    assert [c[0] for c in loop.agent.calls] == ["inputs_ready", "step", "status", "publish"]
    assert loop.agent.calls[-1] == ("publish", (0.1, -0.2), True, "brake", 5.0)
    (report,) = loop.reports
    used_own, used_ref, now, wall, compute, command, ok, trigger = report
    assert used_own is own.last and used_ref is None
    assert (now, command, ok, trigger) == (5.0, (0.1, -0.2), True, "timer")
    assert wall > 0 and all(t >= 0 for t in compute)
    assert loop.readiness == [True]


def test_the_pose_trigger_waits_for_every_sample_past_the_boundary(loop):
    own, ref = TrackedBody(PoseLimits()), TrackedBody(PoseLimits())
    loop.agent = FakeAgent(loop.lock, (own, ref))
    on_own, on_ref = loop.pose_callback(own), loop.pose_callback(ref)
    on_own(_pose(4.995))
    assert loop.reports == []             # no reference pose yet: no step
    on_ref(_pose(4.995))
    assert [r[7] for r in loop.reports] == ["pose"]
    on_own(_pose(5.000))
    on_ref(_pose(5.000))                  # the next period begins at 5.00
    assert [r[7] for r in loop.reports] == ["pose", "pose"]
    on_own(_pose(5.005))
    on_ref(_pose(5.005))                  # still in the period of 5.00: no step
    assert len(loop.reports) == 2


def test_the_timer_trigger_feeds_the_track_and_steps_at_each_tick(loop, monkeypatch):
    monkeypatch.setattr(rospy, "get_param", lambda name, default=None: default)
    timed = ControllerLoop("drone", 0.02, threading.Lock())
    assert timed.schedule.trigger == "timer"
    track = TrackedBody(PoseLimits())
    timed.agent, timed.gate = FakeAgent(timed.lock, (track, track)), Gate()
    timed.reports, timed.ready = [], lambda ready: None
    timed.report = lambda *args: timed.reports.append(args)
    timed.pose_callback(track)(_pose(4.99))
    assert track.last is not None and timed.reports == []   # a pose does not step
    timed.tick(None)
    assert [r[7] for r in timed.reports] == ["timer"]


def test_the_shared_loop_is_the_only_step_of_the_controller_nodes():
    """Both controller nodes go through ControllerLoop (no step of their own)."""
    import inspect

    from airground_formation.ros import drone_controller, ground_controller
    for module in (drone_controller, ground_controller):
        source = inspect.getsource(module)
        assert "ControllerLoop(" in source and "perf_counter" not in source, module.__name__
    assert "perf_counter" in inspect.getsource(controller_loop)
