"""Sphinx configuration of the wetgas reference (README: ``sphinx-build -W --keep-going
-b html docs docs/_build/html``).

The pages are the repository's Markdown (read by myst-parser) and one reST page per layer
of the API (autodoc, numpy-style docstrings through napoleon); ``wetgas-cli`` below writes
the command-line reference from the typer app itself.  ARCHITECTURE.md says why.
"""

import re

from docutils import nodes
from docutils.statemachine import StringList
from sphinx.util.docutils import SphinxDirective
from sphinx.util.nodes import nested_parse_with_titles

import wetgas

project = "wetgas"
release = version = wetgas.__version__
author = "wetgas developers"

extensions = ["myst_parser", "sphinx.ext.autodoc", "sphinx.ext.napoleon",
              "sphinx.ext.viewcode"]
source_suffix = {".rst": "restructuredtext", ".md": "markdown"}
root_doc = "index"
exclude_patterns = ["_build"]
html_theme = "alabaster"
html_theme_options = {"description": "physics of dilute wet granular gases",
                      "page_width": "1100px", "sidebar_width": "260px"}

autodoc_default_options = {"members": True, "member-order": "bysource"}
autodoc_typehints = "description"
autodoc_typehints_description_target = "documented"
autodoc_preserve_defaults = True
napoleon_google_docstring = False
napoleon_use_rtype = False
# Attributes as a field list like Parameters ("a, b" entries kept whole): their members are
# described by autodoc already, so the section must not describe them a second time.
napoleon_custom_sections = [("Attributes", "params_style")]
myst_heading_anchors = 3
# Every reference to the package must resolve.  Classes outside it (numpy, pathlib, ...)
# have no inventory offline, and napoleon turns the free-text types of the docstrings
# ("ndarray, shape (N, D)", "{'paper', 'flux'}") into class references: those are let be.
nitpicky = True
nitpick_ignore_regex = [("py:class", r"(?!wetgas\.).*"),
                        ("py:.*", r"(numpy|scipy|concurrent|distributed|dask|xarray)\..*")]


_LITERAL = re.compile(r"(``.*?``)")


def bars_as_text(lines: list[str]) -> None:
    """Escape ``|`` outside literals, in place: |v| is an absolute value, not a substitution.

    The docstrings are physics in plain text (|v|, ln|det M|, "a" | "b") and use no reST
    substitutions; literal blocks (after ``::``), doctest lines and inline literals keep
    their bars.
    """
    block = None  # indentation of the paragraph that opened a literal block
    for k, line in enumerate(lines):
        indent = len(line) - len(line.lstrip())
        if block is not None and line.strip() and indent <= block:
            block = None
        if block is None and not line.lstrip().startswith(">>>"):
            parts = _LITERAL.split(line)
            lines[k] = "".join(p if p.startswith("``") else p.replace("|", r"\|")
                               for p in parts)
        if block is None and line.rstrip().endswith("::"):
            block = indent


def _bars(app, what, name, obj, options, lines):
    bars_as_text(lines)


def _text(s: str) -> str:
    """Plain text as reST: every punctuation character escaped."""
    return re.sub(r"([^A-Za-z0-9\s])", r"\\\1", s)


class WetgasCli(SphinxDirective):
    """Every ``wetgas`` command, subcommands included: its help and its options."""

    def run(self):
        from typer.main import get_command

        from wetgas.cli.main import app

        lines: list[str] = []

        def walk(cmd, path, ctx):
            name = " ".join(path)
            lines.extend([name, "-" * len(name), "", f".. program:: {name}", ""])
            for para in (cmd.help or "").strip().split("\n\n"):
                lines.extend([_text(" ".join(para.split())), ""])
            for param in cmd.params:
                record = param.get_help_record(ctx)
                if record is None:
                    continue
                lines.extend([f".. option:: {record[0]}", ""])
                if record[1]:
                    lines.extend(["   " + _text(" ".join(record[1].split())), ""])
            for key, child in getattr(cmd, "commands", {}).items():
                walk(child, [*path, key], child.context_class(child, info_name=key,
                                                               parent=ctx))

        root = get_command(app)
        context = root.context_class(root, info_name="wetgas")
        walk(root, ["wetgas"], context)
        node = nodes.section()
        nested_parse_with_titles(self.state, StringList(lines, "wetgas-cli"), node)
        return node.children


def setup(app):
    app.add_directive("wetgas-cli", WetgasCli)
    app.connect("autodoc-process-docstring", _bars)
    return {"parallel_read_safe": True, "parallel_write_safe": True}
