"""The docs cover what the code has, and nothing it no longer has.

Checked against the tree as it is (nothing here lists a layer, node or parameter by hand):

* README.md's layer table (the table whose first column is ``layer``: every backticked
  ``name/`` of that column) names every subpackage of src/airground_formation/ and no other;
* docs/station.md has a section ``### `name``` under ``## Nodes`` for every file of nodes/
  and no other, and one under ``## Messages`` for every msg/*.msg and no other;
* each node's section lists, in its tables whose first column is ``parameter`` (every
  backticked name of that column counts), exactly the private parameters the node reads;
  the stub's section lists, in its table whose first column is ``option``, exactly the
  options of ``python -m airground_formation stub``;
* docs/station.md's section ``### `<file>.launch``` under ``## Launch files`` lists, in its
  table whose first column is ``argument``, exactly the arguments of launch/<file>.launch
  (those a user may set: with a default or none, not the computed ``value=`` ones);
* every ``python -m airground_formation`` command shown in a code block of README.md or
  docs/*.md parses with the package's own parser, every ``make`` target shown exists, and
  every script a shown command runs (``python bench/...``, ``bash scripts/...``) exists.
  (The ROS tools' commands are run by test/integration/test_readme_commands.py.)

The parameters are read from src/airground_formation/ros/ with ``ast``, not imported:

* a *reader* is a function that passes one of its own arguments on as a parameter name:
  ``rospy.get_param("~" + name, ...)``, or a call of another reader with that argument in
  the reader's name position (``params.param``, ``number``, ``port``, ``choice`` ... of
  params.py: whatever the module is called after a split, found by what the code does);
* a node reads the literal names it passes to a reader (``params.number("v_max", ...)``,
  ``rospy.get_param("~name")``), including names a loop takes from a literal tuple
  (``for key, default in (("server", ...), ...)``), and everything the functions and
  classes of the ROS layer it calls or refers to read (``params.pose_limits()``,
  ``params.scenario_and_gains()``, ``params.natnet_client(...)``), from the ``main`` its
  nodes/ file runs. A global ``rospy.get_param("/name")`` is not a node parameter.
  A first argument that is not a parameter name (``params.fatal("node", ...)``,
  ``params.step_reporter("drone")``) is not taken for one, since those functions pass it
  to no reader. A name the checker cannot work out is reported, not skipped.

The checker itself is tested on small synthetic trees: dropping each kind of item from
the docs, or documenting one the code does not have, makes it report exactly that.
"""

import ast
import os
import re
import shlex
import xml.etree.ElementTree as ET

import pytest

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
ROS_PACKAGE = "airground_formation.ros"


# ----------------------------------------------------------------------------------------
# Markdown: headings, tables, code blocks

def _lines_outside_code(text):
    """(line, in_code) for each line; fences themselves count as code."""
    fence = False
    for line in text.splitlines():
        if line.lstrip().startswith("```"):
            yield line, True
            fence = not fence
            continue
        yield line, fence


def sections(text, level):
    """{title: body} of the headings of ``level`` (2: '##', 3: '###') outside code blocks;
    a body runs to the next heading of that level or higher."""
    out, title, body = {}, None, []
    mark = "#" * level + " "
    for line, code in _lines_outside_code(text):
        heading = re.match(r"^(#{1,6}) ", line) if not code else None
        if heading and len(heading.group(1)) <= level:
            if title is not None:
                out[title] = "\n".join(body)
            title, body = (line[len(mark):].strip(), []) if line.startswith(mark) else (None, [])
            continue
        if title is not None:
            body.append(line)
    if title is not None:
        out[title] = "\n".join(body)
    return out


def named_sections(text, parent):
    """{name: body} of the '### `name` ...' sections under the '## <parent>' section."""
    block = sections(text, 2).get(parent)
    if block is None:
        return None
    out = {}
    for title, body in sections(block, 3).items():
        found = re.match(r"^`([^`]+)`", title)
        if found:
            out[found.group(1)] = body
    return out


