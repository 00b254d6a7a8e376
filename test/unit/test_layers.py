"""The layout by layers, checked mechanically.

Every module's imports (top-level and inside functions) are parsed with ``ast`` and
held against the rule its subpackage's ``__init__.py`` states: which layers of the
package it may import, and which outside packages. The checker is itself tested on a
module that breaks each kind of rule, so that a checker that finds nothing fails here.
"""

import ast
import os
import sys

import pytest

PKG_DIR = os.path.join(os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(
    __file__)))), "src", "airground_formation")

#: Modules at the package's top level: shared by every layer.
COMMON = {"errors", "validation", "ports", "latency", "__init__", "__main__"}

#: layer -> the package's layers it may import (itself and COMMON always allowed).
ALLOWED_LAYERS = {
    "core": set(),
    "natnet": set(),
    "synthesis": {"core"},
    "jammer": {"core"},
    "study": {"core", "synthesis", "jammer"},
    "station": {"core", "synthesis", "natnet"},
    "stub": {"core", "station.protocol", "station.frame_server", "station.signing", "natnet"},
    "robot": {"core", "station.protocol", "station.frame_server", "station.signing"},
    "analysis": {"core", "study", "synthesis"},
    "live": {"study", "analysis"},
    "ros": {"core", "synthesis", "jammer", "study", "station", "natnet", "robot", "msg"},
    "cli": {"core", "synthesis", "jammer", "study", "station", "stub", "analysis", "live",
            "natnet", "robot"},
}

#: Outside packages each layer may import besides the standard library (None: any).
ALLOWED_EXTERNAL = {
    "core": {"numpy", "numba"},
    "natnet": set(),
    "synthesis": {"numpy", "scipy", "cvxpy", "yaml"},
    "jammer": {"numpy"},
    "study": {"numpy", "scipy", "yaml", "matplotlib", "rosbags", "numba"},
    "station": {"numpy"},
    "stub": {"numpy"},
    "robot": {"numpy", "jetbot"},
    "analysis": {"numpy", "lz4", "yaml", "rosbags"},
    "live": {"rosbags"},
    "ros": None,
    "cli": {"numpy", "yaml"},
}
COMMON_EXTERNAL = {"numpy", "yaml"}

#: Only the ROS layer may import these (nor the generated airground_formation.msg).
ROS_PACKAGES = {"rospy", "roslib", "rosgraph", "genpy", "rosbag", "std_msgs", "std_srvs",
                "geometry_msgs", "sensor_msgs", "visualization_msgs", "rosgraph_msgs", "tf2_ros",
                "tf", "tf2_msgs"}


def _stdlib():
    names = getattr(sys, "stdlib_module_names", None)
    if names is not None:
        return set(names)
    import distutils.sysconfig as sc  # Python 3.8: list the standard library's folders
    lib = sc.get_python_lib(standard_lib=True)
    names = set(sys.builtin_module_names)
    for folder in (lib, os.path.join(lib, "lib-dynload")):   # math, _socket... live there
        if os.path.isdir(folder):
            names |= {n.split(".")[0] for n in os.listdir(folder)}
    return names


STDLIB = _stdlib()


def imports_of(source, module_name):
    """(line, absolute module name) of every import in ``source``; relative imports are
    resolved against ``module_name`` (a dotted name inside the package)."""
    out = []
    for node in ast.walk(ast.parse(source)):
        if isinstance(node, ast.Import):
            out += [(node.lineno, alias.name) for alias in node.names]
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                parts = module_name.split(".")[:-node.level]
                base = ".".join(parts + ([base] if base else []))
            for alias in node.names:   # a submodule imported by name counts as itself
                full = base + "." + alias.name
                out.append((node.lineno, full if _is_module(full) else base))
    return out


def _is_module(dotted):
    parts = dotted.split(".")
    if parts[0] != "airground_formation":
        return False
    path = os.path.join(PKG_DIR, *parts[1:])
    return os.path.isdir(path) or os.path.isfile(path + ".py")


def layer_of(module_name):
    """'core', 'station', ... or 'common' for a dotted name inside the package."""
    parts = module_name.split(".")
    if len(parts) < 2 or parts[1] in COMMON:
        return "common"
    return parts[1]


