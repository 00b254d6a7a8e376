"""The safe avoidance mode (core/avoidance.py, docs/safety.md 'The safe mode'): the
feasibility bound and its ConfigError, the scenario key and the CLI option, the
circulation's geometry, the offline kernel and the controller node's core on a start that
deadlocks the paper's guard, and a random batch with no collision, deadlock or miss."""

import math
import os
from dataclasses import replace

import numpy as np
import pytest

from airground_formation.core import avoidance, models
from airground_formation.core.control import FormationTarget, GroundLimits
from airground_formation.errors import ConfigError
from airground_formation.station.ground_control import GroundControllerCore, GuardSettings
from airground_formation.station.tracking import PoseLimits
from airground_formation.study.scenario import load_scenario, parse_scenario, with_avoidance
from airground_formation.study.simulation import make_setup, simulate

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
DEADLOCK_PAIR = os.path.join(ROOT, "test", "scenarios", "deadlock_pair.yaml")


def _scenario_data(delta_12, **extra):
    data = {"name": "t", "duration": 30.0, "epsilon": 0.1,
            "drone": {"start": [0.0, 0.0], "desired": [0.0, 0.0]},
            "g1": {"start": [1.0, 0.0, 0.0]}, "g2": {"start": [2.0, 0.0, 0.0]},
            "delta_a1": [1.0, 0.0], "delta_12": list(delta_12), "obstacles": []}
    data.update(extra)
    return data


def test_the_feasible_spacing_is_two_safety_radii_and_two_offsets_plus_the_margin():
    assert avoidance.feasible_spacing(0.13, 0.18) == pytest.approx(0.65)
    # the margin covers the live guard's clearance: no guard binds in the formation
    from airground_formation.station.ground_control import LIVE_CLEARANCE
    assert avoidance.FEASIBILITY_MARGIN > LIVE_CLEARANCE


@pytest.mark.parametrize("mode", ["paper", "safe"])
@pytest.mark.parametrize("spacing, refused", [(0.40, True), (0.62, True), (0.649, True),
                                              (0.651, False), (1.2, False)])
def test_a_shape_below_the_bound_is_refused_naming_the_pair(mode, spacing, refused):
    angle = 0.7
    sc = parse_scenario(_scenario_data((spacing * math.cos(angle), spacing * math.sin(angle)),
                                       avoidance=mode))
    if refused:
        with pytest.raises(ConfigError) as info:
            make_setup(sc)
        assert info.value.key == "delta_12"
        assert "0.650 m" in str(info.value)
    else:
        assert make_setup(sc).scenario.avoidance == mode


def test_the_simulate_command_refuses_a_tight_shape(tmp_path, capsys):
    import yaml
    from airground_formation.cli import main
    path = tmp_path / "tight.yaml"
    path.write_text(yaml.safe_dump(_scenario_data((0.5, 0.0))))
    assert main(["simulate", "--scenario", str(path), "--avoidance", "safe"]) == 2
    err = capsys.readouterr().err
    assert "delta_12" in err and "feasible spacing" in err


def test_the_scenario_key():
    assert parse_scenario(_scenario_data((1.0, 0.0))).avoidance == "paper"
    safe = parse_scenario(_scenario_data((1.0, 0.0), avoidance="safe"))
    assert safe.avoidance == "safe" and safe.guard      # safe turns the guard on
    with pytest.raises(ConfigError) as info:
        parse_scenario(_scenario_data((1.0, 0.0), avoidance="safe", guard=False))
    assert info.value.key == "guard"
    with pytest.raises(ConfigError) as info:
        parse_scenario(_scenario_data((1.0, 0.0), avoidance="polite"))
    assert info.value.key == "avoidance"
    paper = load_scenario("line_segment")
    assert paper.avoidance == "paper" and not paper.guard
    assert with_avoidance(paper, "safe").guard
    with pytest.raises(ConfigError):
        with_avoidance(paper, "polite")


LIMIT = 0.285
BAND = avoidance.CIRCULATION_BAND
NONE = (np.zeros(0), np.zeros(0), np.zeros(0))   # no obstacles beside the other robot


def _circ(*args, obstacles=NONE):
    return avoidance.circulation(*args, *obstacles)