def _cells(row):
    row = row.strip()
    if row.startswith("|"):
        row = row[1:]
    if row.endswith("|") and not row.endswith("\\|"):
        row = row[:-1]
    return [c.strip() for c in re.split(r"(?<!\\)\|", row)]


def tables(text):
    """[(header cells, [row cells, ...]), ...] of the pipe tables outside code blocks."""
    out, current = [], []
    for line, code in list(_lines_outside_code(text)) + [("", False)]:
        if not code and line.strip().startswith("|"):
            current.append(_cells(line))
            continue
        if len(current) >= 2 and all(re.match(r"^:?-+:?$", c) for c in current[1] if c):
            out.append((current[0], current[2:]))
        current = []
    return out


NAME = re.compile(r"^~?([A-Za-z_][A-Za-z0-9_]*)$")


def first_column_names(text, header, pattern=NAME):
    """Every backticked name in the first column of the tables whose first header cell is
    ``header`` (case-insensitive)."""
    names = set()
    for head, rows in tables(text):
        if head and head[0].strip().lower() == header:
            for row in rows:
                for token in re.findall(r"`([^`]+)`", row[0]):
                    found = pattern.match(token.strip())
                    if found:
                        names.add(found.group(1))
    return names


def code_blocks(text):
    return re.findall(r"^[ \t]*```[a-z]*\n(.*?)^[ \t]*```", text, flags=re.S | re.M)


def shell_lines(text):
    """The lines of the code blocks, continuation lines joined, a '$ ' prompt and a trailing
    comment dropped, leading VAR=value assignments dropped."""
    out = []
    for block in code_blocks(text):
        joined = re.sub(r"[ \t]*\\\n\s*", " ", block)
        for line in joined.splitlines():
            line = line.strip()
            if line.startswith("$ "):
                line = line[2:]
            line = line.split(" #", 1)[0].strip()
            while re.match(r"^[A-Z_][A-Z0-9_]*=\S*\s", line):
                line = line.split(None, 1)[1]
            if line:
                out.append(line)
    return out


# ----------------------------------------------------------------------------------------
# What the code has

def layers(pkg_dir):
    return {name for name in os.listdir(pkg_dir)
            if os.path.isfile(os.path.join(pkg_dir, name, "__init__.py"))}


def node_files(nodes_dir):
    return {name for name in os.listdir(nodes_dir)
            if os.path.isfile(os.path.join(nodes_dir, name)) and not name.startswith(".")
            and not name.endswith((".pyc", "~"))}


def messages(msg_dir):
    return {name[:-4] for name in os.listdir(msg_dir) if name.endswith(".msg")}


def launch_arguments(path):
    """The arguments of a launch file a user may set (``default=`` or none, not ``value=``)."""
    root = ET.parse(path).getroot()
    return {arg.get("name") for arg in root.iter("arg") if arg.get("value") is None}


class _Module:
    def __init__(self, key, tree, is_init):
        self.key, self.tree = key, tree
        # the package relative imports start from (a list of names inside the ROS layer)
        parts = key.split(".") if key else []
        self.package = parts if is_init else parts[:-1]
        self.defs = {n.name: n for n in tree.body
                     if isinstance(n, (ast.FunctionDef, ast.AsyncFunctionDef, ast.ClassDef))}
        self.modules = {}   # local name -> module key
        self.names = {}     # local name -> (module key, name)


