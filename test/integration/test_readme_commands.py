"""Every ROS tool command README.md and docs/*.md show works on this machine, as far as it
can without the robots: a ``roslaunch`` line is parsed with its arguments (``roslaunch
--dump-params``: the launch file found, every argument known, every include resolved); a
``rosrun`` line's node is found and would be run (``rosrun --prefix echo``); ``rosservice``,
``rostopic`` and ``rosparam`` are installed and their verb answers ``-h``. The commands are
read from the code blocks of each page (continuation lines joined, a ``$ `` prompt, leading
``VAR=value`` assignments and trailing comments dropped), so a new one is checked without
editing this file. (The package's own command-line tools, make targets and scripts shown
in the same blocks are checked by test/unit/test_docs_complete.py.)"""

import os
import re
import shlex
import subprocess

import pytest

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
TOOLS = ("roslaunch", "rosrun", "rosservice", "rostopic", "rosparam")
DOCS = ["README.md"] + sorted(os.path.join("docs", n)
                              for n in os.listdir(os.path.join(ROOT, "docs")) if n.endswith(".md"))


def page_commands(name):
    """The ROS tool commands in the code blocks of ``name`` (relative to the repository)."""
    with open(os.path.join(ROOT, name), encoding="utf-8") as handle:
        text = handle.read()
    commands = []
    for block in re.findall(r"^[ \t]*```[a-z]*\n(.*?)^[ \t]*```", text, flags=re.S | re.M):
        joined = re.sub(r"\\\n\s*", " ", block)
        for line in joined.splitlines():
            line = line.split(" #", 1)[0].strip()
            if line.startswith("$ "):
                line = line[2:]
            while re.match(r"^[A-Z_][A-Z0-9_]*=\S*\s", line):
                line = line.split(None, 1)[1]
            words = line.split()
            if words and words[0] in TOOLS and "<" not in line:
                commands.append(line)
    return commands


def readme_commands():
    return page_commands("README.md")


COMMANDS = readme_commands()
DOC_COMMANDS = [(name, line) for name in DOCS for line in page_commands(name)]


def test_the_readme_shows_ros_commands():
    tools = {c.split()[0] for c in COMMANDS}
    assert {"roslaunch", "rosrun", "rosservice"} <= tools, COMMANDS


@pytest.mark.parametrize("page", ["docs/station.md", "docs/lab.md"])
def test_the_docs_show_ros_commands(page):
    tools = {c.split()[0] for c in page_commands(page)}
    assert {"roslaunch", "rosrun", "rosservice"} <= tools, page_commands(page)


@pytest.mark.parametrize("page,line", DOC_COMMANDS)
def test_readme_command(page, line, ros_env):
    words = shlex.split(line)
    tool = words[0]
    if tool == "roslaunch":
        cmd = ["roslaunch", "--dump-params"] + words[1:]
    elif tool == "rosrun":
        cmd = ["rosrun", "--prefix", "echo"] + words[1:]
    else:
        cmd = words[:2] + ["-h"]   # e.g. 'rosservice call -h': the verb exists
    proc = subprocess.run(cmd, env=ros_env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                          universal_newlines=True, timeout=120)
    assert proc.returncode == 0, "{}: {}\n{}".format(page, " ".join(cmd), proc.stdout[-3000:])
    if tool == "rosrun":
        # one executable found (rosrun asks which to run when it finds several: a package
        # folder holding its own workspace did that), run with the line's arguments
        lines = proc.stdout.strip().splitlines()
        assert len(lines) == 1 and "non-unique" not in proc.stdout, proc.stdout
        assert lines[0].split()[0].endswith("/" + words[2]), proc.stdout
    elif tool == "roslaunch":
        assert proc.stdout.strip(), "roslaunch printed no parameters"
