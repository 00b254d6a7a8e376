"""The command delay of the offline study (``simulate --delay-steps``, the kernel's
``command_delay``): an input delay of D samples on each agent's command, beyond the paper.

Checked against constructions of this file: the plant's own increments read back from the
trajectory (the plant received, at step k, the command recorded at step k - D, and nothing
before D), the drone's error series against the exact augmented linear model of
synthesis/delay.py (the drone's block of (14) is linear, and fed by nothing else), D = 0
against no option, and the demonstration of docs/study.md ("A command delay in the study
and the stub"): at 6 samples (120 ms) the paper's simulation gains (margin 4) do not settle
on triangle_top, the gains certified for [0, 8] do."""

import json
import math
from dataclasses import replace

import numpy as np
import pytest

from airground_formation.errors import ConfigError
from airground_formation.study.scenario import load_scenario
from airground_formation.study.simulation import SimulationSetup, make_setup, simulate
from airground_formation.synthesis import delay as delay_model

from test_cli_gains import run_main

DELAY8 = "config/gains_delay8.yaml"


def _run(root, scenario="triangle_top", mode="ideal", delay=(0, 0, 0), gains=None,
         duration=None, **kwargs):
    sc = load_scenario(scenario)
    if duration is not None:
        sc = replace(sc, duration=duration)
    gains_path = None if gains is None else "{}/{}".format(root, gains)
    setup = replace(make_setup(sc, mode, gains_path=gains_path), command_delay=delay)
    return setup, simulate(setup, keep_series=True, **kwargs)[0]


@pytest.mark.parametrize("delay", [(3, 5, 7), (6, 0, 2)])
def test_the_plant_receives_the_command_sent_d_steps_earlier(root, delay):
    """From the recorded trajectory alone: each robot's step k moves it by the (v, omega)
    recorded at k - D (the unicycle's Euler step), the drone's velocity changes by the
    small-angle acceleration of the attitude recorded at k - D; nothing moves before D."""
    setup, res = _run(root, delay=delay, duration=6.0)
    traj, dt, g = res.trajectory, setup.dt, setup.gains.model.g
    n = traj.shape[0] - 1
    d_drone, d_1, d_2 = delay
    for col_x, col_v, d in ((4, 12, d_1), (7, 14, d_2)):
        x, y, th = traj[:, col_x], traj[:, col_x + 1], traj[:, col_x + 2]
        moved_v = np.hypot(np.diff(x), np.diff(y)) / dt
        turned = np.angle(np.exp(1j * np.diff(th))) / dt
        assert np.all(moved_v[:d] == 0.0) and np.all(turned[:d] == 0.0)
        sent_v, sent_w = traj[:n - d, col_v], traj[:n - d, col_v + 1]
        np.testing.assert_allclose(moved_v[d:], np.abs(sent_v), atol=1e-9)
        np.testing.assert_allclose(turned[d:], sent_w, atol=1e-9)
        assert np.abs(sent_w).max() > 0.1       # the robots did turn and move
    acc = np.hypot(np.diff(traj[:, 2]), np.diff(traj[:, 3])) / dt
    assert np.all(acc[:d_drone] == 0.0)
    np.testing.assert_allclose(acc[d_drone:], g * np.hypot(traj[:n - d_drone, 10],
                                                           traj[:n - d_drone, 11]), atol=1e-9)
    # and the commands recorded are those sent: not zero in the first D steps
    assert np.abs(traj[:max(delay), 10:16]).max() > 0.0