class RosParameters:
    """The private parameters each function and class of the ROS layer reads (module
    docstring). ``ros_dir``: src/airground_formation/ros (any depth of subpackages)."""

    def __init__(self, ros_dir):
        self.modules = {}
        for base, _, files in os.walk(ros_dir):
            for name in sorted(files):
                if not name.endswith(".py"):
                    continue
                rel = os.path.relpath(os.path.join(base, name), ros_dir)[:-3]
                parts = rel.split(os.sep)
                is_init = parts[-1] == "__init__"
                key = ".".join(parts[:-1] if is_init else parts)
                with open(os.path.join(base, name), encoding="utf-8") as handle:
                    self.modules[key] = _Module(key, ast.parse(handle.read()), is_init)
        for module in self.modules.values():
            self._imports(module)
        self.problems = []
        self.readers = self._find_readers()
        self._memo = {}

    # -- imports and names
    def _ros_key(self, dotted):
        """The module key of a dotted name inside the ROS layer, or None."""
        if dotted == ROS_PACKAGE:
            return ""
        if dotted.startswith(ROS_PACKAGE + "."):
            return dotted[len(ROS_PACKAGE) + 1:]
        return None

    def _imports(self, module):
        package = module.package
        for node in ast.walk(module.tree):
            if isinstance(node, ast.Import):
                for alias in node.names:
                    key = self._ros_key(alias.name)
                    if key is not None and alias.asname and key in self.modules:
                        module.modules[alias.asname] = key
            elif isinstance(node, ast.ImportFrom):
                if node.level:
                    if node.level - 1 > len(package):
                        continue   # above the ROS layer
                    parts = package[:len(package) - (node.level - 1)]
                    base = ".".join(parts + ([node.module] if node.module else []))
                else:
                    base = self._ros_key(node.module or "")
                if base is None:
                    continue
                for alias in node.names:
                    local = alias.asname or alias.name
                    sub = "{}.{}".format(base, alias.name) if base else alias.name
                    if sub in self.modules:
                        module.modules[local] = sub
                    elif base in self.modules:
                        module.names[local] = (base, alias.name)

    def resolve(self, module_key, name, depth=0):
        """(module key, top-level name) that ``name`` means in ``module_key``, or None."""
        module = self.modules.get(module_key)
        if module is None or depth > 10:
            return None
        if name in module.defs:
            return (module_key, name)
        if name in module.names:
            return self.resolve(*module.names[name], depth=depth + 1)
        return None

    def _target(self, module, expr):
        """What a Name or ``alias.attr`` refers to in the ROS layer, or None."""
        if isinstance(expr, ast.Name):
            return self.resolve(module.key, expr.id)
        if isinstance(expr, ast.Attribute) and isinstance(expr.value, ast.Name) and \
                expr.value.id in module.modules:
            return self.resolve(module.modules[expr.value.id], expr.attr)
        return None

    @staticmethod
    def _arguments(node):
        if isinstance(node, ast.ClassDef):
            return []
        return [a.arg for a in node.args.args]

    @staticmethod
    def _is_get_param(call):
        func = call.func
        return (isinstance(func, ast.Attribute) and func.attr == "get_param" and
                isinstance(func.value, ast.Name) and func.value.id == "rospy")

    @staticmethod
    def _tilde_argument(expr):
        """The Name ``x`` of ``"~" + x`` or ``"~{}".format(x)``, else None."""
        if isinstance(expr, ast.BinOp) and isinstance(expr.op, ast.Add) and \
                isinstance(expr.left, ast.Constant) and expr.left.value == "~" and \
                isinstance(expr.right, ast.Name):
            return expr.right.id
        if isinstance(expr, ast.Call) and isinstance(expr.func, ast.Attribute) and \
                expr.func.attr == "format" and isinstance(expr.func.value, ast.Constant) and \
                expr.func.value.value == "~{}" and len(expr.args) == 1 and \
                isinstance(expr.args[0], ast.Name):
            return expr.args[0].id
        return None

    def _name_argument(self, call, reader):
        """The expression a call passes in the reader's name position, or None."""
        index, name = reader
        if index < len(call.args):
            return call.args[index]
        for keyword in call.keywords:
            if keyword.arg == name:
                return keyword.value
        return None

    def _find_readers(self):
        """{(module, function): (argument index, argument name)} of the readers."""
        readers = {}
        changed = True
        while changed:
            changed = False
            for module in self.modules.values():
                for name, node in module.defs.items():
                    key = (module.key, name)
                    arguments = self._arguments(node)
                    if key in readers or not arguments:
                        continue
                    for call in ast.walk(node):
                        if not isinstance(call, ast.Call):
                            continue
                        passed = None
                        if self._is_get_param(call) and call.args:
                            passed = self._tilde_argument(call.args[0])
                        else:
                            target = self._target(module, call.func)
                            if target in readers:
                                expr = self._name_argument(call, readers[target])
                                if isinstance(expr, ast.Name):
                                    passed = expr.id
                        if passed in arguments:
                            readers[key] = (arguments.index(passed), passed)
                            changed = True
                            break
        return readers

    # -- reads
    @staticmethod
    def _loop_values(node):
        """{variable: {strings}} of the for loops over literal tuples or lists in ``node``."""
        values = {}
        for loop in ast.walk(node):
            if not isinstance(loop, ast.For) or not isinstance(loop.iter, (ast.Tuple, ast.List)):
                continue
            for element in loop.iter.elts:
                if isinstance(loop.target, ast.Name) and isinstance(element, ast.Constant):
                    values.setdefault(loop.target.id, set()).add(element.value)
                elif isinstance(loop.target, ast.Tuple) and isinstance(element, ast.Tuple):
                    for target, value in zip(loop.target.elts, element.elts):
                        if isinstance(target, ast.Name) and isinstance(value, ast.Constant):
                            values.setdefault(target.id, set()).add(value.value)
        return values

    def _own_reads(self, module, key, node):
        """(the literal parameter names ``node`` reads, the ROS-layer functions it refers to)."""
        names, refers = set(), set()
        loops = self._loop_values(node)
        own_arguments = self._arguments(node)
        where = "ros/{}.py:{}".format(module.key.replace(".", "/") or "__init__", "{}")
        for item in ast.walk(node):
            if isinstance(item, (ast.Name, ast.Attribute)):
                target = self._target(module, item)
                if target is not None and target != key:
                    refers.add(target)
            if not isinstance(item, ast.Call):
                continue
            if self._is_get_param(item) and item.args:
                first = item.args[0]
                if isinstance(first, ast.Constant) and isinstance(first.value, str):
                    if first.value.startswith("~"):
                        names.add(first.value[1:])
                elif self._tilde_argument(first) not in own_arguments:
                    self.problems.append("{}: rospy.get_param of a name the checker cannot "
                                         "read".format(where.format(item.lineno)))
                continue
            target = self._target(module, item.func)
            if target not in self.readers:
                continue
            expr = self._name_argument(item, self.readers[target])
            if isinstance(expr, ast.Constant) and isinstance(expr.value, str):
                names.add(expr.value)
            elif isinstance(expr, ast.Name) and expr.id in loops:
                names |= {v for v in loops[expr.id] if isinstance(v, str)}
            elif isinstance(expr, ast.Name) and key in self.readers and \
                    expr.id == self.readers[key][1]:
                pass   # a reader passing its own name argument on
            else:
                self.problems.append("{}: a parameter name the checker cannot read ({}(...))"
                                     .format(where.format(item.lineno), target[1]))
        return names, refers

    def reads(self, key, seen=None):
        """Every private parameter the function or class ``key`` reads, itself or through
        what it calls or refers to."""
        if key in self._memo:
            return self._memo[key]
        seen = set() if seen is None else seen
        if key in seen:
            return set()
        seen.add(key)
        module = self.modules[key[0]]
        names, refers = self._own_reads(module, key, module.defs[key[1]])
        for other in refers:
            names |= self.reads(other, seen)
        self._memo[key] = names
        return names

    def entry_points(self, script_source):
        """The ROS-layer functions a nodes/ script calls (none: not a ROS node)."""
        tree = ast.parse(script_source)
        local_names, local_modules = {}, {}
        for node in ast.walk(tree):
            if isinstance(node, ast.ImportFrom) and not node.level:
                base = self._ros_key(node.module or "")
                if base is None:
                    continue
                for alias in node.names:
                    sub = "{}.{}".format(base, alias.name) if base else alias.name
                    if sub in self.modules:
                        local_modules[alias.asname or alias.name] = sub
                    else:
                        local_names[alias.asname or alias.name] = (base, alias.name)
        found = set()
        for call in ast.walk(tree):
            if not isinstance(call, ast.Call):
                continue
            func = call.func
            if isinstance(func, ast.Name) and func.id in local_names:
                target = self.resolve(*local_names[func.id])
            elif isinstance(func, ast.Attribute) and isinstance(func.value, ast.Name) and \
                    func.value.id in local_modules:
                target = self.resolve(local_modules[func.value.id], func.attr)
            else:
                continue
            if target is not None:
                found.add(target)
        return found


