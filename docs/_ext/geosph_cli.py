"""The command-line reference, from the commands themselves.

The directive ``.. geosph-cli::`` writes one section per command: the
``geosph`` usage, ``geosph list``, every scene that
:func:`geosph.run.scenes.list_applications` finds (a new file in
``applications/`` appears without editing the manual), ``geosph
analyse``, ``geosph export`` and ``geosph study``.  Each section holds
what the command prints for ``-h``, captured at build time from
:func:`geosph.cli.main`, the function the ``geosph`` command calls: a
scene builds its parser and prints its help without setting anything up.
"""
import contextlib
import io
import os

from docutils import nodes
from docutils.statemachine import StringList
from sphinx.util.docutils import SphinxDirective
from sphinx.util.nodes import nested_parse_with_titles

#: the width the help is formatted to (argparse reads ``COLUMNS``)
WIDTH = 79


def help_text(argv):
    """What ``geosph ARGV`` prints (stdout and stderr), at :data:`WIDTH`
    columns."""
    from geosph.cli import main
    out = io.StringIO()
    columns = os.environ.get("COLUMNS")
    os.environ["COLUMNS"] = str(WIDTH)
    try:
        with contextlib.redirect_stdout(out), contextlib.redirect_stderr(out):
            try:
                main(list(argv))
            except SystemExit:
                pass
    finally:
        if columns is None:
            os.environ.pop("COLUMNS", None)
        else:
            os.environ["COLUMNS"] = columns
    return out.getvalue()


def commands():
    """``[(title, what it is, argv, help text)]`` of every command, in the
    order of the page."""
    from geosph.run.scenes import list_applications
    entries = [("geosph", "the command and its sub-commands", ["-h"]),
               ("geosph list", "the scenes (also ``geosph run``)", ["list"])]
    for name, description in list_applications().items():
        entries.append(("geosph run %s" % name, escape(description),
                        ["run", name, "-h"]))
    entries += [
        ("geosph analyse", "a scene's metrics and figures again from its "
         "output files", ["analyse", "-h"]),
        ("geosph export", "output files for ParaView", ["export", "-h"]),
        ("geosph study", "many runs of one scene (:doc:`studies`)",
         ["study", "-h"])]
    return [(title, what, argv, help_text(argv))
            for title, what, argv in entries]


def escape(text):
    """``text`` as plain reStructuredText (its markup characters
    escaped)."""
    for c in "\\*`_|[]":
        text = text.replace(c, "\\" + c)
    return text


def rest(entries):
    """The reStructuredText lines of the page's sections."""
    lines = []
    for title, what, argv, text in entries:
        heading = "``%s``" % title
        lines += [heading, "-" * len(heading), "",
                  "%s; ``geosph %s`` prints::" % (what, " ".join(argv)), ""]
        lines += ["    " + line if line.strip() else ""
                  for line in text.rstrip().splitlines()]
        lines.append("")
    return lines


class GeosphCli(SphinxDirective):
    """``.. geosph-cli::``: the sections of every command's help."""

    def run(self):
        from geosph.run.scenes import applications_dir, list_applications
        import geosph.cli
        # rebuilt when a scene or the command changes
        for name in list_applications():
            self.env.note_dependency(
                os.path.join(applications_dir(), name + ".py"))
        self.env.note_dependency(geosph.cli.__file__)
        source = StringList(rest(commands()), source="geosph-cli")
        holder = nodes.section()
        holder.document = self.state.document
        nested_parse_with_titles(self.state, source, holder)
        return holder.children


def setup(app):
    app.add_directive("geosph-cli", GeosphCli)
    return {"parallel_read_safe": True, "parallel_write_safe": True}
