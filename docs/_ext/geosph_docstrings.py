"""The parameter lists of geosph's docstrings, for napoleon.

geosph writes a parameter as ``name : what it is`` on one line, the
description after the colon (continued on indented lines), where numpy
style puts a type there; napoleon would show the description as the type.
Before napoleon reads a docstring, each such line of a ``Parameters``
section becomes numpy's ``name`` with the description indented below it.
"""
import re

#: the underlined heading of a numpy section
_HEADING = re.compile(r"^(\s*)([A-Z][A-Za-z ]*)\n\1-{3,}\s*$")
#: ``name : description`` (``soils, walls : ...`` names several)
_FIELD = re.compile(r"^(\s*)(\*{0,2}\w+(?:, \*{0,2}\w+)*) : (\S.*)$")


def split_fields(lines):
    """``lines`` with every ``name : description`` line of a
    ``Parameters`` section split in two (in place)."""
    out, section, indent = [], None, None
    for i, line in enumerate(lines):
        pair = "%s\n%s" % (line, lines[i + 1] if i + 1 < len(lines) else "")
        heading = _HEADING.match(pair)
        if heading:
            section, indent = heading.group(2), heading.group(1)
        field = _FIELD.match(line)
        if section == "Parameters" and field and field.group(1) == indent:
            out.append(indent + field.group(2))
            out.append(indent + "    " + field.group(3))
        else:
            out.append(line)
    lines[:] = out


def _process(app, what, name, obj, options, lines):
    split_fields(lines)


def setup(app):
    # before napoleon's own handler (priority 500)
    app.connect("autodoc-process-docstring", _process, priority=400)
    return {"parallel_read_safe": True, "parallel_write_safe": True}
