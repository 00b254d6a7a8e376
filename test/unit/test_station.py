"""Node logic without ROS: pose filtering, staleness, controllers, monitor; and the stub's
watchdogs and links over real TCP and UDP sockets on 127.0.0.1."""

import math
import socket
import threading
import time

import pytest

from airground_formation.station import protocol as p
from airground_formation.core.control import GroundLimits
from airground_formation.synthesis.gains import load_controller_gains
from airground_formation.station.links import MocapReceiver, RobotLink
from airground_formation.study.scenario import load_scenario
from airground_formation.station.drone_control import DroneControllerCore
from airground_formation.station.ground_control import GroundControllerCore
from airground_formation.station.monitor import FormationMonitorCore
from airground_formation.station.tracking import (PoseFilter, PoseLimits, VelocityEstimator,
                                                  yaw_from_quaternion)
from airground_formation.stub.build import StubOptions, build_stub
from airground_formation.stub.world import StubConfig, StubWorld, quaternion

from waiting import wait_for

LIMITS = PoseLimits()
Q0 = (0.0, 0.0, 0.0, 1.0)


def test_pose_filter_rejects_and_counts():
    f = PoseFilter(LIMITS)
    assert f.accept(0.0, 0.0, 0.0, 0.0, *Q0) is not None
    assert f.accept(0.01, float("nan"), 0.0, 0.0, *Q0) is None
    assert f.accept(0.02, 0.0, 50.0, 0.0, *Q0) is None
    assert f.accept(0.03, 1.0, 0.0, 0.0, *Q0) is None       # 1 m in 30 ms: a jump
    assert f.accept(0.04, 0.01, 0.0, 0.0, 0.0, 0.0, 0.0, 2.0) is None
    assert f.accept(0.04, 0.01, 0.0, 0.0, *Q0) is not None
    assert f.accept(0.03, 0.01, 0.0, 0.0, *Q0) is None      # older than the last
    r = f.rejected
    assert (r.non_finite, r.out_of_arena, r.jump, r.bad_quaternion, r.old) == (1, 1, 1, 1, 1)
    assert f.accepted == 2


def test_a_persistent_offset_stays_rejected_at_a_ground_robots_speed_limit():
    """A rigid body reported 2 m off (a mislabelled marker set) for 0.9 s: at the drone's
    3 m/s it looks plausible after 0.67 s, at a ground robot's 1 m/s it stays rejected."""
    ground, drone = PoseFilter(LIMITS.for_body("g2")), PoseFilter(LIMITS.for_body("drone"))
    for f in (ground, drone):
        assert f.accept(0.0, 0.0, 0.0, 0.0, *Q0) is not None
    t = 0.0
    used = {"ground": 0, "drone": 0}
    n = 0
    while t < 0.9:
        n += 1
        t += 1.0 / 120
        used["ground"] += ground.accept(t, 2.0, 0.0, 0.0, *Q0) is not None
        used["drone"] += drone.accept(t, 2.0, 0.0, 0.0, *Q0) is not None
    assert used["ground"] == 0 and ground.rejected.jump == n
    assert used["drone"] > 0
    assert ground.accept(t + 0.01, 0.01, 0.0, 0.0, *Q0) is not None  # the true pose again


@pytest.mark.parametrize("kwargs,name", [
    ({"max_speed": 0.0}, "max_speed"), ({"stale_timeout": float("nan")}, "stale_timeout"),
    ({"body_max_speed": (("drone", -1.0),)}, "body_max_speed/drone"),
    ({"arena_min": (0.0, 0.0, 0.0), "arena_max": (1.0, -1.0, 1.0)}, "arena_min"),
])
def test_pose_limits_refuse_bad_values(kwargs, name):
    with pytest.raises(ValueError, match=name):
        PoseLimits(**kwargs)


def test_stamp_mapper_keeps_the_sender_spacing_and_ignores_non_finite_stamps():
    from airground_formation.station.tracking import StampMapper
    m = StampMapper()
    # sender clock 100 s behind, transport delay 5 ms, with one late datagram
    assert m.local(0.0, 100.005) == pytest.approx(100.005)
    assert m.local(0.01, 100.030) == pytest.approx(100.015)   # late: keeps the spacing
    assert math.isnan(m.local(float("nan"), 100.04))
    assert math.isnan(m.local(float("inf"), 100.05))
    assert m.local(0.02, 100.025) == pytest.approx(100.025)   # the offset was not poisoned
    # one wild stamp (a sender clock 1e9 s ahead, once) leaves the offset alone
    assert m.local(1e9, 100.035) == pytest.approx(100.035)    # stamped on receipt
    assert m.local(0.04, 100.045) == pytest.approx(100.045)
    # a sender clock that really leapt ahead: confirmed by the next datagram, then followed
    m.local(5000.0, 100.055)
    assert m.local(5000.01, 100.065) == pytest.approx(100.065)
    assert m.local(5000.02, 100.075) == pytest.approx(100.075)


