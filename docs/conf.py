"""Sphinx configuration of the geosph manual.

Build: ``python -m sphinx -W --keep-going -b html docs docs/_build/html``.
The manual runs no simulation: its numbers are read from the results
files each page names.  Two pages import the package: the API reference
(autodoc reads the docstrings; importing compiles nothing) and the
command-line reference (``_ext/geosph_cli.py`` builds each scene's parser,
as ``geosph run NAME -h`` does, without running it).
"""
import re
import sys
from pathlib import Path

_root = Path(__file__).resolve().parents[1]
# this checkout's package and scenes, not an installed copy
sys.path[:0] = [str(_root), str(Path(__file__).resolve().parent / "_ext")]

project = "geosph"
author = "the geosph developers"
copyright = "the geosph developers"
# the version of the package, read from its source without importing it
_init = _root / "geosph" / "__init__.py"
_found = re.search(r'^__version__\s*=\s*["\']([^"\']+)["\']',
                   _init.read_text(), re.M)
release = version = _found.group(1) if _found else "unknown"

extensions = ["sphinx.ext.mathjax", "sphinx.ext.autodoc",
              "sphinx.ext.napoleon", "geosph_docstrings", "geosph_cli"]
# the docstrings' "Parameters / ----------" sections are numpy style, with
# geosph's "name : description" lines (_ext/geosph_docstrings.py)
napoleon_google_docstring = False
napoleon_numpy_docstring = True
autodoc_member_order = "bysource"
autodoc_default_options = {"members": True, "show-inheritance": True}
# a module's reference list (geosph.core.equations) is a bibliography: its
# entries need not be cited in the text
suppress_warnings = ["ref.citation"]
html_theme = "furo"
html_title = "geosph %s" % release
exclude_patterns = ["_build"]
# every page says what it is about in its own title; no source links
html_show_sourcelink = False
