"""Integration tests start a real ROS master, real nodes and real sockets; they need the
catkin workspace that 'make setup' builds in .ws/."""

import os
import shutil

import pytest

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))


@pytest.fixture(scope="session")
def ros_env(tmp_path_factory):
    """The environment of scripts/env.sh (the tests run under it), with its own ROS_HOME."""
    if shutil.which("roslaunch") is None or shutil.which("rostest") is None:
        pytest.fail("roslaunch/rostest not found: run the suite with 'make test'")
    if "airground_formation" not in os.environ.get("ROS_PACKAGE_PATH", "") and \
            ".ws/devel" not in os.environ.get("CMAKE_PREFIX_PATH", ""):
        pytest.fail("the catkin workspace is not sourced: run the suite with 'make test'")
    env = dict(os.environ)
    env["ROS_HOME"] = str(tmp_path_factory.mktemp("ros_home"))
    env.pop("ROS_MASTER_URI", None)
    # the live graph's command links signed, with a key of the tests' own (sim.launch's
    # key_file defaults to AIRGROUND_KEY_FILE; docs/protocol.md, 'Signed frames')
    from airground_formation.station.signing import write_key
    key = tmp_path_factory.mktemp("key") / "links.key"
    write_key(str(key))
    env["AIRGROUND_KEY_FILE"] = str(key)
    return env
