"""The synchronised start and the emergency stop (station/start.py), without ROS."""

import math

import pytest

from airground_formation.core.control import FormationTarget
from airground_formation.jammer.teleop import FLEET_STOP_KEY, JoyTeleop, KeyboardTeleop
from airground_formation.station.monitor import FormationMonitorCore
from airground_formation.station.start import (READY_TIMEOUT, RunState, StartGate,
                                               StartSupervisor, hold_target)

TARGET = FormationTarget(0.0, 0.0, 0.5, 0.0, 0.5, 0.0)


def _all_ready(sup, now, but=()):
    for agent in ("drone", "g1", "g2"):
        sup.report(agent, agent not in but, now)


def test_auto_start_waits_for_every_agent_then_starts_all_at_one_time():
    sup = StartSupervisor(auto_start=True, start_lead=0.2)
    _all_ready(sup, 1.0, but=("g1",))
    assert not sup.step(1.0) and sup.state == RunState.WAITING
    assert sup.not_ready(1.0) == ["g1"]
    _all_ready(sup, 2.0)
    assert sup.step(2.0) and sup.state == RunState.RUNNING
    assert sup.start_time == pytest.approx(2.2) and sup.resume_time == pytest.approx(2.2)
    assert not sup.step(2.1)   # started once


def test_a_readiness_report_that_stops_coming_does_not_count():
    sup = StartSupervisor(auto_start=True)
    _all_ready(sup, 0.0)
    assert sup.not_ready(READY_TIMEOUT + 0.01) == ["drone", "g1", "g2"]
    assert not sup.step(READY_TIMEOUT + 0.01)


def test_the_recorder_holds_the_start_back_until_it_has_subscribed():
    sup = StartSupervisor(auto_start=True, wait_for_recorder=True)
    _all_ready(sup, 1.0)
    assert sup.not_ready(1.0) == ["recorder"] and not sup.step(1.0)
    sup.recorder_ready(True)
    assert sup.step(1.0)


def test_without_auto_start_the_operator_starts_and_is_refused_with_a_reason():
    sup = StartSupervisor(auto_start=False)
    _all_ready(sup, 1.0, but=("drone", "g2"))
    assert not sup.step(1.0)
    ok, why = sup.request_start(1.0)
    assert not ok and "drone" in why and "g2" in why and sup.state == RunState.WAITING
    _all_ready(sup, 2.0)
    assert not sup.step(2.0)   # still waits for the operator
    ok, why = sup.request_start(2.0)
    assert ok and sup.state == RunState.RUNNING and sup.start_time == pytest.approx(2.2)


def test_the_stop_is_always_accepted_and_a_start_resumes_with_t0_kept():
    sup = StartSupervisor(auto_start=True)
    _all_ready(sup, 1.0)
    sup.step(1.0)
    t0 = sup.start_time
    ok, _ = sup.request_stop(5.0)
    assert ok and sup.state == RunState.STOPPED
    assert not sup.step(5.5)   # auto_start never undoes a stop
    _all_ready(sup, 9.0)
    ok, _ = sup.request_start(9.0)
    assert ok and sup.state == RunState.RUNNING
    assert sup.start_time == t0 and sup.resume_time == pytest.approx(9.2)
    # a stop while agents are dead is still accepted
    ok, _ = sup.request_stop(30.0)
    assert ok and sup.state == RunState.STOPPED and sup.stops == 2


def test_the_gate_opens_at_the_start_time_only_and_closes_on_a_stop():
    gate = StartGate()
    assert not gate.running(0.0) and not gate.stopped and not gate.ready_to_start
    gate.update(RunState.WAITING, 0.0, 0.0)
    assert gate.ready_to_start and not gate.running(0.0)
    gate.update(RunState.RUNNING, 2.0, 2.0)
    assert not gate.running(1.99) and gate.running(2.0)
    gate.update(RunState.STOPPED, 2.0, 2.0)
    assert gate.stopped and not gate.running(3.0)
    gate.update(RunState.RUNNING, 2.0, 5.0)
    assert not gate.running(4.9) and gate.running(5.0)
    assert StartGate(enabled=False).running(0.0)   # the barrier off: moves at once


def test_hold_target_moves_only_the_drones_goal():
    held = hold_target(TARGET, 1.5, -2.0)
    assert (held.drone_x, held.drone_y) == (1.5, -2.0)
    assert held[2:] == TARGET[2:]


