"""Security rules of issue 7: every socket binds to 127.0.0.1 unless an address is
configured; no network data is unpickled or evaluated; frames are bounded."""

import ast
import inspect
import os
import re
import xml.etree.ElementTree as ET

import pytest

from airground_formation import cli
from airground_formation.station import links, protocol
from airground_formation.stub.build import StubOptions, build_stub

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
SOURCES = [os.path.join(d, f) for d in (os.path.join(ROOT, "src", "airground_formation"),)
           for f in sorted(os.listdir(d)) if f.endswith(".py")] + \
          [os.path.join(ROOT, "nodes", f) for f in sorted(os.listdir(os.path.join(ROOT, "nodes")))]

FORBIDDEN_MODULES = {"pickle", "cPickle", "marshal", "shelve", "dill", "cloudpickle"}
FORBIDDEN_CALLS = {"eval", "exec", "compile", "__import__"}


def _trees():
    for path in SOURCES:
        with open(path, encoding="utf-8") as handle:
            yield path, ast.parse(handle.read(), path)


def _forbidden(tree, path):
    """Imports of unpickling modules, eval/exec-like calls, unsafe yaml loads and shell=."""
    found = []
    for node in ast.walk(tree):
        if isinstance(node, (ast.Import, ast.ImportFrom)):
            names = [a.name for a in node.names] if isinstance(node, ast.Import) \
                else [node.module or ""]
            found += ["{}: import {}".format(path, n) for n in names
                      if n.split(".")[0] in FORBIDDEN_MODULES]
        elif isinstance(node, ast.Call):
            func = node.func
            if isinstance(func, ast.Name) and func.id in FORBIDDEN_CALLS:
                found.append("{}:{}: {}()".format(path, node.lineno, func.id))
            if isinstance(func, ast.Attribute) and func.attr in ("load", "unsafe_load",
                                                                 "full_load") and \
                    isinstance(func.value, ast.Name) and func.value.id == "yaml":
                found.append("{}:{}: yaml.{}".format(path, node.lineno, func.attr))
            if any(k.arg == "shell" for k in node.keywords):
                found.append("{}:{}: shell=".format(path, node.lineno))
    return found


def test_no_unpickling_or_evaluation_anywhere():
    found = []
    for path, tree in _trees():
        found += _forbidden(tree, path)
    assert not found, found


def test_the_scan_sees_each_forbidden_thing():
    """The scan above is not vacuous: it flags each of these, and nothing in clean code."""
    bad = ("import pickle\nfrom marshal import loads\nimport yaml\nyaml.load(x)\n"
           "eval(y)\nexec(z)\nsubprocess.run(c, shell=True)\n")
    assert len(_forbidden(ast.parse(bad), "bad.py")) == 6
    assert _forbidden(ast.parse("import yaml\nyaml.safe_load(x)\n"), "ok.py") == []


def test_servers_bind_loopback_by_default():
    server = build_stub(StubOptions({"g1": (0.0, 0.0, 0.0)}, command_port=0)).server
    try:
        assert server.listener.getsockname()[0] == "127.0.0.1"
        assert server.mocap_addr[0] == "127.0.0.1"
    finally:
        server.close()
    receiver = links.MocapReceiver(port=0)
    try:
        assert receiver.sock.getsockname()[0] == "127.0.0.1"
    finally:
        receiver.close()
    assert inspect.signature(links.MocapReceiver).parameters["host"].default == "127.0.0.1"
    args = cli.build_parser().parse_args(["stub", "--scenario", "triangle_top"])
    assert args.host == "127.0.0.1" and args.mocap_host == "127.0.0.1"