def node_parameters(root):
    """({node: set of parameters, or None for a node that is not a ROS node}, problems)."""
    index = RosParameters(os.path.join(root, "src", "airground_formation", "ros"))
    out = {}
    for node in sorted(node_files(os.path.join(root, "nodes"))):
        with open(os.path.join(root, "nodes", node), encoding="utf-8") as handle:
            entries = index.entry_points(handle.read())
        out[node] = None
        for entry in entries:
            out[node] = (out[node] or set()) | index.reads(entry)
    return out, index.problems


def stub_options():
    """The long options of 'python -m airground_formation stub' (--help left out)."""
    import argparse
    from airground_formation.cli import build_parser
    parser = build_parser()
    sub = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    return {s for action in sub.choices["stub"]._actions for s in action.option_strings
            if s.startswith("--") and s != "--help"}


# ----------------------------------------------------------------------------------------
# The comparison

def _compare(what, documented, actual, where):
    out = []
    for name in sorted(actual - documented):
        out.append("{}: {} {!r} is not documented".format(where, what, name))
    for name in sorted(documented - actual):
        out.append("{}: documents {} {!r}, which does not exist".format(where, what, name))
    return out


def problems(root, options=None):
    """Everything README.md and docs/station.md leave out or have too much of, as lines of
    text (empty: complete). ``options``: the stub's options to hold its table against
    (None: not checked)."""
    out = []
    with open(os.path.join(root, "README.md"), encoding="utf-8") as handle:
        readme = handle.read()
    layer_names = first_column_names(readme, "layer", re.compile(r"^([a-z_][a-z0-9_]*)/$"))
    if not layer_names:
        out.append("README.md: no layer table (a table whose first column is 'layer')")
    out += _compare("layer", layer_names, layers(os.path.join(root, "src", "airground_formation")),
                    "README.md layer table")

    station_path = os.path.join(root, "docs", "station.md")
    with open(station_path, encoding="utf-8") as handle:
        station = handle.read()
    nodes = named_sections(station, "Nodes")
    if nodes is None:
        return out + ["docs/station.md: no '## Nodes' section"]
    out += _compare("node", set(nodes), node_files(os.path.join(root, "nodes")),
                    "docs/station.md, Nodes")
    msgs = named_sections(station, "Messages")
    if msgs is None:
        out.append("docs/station.md: no '## Messages' section")
    else:
        out += _compare("message", set(msgs), messages(os.path.join(root, "msg")),
                        "docs/station.md, Messages")

    params, unreadable = node_parameters(root)
    out += unreadable
    for node, actual in sorted(params.items()):
        body = nodes.get(node)
        if body is None:
            continue
        documented = first_column_names(body, "parameter")
        where = "docs/station.md, node {}".format(node)
        if actual is None:   # not a ROS node: the stub, whose options are its parameters
            out += _compare("parameter", documented, set(), where)
            if options is not None:
                shown = first_column_names(body, "option", re.compile(r"^(--[a-z0-9-]+)"))
                out += _compare("option", shown, set(options), where)
        else:
            out += _compare("parameter", documented, actual, where)

    launch_dir = os.path.join(root, "launch")
    if os.path.isdir(launch_dir):
        launches = named_sections(station, "Launch files") or {}
        for name in sorted(n for n in os.listdir(launch_dir) if n.endswith(".launch")):
            where = "docs/station.md, Launch files, {}".format(name)
            if name not in launches:
                out.append("{}: no section".format(where))
                continue
            out += _compare("argument", first_column_names(launches[name], "argument"),
                            launch_arguments(os.path.join(launch_dir, name)), where)
    return out


