"""Imports point down the layers of ARCHITECTURE.md (lazy imports inside functions too)."""

from __future__ import annotations

import ast
from pathlib import Path

import wetgas

PKG = Path(wetgas.__file__).parent

# highest first; a module may import from its own layer or any layer below it.
# runs drives the engine and the tangent replay from a configuration to its files, so it
# sits above io; io reads and writes the sim layer's data types (state, event log).
LAYERS = ["cli", "reproduce", "figures", "sweep", "runs", "io", "analysis", "tangent", "sim",
          "theory", "models", "leaf"]
LEAVES = {"wetgas", "wetgas.errors", "wetgas._jit"}


def layer_of(module: str) -> str:
    """Layer of a dotted module name inside wetgas."""
    if module in LEAVES:
        return "leaf"
    return module.split(".")[1]


def wetgas_imports(path: Path):
    """(line, module) of every import of a wetgas module in the file."""
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
            if node.module == "wetgas" or node.module.startswith("wetgas."):
                yield node.lineno, node.module
        elif isinstance(node, ast.Import):
            for alias in node.names:
                if alias.name == "wetgas" or alias.name.startswith("wetgas."):
                    yield node.lineno, alias.name


def test_layer_of_knows_every_package_module():
    for path in PKG.rglob("*.py"):
        rel = path.relative_to(PKG.parent).with_suffix("")
        module = ".".join(rel.parts).removesuffix(".__init__")
        assert layer_of(module) in LAYERS, module


def test_imports_point_down():
    rank = {name: k for k, name in enumerate(LAYERS)}
    upward = []
    for path in sorted(PKG.rglob("*.py")):
        rel = path.relative_to(PKG.parent).with_suffix("")
        here = layer_of(".".join(rel.parts).removesuffix(".__init__"))
        for line, module in wetgas_imports(path):
            if rank[layer_of(module)] < rank[here]:
                upward.append(f"{path.relative_to(PKG)}:{line} ({here}) imports {module}")
    assert not upward, "imports pointing up the layers:\n" + "\n".join(upward)


def test_an_upward_import_is_caught(tmp_path):
    """The checker itself: a theory module importing sim is flagged."""
    bad = tmp_path / "bad.py"
    bad.write_text("def f():\n    from wetgas.sim.engine import Simulation\n")
    ((line, module),) = wetgas_imports(bad)
    assert (line, layer_of(module)) == (2, "sim")
    assert LAYERS.index("sim") < LAYERS.index("theory")


def module_name(path: Path, pkg: Path = PKG) -> str:
    """Dotted name of a file of the package in the folder ``pkg``."""
    return ".".join(path.relative_to(pkg.parent).with_suffix("").parts).removesuffix(
        ".__init__")


def import_graph(pkg: Path) -> dict[str, set[str]]:
    """module -> the package's modules it imports (lazy imports too).

    ``from a.b import c`` is an edge to the module ``a.b.c`` where that is one, else to
    ``a.b``; a module's own name is left out (``import a.b`` inside ``a.b``'s package).
    """
    files = {module_name(path, pkg): path for path in sorted(pkg.rglob("*.py"))}
    graph: dict[str, set[str]] = {}
    for here, path in files.items():
        targets = set()
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.ImportFrom) and node.level == 0 and node.module in files:
                for alias in node.names:
                    sub = f"{node.module}.{alias.name}"
                    targets.add(sub if sub in files else node.module)
            elif isinstance(node, ast.Import):
                targets |= {alias.name for alias in node.names if alias.name in files}
        graph[here] = targets - {here}
    return graph


def import_cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    """The strongly connected components with more than one module (Tarjan), sorted."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    cycles = []

    def visit(v):
        index[v] = low[v] = len(index)
        stack.append(v)
        for w in sorted(graph.get(v, ())):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in stack:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            component = []
            while True:
                w = stack.pop()
                component.append(w)
                if w == v:
                    break
            if len(component) > 1:
                cycles.append(sorted(component))

    for v in sorted(graph):
        if v not in index:
            visit(v)
    return sorted(cycles)


def test_no_import_cycles():
    """No two modules import each other, directly or round a longer circle, lazily or not.

    With the imports pointing down the layers, a cycle can only lie inside one layer.
    """
    cycles = import_cycles(import_graph(PKG))
    assert not cycles, "import cycles:\n" + "\n".join(" <-> ".join(c) for c in cycles)


def test_an_import_cycle_is_caught(tmp_path):
    """The checker itself: a lazy circle of three modules and a from-import of a module."""
    pkg = tmp_path / "wetgas"
    (pkg / "sim").mkdir(parents=True)
    for name in ("__init__", "sim/__init__", "sim/d"):
        (pkg / f"{name}.py").write_text("")
    (pkg / "sim" / "a.py").write_text("from wetgas.sim import b\n")
    (pkg / "sim" / "b.py").write_text("import wetgas.sim.d\nfrom wetgas.sim.c import f\n")
    (pkg / "sim" / "c.py").write_text("def f():\n    from wetgas.sim.a import g\n")
    graph = import_graph(pkg)
    assert graph["wetgas.sim.a"] == {"wetgas.sim.b"}
    assert graph["wetgas.sim.b"] == {"wetgas.sim.c", "wetgas.sim.d"}
    assert import_cycles(graph) == [["wetgas.sim.a", "wetgas.sim.b", "wetgas.sim.c"]]
    (pkg / "sim" / "c.py").write_text("def f():\n    pass\n")
    assert import_cycles(import_graph(pkg)) == []


def test_the_package_docstring_lists_these_layers():
    """``wetgas.__doc__`` names the layers in this file's order (it once listed old ones)."""
    chain = wetgas.__doc__.split("):", 1)[1].split(", with", 1)[0]
    assert [name.strip() for name in chain.split("->")] == LAYERS[:-1]