def test_the_monitor_counts_t_bar_from_the_start_time():
    core = FormationMonitorCore(TARGET, r=0.18, epsilon=0.1, wait_for_start=True)
    poses = {"drone": (0.0, 0.0), "g1": (0.5 - 0.18, 0.0), "g2": (1.0 - 0.18, 0.0)}
    for t in (0.0, 0.5, 1.0, 1.5, 2.0, 2.5):
        for name, (x, y) in poses.items():
            core.bodies[name].update(t, x, y, 1.0, 0.0, 0.0, 0.0, 1.0)
        sample = core.sample(t)
        assert sample is not None
        if t < 2.0:
            assert sample.t_bar is None   # in formation already, but not started
        if t == 1.0:
            core.engage(2.0)
    assert sample.t_bar == pytest.approx(0.0) and sample.held_for == pytest.approx(0.5)


def test_a_start_message_that_comes_late_still_counts_from_the_start_time():
    """The supervisor's start (1.0) reaches the monitor at 2.0: the samples since 1.0,
    kept meanwhile, are counted, as `analyze` counts them on the bag."""
    core = FormationMonitorCore(TARGET, r=0.18, epsilon=0.1, wait_for_start=True)
    poses = {"drone": (0.0, 0.0), "g1": (0.5 - 0.18, 0.0), "g2": (1.0 - 0.18, 0.0)}
    for t in (0.0, 0.5, 1.0, 1.5, 2.0, 2.5):
        for name, (x, y) in poses.items():
            core.bodies[name].update(t, x, y, 1.0, 0.0, 0.0, 0.0, 1.0)
        if t == 2.0:
            core.engage(1.0)
        sample = core.sample(t)
        assert (sample.t_bar is None) == (t < 2.0)
    assert sample.t_bar == pytest.approx(0.0) and sample.held_for == pytest.approx(1.5)


def test_the_monitor_times_t_bar_by_the_poses_stamps_whenever_they_arrive():
    """t = 0 is the earliest pose (replay.launch: no start) and the stretch starts at the
    stamp of the first settled poses, whenever the tick looks at them: ticks late after
    the poses, and G2's poses delivered a tick late, give the t-bar of the poses alone
    (as `analyze` on the bag); a drone sample is joined only once G2 has reached it."""
    prompt = FormationMonitorCore(TARGET, r=0.18, epsilon=0.1)
    late = FormationMonitorCore(TARGET, r=0.18, epsilon=0.1)
    held = {"drone": (0.0, 0.0), "g1": (0.5 - 0.18, 0.0), "g2": (1.0 - 0.18, 0.0)}
    away = dict(held, drone=(0.0, 0.3), g2=(1.0 - 0.18, 0.2))   # G2 within its 1 m/s
    stamps = (10.0, 10.25, 10.5, 10.75, 11.0, 11.25, 11.5)
    waiting = None
    for k, stamp in enumerate(stamps):
        poses = away if k < 2 else held
        for name, (x, y) in poses.items():
            prompt.bodies[name].update(stamp, x, y, 1.0, 0.0, 0.0, 0.0, 1.0)
            if name != "g2":
                late.bodies[name].update(stamp, x, y, 1.0, 0.0, 0.0, 0.0, 1.0)
        tick = stamp + 0.005 * (k + 1)     # each tick later after the poses than the last
        a = prompt.sample(tick)
        if k == 2:   # in `late` G2 has reached 10.0 only: later drone samples wait
            assert late.join.reached() == pytest.approx(10.0)
        late.sample(tick)
        if waiting is not None:
            late.bodies["g2"].update(*waiting)
        x, y = poses["g2"]
        waiting = (stamp, x, y, 1.0, 0.0, 0.0, 0.0, 1.0)
    late.bodies["g2"].update(*waiting)
    b = late.sample(stamps[-1] + 0.04)
    for s in (a, b):
        assert s.t_bar == pytest.approx(0.5) and s.held_for == pytest.approx(1.0)
    # a drone gap longer than max_gap (0.5 s) restarts the stretch at the next pose
    for name, (x, y) in held.items():
        prompt.bodies[name].update(12.1, x, y, 1.0, 0.0, 0.0, 0.0, 1.0)
    s = prompt.sample(12.1)
    assert s.t_bar == pytest.approx(2.1) and s.held_for == 0.0


def test_teleop_asks_for_the_fleets_emergency_stop():
    keys = KeyboardTeleop()
    keys.key("i", 0.0)
    assert keys.command(0.1) != (0.0, 0.0)
    assert keys.key(FLEET_STOP_KEY, 0.2) and keys.fleet_stop
    assert keys.command(0.3) == (0.0, 0.0)
    joy = JoyTeleop(enable_button=0, stop_button=1)
    joy.joy([0.0, 1.0], [1, 0])
    assert not joy.fleet_stop
    joy.joy([0.0, 1.0], [1, 1])
    assert joy.fleet_stop
    joy.fleet_stop = False
    joy.joy([0.0, 1.0], [1, 1])   # held: one request per press
    assert not joy.fleet_stop