@pytest.mark.parametrize("gains,d", [(None, 4), (None, 6), (DELAY8, 6), (DELAY8, 8)])
def test_the_drone_follows_the_augmented_model_of_synthesis_delay(root, gains, d):
    """The drone's block of (14) is linear (model (5), explicit Euler) and nothing feeds
    it: its errors under the kernel's delay are those of A_cl(d) = F_d + G_d K C H of
    synthesis/delay.py, from the same e(0) (at rest)."""
    setup, res = _run(root, delay=(d, d, d), gains=gains)
    model = setup.gains.model
    a_d, b_d = model.discrete_system(False)
    closed = delay_model.delay_closed_loop(a_d, b_d, setup.gains.stacked(),
                                           model.measurement_matrix(False), d)
    xi = np.zeros(closed.shape[0])
    xi[0], xi[2] = res.errors[0, 0], res.errors[0, 1]     # e_Ax, e_Ay; the rates 0
    xi[4:8] = res.errors[0, 2:6]                           # (does not feed the drone)
    linear = np.empty((res.errors.shape[0], 2))
    for k in range(linear.shape[0]):
        linear[k] = xi[0], xi[2]
        xi = closed @ xi
    scale = np.abs(linear).max()
    np.testing.assert_allclose(res.errors[:, :2], linear, rtol=0, atol=1e-9 * scale)
    radius = delay_model.delay_spectral_radius(a_d, b_d, setup.gains.stacked(),
                                               model.measurement_matrix(False), d)
    # the published gains' drone axes go unstable at d = 6 (docs/study.md): the last 10 s
    # swing wider than the 10 s after the first 10
    steps = int(round(10.0 / setup.dt))
    late, early = np.abs(linear[-steps:]).max(), np.abs(linear[steps:2 * steps]).max()
    assert (late > early) == (radius >= 1.0) == (gains is None and d == 6), (radius, late, early)


@pytest.mark.parametrize("gains,d,settles", [(None, 0, True), (None, 4, True),
                                             (None, 6, False), (DELAY8, 0, True),
                                             (DELAY8, 6, True)])
def test_at_120_ms_the_paper_gains_do_not_settle_and_the_certified_do(root, gains, d, settles):
    args = ["simulate", "--scenario", "triangle_top", "--json", "--delay-steps", str(d)]
    if gains:
        args += ["--gains", gains]
    proc = run_main(root, *args)
    assert proc.returncode == 0, proc.stderr
    data = json.loads(proc.stdout)
    assert (data["t_bar"] is not None) == settles, data
    assert data["formation_reached"] == settles and data["collided"] is False
    if d:
        assert data["command_delay_steps"] == {"drone": d, "g1": d, "g2": d}
    if not settles:
        # not a slow settling: the drone's errors have grown far beyond where they started
        assert max(abs(e) for e in data["final_errors"]) > 10.0


@pytest.mark.parametrize("extra", [[], ["--mode", "no_apf"], ["--mode", "disturbed", "--runs", "2"],
                                   ["--guard"], ["--avoidance", "safe"]])
def test_delay_zero_is_no_option(root, extra):
    plain = run_main(root, "simulate", "--scenario", "line_segment", "--json", *extra)
    for zero in ("0", "drone=0,g1=0,g2=0", "g1=0"):
        zeroed = run_main(root, "simulate", "--scenario", "line_segment", "--json",
                          "--delay-steps", zero, *extra)
        assert plain.returncode == zeroed.returncode == 0, zeroed.stderr
        assert zeroed.stdout == plain.stdout and "command_delay_steps" not in plain.stdout
    text = run_main(root, "simulate", "--scenario", "line_segment", *extra)
    assert "command delay" not in text.stdout


def test_per_agent_syntax_and_the_header(root):
    same = run_main(root, "simulate", "--scenario", "triangle_top", "--json", "--delay-steps",
                    "drone=2,g1=3")
    assert same.returncode == 0, same.stderr
    assert json.loads(same.stdout)["command_delay_steps"] == {"drone": 2, "g1": 3, "g2": 0}
    spaced = run_main(root, "simulate", "--scenario", "triangle_top", "--json", "--delay-steps",
                      " g1=3 , drone=2")
    assert spaced.stdout == same.stdout
    text = run_main(root, "simulate", "--scenario", "triangle_top", "--delay-steps", "6")
    assert "command delay drone 6, g1 6, g2 6 samples (dt 0.02 s)" in text.stdout
    assert "t_bar = never" in text.stdout
    helptext = run_main(root, "simulate", "--help").stdout
    assert "--delay-steps D|AGENT=D,..." in helptext and "drone=6,g1=6,g2=6" in helptext