def test_the_circulation_leaves_a_free_way_alone():
    # the other robot is beside the way, not on it
    assert _circ(1.0, 0.0, 0.0, 0.0, 2.0, 0.0, 0.5, 0.5, LIMIT, BAND) == (1.0, 0.0)
    # moving away from the other robot
    assert _circ(-1.0, 0.0, 0.0, 0.0, -2.0, 0.0, 0.3, 0.0, LIMIT, BAND) == \
        (-1.0, 0.0)
    # beyond the band
    assert _circ(1.0, 0.0, 0.0, 0.0, 3.0, 0.0, LIMIT + BAND + 0.01, 0.0, LIMIT,
                                 BAND) == (1.0, 0.0)


def test_at_the_limit_a_blocked_approach_becomes_a_turn_of_the_same_speed():
    # head on, the goal straight behind the other robot: the tie-break turns right (-y)
    ux, uy = _circ(0.4, 0.0, 0.0, 0.0, 2.0, 0.0, LIMIT, 0.0, LIMIT, BAND)
    assert ux == pytest.approx(0.0, abs=1e-12) and uy == pytest.approx(-0.4)
    # the goal a little to the left of the line: turn left
    ux, uy = _circ(0.4, 0.0, 0.0, 0.0, 2.0, 0.05, LIMIT, 0.0, LIMIT, BAND)
    assert uy == pytest.approx(0.4)
    # half way into the band: half of the approach kept, the speed kept
    d = LIMIT + BAND / 2
    ux, uy = _circ(0.4, 0.0, 0.0, 0.0, 2.0, 0.0, d, 0.0, LIMIT, BAND)
    assert ux == pytest.approx(0.2) and uy == pytest.approx(-0.2)


def test_the_circulation_is_continuous_where_u_turns_square_to_the_other_robot():
    # the other robot 0.4 m ahead (+x), in the way to the goal; u swings about the normal
    # (+-y) by a hair: the old rule (all of u turned once it approached) jumped by |u|
    before = _circ(-1e-6, 1.0, 0.0, 0.0, 2.0, 0.0, 0.4, 0.0, LIMIT, BAND)
    after = _circ(1e-6, 1.0, 0.0, 0.0, 2.0, 0.0, 0.4, 0.0, LIMIT, BAND)
    assert math.hypot(after[0] - before[0], after[1] - before[1]) < 1e-5
    # and a u that mostly approaches is turned whole, its share against the turn (+y, the
    # tie turning right, -y) cancelled too
    ux, uy = _circ(1.0, 0.1, 0.0, 0.0, 2.0, 0.0, LIMIT, 0.0, LIMIT, BAND)
    assert abs(ux) < 1e-9 and uy == pytest.approx(-1.0)


@pytest.mark.parametrize("u,goal_y,obstacles", [
    ((0.4, 0.4), 0.0, NONE),      # the tie turns right, u points left-forward
    ((0.4, 0.5), 0.5, "cone"),    # the goal's side (left) closed: u points into it
    ((0.4, 0.4), 0.5, "cone"),
])
def test_at_the_limit_an_approach_against_the_turn_is_still_a_turn(u, goal_y, obstacles):
    # u' = u + w a (t - n) alone left these at (0, +0.1) or (0, 0): a stop with the way
    # blocked (the review of stop 34)
    if obstacles == "cone":
        obstacles = (np.array([LIMIT - 0.02]), np.array([0.2]), np.array([LIMIT + 0.255]))
    ux, uy = _circ(u[0], u[1], 0.0, 0.0, 2.0, goal_y, LIMIT, 0.0, LIMIT, BAND,
                   obstacles=obstacles)
    assert abs(ux) < 1e-9 and uy < -0.3