def test_pose_filter_rejects_stamps_a_ros_time_cannot_hold_and_future_poses_are_not_fresh():
    from airground_formation.station.tracking import TrackedBody
    f = PoseFilter(LIMITS)
    assert f.accept(-5.0, 0.0, 0.0, 0.0, *Q0) is None
    assert f.accept(5e9, 0.0, 0.0, 0.0, *Q0) is None
    assert f.rejected.bad_stamp == 2 and f.accepted == 0
    track = TrackedBody(LIMITS)
    track.update(100.0, 0.0, 0.0, 0.0, *Q0)
    assert not track.stale(99.5)          # a little ahead of this clock: fresh
    assert track.stale(98.0)              # 2 s ahead: a clock that jumped, not fresh
    assert track.stale(100.2)             # older than stale_timeout


def test_a_long_offset_becomes_plausible_only_at_the_bodys_speed():
    """2 m off for 1.5 s: still rejected (1 m/s allows 2 m only after 2 s), and the true
    pose is accepted again at once."""
    f = PoseFilter(LIMITS.for_body("g1"))
    assert f.accept(0.0, 0.0, 0.0, 0.0, *Q0) is not None
    t = 0.0
    while t < 1.5:
        t += 1.0 / 120
        assert f.accept(t, 2.0, 0.0, 0.0, *Q0) is None
    assert f.accept(t + 0.01, 0.05, 0.0, 0.0, *Q0) is not None
    assert f.accept(t + 3.0, 2.0, 0.0, 0.0, *Q0) is not None  # 2 m in 3 s: it could have


def test_yaw_and_velocity():
    for yaw in (-3.0, -0.5, 0.0, 1.0, 3.1):
        assert yaw_from_quaternion(*quaternion(0.0, 0.0, yaw)) == pytest.approx(yaw)
    est = VelocityEstimator(window=0.05)
    for k in range(10):
        est.add(k / 120.0, 0.3 * k / 120.0, -0.1 * k / 120.0)
    assert est.velocity() == pytest.approx((0.3, -0.1))


@pytest.fixture(scope="module")
def setup():
    sc = load_scenario("triangle_top")
    return sc, load_controller_gains(sc.gains_path)


def test_controllers_stop_on_stale_input(setup):
    sc, gains = setup
    drone = DroneControllerCore(gains, sc.target, LIMITS)
    g1 = GroundControllerCore("g1", gains, sc.target, GroundLimits(), LIMITS)
    assert drone.step(0.0)[2] is False and g1.step(0.0) == (0.0, 0.0, False)
    for k in range(6):
        t = k / 120.0
        drone.drone.update(t, -2.0 + 0.01 * k, -2.0, 1.0, *Q0)
        g1.reference.update(t, -2.0, -2.0, 1.0, *Q0)
        g1.own.update(t, -1.5, -1.0, 0.0, *Q0)
    phi, theta, ok = drone.step(0.05)
    v, w, ok1 = g1.step(0.05)
    assert ok and ok1 and (phi, theta) != (0.0, 0.0) and (v, w) != (0.0, 0.0)
    # 0.2 s after the last pose: stale. The drone was doing +1.2 m/s along x (y in {F}):
    # it is braked (phi < 0 decelerates y^F), not levelled, for at most brake_time, then
    # held level (a level drone would keep its velocity: docs/reliability.md, "Timing jitter")
    ticks = [0.05 + 0.02 * k for k in range(1, 11)]          # 50 Hz up to 0.25 s
    out = [(t, drone.step(t), drone.hold) for t in ticks]
    stale = [(t, cmd, hold) for t, cmd, hold in out if not cmd[2]]
    assert stale and stale[0][0] <= 5 / 120.0 + LIMITS.stale_timeout + 0.02
    phi, theta, _ = stale[0][1]
    assert stale[0][2] == "brake" and phi < 0.0 and theta == 0.0
    assert drone.step(0.05 + 0.2 + drone.brake_time) == (0.0, 0.0, False)
    assert drone.hold == "level"
    assert g1.step(0.05 + 0.2) == (0.0, 0.0, False)