def test_the_drone_holds_its_start_then_flies_then_hovers_where_the_stop_found_it():
    """GatedDroneController (the drone node's logic): before the start the law about the
    start position (no command while there), after it the formation law, after a stop the
    law about the stop position."""
    from airground_formation.station.drone_control import GatedDroneController
    from airground_formation.station.tracking import PoseLimits
    from airground_formation.study.scenario import load_scenario
    from airground_formation.synthesis.gains import load_controller_gains
    sc = load_scenario("triangle_top")
    ctl = GatedDroneController(load_controller_gains(sc.gains_path), sc.target, PoseLimits())
    gate = StartGate()
    assert ctl.step(0.0, gate) == (0.0, 0.0, False)          # no pose yet: level

    def feed(t, x, y):
        ctl.drone.update(t, x, y, 1.0, 0.0, 0.0, 0.0, 1.0)
    start = (sc.drone_start[0], sc.drone_start[1])
    for k in range(5):
        feed(k * 0.02, *start)
    phi, theta, ok = ctl.step(0.08, gate)
    assert ok and abs(phi) < 1e-9 and abs(theta) < 1e-9      # at rest where it holds
    gate.update(RunState.RUNNING, 0.1, 0.1)
    feed(0.10, *start)
    phi, theta, ok = ctl.step(0.10, gate)
    assert ok and math.hypot(phi, theta) > 1e-3              # the formation law moves it
    assert (phi, theta) == ctl.core.step(0.10)[:2]
    gate.update(RunState.STOPPED, 0.1, 0.1)
    ctl.state_changed()
    stop_at = (start[0] + 0.02, start[1] - 0.01)   # within the pose filter's 3 m/s
    feed(0.12, *stop_at)
    feed(0.14, *stop_at)
    feed(0.16, *stop_at)
    ctl.step(0.16, gate)
    assert (ctl.hold.target.drone_x, ctl.hold.target.drone_y) == stop_at
    assert ctl.active(0.16, gate) is ctl.hold


def test_the_monitor_stays_bounded_when_a_body_is_never_tracked():
    """G2 never seen: the drone's samples are let go HORIZON s after they came (no
    sample: G2 is no pose), and with no drone pose G1's rows are let go likewise."""
    from airground_formation.station.monitor import HORIZON
    core = FormationMonitorCore(TARGET, r=0.18, epsilon=0.1)
    for k in range(120 * 30):
        t = k / 120.0
        core.bodies["drone"].update(t, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0)
        core.bodies["g1"].update(t, 0.32, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0)
        assert core.sample(t) is None
    pending = sum(len(r) for r in core.join._drone)
    assert pending <= 120 * HORIZON + 2
    assert len(core.join.joins["g1"].pending) <= 120 * (HORIZON + core.max_gap) + 2


def test_the_start_waits_for_the_bridges_link_to_every_robot():
    # every controller ready, but the bridge's link to G1's robot is not up: a start now
    # would command a robot that nothing reaches, which then starts late
    sup = StartSupervisor(auto_start=True, wait_for_links=True)
    _all_ready(sup, 1.0)
    assert sup.not_ready(1.0) == ["drone link", "g1 link", "g2 link"] and not sup.step(1.0)
    for agent in ("drone", "g1", "g2"):
        sup.link_status(agent, agent != "g1", 1.0)
    assert sup.not_ready(1.0) == ["g1 link"] and not sup.step(1.0)
    ok, why = sup.request_start(1.0)
    assert not ok and why == "not ready: g1 link"
    sup.link_status("g1", True, 1.1)
    _all_ready(sup, 1.1)
    assert sup.step(1.1) and sup.start_time == pytest.approx(1.3)


def test_a_link_report_that_stops_coming_does_not_count():
    from airground_formation.station.start import LINK_TIMEOUT
    sup = StartSupervisor(auto_start=False, wait_for_links=True)
    for agent in ("drone", "g1", "g2"):
        sup.link_status(agent, True, 0.0)
    _all_ready(sup, LINK_TIMEOUT + 0.01)
    assert sup.not_ready(LINK_TIMEOUT + 0.01) == ["drone link", "g1 link", "g2 link"]
    sup.link_status("jammer", True, 0.0)   # not an agent: ignored
    assert "jammer link" not in sup.not_ready(0.0)


def test_links_are_not_waited_for_unless_asked():
    sup = StartSupervisor(auto_start=True)
    _all_ready(sup, 1.0)
    assert sup.not_ready(1.0) == [] and sup.step(1.0)