def test_a_cone_beside_the_other_robot_sends_the_turn_round_the_open_side():
    # head on, the tie turns right (-y); a cone just right of the other robot closes that
    # side (0.2 m from its centre, less than the room of the two limits): turn left
    cone = (np.array([LIMIT - 0.02]), np.array([-0.2]), np.array([LIMIT + 0.255]))
    ux, uy = _circ(0.4, 0.0, 0.0, 0.0, 2.0, 0.0, LIMIT, 0.0, LIMIT, BAND, obstacles=cone)
    assert uy == pytest.approx(0.4)
    # the goal's side (left) closed instead: the turn stays right, away from the cone
    mirrored = (cone[0], -cone[1], cone[2])
    ux, uy = _circ(0.4, 0.0, 0.0, 0.0, 2.0, 0.01, LIMIT, 0.0, LIMIT, BAND, obstacles=mirrored)
    assert uy == pytest.approx(-0.4)
    # both sides closed: the goal's side, the guard holds the rest
    both = (np.repeat(cone[0], 2), np.array([-0.2, 0.2]), np.repeat(cone[2], 2))
    ux, uy = _circ(0.4, 0.0, 0.0, 0.0, 2.0, 0.01, LIMIT, 0.0, LIMIT, BAND, obstacles=both)
    assert uy == pytest.approx(0.4)
    # a cone far from the other robot, or behind this one, closes nothing
    for far in ((np.array([LIMIT]), np.array([-1.0]), cone[2]),
                (np.array([-0.3]), np.array([-0.2]), np.array([1.0]))):
        ux, uy = _circ(0.4, 0.0, 0.0, 0.0, 2.0, 0.0, LIMIT, 0.0, LIMIT, BAND, obstacles=far)
        assert uy == pytest.approx(-0.4)


#: Poses (drone (x, y); G1, G2 (x, y, yaw)) every 40 ms of a live run of the cones scenario
#: in the safe mode (CI, stop 33) in which both robots stood 145 s, each between the other
#: and the cone at (0, -0.6): G1's command flipped between v = +0.25 and -0.5 m/s from one
#: pose to the next (its u swung about the normal to G2 and the circulation switched on and
#: off), and its turn went right, into the gap that cone closed.
STALLED = [((0.0001, 1.0005), (0.1376, -1.1549, 1.7743), (-0.1163, -0.8267, -0.1186)),
           ((0.0005, 1.0005), (0.1416, -1.172, 1.7887), (-0.1172, -0.8267, -0.1096)),
           ((-0.0, 1.0006), (0.1389, -1.1613, 1.8074), (-0.1162, -0.8267, -0.1305)),
           ((0.0003, 1.0004), (0.1382, -1.1575, 1.7922), (-0.1173, -0.8265, -0.0994)),
           ((0.0002, 1.0002), (0.136, -1.1485, 1.7713), (-0.1173, -0.8264, -0.0811)),
           ((0.0002, 1.0005), (0.1399, -1.1651, 1.7836), (-0.117, -0.8264, -0.0671)),
           ((-0.0001, 1.0003), (0.1375, -1.1554, 1.7633), (-0.1166, -0.8267, -0.0886)),
           ((0.0002, 1.0), (0.1419, -1.1752, 1.7843), (-0.1172, -0.8265, -0.0687))]


def test_the_live_stall_between_two_robots_and_a_cone_gives_one_steady_command():
    from airground_formation.synthesis.gains import load_controller_gains
    sc = load_scenario("cones")
    gains = load_controller_gains(sc.gains_path)
    limits = GroundLimits(r=gains.model.r, d_rep=5.0 * gains.model.r)
    commands = []
    for drone, g1, g2 in STALLED:
        core = GroundControllerCore("g1", gains, sc.target, limits, PoseLimits(),
                                    guard_settings=GuardSettings(cone_radius=sc.obstacle_radius,
                                                                 avoidance_mode="safe"))
        core.set_obstacles(sc.obstacles, 0.0, static=True)
        for track, (x, y, yaw) in ((core.own, g1), (core.reference, drone + (0.0,)),
                                   (core.other, g2)):
            track.update(0.0, x, y, 0.0, *_quaternion(yaw))
        v, w, ok = core.step(0.0)
        assert ok
        commands.append((v, w))
    # one command, whatever the pose's jitter: backing out, turning left, away from the
    # cone and from G2 (G2's left of G1's way to its goal, the cone right of it)
    assert all(v < -0.4 and w > 0.4 for v, w in commands), commands


def _run(scenario, avoidance_mode, guard=True):
    sc = replace(with_avoidance(scenario, avoidance_mode), guard=guard)
    return simulate(make_setup(sc, "ideal"), keep_series=True)[0]


def test_offline_the_safe_mode_forms_a_start_that_deadlocks_the_papers_guard():
    scenario = load_scenario(DEADLOCK_PAIR)
    paper_guarded = _run(scenario, "paper")
    assert paper_guarded.t_bar is None and paper_guarded.guard_infeasible_s >= 2.0
    assert _run(scenario, "paper", guard=False).collided
    safe = _run(scenario, "safe")
    assert safe.t_bar is not None and safe.t_bar < 20.0
    assert not safe.collided and safe.guard_infeasible_s == 0.0
    assert safe.min_center_distance_12 >= 2 * 0.13