# ----------------------------------------------------------------------------------------
# The tree as it is

def test_the_docs_cover_the_tree_and_no_more():
    found = problems(ROOT, stub_options())
    assert not found, "\n".join(found)


def test_the_checker_sees_the_real_nodes_parameters():
    """A checker that finds nothing would pass the test above: it finds the parameters a
    node reads directly, through params' helpers, and through a loop over a literal tuple."""
    params, unreadable = node_parameters(ROOT)
    assert not unreadable, unreadable
    assert params["stub"] is None
    assert {"v_max", "role", "guard", "scenario", "gains", "arena_min", "stale_timeout",
            "trigger", "publish_steps", "start_barrier"} <= params["ground_controller"]
    assert {"server", "multicast_group", "local_address", "command_port", "up_axis",
            "bodies", "bodies_map"} <= params["mocap_relay"]
    assert "drone" not in params["drone_controller"]          # step_reporter("drone")
    assert "teleop_joy" not in params["teleop_joy"]           # fatal("teleop_joy", ...)


def _doc_files():
    docs = os.path.join(ROOT, "docs")
    return ["README.md"] + sorted(os.path.join("docs", n) for n in os.listdir(docs)
                                  if n.endswith(".md"))


def _shell_words(line):
    """The words of a shown command up to the first shell operator."""
    try:
        words = shlex.split(line)
    except ValueError:
        return []
    for i, word in enumerate(words):
        if word in ("&", "&&", "|", "||", ";") or word.startswith((">", "2>", "<")):
            return words[:i]
    return words


