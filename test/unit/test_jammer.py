"""The scripted jammer (jammer/script.py) and the monitor's obstacle distances, without ROS."""

import math

import pytest

from airground_formation.core import models
from airground_formation.errors import ConfigError
from airground_formation.jammer.script import JammerLeg, JammerLimits, JammerScript, parse_path
from airground_formation.study.scenario import load_scenario
from airground_formation.station.monitor import obstacle_distances


def drive(script, pose, robots, t0, t1, dt=0.02):
    """Integrate the jammer's unicycle (1) under the script from t0 to t1."""
    x, y, th = pose
    t = t0
    while t < t1:
        v, w = script.command(t, (x, y, th), robots)
        x, y, th = (float(c) for c in models.unicycle_step(x, y, th, v, w, dt))
        t += dt
    return x, y, th


def test_goal_leg_reaches_the_goal_and_stops_there():
    script = JammerScript([JammerLeg(at=1.0, goal=(1.0, 2.0))])
    assert script.command(0.5, (0.0, 0.0, 0.0), {}) == (0.0, 0.0)   # before the first leg
    x, y, th = drive(script, (0.0, 0.0, math.pi), {}, 1.0, 30.0)
    assert math.hypot(x - 1.0, y - 2.0) <= script.limits.tolerance + 1e-3
    assert script.command(30.0, (x, y, th), {}) == (0.0, 0.0)


def test_commands_respect_the_limits_of_section_4():
    lim = JammerLimits(v_max=0.3, omega_max=0.4, gain=10.0)
    script = JammerScript([JammerLeg(at=0.0, goal=(-5.0, 3.0))], lim)
    for th in (0.0, 1.0, 2.0, 3.0, -2.0):
        v, w = script.command(0.0, (0.0, 0.0, th), {})
        assert abs(v) <= 0.3 + 1e-12 and abs(w) <= 0.4 + 1e-12
        assert (v, w) != (0.0, 0.0)


def test_approach_leg_chases_a_moving_robot_and_keeps_its_distance():
    script = JammerScript([JammerLeg(at=0.0, approach="g2", distance=0.5)])
    pose = (3.0, 0.0, math.pi)
    robot = [0.0, 0.0]
    t = 0.0
    for _ in range(20):                 # the robot walks away along -y at 0.05 m/s
        pose = drive(script, pose, {"g2": tuple(robot)}, t, t + 1.0)
        robot[1] -= 0.05
        t += 1.0
    d = math.hypot(pose[0] - robot[0], pose[1] - robot[1])
    assert 0.4 < d < 0.7
    assert script.command(t, pose, {}) == (0.0, 0.0)     # robot's pose unknown: stand still


def test_leg_in_force():
    legs = [JammerLeg(at=5.0, goal=(0.0, 0.0)), JammerLeg(at=9.0, approach="g1", distance=0.3)]
    script = JammerScript(legs)
    assert script.leg(4.9) is None
    assert script.leg(5.0) is legs[0] and script.leg(8.99) is legs[0]
    assert script.leg(100.0) is legs[1]


def test_shipped_jammer_path_visits_g2_then_g1():
    sc = load_scenario("jammer")
    approaches = [leg.approach for leg in sc.jammer_path if leg.approach]
    assert approaches == ["g2", "g1"]
    assert sc.jammer_start is not None


@pytest.mark.parametrize("raw,key", [
    ("left", "jammer.path"),
    ([{"goal": [0, 0]}], "jammer.path[0].at"),
    ([{"at": 1.0}], "jammer.path[0]"),
    ([{"at": 1.0, "goal": [0, 0], "approach": "g1"}], "jammer.path[0]"),
    ([{"at": 1.0, "goal": [0, 0, 0]}], "jammer.path[0].goal"),
    ([{"at": 1.0, "approach": "g3"}], "jammer.path[0].approach"),
    ([{"at": 1.0, "approach": "g1", "distance": -1}], "jammer.path[0].distance"),
    ([{"at": 1.0, "goal": [0, 0], "distance": 1}], "jammer.path[0].distance"),
    ([{"at": 2.0, "goal": [0, 0]}, {"at": 1.0, "goal": [1, 1]}], "jammer.path[1].at"),
    ([{"at": float("nan"), "goal": [0, 0]}], "jammer.path[0].at"),
    ([{"at": 1.0, "goal": [0, 0], "speed": 1}], "jammer.path[0].speed"),
])
def test_bad_path_names_the_key(raw, key):
    with pytest.raises(ConfigError) as info:
        parse_path(raw)
    assert info.value.key == key


def test_obstacle_distances_table_and_clearance():
    table = obstacle_distances([("g1", 0.0, 0.0), ("g2", 3.0, 0.0)],
                               [(1.0, 0.0, 0.1), (3.0, 4.0, 0.0)], d_safe=0.13)
    assert table.robots == ("g1", "g2")
    assert table.distances[0] == pytest.approx((1.0, 5.0))
    assert table.distances[1] == pytest.approx((2.0, 4.0))
    assert table.min_clearance == pytest.approx(1.0 - 0.1 - 0.13)
    assert obstacle_distances([("g1", 0.0, 0.0)], [], 0.13).min_clearance == math.inf
