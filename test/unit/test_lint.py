"""Static checks that belong to the suite: Python 3.8 compatibility, catkin_lint, hadolint."""

import glob
import os
import shutil
import subprocess
import sys
import xml.etree.ElementTree as ET

import pytest


def _vermin():
    exe = os.path.join(os.path.dirname(sys.executable), "vermin")
    if not os.path.exists(exe):
        exe = shutil.which("vermin")
    if exe is None:
        pytest.fail("vermin is not installed: run 'make setup'")
    return [exe, "--no-tips", "--violations", "--target=3.8-", "--eval-annotations"]


def _python_files(root):
    files = glob.glob(os.path.join(root, "src", "**", "*.py"), recursive=True)
    for path in glob.glob(os.path.join(root, "nodes", "*")):
        if os.path.isfile(path) and not path.endswith(".md"):
            files.append(path)
    # the rostest nodes run under the ROS distribution's Python (3.8 on Noetic)
    files += glob.glob(os.path.join(root, "test", "rostest", "*.py"))
    return sorted(files)


def test_every_test_file_compiles(root):
    """A syntax error in a rostest node only shows as "did not generate test results"
    deep in a rostest run: catch it here, by name."""
    files = glob.glob(os.path.join(root, "test", "**", "*.py"), recursive=True)
    assert len(files) >= 20
    for path in files:
        with open(path, encoding="utf-8") as handle:
            compile(handle.read(), path, "exec")


def test_src_nodes_and_rostest_nodes_need_no_python_newer_than_3_8(root):
    files = _python_files(root)
    assert len(files) >= 5
    proc = subprocess.run(_vermin() + files, stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                          universal_newlines=True)
    assert proc.returncode == 0, proc.stdout


def test_vermin_catches_newer_syntax(tmp_path):
    """The check above can fail: a 3.9+ construct is reported."""
    bad = tmp_path / "new.py"
    bad.write_text("def f(d: dict[str, int]) -> str:\n    return 'x'.removeprefix('y')\n")
    proc = subprocess.run(_vermin() + [str(bad)],
                          stdout=subprocess.PIPE, stderr=subprocess.STDOUT, universal_newlines=True)
    assert proc.returncode != 0


def test_catkin_lint_reports_nothing(root):
    exe = shutil.which("catkin_lint")
    if exe is None:
        pytest.fail("catkin_lint is not installed: run 'make setup'")
    pkg = os.path.join(root, ".ws", "src", "airground_formation")
    target = pkg if os.path.isdir(pkg) else root
    proc = subprocess.run([exe, "-W2", "--strict", target], stdout=subprocess.PIPE,
                          stderr=subprocess.PIPE, universal_newlines=True)
    problems = [line for line in proc.stdout.splitlines() if line.strip()]
    assert proc.returncode == 0 and not problems, proc.stdout + proc.stderr


def test_package_xml_is_format_3(root):
    tree = ET.parse(os.path.join(root, "package.xml"))
    pkg = tree.getroot()
    assert pkg.get("format") == "3"
    assert pkg.findtext("name") == "airground_formation"
    deps = {e.text for e in pkg if e.tag.endswith("depend")}
    for key in ("rospy", "message_runtime", "python3-numpy", "python3-yaml", "rostest",
                "python3-cvxpy-pip", "python3-rosbags-pip"):
        assert key in deps


def test_dockerfile_passes_hadolint(root):
    exe = shutil.which("hadolint") or os.path.join(os.path.dirname(sys.executable), "hadolint")
    if not os.path.exists(exe):
        pytest.fail("hadolint is not installed: run 'make setup'")
    dockerfiles = glob.glob(os.path.join(root, "docker", "Dockerfile*"))
    assert dockerfiles
    proc = subprocess.run([exe, "--failure-threshold", "info"] + dockerfiles,
                          stdout=subprocess.PIPE, stderr=subprocess.STDOUT, universal_newlines=True)
    assert proc.returncode == 0, proc.stdout
