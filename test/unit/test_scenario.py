"""Scenario files: the documented schema and errors that name the key."""

import copy

import pytest
import yaml

from airground_formation.errors import ConfigError
from airground_formation.study.scenario import load_scenario, parse_scenario

GOOD = {
    "name": "t", "duration": 60.0, "epsilon": 0.1,
    "drone": {"start": [-1.0, -1.5], "desired": [0.0, 1.0]},
    "g1": {"start": [-1.0, -2.0, 0.0]}, "g2": {"start": [1.0, -2.0, 1.57]},
    "delta_a1": [-0.5, -1.0], "delta_12": [1.0, 0.0],
    "obstacles": [[0.0, -0.5]],
}


def test_good_scenario_parses(tmp_path):
    path = tmp_path / "t.yaml"
    path.write_text(yaml.safe_dump(GOOD))
    sc = load_scenario(str(path))
    assert sc.name == "t" and sc.duration == 60.0
    assert sc.g2_start == (1.0, -2.0, 1.57)
    assert (sc.target.delta_a1_x, sc.target.delta_a1_y) == (-0.5, -1.0)
    assert sc.obstacles == ((0.0, -0.5),)
    assert sc.gains_path.endswith("gains_simulation.yaml")
    assert sc.jammer_start is None
    path.write_text(yaml.safe_dump(dict(GOOD, jammer={"start": [2.0, 0.0, 3.14]})))
    assert load_scenario(str(path)).jammer_start == (2.0, 0.0, 3.14)


@pytest.mark.parametrize("mutate,key", [
    (lambda d: d.pop("duration"), "duration"),
    (lambda d: d.update(speed=1), "speed"),
    (lambda d: d["drone"].update(start=[1.0]), "drone.start"),
    (lambda d: d["drone"].pop("desired"), "drone.desired"),
    (lambda d: d["g1"].update(start=[0.0, 0.0, float("inf")]), "g1.start[2]"),
    (lambda d: d["g2"].update(pose=[0, 0, 0]), "g2.pose"),
    (lambda d: d.update(delta_12=[1.0, 2.0, 3.0]), "delta_12"),
    (lambda d: d.update(obstacles=[[0.0, float("nan")]]), "obstacles[0][1]"),
    (lambda d: d.update(obstacles=3), "obstacles"),
    (lambda d: d.update(epsilon=0.0), "epsilon"),
    (lambda d: d.update(gains="no_such_gains.yaml"), "gains"),
    (lambda d: d.update(jammer={"start": [0.0, 1.0]}), "jammer.start"),
    (lambda d: d.update(jammer={"pose": [0.0, 1.0, 0.0]}), "jammer.pose"),
])
def test_bad_scenarios_name_the_key(mutate, key):
    data = copy.deepcopy(GOOD)
    mutate(data)
    with pytest.raises(ConfigError) as info:
        parse_scenario(data, source="s.yaml")
    assert info.value.key == key


def test_unknown_scenario_name_lists_the_shipped_ones():
    with pytest.raises(ConfigError, match="neither a file nor a shipped scenario"):
        load_scenario("no_such_scenario")