@pytest.mark.parametrize("value,needle", [
    ("-1", "0..100000"), ("100001", "0..100000"), ("1.5", "not a whole number"),
    ("six", "not a whole number"), ("", "not a whole number"), ("1,2", "not a whole number"),
    ("g3=1", "AGENT one of drone, g1, g2"), ("g1=1,g1=2", "g1 given twice"),
    ("g2=-3", "g2: must be a whole number of samples in 0..100000"),
    ("drone=1e3", "not a whole number"), ("g1", "not a whole number"),
])
def test_bad_delay_values_name_the_option(root, value, needle):
    proc = run_main(root, "simulate", "--scenario", "triangle_top", "--delay-steps", value)
    assert proc.returncode == 2, proc.stdout
    assert proc.stderr.startswith("error: --delay-steps ") and needle in proc.stderr, proc.stderr
    assert "Traceback" not in proc.stderr and proc.stdout == ""


@pytest.mark.parametrize("delay", [(-1, 0, 0), (0, 1.0, 0), (0, 0), (True, 0, 0), None,
                                   (0, 0, 10 ** 6)])
def test_the_setup_refuses_a_bad_delay(root, delay):
    setup = make_setup(load_scenario("triangle_top"))
    with pytest.raises(ConfigError) as info:
        SimulationSetup(scenario=setup.scenario, gains=setup.gains, command_delay=delay)
    assert info.value.key == "command_delay"


def test_a_delay_longer_than_the_run_leaves_the_plant_at_rest(root):
    setup, res = _run(root, delay=(50, 50, 50), duration=0.5)   # 25 steps
    traj = res.trajectory
    assert np.all(traj[:, :10] == traj[0, :10])
    assert math.isclose(res.min_center_distance_12, res.center_distance_12[0])


# ----------------------------------------------------------------------------------------
# The stub: --command-latency (stub/world.py, stub/server.py, cli/stub.py)

from airground_formation import cli  # noqa: E402
from airground_formation.latency import command_latencies, latency_of  # noqa: E402
from airground_formation.errors import AirGroundError  # noqa: E402
from airground_formation.station import protocol as proto  # noqa: E402
from airground_formation.stub.build import StubOptions, build_stub  # noqa: E402
from airground_formation.stub.server import Link  # noqa: E402
from airground_formation.stub.world import StubConfig, StubWorld  # noqa: E402

STARTS = {"drone": (0.0, 0.0), "g1": (1.0, 0.0, 0.0), "g2": (2.0, 0.0, 0.0)}


def _world(latency=()):
    return StubWorld(STARTS, StubConfig(mocap_noise=0.0, mocap_heading_noise=0.0,
                                        command_latency=latency))


def _run_world(world, until):
    while world.time < until - 1e-9:
        world.step()


def test_a_command_acts_its_latency_after_its_receipt():
    world = _world((("g1", 0.12), ("drone", 0.06)))
    _run_world(world, 0.1)
    received = world.time
    world.command_twist("g1", 0.3, 0.1)
    world.command_twist("g2", 0.2, 0.0)          # no latency: at once
    world.command_attitude(0.05, -0.02)
    g1, g2, drone = world.unicycles["g1"], world.unicycles["g2"], world.drone
    assert (g2.v, g2.omega) == (0.2, 0.0) and g2.last_command == received
    seen = []
    while world.time < received + 0.2:
        seen.append((world.time, g1.v, drone.phi_cmd))
        world.step()
    for t, v, phi in seen:
        assert v == (0.3 if t >= received + 0.12 - 1e-9 else 0.0), (t, v)
        assert phi == (0.05 if t >= received + 0.06 - 1e-9 else 0.0), (t, phi)
    # the watchdog counts from when the command acted, not from its receipt
    assert abs(g1.last_command - (received + 0.12)) < 1e-9
    assert world.commands_delayed == 2 and world.commands_in_flight == 0


def test_delayed_commands_act_in_the_order_received():
    world = _world((("drone", 0.1),))
    world.command_attitude(0.1, 0.0)
    world.command_drone_mode(proto.DroneMode.LAND)
    world.command_attitude(0.2, 0.0)
    _run_world(world, 0.05)
    assert world.drone.mode == "flying" and world.commands_in_flight == 3
    _run_world(world, 0.11)
    assert world.drone.mode == "landing" and world.drone.phi_cmd == 0.2
    assert world.commands_in_flight == 0