def _allowed_internal(layer, target):
    target_layer = layer_of(target)
    if target_layer in ("common", layer) or target == "airground_formation":
        return True
    allowed = ALLOWED_LAYERS.get(layer, set())
    sub = ".".join(target.split(".")[1:3])
    return target_layer in allowed or sub in allowed


def violations(source, module_name):
    """What ``source`` (the module ``module_name``) imports against its layer's rule."""
    layer = layer_of(module_name)
    found = []
    for line, target in imports_of(source, module_name):
        top = target.split(".")[0]
        where = "{}:{}".format(module_name, line)
        if top == "airground_formation":
            if module_name == "airground_formation.__main__" and target == "airground_formation.cli":
                continue   # the entry point of 'python -m airground_formation'
            if layer == "common":
                if layer_of(target) != "common":
                    found.append("{} imports {} (shared modules import no layer)".format(
                        where, target))
            elif not _allowed_internal(layer, target):
                found.append("{} ({}) imports {}".format(where, layer, target))
        elif top in ROS_PACKAGES:
            if layer != "ros":
                found.append("{} ({}) imports {}: only the ros layer may".format(
                    where, layer, target))
        elif top not in STDLIB:
            allowed = COMMON_EXTERNAL if layer == "common" else ALLOWED_EXTERNAL[layer]
            if allowed is not None and top not in allowed:
                found.append("{} ({}) imports the outside package {}".format(where, layer, top))
    return found


def _modules():
    for root, _, files in os.walk(PKG_DIR):
        for name in sorted(files):
            if name.endswith(".py"):
                path = os.path.join(root, name)
                rel = os.path.relpath(path, PKG_DIR)[:-3].replace(os.sep, ".")
                yield path, "airground_formation." + rel


def test_every_module_keeps_to_its_layers_rule():
    found, seen = [], set()
    for path, module in _modules():
        with open(path, encoding="utf-8") as handle:
            found += violations(handle.read(), module)
        seen.add(layer_of(module))
    assert seen == set(ALLOWED_LAYERS) | {"common"}, "a layer without a rule: {}".format(
        seen - set(ALLOWED_LAYERS))
    assert not found, "\n".join(found)


def test_every_layer_states_its_imports_rule():
    for layer in ALLOWED_LAYERS:
        init = os.path.join(PKG_DIR, layer, "__init__.py")
        with open(init, encoding="utf-8") as handle:
            doc = ast.get_docstring(ast.parse(handle.read()))
        if layer == "cli":
            assert doc and "dispatcher" in doc
        else:
            assert doc and "Imports rule" in doc, "{}/__init__.py states no imports rule".format(
                layer)


@pytest.mark.parametrize("module,source,what", [
    ("airground_formation.core.models", "import rospy\n", "rospy"),
    ("airground_formation.core.control", "from airground_formation.synthesis.gains import X\n",
     "synthesis"),
    ("airground_formation.core.apf", "import scipy.linalg\n", "scipy"),
    ("airground_formation.study.simulation", "def f():\n    from airground_formation.ros import "
     "params\n", "ros"),
    ("airground_formation.station.relay", "from ..study import scenario\n", "study"),
    ("airground_formation.stub.world", "from airground_formation.station.links import X\n",
     "links"),
    ("airground_formation.analysis.bagfile", "from geometry_msgs.msg import PoseStamped\n",
     "geometry_msgs"),
    ("airground_formation.cli.stub", "from airground_formation.msg import FormationError\n",
     "msg"),
    ("airground_formation.live.runs", "from airground_formation.stub.server import StubServer\n",
     "stub"),
    ("airground_formation.validation", "from airground_formation.core import models\n", "core"),
])
def test_the_checker_finds_each_kind_of_breach(module, source, what):
    found = violations(source, module)
    assert len(found) == 1 and what in found[0], found


def test_the_checker_accepts_allowed_imports():
    ok = ("import math\nimport numpy as np\nfrom airground_formation.errors import ConfigError\n"
          "from airground_formation.core import models\nfrom . import protocol\n")
    assert violations(ok, "airground_formation.station.links") == []
    assert violations("from airground_formation.station.protocol import MAX_FRAME\n",
                      "airground_formation.stub.world") == []
