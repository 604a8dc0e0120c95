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