def test_monitor_running_t_bar(setup):
    sc, gains = setup
    mon = FormationMonitorCore(sc.target, 0.18, 0.1)
    t = sc.target
    a = (t.drone_x, t.drone_y)
    r1 = (a[0] + t.delta_a1_x, a[1] + t.delta_a1_y)
    r2 = (r1[0] + t.delta_12_x, r1[1] + t.delta_12_y)

    def feed(time, offset):
        mon.bodies["drone"].update(time, a[0] + offset, a[1], 1.0, *Q0)
        mon.bodies["g1"].update(time, r1[0] - 0.18, r1[1], 0.0, *Q0)
        mon.bodies["g2"].update(time, r2[0] - 0.18, r2[1], 0.0, *Q0)
        return mon.sample(time)

    # samples 0.5 s apart (the pose filter refuses faster jumps)
    assert feed(0.0, 0.5).t_bar is None
    assert feed(0.5, 0.05).t_bar == pytest.approx(0.5)
    s = feed(1.0, 0.0)
    assert s.t_bar == pytest.approx(0.5) and s.held_for == pytest.approx(0.5)
    assert max(abs(e) for e in s.errors[2:]) < 1e-12
    assert feed(1.5, 0.2).t_bar is None and feed(2.0, 0.0).t_bar == pytest.approx(2.0)
    assert feed(2.5, 0.0).held_for == pytest.approx(0.5)
    # poses missing: a short gap (0.3 s beyond staleness) keeps the stretch, a long one ends it
    assert mon.sample(2.7) is None and mon.sample(2.9) is None
    assert feed(2.95, 0.0).t_bar == pytest.approx(2.0)
    for t in (3.1, 3.4, 3.7, 4.0):
        assert mon.sample(t) is None
    s = feed(4.1, 0.0)
    assert s.t_bar == pytest.approx(4.1) and s.held_for == 0.0


def _stub(starts, config=None, **options):
    """The stub of these tests, built, not yet running: rate 4, commands on a free port,
    mocap to the discard port, no mocap noise (unless told otherwise)."""
    options = dict(dict(command_port=0, mocap_addr=("127.0.0.1", 9), rate=4.0), **options)
    return build_stub(StubOptions(starts, config or StubConfig(mocap_noise=0.0), **options))


def _serve(stub, duration):
    """(server, thread): ``stub`` run in a thread for ``duration`` (None: until stopped)."""
    thread = threading.Thread(target=stub.server.run, kwargs={"duration": duration})
    thread.start()
    return stub.server, thread




def _record_steps(robot):
    """(now, v, last_command) after each physics step of ``robot``, recorded by the world's
    own thread: what happened in simulated time, however the test thread is scheduled."""
    steps = []
    step = robot.step

    def recording(dt, now):
        step(dt, now)
        steps.append((now, robot.v, robot.last_command))
    robot.step = recording
    return steps


def test_robot_stops_when_its_commands_stop():
    """Real TCP: commands (0.4 m/s) move G1; the stub's watchdog stops it once its commands
    have stopped for its watchdog time (0.25 s of simulated time), and not before. Observed
    at every physics step, in simulated time: G1 drives at 0.4 m/s while its last command is
    at most the watchdog time old, and stands still at every step more than a step later;
    each watchdog stop is one such lapse (one at the end; more only if the test thread,
    starved, left a gap in its commands)."""
    cfg = StubConfig(mocap_noise=0.0)
    stub = _stub({"g1": (0.0, 0.0, 0.0)}, cfg)
    world = stub.world
    g1 = world.unicycles["g1"]
    steps = _record_steps(g1)
    server, thread = _serve(stub, None)
    link = RobotLink("g1", "127.0.0.1", server.port)
    try:
        def command():
            if link.poll():
                link.send_twist(world.time, 0.4, 0.0)
        wait_for(lambda: world.time >= 1.0 and g1.last_command > 0.0, 30.0,
                  "1 s of commands", command)
        # silence: let the world run on, well past the watchdog after the last command
        wait_for(lambda: world.time > g1.last_command + 1.0, 30.0, "1 s of silence")
    finally:
        link.close()
        server.stop()
        thread.join()
        server.close()
    dt, watchdog = cfg.physics_dt, cfg.watchdog
    last = g1.last_command
    moving = [v for now, v, cmd in steps if now - cmd <= watchdog - 0.5 * dt]
    stopped = [v for now, v, cmd in steps if now - cmd > watchdog + 1.5 * dt]
    assert moving and all(v == pytest.approx(0.4) for v in moving)
    assert stopped and all(v == 0.0 for v in stopped)
    kept = [v for now, v, _ in steps if last <= now <= last + watchdog - 0.5 * dt]
    assert len(kept) >= round(watchdog / dt) - 1 and all(v == pytest.approx(0.4) for v in kept)
    assert steps[-1][0] > last + watchdog + 1.5 * dt and steps[-1][1] == 0.0
    lapses = sum(1 for a, b in zip(steps, steps[1:]) if a[1] != 0.0 and b[1] == 0.0)
    assert g1.watchdog_stops == lapses >= 1