def test_nodes_and_launch_files_default_to_loopback():
    ros_dir = os.path.join(ROOT, "src", "airground_formation", "ros")
    text = ""
    for name in sorted(os.listdir(ros_dir)):
        if name.endswith(".py"):
            with open(os.path.join(ros_dir, name), encoding="utf-8") as handle:
                text += handle.read()
    for name in ("bind", "host"):
        defaults = re.findall(r'params\.param\("{}", "([^"]*)"\)'.format(name), text)
        assert defaults and all(d == "127.0.0.1" for d in defaults), (name, defaults)
    for launch in ("sim.launch", "lab.launch"):
        root = ET.parse(os.path.join(ROOT, "launch", launch)).getroot()
        for arg in root.iter("arg"):
            default = arg.get("default", "")
            if arg.get("name", "").endswith(("_bind", "_peer", "host")):
                assert default.startswith("127.0.0.1"), (launch, arg.get("name"), default)


def test_signing_is_on_unless_asked_off():
    """Issue 31: unsigned frames are refused unless --insecure. The peers' --insecure, the
    bridge's ~insecure and the launch files' insecure default to off; a peer's command line
    without a key is refused (test_cli_peers.py starts each), and so is the bridge
    (test/integration/test_bad_params.py)."""
    from airground_formation.station import signing
    for argv in (["stub", "--scenario", "triangle_top"], ["jetbot"], ["drone-link"]):
        args = cli.build_parser().parse_args(argv)
        assert args.insecure is False and args.key_file is None, argv
        with pytest.raises(signing.MissingKeyError):
            signing.auth_from(args.key_file, args.insecure)
    with open(os.path.join(ROOT, "src", "airground_formation", "ros", "tcp_bridge.py"),
              encoding="utf-8") as handle:
        assert 'params.param("insecure", False)' in handle.read()
    for launch in ("sim.launch", "lab.launch"):
        root = ET.parse(os.path.join(ROOT, "launch", launch)).getroot()
        args = {a.get("name"): a.get("default") for a in root.iter("arg")}
        assert args["insecure"] == "false", launch
        bridge = next(n for n in root.iter("node") if n.get("type") == "tcp_bridge")
        params = {p.get("name"): p.get("value") for p in bridge.iter("param")}
        assert params["key_file"] == "$(arg key_file)" and \
            params["insecure"] == "$(arg insecure)", (launch, params)
    sim = ET.parse(os.path.join(ROOT, "launch", "sim.launch")).getroot()
    stub = next(n for n in sim.iter("node") if n.get("type") == "stub")
    assert "$(arg stub_key)" in stub.get("args") and "$(arg stub_insecure)" in stub.get("args")


def test_frames_are_bounded():
    assert protocol.MAX_FRAME <= 256
    with pytest.raises(protocol.BadLength):
        protocol.encode(protocol.FrameType.HELLO, 1, b"x" * (protocol.MAX_PAYLOAD + 1))
    decoder = protocol.StreamDecoder()
    decoder.feed(b"\xff" * (1 << 20))
    assert len(decoder._buf) <= decoder.max_buffer and decoder.rejected > 0


@pytest.mark.parametrize("env,expected", [
    ({}, "127.0.0.1"),
    ({"ROS_MASTER_URI": "http://127.0.0.1:11311"}, "127.0.0.1"),
    ({"ROS_MASTER_URI": "http://10.1.2.3:11311"}, "0.0.0.0"),
    ({"ROS_IP": "10.1.2.4"}, "0.0.0.0"),
], ids=["default", "local-master", "remote-master", "lab-ros-ip"])
def test_env_sh_keeps_a_local_graph_on_loopback(env, expected):
    """ROS nodes bind what rosgraph.network.get_bind_address says: 127.0.0.1 when ROS_IP
    is loopback, 0.0.0.0 otherwise. scripts/env.sh sets ROS_IP=127.0.0.1 for a graph on
    this machine alone, and leaves a lab's settings alone."""
    import subprocess
    base = {k: v for k, v in os.environ.items()
            if k not in ("ROS_IP", "ROS_HOSTNAME", "ROS_MASTER_URI")}
    base.update(env)
    script = ('. "{}/scripts/env.sh" && python -c "import rosgraph.network as n; '
              'print(n.get_bind_address())"').format(ROOT)
    out = subprocess.run(["bash", "-c", script], env=base, stdout=subprocess.PIPE,
                         universal_newlines=True, check=True).stdout.split()
    assert out[-1] == expected, out