def shown_commands():
    """(file, line) of each command shown in a code block of README.md and docs/*.md."""
    out = []
    for name in _doc_files():
        with open(os.path.join(ROOT, name), encoding="utf-8") as handle:
            out += [(name, line) for line in shell_lines(handle.read())]
    return out


def _is_cli(words):
    return len(words) >= 3 and os.path.basename(words[0]).startswith("python") and \
        words[1] == "-m" and words[2] == "airground_formation"


CLI_LINES = [(f, line) for f, line in shown_commands() if _is_cli(_shell_words(line))
             and not re.search(r"[<\[|{]|\.\.\.|NAME|FILE", line)]


def test_the_docs_show_cli_commands():
    files = {f for f, _ in CLI_LINES}
    assert "README.md" in files and "docs/study.md" in files, CLI_LINES


@pytest.mark.parametrize("where,line", CLI_LINES)
def test_a_shown_cli_command_parses(where, line, capsys):
    from airground_formation.cli import build_parser
    words = _shell_words(line)
    try:
        build_parser().parse_args(words[3:])
    except SystemExit as exc:   # --help exits 0; a bad option 2
        assert exc.code == 0, "{}: {}\n{}".format(where, line, capsys.readouterr().err)


def _make_targets():
    with open(os.path.join(ROOT, "Makefile"), encoding="utf-8") as handle:
        return set(re.findall(r"^([A-Za-z][A-Za-z0-9_-]*):", handle.read(), flags=re.M))


def test_shown_make_targets_and_scripts_exist():
    targets, missing, seen = _make_targets(), [], 0
    for where, line in shown_commands():
        words = _shell_words(line)
        if words[:1] == ["make"] and re.match(r"^make( [A-Za-z0-9_=./-]+)*$", " ".join(words)):
            seen += 1
            for word in words[1:]:
                if "=" not in word and not word.startswith("-") and word not in targets:
                    missing.append("{}: {} (no make target {})".format(where, line, word))
        elif len(words) >= 2 and (os.path.basename(words[0]).startswith("python") or
                                  words[0] in ("bash", "sh")) and \
                words[1].startswith(("bench/", "scripts/")):
            seen += 1
            if not os.path.isfile(os.path.join(ROOT, words[1])):
                missing.append("{}: {} (no file {})".format(where, line, words[1]))
    assert seen and not missing, "\n".join(missing)


# ----------------------------------------------------------------------------------------
# The checker on synthetic trees