def _quaternion(yaw):
    return 0.0, 0.0, math.sin(yaw / 2), math.cos(yaw / 2)


def _live_cores(scenario, mode, seconds=30.0):
    """G1's and G2's node cores in closed loop (exact poses, no delay), the drone held at
    its goal: (formed, least centre distance, steps with no safe command)."""
    from airground_formation.synthesis.gains import load_controller_gains
    gains = load_controller_gains(scenario.gains_path)
    limits = GroundLimits(r=gains.model.r, d_rep=5 * gains.model.r)
    dt = gains.model.dt
    cores = {role: GroundControllerCore(role, gains, scenario.target, limits, PoseLimits(),
                                        guard_settings=GuardSettings(avoidance_mode=mode))
             for role in ("g1", "g2")}
    pose = {"g1": list(scenario.g1_start), "g2": list(scenario.g2_start)}
    drone = (scenario.target.drone_x, scenario.target.drone_y)
    closest, stuck = math.inf, 0
    for k in range(int(seconds / dt)):
        t = k * dt
        for role, core in cores.items():
            other = "g2" if role == "g1" else "g1"
            core.own.update(t, pose[role][0], pose[role][1], 0.0, *_quaternion(pose[role][2]))
            ref = (drone[0], drone[1], 0.0) if role == "g1" else pose["g1"]
            core.reference.update(t, ref[0], ref[1], 0.0, *_quaternion(ref[2]))
            core.other.update(t, pose[other][0], pose[other][1], 0.0,
                              *_quaternion(pose[other][2]))
        commands = {}
        for role, core in cores.items():
            v, w, ok = core.step(t)
            assert ok
            stuck += not core.guard_feasible
            commands[role] = (v, w)
        for role in cores:
            pose[role] = list(models.unicycle_step(*pose[role], *commands[role], dt))
        closest = min(closest, math.hypot(pose["g1"][0] - pose["g2"][0],
                                          pose["g1"][1] - pose["g2"][1]))
    r1 = models.point_ahead(*pose["g1"], limits.r)
    r2 = models.point_ahead(*pose["g2"], limits.r)
    tg = scenario.target
    e1 = math.hypot(r1[0] - drone[0] - tg.delta_a1_x, r1[1] - drone[1] - tg.delta_a1_y)
    e2 = math.hypot(r2[0] - r1[0] - tg.delta_12_x, r2[1] - r1[1] - tg.delta_12_y)
    return max(e1, e2) < scenario.epsilon, closest, stuck


def test_the_controller_nodes_core_forms_it_in_the_safe_mode_and_not_in_the_papers():
    scenario = load_scenario(DEADLOCK_PAIR)
    formed, closest, stuck = _live_cores(scenario, "paper")
    assert not formed and stuck > 0
    formed, closest, stuck = _live_cores(scenario, "safe")
    assert formed and stuck == 0
    assert closest >= 2 * 0.13 + 0.02     # the live limit: 2 d_Safe + the live clearance


def test_a_random_batch_forms_without_collision_or_deadlock():
    """200 random starts and shapes (spacing 0.65-1.5 m) of docs/safety.md's generator on
    a seed of this test's own: in the safe mode every one forms, none collides, the guard
    always finds a command; the paper's guard, on the same cases, finds no safe command on some."""
    from airground_formation.study.safety import CaseSpec, draw_cases, run_configuration
    n = 200
    states, targets, delays = draw_cases(n, 91, CaseSpec(delta_min=0.65))
    seeds = list(range(n))
    safe = run_configuration(states, targets, delays, seeds, "ideal", None, True,
                             processes=1, avoidance="safe")
    assert not np.isnan(safe["t_bar"]).any()
    assert not safe["collided"].any()
    assert (safe["guard_infeasible_s"] == 0).all()
    assert safe["d_min"].min() >= 2 * 0.13
    paper = run_configuration(states, targets, delays, seeds, "ideal", None, True,
                              processes=1, avoidance="paper")
    assert (paper["guard_infeasible_s"] > 0).any()


