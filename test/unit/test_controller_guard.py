"""The collision guard in the controller nodes' core (station.ground_control), without ROS:
G2's law driven straight at G1 is stopped at the limit with the guard, and collides
without it; G1 keeps the paper's command while G2 complies; a cone is kept at its limit."""

import math

import numpy as np
import pytest

from airground_formation.core import models
from airground_formation.core.control import FormationTarget, GroundLimits
from airground_formation.station.ground_control import GroundControllerCore, GuardSettings
from airground_formation.station.tracking import PoseLimits
from airground_formation.study.scenario import load_scenario
from airground_formation.synthesis.gains import load_controller_gains

GAINS = load_controller_gains(load_scenario("line_segment").gains_path)
LIMITS = GroundLimits(r=GAINS.model.r)
DT = GAINS.model.dt


def _quaternion(yaw):
    return 0.0, 0.0, math.sin(yaw / 2), math.cos(yaw / 2)


def _feed(track, t, x, y, yaw):
    track.update(t, x, y, 0.0, *_quaternion(yaw))


def _drive_g2_into_g1(guard_on, seconds=8.0):
    """G1 stands at the origin facing +x; G2 starts 0.8 m away, facing it, and its
    formation target puts its point R at (-R, 0), where G2's centre, facing -x, would be
    G1's (Delta_12 = (-2R, 0)): the paper's law without APF (only the guard may keep them
    apart) drives it into G1."""
    target = FormationTarget(0.0, 0.0, 0.0, 0.0, -2.0 * LIMITS.r, 0.0)
    core = GroundControllerCore("g2", GAINS, target, LIMITS, PoseLimits(), apf_enabled=False,
                                guard_settings=GuardSettings() if guard_on else None)
    g1 = (0.0, 0.0, 0.0)
    x, y, th = 0.8, 0.02, math.pi
    closest, active = math.inf, 0
    for k in range(int(seconds / DT)):
        t = k * DT
        _feed(core.own, t, x, y, th)
        _feed(core.reference, t, *g1)
        _feed(core.other, t, *g1)
        v, w, ok = core.step(t)
        assert ok
        active += core.guard_active
        x, y, th = models.unicycle_step(x, y, th, v, w, DT)
        closest = min(closest, math.hypot(x - g1[0], y - g1[1]))
    return closest, active


def test_without_the_guard_g2s_law_drives_it_into_g1():
    closest, _ = _drive_g2_into_g1(False)
    assert closest < 0.26


def test_with_the_guard_g2_stops_at_the_limit():
    closest, active = _drive_g2_into_g1(True)
    # beyond 2 d_Safe, by the clearance, G2's priority margin and G1's worst case (G1
    # faces G2 and might drive at it): near the limit, not far from it
    assert 0.26 + 0.02 < closest < 0.37, closest
    assert active > 0


def test_g1_keeps_the_papers_command_when_nothing_is_near():
    target = load_scenario("line_segment").target
    plain = GroundControllerCore("g1", GAINS, target, LIMITS, PoseLimits())
    guarded = GroundControllerCore("g1", GAINS, target, LIMITS, PoseLimits(),
                                   guard_settings=GuardSettings())
    for core in (plain, guarded):
        _feed(core.own, 0.0, 0.0, 0.0, 0.3)
        _feed(core.reference, 0.0, 1.0, 1.0, 0.0)
        _feed(core.other, 0.0, -1.5, 0.0, 0.0)
    assert guarded.step(0.0) == plain.step(0.0)
    assert not guarded.guard_active and guarded.guard_feasible


def test_a_cone_in_the_way_is_kept_at_its_limit():
    """G1 driven through a cone (APF off, so only the guard keeps it away)."""
    target = FormationTarget(1.0, 0.0, 0.0, 0.0, 0.5, 0.0)
    core = GroundControllerCore("g1", GAINS, target, LIMITS, PoseLimits(), apf_enabled=False,
                                guard_settings=GuardSettings(cone_radius=0.1))
    core.set_obstacles([(0.5, 0.0)], 0.0, static=True)
    x, y, th = -0.3, 0.0, 0.0
    closest = math.inf
    for k in range(int(10.0 / DT)):
        t = k * DT
        _feed(core.own, t, x, y, th)
        _feed(core.reference, t, 1.0, 0.0, 0.0)
        v, w, _ = core.step(t)
        x, y, th = models.unicycle_step(x, y, th, v, w, DT)
        closest = min(closest, math.hypot(x - 0.5, y))
    assert closest > 0.1 + 0.13, closest


def test_bad_guard_settings_are_refused():
    with pytest.raises(ValueError, match="cone_radius"):
        GuardSettings(cone_radius=float("nan"))
    assert np.isfinite(GuardSettings().gain)


@pytest.mark.parametrize("role", ["g1", "g2"])
def test_a_guarded_robot_is_not_ready_before_it_has_seen_the_other_robot(role):
    """The guard drops the entry of a robot it has never seen (no distance kept to it), so
    the robot must not report ready to the start until that robot's pose is fresh."""
    target = load_scenario("line_segment").target
    guarded = GroundControllerCore(role, GAINS, target, LIMITS, PoseLimits(),
                                   guard_settings=GuardSettings())
    plain = GroundControllerCore(role, GAINS, target, LIMITS, PoseLimits())
    for core in (guarded, plain):
        assert not core.inputs_ready(0.0)         # nothing seen yet
        _feed(core.own, 0.0, 0.0, 0.0, 0.3)
        _feed(core.reference, 0.0, 1.0, 1.0, 0.0)
    assert plain.inputs_ready(0.0)
    # (for G2 the other robot is its reference, G1, but the guard tracks it apart, with
    # its velocity: the node feeds both trackers)
    assert not guarded.inputs_ready(0.0)
    _feed(guarded.other, 0.0, -1.5, 0.0, 0.0)
    assert guarded.inputs_ready(0.0)
    # a stale other robot: not ready again (the guard would keep the old pose's distance)
    stale = PoseLimits().for_body("g2").stale_timeout
    _feed(guarded.own, 1.0, 0.0, 0.0, 0.3)
    _feed(guarded.reference, 1.0, 1.0, 1.0, 0.0)
    assert 1.0 > stale
    assert not guarded.inputs_ready(1.0)
