"""No import cycle in the library (issue 27).

The import graph of ``src/airground_formation`` has one node per module (a package is its
``__init__``) and an edge for every ``import`` / ``from ... import`` statement, at module
level or inside a function or method, parsed with ``ast`` and resolved by
:func:`test_layers.imports_of` (relative imports; ``from package import module`` is an
import of the module). The parent packages an import runs first are not edges: a package
whose ``__init__`` gathers its own submodules (``natnet``, ``cli``) is no cycle. Every cycle
fails the test, named with the import lines that close it. The finder is itself tested on
made-up modules, the cycle of issue 27 among them, so that a finder that finds nothing
fails here.
"""

import pytest

from test_layers import _modules, imports_of

INIT = ".__init__"


def node_of(module):
    """The graph's node of a module name: a package's ``__init__`` is the package."""
    return module[:-len(INIT)] if module.endswith(INIT) else module


def library_sources():
    """{module name: source} of every module of the library."""
    out = {}
    for path, module in _modules():
        with open(path, encoding="utf-8") as handle:
            out[module] = handle.read()
    return out


def import_graph(sources):
    """{node: {imported node: [line, ...]}} of ``sources`` ({module name: source}), the
    imports of modules outside ``sources`` left out."""
    graph = {node_of(m): {} for m in sources}
    for module, source in sources.items():
        edges = graph[node_of(module)]
        for line, target in imports_of(source, module):
            target = node_of(target)
            if target in graph:
                edges.setdefault(target, []).append(line)
    return graph


def cycles(graph):
    """The strongly connected components of ``graph`` that hold a cycle (two modules or
    more, or one that imports itself), each a sorted list, in sorted order (Tarjan)."""
    index, low, stack, on_stack, found = {}, {}, [], set(), []

    def visit(v):
        index[v] = low[v] = len(index)
        stack.append(v)
        on_stack.add(v)
        for w in sorted(graph[v]):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on_stack:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            component = []
            while True:
                w = stack.pop()
                on_stack.discard(w)
                component.append(w)
                if w == v:
                    break
            if len(component) > 1 or v in graph[v]:
                found.append(sorted(component))

    for v in sorted(graph):
        if v not in index:
            visit(v)
    return sorted(found)


def shortest_cycle(graph, component):
    """One shortest cycle through the first module of ``component``: [m0, m1, ..., m0]."""
    start, members = component[0], set(component)
    previous = {start: None}
    frontier = [start]
    while frontier:
        nxt = []
        for v in frontier:
            for w in sorted(graph[v]):
                if w == start:   # back along the predecessors: v, ..., start
                    path = [v]
                    while previous[path[-1]] is not None:
                        path.append(previous[path[-1]])
                    return path[::-1] + [start]
                if w in members and w not in previous:
                    previous[w] = v
                    nxt.append(w)
        frontier = nxt
    raise AssertionError("no cycle through {}".format(start))   # a component always has one


def describe(graph, component):
    """The text naming a cycle: the modules, one cycle through them, and every import line
    among them."""
    lines = ["import cycle among {}:".format(", ".join(component)),
             "  " + " -> ".join(shortest_cycle(graph, component))]
    for v in component:
        for w in sorted(graph[v]):
            if w in component:
                lines.append("  {} line {} imports {}".format(
                    v, ", ".join(str(n) for n in sorted(set(graph[v][w]))), w))
    return "\n".join(lines)


def cycle_report(graph):
    return "\n".join(describe(graph, c) for c in cycles(graph))


def test_the_library_has_no_import_cycle():
    graph = import_graph(library_sources())
    # The graph is the library's, with its edges: a parse that found nothing would pass.
    assert "airground_formation.synthesis.problem" in graph["airground_formation.synthesis.lmi"]
    assert sum(len(edges) for edges in graph.values()) > len(graph)
    assert not cycles(graph), cycle_report(graph)


# --- the finder on made-up modules (real names: imports_of resolves against the tree) ---

LMI = "airground_formation.synthesis.lmi"
INTEGRAL = "airground_formation.synthesis.integral"
GAINS = "airground_formation.synthesis.gains"
SYNTHESIS = "airground_formation.synthesis"
MODELS = "airground_formation.core.models"
CONTROL = "airground_formation.core.control"


def test_the_finder_names_the_cycle_of_issue_27():
    """lmi imported integral inside a function; integral imported lmi at the top."""
    sources = {
        LMI: "import time\n\n\ndef evaluate_gains(gains):\n    if gains:\n"
             "        from airground_formation.synthesis import integral\n"
             "        return integral.evaluate(gains)\n",
        INTEGRAL: "from airground_formation.synthesis.lmi import (GainReport,\n"
                  "    _Problem)\n",
        GAINS: "import numpy as np\n",
    }
    graph = import_graph(sources)
    assert cycles(graph) == [[INTEGRAL, LMI]]
    report = cycle_report(graph)
    assert "{} line 6 imports {}".format(LMI, INTEGRAL) in report
    assert "{} line 1 imports {}".format(INTEGRAL, LMI) in report
    assert "{} -> {} -> {}".format(INTEGRAL, LMI, INTEGRAL) in report


@pytest.mark.parametrize("statement", [
    "import airground_formation.synthesis.lmi\n",
    "import airground_formation.synthesis.lmi as lmi\n",
    "from airground_formation.synthesis.lmi import synthesize_gains\n",
    "from airground_formation.synthesis import lmi\n",
    "from . import lmi\n",
    "from .lmi import synthesize_gains\n",
    "from ..synthesis.lmi import synthesize_gains\n",
    "from ..synthesis import gains, lmi\n",
    "class A:\n    def m(self):\n        import airground_formation.synthesis.lmi\n",
    "try:\n    pass\nfinally:\n    from . import lmi\n",
])
def test_the_finder_resolves_every_form_of_import(statement):
    sources = {LMI: "from . import integral\n", INTEGRAL: statement}
    assert cycles(import_graph(sources)) == [[INTEGRAL, LMI]], statement


def test_the_finder_sees_a_package_init_and_longer_cycles():
    # synthesis/__init__ -> gains -> synthesis (the package, as 'from x import package')
    sources = {SYNTHESIS + INIT: "from . import gains\n",
               GAINS: "from airground_formation import synthesis\n"}
    assert cycles(import_graph(sources)) == [[SYNTHESIS, GAINS]]
    # models -> control -> lmi -> models, and a separate self-import
    sources = {MODELS: "from airground_formation.core import control\n",
               CONTROL: "def f():\n    from airground_formation.synthesis import lmi\n",
               LMI: "from ..core.models import unicycle_step\n",
               GAINS: "from airground_formation.synthesis import gains\n"}
    graph = import_graph(sources)
    assert cycles(graph) == [sorted([CONTROL, MODELS, LMI]), [GAINS]]
    assert "{} -> {} -> {} -> {}".format(CONTROL, LMI, MODELS, CONTROL) in cycle_report(graph)


def test_the_finder_accepts_a_graph_without_cycle():
    sources = {INTEGRAL: "from . import lmi, gains\nimport numpy\n",
               LMI: "from .gains import GainsConfig\nimport airground_formation.errors\n",
               GAINS: "from airground_formation.core import models\n", MODELS: ""}
    graph = import_graph(sources)
    assert graph[INTEGRAL] == {LMI: [1], GAINS: [1]}
    assert cycles(graph) == []