def _one(value):
    return np.array([value], dtype=float)


def _guard(x, theta, v_nom, omega_nom, other_vx, share, command=None):
    """One robot at (x, 0) heading theta, the other robot's centre at the origin moving
    at (other_vx, 0); the bare limit 0.285 m, gamma 25 1/s."""
    from airground_formation.core import guard
    command = command or guard.shared_guard_command
    return command(x, 0.0, theta, v_nom, omega_nom, _one(0.0), _one(0.0), _one(other_vx),
                   _one(0.0), _one(0.0), _one(0.0), _one(LIMIT), _one(0.0), _one(share),
                   0.5, 0.5, 0.02, 25.0, 0.0, 0.18 ** 2)


def test_the_reciprocal_guard_keeps_its_half_and_takes_the_others_excess():
    # 0.30 m apart, facing the other robot (heading pi: towards the origin), h = 0.0088
    h = 0.30 ** 2 - LIMIT ** 2
    # the other at rest: half of the decay, v <= share * gamma * h / (2 |D|)
    v, _, _, ok = _guard(0.30, math.pi, 0.5, 0.0, 0.0, 0.5)
    assert ok and v == pytest.approx(0.5 * 25.0 * h / (2 * 0.30))
    # the paper's rule (share 1): the whole decay
    v_whole, _, _, _ = _guard(0.30, math.pi, 0.5, 0.0, 0.0, 1.0)
    assert v_whole == pytest.approx(25.0 * h / (2 * 0.30))
    # the other coasting at it at 0.3 m/s, beyond its half: this one takes the excess
    v_at_rest = v
    v, _, _, ok = _guard(0.30, math.pi, 0.5, 0.0, 0.3, 0.5)
    assert ok and v == pytest.approx((25.0 * h - 2 * 0.30 * 0.3) / (2 * 0.30))
    assert v < v_at_rest
    # ... and at 0.5 m/s, more than the pair may lose: it backs off
    v, _, _, ok = _guard(0.30, math.pi, 0.5, 0.0, 0.5, 0.5)
    assert ok and v < 0.0


def test_within_the_limit_the_safe_guard_backs_out_where_the_papers_stops():
    from airground_formation.core import guard
    # 0.24 m apart (inside 0.285), facing away from the other robot: no v opens the
    # distance as fast as the barrier asks
    v, w, _, ok = _guard(0.24, 0.0, 0.0, 0.2, 0.0, 0.5)
    assert not ok and (v, w) == (0.0, 0.0)
    v, w, _, ok = _guard(0.24, 0.0, 0.0, 0.2, 0.0, 0.5, avoidance.safe_guard_command)
    assert not ok and v == pytest.approx(0.5) and w == pytest.approx(0.2)
    # square to the other robot: no v helps, it turns on the spot
    v, w, _, ok = _guard(0.24, math.pi / 2, 0.3, 0.0, 0.0, 0.5, avoidance.safe_guard_command)
    assert not ok and v == pytest.approx(0.0, abs=1e-9) and w == pytest.approx(-0.5)
    assert guard.guard_command is not avoidance.safe_guard_command


def test_a_stale_numba_cache_is_dropped_when_a_callee_changes(tmp_path, monkeypatch):
    """numba checks a cached kernel against its own file only: an edit of a callee's module
    must drop the package's cache (core/compiled.py)."""
    from airground_formation.core import compiled
    src = tmp_path / "src"
    src.mkdir()
    module = src / "control.py"
    module.write_text("x = 1\n")
    cache = tmp_path / "cache"
    monkeypatch.setenv("NUMBA_CACHE_DIR", str(cache))
    monkeypatch.setattr(compiled, "_sources", lambda: [str(module)])
    mirrored = cache / str(src).lstrip(os.sep)
    mirrored.mkdir(parents=True)
    cached = mirrored / "control.ground_command-136.py311.nbi"
    other = mirrored / "unrelated.f-1.py311.nbi"
    for f in (cached, other):
        f.write_text("")
    assert compiled.drop_stale_cache()          # no fingerprint yet
    assert not cached.exists() and other.exists()
    cached.write_text("")
    assert not compiled.drop_stale_cache() and cached.exists()   # nothing changed
    module.write_text("x = 22\n")               # the callee changed
    assert compiled.drop_stale_cache() and not cached.exists()