PARAMS_PY = '''
import rospy

def param(name, default):
    return rospy.get_param("~" + name, default)

def number(name, default, positive=False):
    return float(param(name, default))

def fatal(what, exc):
    raise SystemExit(2)

def reporter(body):
    if not param("publish_steps", False):
        return None
    return body

def limits():
    return number("arena", 1.0), rospy.get_param("/global_flag", True)

def client():
    for key, default in (("server", "x"), ("group", "y")):
        param(key, default)
'''

NODE_PY = '''
import rospy
from airground_formation.ros import params

def main():
    params.fatal("not_a_parameter", None)
    params.number("speed", 1.0, positive=True)
    params.limits()
    params.reporter("drone")
    rospy.get_param("~direct", 0)
    rospy.get_param("/global", 0)
    helper()

def helper():
    params.client()
'''

README = '''# x

| layer | role |
|---|---|
| `core/` | the core |
| `ros/` | the nodes |
'''

STATION = '''# Station

## Nodes

### `foo`

| parameter | default | meaning |
|---|---|---|
| `speed` | 1.0 | m/s |
| `arena` | 1.0 | m |
| `server`, `group` | | NatNet |
| `direct` | 0 | |
| `publish_steps` | false | |

### `stub`

Not a ROS node.

## Messages

### `A`

### `B`
'''


def _tree(tmp_path, readme=README, station=STATION, params_py=PARAMS_PY, node_py=NODE_PY,
          extra=None):
    files = {
        "src/airground_formation/__init__.py": "",
        "src/airground_formation/core/__init__.py": "",
        "src/airground_formation/ros/__init__.py": "",
        "src/airground_formation/ros/params.py": params_py,
        "src/airground_formation/ros/foo.py": node_py,
        "nodes/foo": "from airground_formation.ros.foo import main\nif __name__ == '__main__':\n"
                     "    main()\n",
        "nodes/stub": "import sys\nfrom airground_formation.cli import main\n"
                      "sys.exit(main(['stub']))\n",
        "msg/A.msg": "float64 a\n",
        "msg/B.msg": "float64 b\n",
        "README.md": readme,
        "docs/station.md": station,
    }
    files.update(extra or {})
    for rel, text in files.items():
        path = tmp_path / rel
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(text)
    return str(tmp_path)


def test_the_checker_passes_a_complete_synthetic_tree(tmp_path):
    assert problems(_tree(tmp_path)) == []
    params, _ = node_parameters(str(tmp_path))
    assert params == {"foo": {"speed", "arena", "server", "group", "direct", "publish_steps"},
                      "stub": None}


@pytest.mark.parametrize("change,expected", [
    (("readme", "| `ros/` | the nodes |\n", ""), "layer 'ros' is not documented"),
    (("readme", "| `ros/` |", "| `ros/`, `gone/` |"), "documents layer 'gone'"),
    (("station", "### `foo`\n", "### foo, untagged\n"), "node 'foo' is not documented"),
    (("station", "### `stub`\n", "### `stub`\n\n### `gone`\n"), "documents node 'gone'"),
    (("station", "### `B`\n", ""), "message 'B' is not documented"),
    (("station", "### `B`\n", "### `B`\n\n### `C`\n"), "documents message 'C'"),
    (("station", "| `speed` | 1.0 | m/s |\n", ""), "parameter 'speed' is not documented"),
    (("station", "| `arena` | 1.0 | m |\n", ""), "parameter 'arena' is not documented"),
    (("station", "`server`, `group`", "`server`"), "parameter 'group' is not documented"),
    (("station", "| `direct` | 0 | |\n", ""), "parameter 'direct' is not documented"),
    (("station", "| `publish_steps` | false | |\n", ""),
     "parameter 'publish_steps' is not documented"),
    (("station", "| `direct` |", "| `direct`, `gone` |"), "documents parameter 'gone'"),
    (("station", "Not a ROS node.\n", "| parameter |\n|---|\n| `x` |\n"),
     "documents parameter 'x'"),
])
def test_the_checker_reports_each_dropped_or_extra_item(tmp_path, change, expected):
    which, old, new = change
    texts = {"readme": README, "station": STATION}
    assert old in texts[which]
    texts[which] = texts[which].replace(old, new, 1)
    found = problems(_tree(tmp_path, readme=texts["readme"], station=texts["station"]))
    assert len(found) == 1 and expected in found[0], found


