"""The manual's generated pages: the command-line reference lists every
scene and every option each command's parser accepts; the API reference's
docstring reader turns geosph's ``name : description`` parameter lines
into numpy style; the example scene the manual builds runs.  Nothing here
builds the manual."""
import argparse
import importlib.util
import json
import os
import re

import pytest

from geosph.run.scenes import list_applications

pytest.importorskip("sphinx")

EXT = os.path.join(os.path.dirname(os.path.dirname(os.path.abspath(
    __file__))), "docs", "_ext")


def _extension(name):
    spec = importlib.util.spec_from_file_location(
        "docs_ext_" + name, os.path.join(EXT, name + ".py"))
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


@pytest.fixture(scope="module")
def reference():
    """``(sections, parsers)``: the page's text per command title as the
    directive writes it, and every parser that formatted its help while
    the page was made, by its ``prog``."""
    cli = _extension("geosph_cli")
    parsers = {}
    format_help = argparse.ArgumentParser.format_help

    def recording(parser):
        parsers[parser.prog] = parser
        return format_help(parser)
    argparse.ArgumentParser.format_help = recording
    try:
        entries = cli.commands()
    finally:
        argparse.ArgumentParser.format_help = format_help
    sections = {title: "\n".join(cli.rest([entry]))
                for entry in entries for title in entry[:1]}
    return sections, parsers


def _shown(parser):
    """The option strings (and positional names) ``parser`` shows."""
    for action in parser._actions:
        if action.help == argparse.SUPPRESS:
            continue
        yield from action.option_strings or [action.metavar or action.dest]


def test_every_scene_has_a_section(reference):
    sections, _ = reference
    scenes = list(list_applications())
    assert scenes, "no scene found"
    for name in scenes:
        assert "geosph run %s" % name in sections, name
    for command in ("geosph", "geosph list", "geosph analyse",
                    "geosph export", "geosph study"):
        assert command in sections, command
    listing = sections["geosph list"]
    assert all(name in listing for name in scenes)


@pytest.mark.parametrize("command", ["run %s" % name
                                     for name in list_applications()]
                         + ["export", "study"])
def test_every_option_of_the_parser_is_on_the_page(reference, command):
    """Each option the command's parser accepts and shows in ``-h`` is in
    that command's section, as a whole option (``--k0`` is not found in
    ``--k0-start``)."""
    sections, parsers = reference
    title = "geosph " + command
    parser = parsers.get(title)
    assert parser is not None, "%s printed no argparse help" % title
    text = sections[title]
    options = list(_shown(parser))
    assert len(options) > 3, options
    missing = [o for o in options
               if not re.search(r"(?<![\w-])%s(?![\w-])" % re.escape(o),
                                text)]
    assert not missing, "%s: not on the page: %s" % (title, missing)
    if command.startswith("run "):
        # the scene's own options and the shared material options
        for option in ("--dx", "--E", "--nu", "--rho", "--phi", "--psi",
                       "--cohesion"):
            assert option in options, option


def test_parameter_lines_become_numpy_fields():
    doc = _extension("geosph_docstrings")
    lines = ["Elastoplastic SPH.", "", "Parameters", "----------",
             "soils, walls : lists of particle array names",
             "material : the soil; a scene",
             "    sets it itself", "dx : spacing [m]", "",
             "Other text : not a parameter"]
    doc.split_fields(lines)
    assert lines == ["Elastoplastic SPH.", "", "Parameters", "----------",
                     "soils, walls", "    lists of particle array names",
                     "material", "    the soil; a scene",
                     "    sets it itself", "dx", "    spacing [m]", "",
                     "Other text : not a parameter"]


def test_the_manuals_example_scene_runs(tmp_path):
    """docs/examples/cut_slope.py, the scene "Write your own scene" builds
    block by block, is a scene as it stands: listed, run, refused."""
    import subprocess
    import sys
    root = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
    env = dict(os.environ, GEOSPH_APPS=os.path.join(root, "docs",
                                                    "examples"),
               OMP_NUM_THREADS="1")
    cmd = [sys.executable, "-m", "geosph.cli"]
    r = subprocess.run(cmd + ["list"], capture_output=True, text=True,
                       env=env, cwd=root)
    assert "cut_slope" in r.stdout, r.stdout
    out = tmp_path / "run"
    r = subprocess.run(cmd + ["run", "cut_slope", "--dx", "0.2",
                              "--max-steps", "20", "-d", str(out)],
                       capture_output=True, text=True, env=env, cwd=root,
                       timeout=600)
    assert r.returncode == 0, r.stderr
    with open(out / "summary.json") as f:
        s = json.load(f)
    assert s["scene"] == "cut_slope" and s["steps"] == 20
    r = subprocess.run(cmd + ["run", "cut_slope", "--angle", "95", "-d",
                              str(tmp_path / "bad")], capture_output=True,
                       text=True, env=env, cwd=root)
    assert r.returncode == 2 and r.stderr == (
        "geosph: error: --angle 95 is invalid; valid: 0 < angle < 90 "
        "degrees\n")