def _bodies(*rows):
    """Arrays of guard rows: each (x, y, vx, vy, limit, share)."""
    cols = list(zip(*rows))
    z = np.zeros(len(rows))
    return (np.array(cols[0], float), np.array(cols[1], float), np.array(cols[2], float),
            np.array(cols[3], float), z, z, np.array(cols[4], float), z,
            np.array(cols[5], float))


def _recover(x, y, theta, omega_nom, bodies):
    ox, oy, ovx, ovy, hd, sp, lim, mar, share = bodies
    return avoidance.safe_guard_command(x, y, theta, 0.0, omega_nom, ox, oy, ovx, ovy, hd, sp,
                                        lim, mar, share, 0.5, 0.5, 0.02, 25.0, 0.0, 0.18 ** 2)


def test_the_recovery_never_gives_up_a_cone_it_is_clear_of():
    """The review's case: within the other robot's limit, square to it, a cone just ahead
    (clear of its limit): backing out must not drive into the cone."""
    bodies = _bodies((-0.02, 0.25, 0.0, 0.0, LIMIT, 0.5), (0.257, 0.0, 0.0, 0.0, 0.255, 1.0))
    x, y, th = 0.0, 0.0, 0.0
    closest_cone = math.inf
    for _ in range(400):      # 8 s: it turns until its heading opens a way out
        v, w, _, ok = _recover(x, y, th, 0.0, bodies)
        x, y, th = models.unicycle_step(x, y, th, v, w, 0.02)
        closest_cone = min(closest_cone, math.hypot(x - 0.257, y))
    assert closest_cone >= 0.255 - 1e-9
    # and it gets out: away from the robot, the cone still kept
    assert math.hypot(x + 0.02, y - 0.25) >= LIMIT - 1e-6


def test_the_circulation_does_not_go_round_to_a_goal_within_the_limit():
    # the goal lies 0.25 m from the other centre (limit 0.285): nothing to go round to
    assert _circ(0.4, 0.0, -1.0, 0.0, 0.25, 0.0, 0.0, 0.0, LIMIT, BAND) == \
        (0.4, 0.0)


def test_back_to_paper_the_guard_stays_only_where_it_was_asked_for():
    implied = parse_scenario(_scenario_data((1.0, 0.0), avoidance="safe"))
    assert implied.guard and not with_avoidance(implied, "paper").guard
    explicit = parse_scenario(_scenario_data((1.0, 0.0), avoidance="safe", guard=True))
    assert with_avoidance(explicit, "paper").guard
    paper_guarded = parse_scenario(_scenario_data((1.0, 0.0), guard=True))
    assert with_avoidance(with_avoidance(paper_guarded, "safe"), "paper").guard
    assert not with_avoidance(with_avoidance(load_scenario("line_segment"), "safe"),
                              "paper").guard


def test_with_a_command_delay_the_guard_keeps_the_robots_apart():
    # 120 ms on both robots' links: the guard's limits grow by 2 v_max x 0.12 s; without
    # that the pair met at 0.237 m in this scenario (each acting on its command 6 samples
    # after the poses it was made from)
    from airground_formation.core.guard import delay_clearance
    assert delay_clearance(0.5, 0.12) == pytest.approx(0.12)
    with pytest.raises(ValueError):
        delay_clearance(0.5, math.nan)
    sc = with_avoidance(load_scenario("cones"), "safe")
    setup = replace(make_setup(sc, "ideal"), command_delay=(0, 6, 6))
    assert setup.link_clearance == pytest.approx(0.12)
    run = simulate(setup)[0]
    assert not run.collided and run.min_center_distance_12 > 2 * 0.13, run
    # none without a delay
    assert make_setup(sc, "ideal").link_clearance == 0.0


def test_with_a_command_delay_a_tight_shape_is_refused_naming_the_pair():
    scenario = with_avoidance(load_scenario(DEADLOCK_PAIR), "safe")   # 0.671 m
    setup = make_setup(scenario, "ideal")
    with pytest.raises(ConfigError) as err:
        replace(setup, command_delay=(0, 2, 2))                         # + 0.04 m: 0.69 m
    assert err.value.key == "delta_12" and "command link's delay" in str(err.value)
    # without the guard nothing grows
    replace(make_setup(replace(scenario, avoidance="paper", guard=False), "ideal"),
            command_delay=(0, 2, 2))