def test_the_checker_reports_a_name_it_cannot_read(tmp_path):
    node_py = NODE_PY.replace('params.number("speed", 1.0, positive=True)',
                              'params.number(NAMES[0], 1.0)')
    found = problems(_tree(tmp_path, node_py=node_py))
    assert any("cannot read" in p and "number" in p for p in found), found


def test_the_checker_follows_a_split_and_reexported_helper_module(tmp_path):
    """params.py split into parameters.py (the readers) and wiring.py (helpers), re-exported
    from params.py, and a node importing the new modules by other names: the same reads."""
    parameters = PARAMS_PY.split("def reporter")[0]
    wiring = ("import rospy\nfrom airground_formation.ros.parameters import param, number\n"
              "\ndef reporter" + PARAMS_PY.split("def reporter")[1])
    params_py = ("from airground_formation.ros.parameters import param, number, fatal\n"
                 "from airground_formation.ros.wiring import reporter, limits, client\n")
    node_py = NODE_PY.replace("from airground_formation.ros import params",
                              "from airground_formation.ros import params\n"
                              "from airground_formation.ros import wiring as w\n"
                              "from . import parameters as p").replace(
        "params.limits()", "w.limits()").replace("params.number(", "p.number(")
    root = _tree(tmp_path, params_py=params_py, node_py=node_py,
                 extra={"src/airground_formation/ros/parameters.py": parameters,
                        "src/airground_formation/ros/wiring.py": wiring})
    assert problems(root) == []


def test_the_checker_reads_a_class_the_node_uses(tmp_path):
    node_py = NODE_PY + '''

class Loop:
    def __init__(self):
        self.trigger = params.param("trigger", "timer")
'''
    node_py = node_py.replace("    helper()\n", "    helper()\n    Loop()\n")
    found = problems(_tree(tmp_path, node_py=node_py))
    assert len(found) == 1 and "parameter 'trigger' is not documented" in found[0], found


def test_the_checker_reads_launch_arguments_and_stub_options(tmp_path):
    launch = ('<launch>\n  <arg name="scenario" default="x"/>\n  <arg name="bag"/>\n'
              '  <arg name="computed" value="y"/>\n</launch>\n')
    station = STATION.replace("Not a ROS node.\n", "| option | meaning |\n|---|---|\n"
                              "| `--scenario NAME` | |\n| `--rate R` | |\n") + (
        "\n## Launch files\n\n### `sim.launch`\n\n| argument | default |\n|---|---|\n"
        "| `scenario` | x |\n| `bag` | |\n")
    root = _tree(tmp_path, station=station, extra={"launch/sim.launch": launch})
    assert problems(root, options={"--scenario", "--rate"}) == []
    found = problems(root, options={"--scenario", "--rate", "--seed"})
    assert len(found) == 1 and "option '--seed' is not documented" in found[0], found
    found = problems(_tree(tmp_path, station=station.replace("| `bag` | |\n", ""),
                           extra={"launch/sim.launch": launch}), options={"--scenario", "--rate"})
    assert len(found) == 1 and "argument 'bag' is not documented" in found[0], found


def test_markdown_helpers_skip_code_blocks_and_escaped_pipes():
    text = ("## Nodes\n\n```\n### `fake`\n| parameter |\n|---|\n| `no` |\n```\n\n### `real`\n\n"
            "| parameter | meaning |\n|---|---|\n| `a`, `b` | `NAME\\|FILE` |\n")
    nodes = named_sections(text, "Nodes")
    assert set(nodes) == {"real"}
    assert first_column_names(nodes["real"], "parameter") == {"a", "b"}
    assert tables(nodes["real"])[0][1] == [["`a`, `b`", "`NAME\\|FILE`"]]
    assert shell_lines("```bash\nX=1 Y=2 make run   # c\n$ python -m a \\\n  --b\n```\n") == [
        "make run", "python -m a --b"]
