"""Sphinx configuration: the user guide, the notebooks as pages, and the API reference from the docstrings.

``make docs`` builds it offline with warnings as errors (``-W --keep-going``): MathJax is served from the
build itself (``sphinx-mathjax-offline``), nothing is fetched at build or view time.

The notebooks (``docs/notebooks``, a link to the repository's ``notebooks/``) are committed without outputs and
are rendered as they are, not executed: executing them all takes longer than a documentation build should
(they run in ``make test``, which asserts their numbers). ``DEFIC_DOCS_EXECUTE=1`` executes them during the
build instead, with their figures, tables and 3-D views.
"""

from __future__ import annotations

import importlib
import json
import os
import pkgutil
import sys
from pathlib import Path

from docutils import nodes
from docutils.statemachine import StringList
from sphinx.util import logging
from sphinx.util.docutils import SphinxDirective
from sphinx.util.nodes import nested_parse_with_titles

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

import defic_arm  # noqa: E402 - after the path: the docs document this tree, installed or not

project = "defic_arm"
author = "the defic_arm authors"
copyright = "the defic_arm authors, BSD-3-Clause"  # noqa: A001 - Sphinx's name
release = defic_arm.__version__
version = ".".join(release.split(".")[:2])

extensions = [
    "sphinx.ext.autodoc",
    "sphinx.ext.napoleon",
    "sphinx.ext.mathjax",
    "sphinx-mathjax-offline",
    "sphinx.ext.viewcode",
    "myst_nb",
]

exclude_patterns = ["_build", "**/.ipynb_checkpoints", "Thumbs.db", ".DS_Store"]
source_suffix = {".md": "myst-nb", ".ipynb": "myst-nb", ".rst": "restructuredtext"}

# ---------------------------------------------------------------------------------------------- MyST, notebooks
myst_enable_extensions = ["dollarmath", "amsmath", "colon_fence", "deflist"]
myst_heading_anchors = 3
nb_execution_mode = "force" if os.environ.get("DEFIC_DOCS_EXECUTE") == "1" else "off"
nb_execution_timeout = 300
nb_execution_raise_on_error = True
nb_execution_in_temp = False  # they run from notebooks/, as the tests run them
nb_merge_streams = True

# ---------------------------------------------------------------------------------------------- autodoc
autodoc_default_options = {
    "members": True,
    "show-inheritance": True,
    "member-order": "bysource",
    "ignore-module-all": True,  # each object once, where it is defined (packages re-export them)
}
autodoc_typehints = "description"
autodoc_typehints_description_target = "documented_params"
autodoc_class_signature = "separated"
autodoc_mock_imports: list[str] = []
napoleon_google_docstring = True
napoleon_numpy_docstring = False
napoleon_use_rtype = False
napoleon_attr_annotations = True
add_module_names = False
python_display_short_literal_types = True

# ---------------------------------------------------------------------------------------------- HTML
html_theme = "furo"
html_title = f"defic_arm {release}"
html_static_path: list[str] = []
html_show_sourcelink = False
html_theme_options = {"navigation_with_keys": True}
suppress_warnings = ["myst.header"]

# ---------------------------------------------------------------------------------------------- the API pages
def _modules_under(package: str) -> list[str]:
    """``package`` and every module below it, private ones (``_name``) excepted, the package first."""
    found = [package]
    module = importlib.import_module(package)
    if not hasattr(module, "__path__") or module.__file__ is None:
        return found
    # the folder of its __init__.py alone: an editable install or a compiled part may add others to __path__
    for info in pkgutil.walk_packages([str(Path(module.__file__).parent)], package + "."):
        if not any(part.startswith("_") for part in info.name.split(".")):
            found.append(info.name)
    return found


class AutoModules(SphinxDirective):
    """``.. automodules:: PACKAGE``: the package and each module below it, each under a heading of its own.

    A module added to a subpackage is documented with no edit here.
    """

    required_arguments = 1

    def run(self) -> list[nodes.Node]:
        """The headings and ``automodule`` directives, parsed in place."""
        lines: list[str] = []
        for name in _modules_under(self.arguments[0]):
            head = f"``{name}``"
            lines += [head, "-" * len(head), "", f".. automodule:: {name}", ""]
        container = nodes.section()
        container.document = self.state.document
        nested_parse_with_titles(self.state, StringList(lines, source=f"automodules {self.arguments[0]}"), container)
        return list(container.children)


def _documented() -> tuple[set[str], set[str]]:
    """The modules the API pages name (``automodule``) and those below the packages they walk (``automodules``)."""
    named, walked = set(), set()
    for page in (Path(__file__).parent / "api").glob("*.rst"):
        for line in page.read_text(encoding="utf-8").splitlines():
            if line.startswith(".. automodule:: "):
                named.add(line.split()[-1])
            elif line.startswith(".. automodules:: "):
                walked.update(_modules_under(line.split()[-1]))
    return named, walked


def _check_api_reference(app: object, env: object) -> None:
    """Warn of a module that no page of the API reference documents, or of a page that names no module."""
    log = logging.getLogger(__name__)
    named, walked = _documented()
    every = set(_modules_under("defic_arm"))
    for name in sorted(every - named - walked):
        log.warning(f"module {name} is not in the API reference: add it to a page of docs/api/")
    for name in sorted(named - every):
        log.warning(f"docs/api/ documents {name}, which is not a public module of defic_arm")


# ---------------------------------------------------------------------------------------------- the notebooks
def _is_commented_markdown(lines: list[str]) -> bool:
    """A markdown cell left as a script's comments: every line starts with ``#``, and there is more than one,
    or it reads ``# # ...`` (a commented heading). One heading alone (``# Title``) is markdown as it is."""
    filled = [line for line in lines if line.strip()]
    return bool(filled) and all(line.startswith("#") for line in filled) and (
        len(filled) > 1 or filled[0].startswith("# #")
    )


def _uncomment_markdown(app: object, docname: str, source: list[str]) -> None:
    """Render a notebook's markdown cells that carry a ``# `` on every line (a conversion from a script's
    comments) as the markdown they hold, instead of one heading per line. A cell written as markdown is
    left as it is."""
    if not docname.startswith("notebooks/"):
        return
    try:
        notebook = json.loads(source[0])
    except ValueError:
        return
    changed = False
    for cell in notebook.get("cells", []):
        text = "".join(cell["source"]) if isinstance(cell.get("source"), list) else cell.get("source", "")
        lines = text.split("\n")
        if cell.get("cell_type") == "markdown" and _is_commented_markdown(lines):
            cell["source"] = "\n".join("" if line.rstrip() == "#" else line.removeprefix("# ") for line in lines)
            changed = True
    if changed:
        source[0] = json.dumps(notebook)


def setup(app: object) -> None:
    """The ``automodules`` directive, the API reference's completeness check, the notebooks' markdown."""
    app.add_directive("automodules", AutoModules)  # type: ignore[attr-defined]
    app.connect("env-check-consistency", _check_api_reference)  # type: ignore[attr-defined]
    app.connect("source-read", _uncomment_markdown)  # type: ignore[attr-defined]
