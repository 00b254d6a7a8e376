"""The ROS nodes stay thin (issue 27): each node's ``main()`` reads its parameters, makes its
topics and timers and calls into the library, in at most MAX_MAIN_LINES lines (from the
``def`` line to its last line), as ros-drivers/nmea_navsat_driver's nodes do. Checked on
the sources with ``ast``, so that it needs no ROS."""

import ast
import glob
import os

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
ROS_DIR = os.path.join(ROOT, "src", "airground_formation", "ros")
MAX_MAIN_LINES = 60


def main_lengths(source):
    """[(line, length)] of every function named ``main`` in ``source`` (at any depth),
    its length from the ``def`` line to its last line."""
    return [(node.lineno, node.end_lineno - node.lineno + 1)
            for node in ast.walk(ast.parse(source))
            if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)) and node.name == "main"]


def too_long(paths, limit=MAX_MAIN_LINES):
    """(every main found, as [(module, line, length)]; those longer than ``limit``)."""
    found = []
    for path in paths:
        with open(path, encoding="utf-8") as handle:
            source = handle.read()
        module = os.path.splitext(os.path.basename(path))[0]
        found += [(module, line, length) for line, length in main_lengths(source)]
    return found, [f for f in found if f[2] > limit]


def test_every_node_main_is_at_most_60_lines():
    found, long_ones = too_long(sorted(glob.glob(os.path.join(ROS_DIR, "*.py"))))
    assert found, "no function named main in {}: nothing was checked".format(ROS_DIR)
    assert not long_ones, "main() longer than {} lines: {}".format(MAX_MAIN_LINES, ", ".join(
        "ros/{}.py:{} ({} lines)".format(*f) for f in long_ones))


def test_every_node_executable_calls_a_main_that_is_checked():
    """Each executable of nodes/ that imports a ros module's main names one the check above
    finds (so a node whose main moved elsewhere is not left unchecked)."""
    found, _ = too_long(sorted(glob.glob(os.path.join(ROS_DIR, "*.py"))))
    modules = {f[0] for f in found}
    called = []
    for path in sorted(glob.glob(os.path.join(ROOT, "nodes", "*"))):
        if not os.path.isfile(path) or path.endswith(".md"):
            continue
        with open(path, encoding="utf-8") as handle:
            tree = ast.parse(handle.read())
        for node in ast.walk(tree):
            if (isinstance(node, ast.ImportFrom) and node.module
                    and node.module.startswith("airground_formation.ros.")
                    and any(alias.name == "main" for alias in node.names)):
                called.append((os.path.basename(path), node.module.rsplit(".", 1)[1]))
    assert len(called) >= 5, called
    assert all(module in modules for _, module in called), (called, modules)


def test_the_check_fails_on_a_long_main_and_on_no_main(tmp_path):
    """The checker is not vacuous: a 61-line main is reported by its module's name, a
    60-line one is not, and a folder without any main finds none."""
    long_body = "def main():\n" + "    x = 1\n" * 60
    short_body = "def main():\n" + "    x = 1\n" * 59
    (tmp_path / "long_node.py").write_text("import os\n\n" + long_body)
    (tmp_path / "short_node.py").write_text(short_body)
    (tmp_path / "helpers.py").write_text("def helper():\n    return 1\n")
    found, long_ones = too_long(sorted(str(p) for p in tmp_path.iterdir()))
    assert [(m, n) for m, _, n in found] == [("long_node", 61), ("short_node", 60)]
    assert [m for m, _, _ in long_ones] == ["long_node"]
    assert too_long([str(tmp_path / "helpers.py")]) == ([], [])