def test_stub_survives_bad_links_and_keeps_serving():
    """A link that sends garbage, a TWIST before HELLO and a HELLO for no body is counted and
    dropped; G2's link keeps driving G2 (the stub runs until both are seen, not for a fixed
    time a starved test thread could let pass first)."""
    stub = _stub({"g1": (0.0, 0.0, 0.0), "g2": (1.0, 0.0, 0.0)})
    world = stub.world
    server, thread = _serve(stub, None)
    good = RobotLink("g2", "127.0.0.1", server.port)
    bad = socket.create_connection(("127.0.0.1", server.port))
    try:
        bad.sendall(b"garbage" * 100 + p.encode_twist(1, p.Twist(0, 1.0, 0)))  # no HELLO
        bad.sendall(p.encode_hello(2, "nobody"))
        bad.sendall(b"AG" + bytes(20))
        def drive():
            good.poll()
            good.send_twist(world.time, 0.3, 0.0)
        wait_for(lambda: world.time >= 1.0 and server.counters.frames_rejected >= 3 and
                  world.unicycles["g2"].x > 1.0, 30.0, "the bad frames and G2 driving", drive)
    finally:
        bad.close()
        good.close()
        server.stop()
        thread.join()
        server.close()
    assert server.counters.frames_rejected >= 3
    assert world.unicycles["g1"].v == 0.0 and world.unicycles["g1"].x == 0.0
    assert world.unicycles["g2"].x > 1.0


def test_commands_before_hello_or_for_unknown_bodies_are_refused():
    """(The stub runs until it has read both links, then 0.5 s of simulated time more.)"""
    stub = _stub({"g1": (0.0, 0.0, 0.0)})
    world = stub.world
    server, thread = _serve(stub, None)
    a = b = None
    try:
        a = socket.create_connection(("127.0.0.1", server.port))
        a.sendall(p.encode_twist(1, p.Twist(0, 0.5, 0)))          # before HELLO
        b = socket.create_connection(("127.0.0.1", server.port))
        b.sendall(p.encode_hello(1, "g7") + p.encode_twist(2, p.Twist(0, 0.5, 0)))
        wait_for(lambda: server.counters.frames_rejected >= 3, 30.0, "the frames to be read")
        t_read = world.time
        wait_for(lambda: world.time > t_read + 0.5, 30.0, "0.5 s more")
    finally:
        for sock in (a, b):
            if sock is not None:
                sock.close()
        server.stop()
        thread.join()
        server.close()
    assert server.counters.frames_rejected == 3  # the two TWISTs and the bad HELLO
    assert world.unicycles["g1"].x == 0.0


def test_link_backs_off_from_a_peer_that_closes_at_once():
    listener = socket.socket()
    listener.bind(("127.0.0.1", 0))
    listener.listen(16)
    port = listener.getsockname()[1]
    stop = threading.Event()

    def closer():
        listener.settimeout(0.05)
        while not stop.is_set():
            try:
                conn, _ = listener.accept()
                conn.close()
            except socket.timeout:
                pass

    thread = threading.Thread(target=closer)
    thread.start()
    # the link's own clock, advanced 5 ms per poll (3 s in all), held while a connection
    # waits for the peer to close it: the attempts' times do not depend on how fast the
    # test thread or the peer runs
    now = [0.0]
    link = RobotLink("g1", "127.0.0.1", port, min_backoff=0.1, max_backoff=2.0,
                     clock=lambda: now[0])
    try:
        for _ in range(600):
            if link.poll():
                wait_for(lambda: not link.poll(), 30.0, "the peer to close the link")
            now[0] += 0.005
    finally:
        stop.set()
        thread.join()
        listener.close()
        link.close()
    # attempts at 0, 0.1, 0.3, 0.7 and 1.5 s (the next due at 3.1 s): the back-off doubles,
    # up to its maximum
    assert link.counters.connects == 5
    assert link.backoff == 2.0


