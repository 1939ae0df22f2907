"""Sphinx configuration of the geosph manual.

Build: ``python -m sphinx -W --keep-going -b html docs docs/_build/html``.
The manual runs no simulation and imports nothing of geosph: its numbers
are read from the results files each page names.
"""
import re
from pathlib import Path

project = "geosph"
author = "the geosph developers"
copyright = "the geosph developers"
# the version of the package, read from its source without importing it
_init = Path(__file__).resolve().parents[1] / "geosph" / "__init__.py"
_found = re.search(r'^__version__\s*=\s*["\']([^"\']+)["\']',
                   _init.read_text(), re.M)
release = version = _found.group(1) if _found else "unknown"

extensions = ["sphinx.ext.mathjax"]
html_theme = "furo"
html_title = "geosph %s" % release
exclude_patterns = ["_build"]
# every page says what it is about in its own title; no source links
html_show_sourcelink = False
