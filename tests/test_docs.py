"""The API reference (docs/, Sphinx) builds without a warning and documents the whole API.

The build is the README's command with warnings as errors, into a temporary directory:
a broken reference, a docstring that is not valid reST or a module missing from the
pages fails here, so CI (the README's test command) fails with it.
"""

from __future__ import annotations

import ast
import html
import re
import subprocess
import sys
from pathlib import Path

import pytest

import wetgas

ROOT = Path(__file__).resolve().parents[1]
DOCS = ROOT / "docs"
PKG = Path(wetgas.__file__).parent


def page_text(path: Path) -> str:
    """The visible text of a built HTML page."""
    return html.unescape(re.sub(r"<[^>]+>", "", path.read_text()))


@pytest.fixture(scope="module")
def built(tmp_path_factory):
    out = tmp_path_factory.mktemp("docs")
    proc = subprocess.run([sys.executable, "-m", "sphinx", "-W", "--keep-going", "-q",
                           "-b", "html", "-d", str(out / "doctrees"), str(DOCS),
                           str(out / "html")], capture_output=True, text=True, cwd=ROOT)
    assert proc.returncode == 0, "the reference has warnings:\n" + proc.stderr[-6000:]
    return out / "html"


def test_the_reference_builds_with_warnings_as_errors(built):
    for page in ["index", "user-guide", "architecture", "changelog", "api/index"]:
        assert (built / f"{page}.html").is_file(), page


def test_every_command_is_in_the_reference(built):
    """Each command path of the typer app has its section (the page is written from it)."""
    from typer.main import get_command

    from wetgas.cli.main import app

    def paths(cmd, path):
        yield " ".join(path)
        for name, sub in getattr(cmd, "commands", {}).items():
            yield from paths(sub, [*path, name])

    text = page_text(built / "api" / "cli.html")
    names = list(paths(get_command(app), ["wetgas"]))
    assert {"wetgas simulate", "wetgas theory kse", "wetgas sweep gather"} <= set(names)
    missing = [name for name in names if f"{name}¶" not in text]
    assert not missing, missing
    assert "--collisions <int>" in text


def test_bars_are_text_and_literal_blocks_are_kept(built):
    """|v| in a docstring is an absolute value (conf.py escapes it), literal blocks as typed."""
    runs = page_text(built / "api" / "runs.html")
    assert '"dry" | "minimal" | "extended"' in runs  # TOML example of wetgas.runs.config
    tangent = page_text(built / "api" / "tangent.html")
    assert "ln|R_ii|" in tangent.replace(" ", "")
    for page in (built / "api").glob("*.html"):
        assert "\\|" not in page_text(page), page.name


def documented_modules() -> set[str]:
    found = set()
    for page in (DOCS / "api").glob("*.rst"):
        found |= set(re.findall(r"^\.\. automodule:: (\S+)$", page.read_text(), re.M))
    return found


def test_every_module_has_its_place_in_the_reference():
    """The pages name every module of the package (the cli's through its commands), no more."""
    modules = {".".join(p.relative_to(PKG.parent).with_suffix("").parts).removesuffix(
        ".__init__") for p in PKG.rglob("*.py")}
    wanted = {m for m in modules if not m.startswith("wetgas.cli")}
    assert documented_modules() == wanted


def public_definitions():
    """(module, name) of every public function and class of the package's public modules.

    Public: no leading underscore, in ``__all__`` where the module has one; the cli's
    functions are its commands (checked above).
    """
    for path in sorted(PKG.rglob("*.py")):
        module = ".".join(path.relative_to(PKG.parent).with_suffix("").parts).removesuffix(
            ".__init__")
        if module.startswith("wetgas.cli") or any(p.startswith("_") and p != "__init__"
                                                  for p in path.with_suffix("").parts[-2:]):
            continue
        tree = ast.parse(path.read_text())
        exported = None
        for node in tree.body:
            if isinstance(node, ast.Assign) and any(getattr(t, "id", None) == "__all__"
                                                    for t in node.targets):
                exported = {e.value for e in node.value.elts}
        for node in tree.body:
            if (isinstance(node, ast.FunctionDef | ast.ClassDef)
                    and not node.name.startswith("_")
                    and (exported is None or node.name in exported)):
                yield module, node.name


def test_every_public_function_and_class_is_described(built):
    """A public function without a docstring would be left out by autodoc: none is."""
    ids = set()
    for page in (built / "api").glob("*.html"):
        ids |= set(re.findall(r'id="(wetgas\.[\w.]+)"', page.read_text()))
    definitions = list(public_definitions())
    assert ("wetgas.sim.quick", "run_simulation") in definitions
    # a name a package re-exports is described there (wetgas.sweep.run_sweep)
    missing = [f"{m}.{n}" for m, n in definitions
               if f"{m}.{n}" not in ids and f"{m.rsplit('.', 1)[0]}.{n}" not in ids]
    assert not missing, missing
