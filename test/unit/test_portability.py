"""The control core gives the same numbers under Debian's own Python and NumPy 1.24
(as the ROS nodes run it, without numba) as in the virtual environment (NumPy 2,
compiled with numba when installed)."""

import json
import os
import subprocess

import pytest

from airground_formation.study.scenario import load_scenario
from airground_formation.study.simulation import make_setup, simulate

SYSTEM_PYTHON = "/usr/bin/python3"

SCRIPT = """
import json, sys
from airground_formation.core import compiled
from airground_formation.study.scenario import load_scenario
from airground_formation.study.simulation import make_setup, simulate
import numpy
sc = load_scenario("line_segment")
out = {"numba": compiled.ENABLED, "numpy": numpy.__version__, "runs": []}
for mode in ("ideal", "no_apf"):
    res = simulate(make_setup(sc, mode))[0]
    out["runs"].append(res.as_dict())
print(json.dumps(out))
"""


def _system_python_usable():
    if not os.path.exists(SYSTEM_PYTHON):
        return False
    probe = subprocess.run([SYSTEM_PYTHON, "-c", "import numpy, yaml"], stdout=subprocess.PIPE,
                           stderr=subprocess.PIPE)
    return probe.returncode == 0


def test_same_results_under_system_python(root):
    if not _system_python_usable():
        pytest.fail("/usr/bin/python3 with numpy and yaml is needed (make setup installs them)")
    env = dict(os.environ, PYTHONPATH=os.path.join(root, "src"), AIRGROUND_NO_NUMBA="1")
    proc = subprocess.run([SYSTEM_PYTHON, "-c", SCRIPT], stdout=subprocess.PIPE,
                          stderr=subprocess.PIPE, universal_newlines=True, env=env, timeout=600)
    assert proc.returncode == 0, proc.stderr
    other = json.loads(proc.stdout)
    assert other["numba"] is False
    sc = load_scenario("line_segment")
    for mode, theirs in zip(("ideal", "no_apf"), other["runs"]):
        ours = simulate(make_setup(sc, mode))[0].as_dict()
        for key in ("t_bar", "t_bar_1", "t_bar_2", "collided", "first_collision_time"):
            assert ours[key] == theirs[key], (mode, key)
        assert ours["min_center_distance_12"] == pytest.approx(theirs["min_center_distance_12"],
                                                               abs=1e-9)
        assert ours["final_errors"] == pytest.approx(theirs["final_errors"], abs=1e-9)