def test_no_latency_is_todays_stub():
    """The world commanded through its new entry points with no latency moves exactly as
    one whose bodies are commanded directly, as the server did before."""
    new, old = _world(), _world()
    for k in range(400):
        t = new.time
        v, w, phi = 0.4 * math.sin(0.03 * k), 0.3 * math.cos(0.05 * k), 0.1 * math.sin(0.02 * k)
        if k % 10 == 0:
            new.command_twist("g1", v, w)
            new.command_attitude(phi, -phi)
            old.unicycles["g1"].command(v, w, t)
            old.drone.command_attitude(phi, -phi, t)
        new.step()
        old.step()
    assert new.unicycles["g1"].pose() == old.unicycles["g1"].pose()
    assert new.drone.pose() == old.drone.pose() and new.commands_delayed == 0


def test_the_server_passes_the_links_commands_through_the_latency():
    stub = build_stub(StubOptions(STARTS, StubConfig(command_latency=(("g1", 0.04),)),
                                  command_port=0, mocap_addr=("127.0.0.1", 9)))
    try:
        world, server = stub.world, stub.server
        link = Link(sock=None, peer=("127.0.0.1", 1), opened=0.0)
        server._handle(link, proto.decode(proto.encode_hello(1, "g1")))
        server._handle(link, proto.decode(proto.encode_twist(2, proto.Twist(0.0, 0.25, 0.0))))
        assert server.counters.frames == 2 and world.unicycles["g1"].v == 0.0
        _run_world(world, 0.04)
        assert world.unicycles["g1"].v == 0.25
    finally:
        server.close()


def test_command_latency_syntax():
    assert command_latencies("0", STARTS, "s") == ()
    assert command_latencies("0.12", STARTS, "s") == (("drone", 0.12), ("g1", 0.12),
                                                      ("g2", 0.12))
    assert command_latencies(" g2=0.1, drone=0.05 ", STARTS, "s") == (("drone", 0.05),
                                                                       ("g2", 0.1))
    assert command_latencies("g1=0", STARTS, "s") == ()


@pytest.mark.parametrize("value,needle", [
    ("-0.1", "need seconds in 0..1"), ("1.5", "need seconds in 0..1"),
    ("nan", "need seconds in 0..1"), ("inf", "need seconds in 0..1"),
    ("fast", "need seconds in 0..1"), ("g1=", "need seconds in 0..1"),
    ("g9=0.1", "no body 'g9' in scenario triangle_top"),
    ("jammer=0.1", "no body 'jammer'"), ("g1=0.1,g1=0.2", "g1 given twice"),
])
def test_bad_command_latency_names_the_option(value, needle, capsys):
    assert cli.main(["stub", "--scenario", "triangle_top", "--insecure",
                     "--command-latency", value]) == 2
    err = capsys.readouterr().err
    assert "--command-latency {}".format(value.strip()) in err and needle in err, err
    with pytest.raises(AirGroundError):
        command_latencies(value, STARTS, "triangle_top")


def test_the_stub_says_its_latency(capsys):
    assert cli.main(["stub", "--scenario", "triangle_top", "--insecure", "--duration", "0.05",
                     "--command-port", "0", "--mocap-format", "datagram", "--mocap-port", "9",
                     "--rate", "50", "--command-latency", "g1=0.12,g2=0.12,drone=0.12"]) == 0
    out = capsys.readouterr().out
    assert "stub: command latency drone 0.12, g1 0.12, g2 0.12 (s of simulated time" in out
    assert "stub: command latency: 0 commands acted late, 0 still in flight" in out
    assert cli.main(["stub", "--scenario", "triangle_top", "--insecure", "--duration", "0.05",
                     "--command-port", "0", "--mocap-format", "datagram", "--mocap-port", "9",
                     "--rate", "50"]) == 0
    assert "command latency" not in capsys.readouterr().out