def test_link_reconnects_after_the_peer_restarts():
    stub = _stub({"g1": (0.0, 0.0, 0.0)})
    world = stub.world
    server, thread = _serve(stub, 0.5)
    link = RobotLink("g1", "127.0.0.1", server.port, min_backoff=0.05, max_backoff=0.2)
    port = server.port
    while thread.is_alive():
        link.poll()
        link.send_twist(world.time, 0.1, 0.0)
        threading.Event().wait(0.005)
    server.close()
    for _ in range(40):
        link.poll()
        link.send_twist(0.0, 0.1, 0.0)
        threading.Event().wait(0.005)
    assert not link.connected
    stub2 = _stub({"g1": (0.0, 0.0, 0.0)}, command_port=port)
    world2, server2 = stub2.world, stub2.server
    thread2 = threading.Thread(target=server2.run)
    thread2.start()

    def drive():
        link.poll()
        link.send_twist(world2.time, 0.1, 0.0)
    try:
        # until the new stub has seen the link drive G1 (not for a fixed time: a starved
        # test thread could reconnect after it)
        wait_for(lambda: world2.unicycles["g1"].x > 0.0, 30.0, "G1 to drive again", drive)
    finally:
        server2.stop()
        thread2.join()
        server2.close()
        link.close()
    assert link.counters.connects == 2 and world2.unicycles["g1"].x > 0.0


def test_a_closed_link_never_reconnects():
    """A node shutting down closes its links while its timers may still poll them: the
    stub once saw every link reopened at the bridge's shutdown."""
    listener = socket.socket()
    listener.bind(("127.0.0.1", 0))
    listener.listen(16)
    link = RobotLink("g1", "127.0.0.1", listener.getsockname()[1], min_backoff=0.01)
    try:
        while not link.poll():
            threading.Event().wait(0.005)
        first, _ = listener.accept()
        link.close()
        for _ in range(50):
            assert not link.poll()
            threading.Event().wait(0.002)
        listener.settimeout(0.2)
        with pytest.raises(socket.timeout):
            listener.accept()
        assert link.counters.connects == 1 and not link.connected
        first.close()
    finally:
        listener.close()


def test_a_peer_name_that_does_not_resolve_is_a_failed_attempt():
    """In docker compose the robot's host name may not resolve until its container is
    up: the link must back off and retry, not raise out of poll()."""
    link = RobotLink("g1", "no-such-host.invalid", 7410, min_backoff=0.01, max_backoff=0.02)
    for _ in range(3):
        assert link.poll() is False
        threading.Event().wait(0.03)
    assert link.counters.lookup_failures >= 2 and not link.connected
    link.close()


def test_second_relay_on_the_same_port_fails():
    first = MocapReceiver("127.0.0.1", 0)
    try:
        with pytest.raises(OSError):
            MocapReceiver("127.0.0.1", first.port)
    finally:
        first.close()


def test_drone_modes_watchdog_and_tilt_limit():
    cfg = StubConfig(mocap_noise=0.0)
    world = StubWorld({"drone": (0.0, 0.0)}, cfg)
    drone = world.drone
    drone.command_attitude(1.0, -1.0, 0.0)
    assert (drone.phi_cmd, drone.theta_cmd) == (cfg.tilt_limit, -cfg.tilt_limit)
    for _ in range(int(0.2 / cfg.physics_dt)):
        world.step()
    assert drone.phi > 0.3 and drone.pos[0] > 0.0  # ddx^I = g phi: it moves towards +x
    for _ in range(int(0.2 / cfg.physics_dt)):
        world.step()
    assert (drone.phi_cmd, drone.theta_cmd) == (0.0, 0.0) and drone.watchdog_levels == 1
    drone.command_mode(p.DroneMode.LAND)
    for _ in range(int(5.0 / cfg.physics_dt)):
        world.step()
    assert drone.mode == "landed" and drone.pos[2] == 0.0
    drone.command_mode(p.DroneMode.TAKE_OFF)
    for _ in range(int(5.0 / cfg.physics_dt)):
        world.step()
    assert drone.mode == "flying" and abs(drone.pos[2] - cfg.hover_height) < 0.05
    drone.command_mode(p.DroneMode.EMERGENCY)
    for _ in range(int(2.0 / cfg.physics_dt)):
        world.step()
    assert drone.mode == "emergency" and drone.pos[2] == 0.0


def test_mocap_latency_dropout_and_blackout():
    cfg = StubConfig(mocap_noise=0.0, mocap_latency=0.05, mocap_dropout=0.5,
                     blackouts=(("g2", 0.5, 1.0),), seed=3)
    world = StubWorld({"g1": (0.0, 0.0, 0.0), "g2": (1.0, 0.0, 0.0)}, cfg)
    out = []
    while world.time < 1.5:
        out.extend((world.time, pose) for pose in world.step())
    lags = [t - pose.stamp for t, pose in out]
    assert min(lags) >= 0.05 - 1e-9 and max(lags) < 0.05 + cfg.physics_dt + 1e-9
    g1 = [pose for _, pose in out if pose.name == "g1"]
    assert 0.3 * 180 < len(g1) < 0.7 * 180  # about half of 1.5 s x 120 Hz
    assert not [pose for _, pose in out if pose.name == "g2" and 0.5 <= pose.stamp < 1.0]
    assert world.mocap.blacked_out == 60 and world.mocap.dropped > 0


def test_mocap_datagrams_reach_the_receiver():
    receiver = MocapReceiver("127.0.0.1", 0)
    stub = _stub({"drone": (1.0, 2.0), "g1": (0.0, 0.0, 0.5)},
                 StubConfig(mocap_noise=0.0, mocap_heading_noise=0.0),
                 mocap_addr=("127.0.0.1", receiver.port))
    world, server = stub.world, stub.server
    thread = threading.Thread(target=server.run, kwargs={"duration": 0.5})
    thread.start()
    try:
        thread.join()
        sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        sock.sendto(b"not a frame", ("127.0.0.1", receiver.port))
        sock.close()
        items = receiver.receive(0.2)
    finally:
        server.close()
        receiver.close()
    poses = [i for i in items if isinstance(i, p.Pose)]
    clocks = [i for i in items if isinstance(i, float)]
    assert {q.name for q in poses} == {"drone", "g1"}
    assert len([q for q in poses if q.name == "g1"]) == pytest.approx(60, abs=2)  # 120 Hz
    g1 = [q for q in poses if q.name == "g1"][-1]
    assert yaw_from_quaternion(g1.qx, g1.qy, g1.qz, g1.qw) == pytest.approx(0.5)
    assert clocks and max(clocks) <= 0.5 + 1e-9
    assert receiver.counters.rejected == 1


def test_stub_and_cores_reach_formation_without_ros(setup):
    """The stub's physics (attitude lag, full drone model, 2 ms steps) closed by the node
    cores at 50 Hz: the formation forms, t-bar within 10 % of the offline study."""
    from airground_formation.study.simulation import make_setup, simulate
    sc, gains = setup
    world = StubWorld({"drone": sc.drone_start, "g1": sc.g1_start, "g2": sc.g2_start},
                      StubConfig())
    dc = DroneControllerCore(gains, sc.target, LIMITS)
    c1 = GroundControllerCore("g1", gains, sc.target, GroundLimits(), LIMITS)
    c2 = GroundControllerCore("g2", gains, sc.target, GroundLimits(), LIMITS)
    mon = FormationMonitorCore(sc.target, 0.18, sc.epsilon)
    feeds = {"drone": (dc.drone, c1.reference, mon.bodies["drone"]),
             "g1": (c1.own, c2.reference, mon.bodies["g1"]), "g2": (c2.own, mon.bodies["g2"])}
    next_control, t_bar = 0.0, None
    while world.time < 70.0:
        for pose in world.step():
            for track in feeds[pose.name]:
                track.update(*pose[1:])
        if world.time + 1e-9 >= next_control:
            next_control += 0.02
            world.drone.command_attitude(*dc.step(world.time)[:2], world.time)
            world.unicycles["g1"].command(*c1.step(world.time)[:2], world.time)
            world.unicycles["g2"].command(*c2.step(world.time)[:2], world.time)
            s = mon.sample(world.time)
            t_bar = s.t_bar if s is not None else None
            assert s is None or not s.collision
    offline = simulate(make_setup(sc, "ideal"))[0].t_bar
    assert t_bar is not None and abs(t_bar - offline) <= 0.1 * offline
