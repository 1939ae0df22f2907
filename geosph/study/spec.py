"""Reading and checking a study file.

A study file is TOML::

    scene = "geostatic_column"          # a scene name, or a path to a .py
    kind = "convergence"                # or "sweep" (the default)
    collect = ["checks.lateral_ratio.measured"]   # dotted summary keys
    exclude = [{dx = 0.125, group = "cohesive"}]  # left out of the product
    presets = {fast = 1.0, balanced = 0.5}  # convergence: the cheapest case
                                        # inside each fraction of tolerance

    [fixed]                             # options every case gets
    height = 2.0

    [vary]                              # the cases: the product of these
    dx = [0.5, 0.25, 0.125]             # an option and its values
    [vary.group.cohesive]               # or named sets of options varied
    cohesion = 100e3                    # together (an axis "group" whose
    psi = 0.0                           # values are "cohesive", ...)

Everything is checked here, before any case runs: the keys, the scene,
every option against the scene's own parser (the one ``geosph run SCENE
-h`` shows), each case's values against that parser's types and choices.
A problem is a :class:`StudyError` whose text is one line naming it.

Why one long module: the study file's schema, its cases and every check
of them against the scene's own parser live together, so that a study is
refused in one place before any case runs.
"""
import argparse
import contextlib
import difflib
import importlib.util
import io
import itertools
import math
import os
import re
import sys
import tempfile
import tomllib

__all__ = ["StudyError", "Study", "Case", "load", "scene_parser",
           "check_in_scene",
           "lookup", "MISSING", "TOP_KEYS", "KINDS"]

#: the keys a study file may have at its top level
TOP_KEYS = ("scene", "kind", "description", "fixed", "vary", "collect",
            "reference", "tolerance", "cost", "threads", "plot",
            "exclude", "presets")
KINDS = ("sweep", "convergence")
#: what a case's cost may be measured in (a column of the table)
COSTS = ("wall_time_s", "particle_steps")
#: options the study sets itself for every case
RESERVED = ("-d", "--directory", "--resume", "--overwrite", "--restart-file",
            "-o", "--fname", "--openmp")
#: the keys of ``plot`` (sweep figures)
PLOT_KEYS = ("x", "panels")


class StudyError(ValueError):
    """A study file that cannot run; the text is one line."""


class _Missing:
    def __repr__(self):
        return "MISSING"


#: what :func:`lookup` gives for a key a summary does not have
MISSING = _Missing()


def lookup(data, dotted):
    """``data["a"]["b"]`` for ``"a.b"`` (an integer part indexes a list,
    ``-1`` the last element); :data:`MISSING` where a part is absent."""
    node = data
    for part in dotted.split("."):
        if isinstance(node, dict) and part in node:
            node = node[part]
        elif isinstance(node, list) and re.fullmatch(r"-?\d+", part) and \
                -len(node) <= int(part) < len(node):
            node = node[int(part)]
        else:
            return MISSING
    return node


class Case:
    """One run of the study: its folder name, the value of each varied
    axis (``labels``), every option it is given and its command line."""

    def __init__(self, name, labels, options, argv):
        self.name = name
        self.labels = labels
        self.options = options
        self.argv = argv

    def __repr__(self):
        return "Case(%r)" % self.name

    def value(self, key):
        """An axis label or an option value of this case (``None``: not
        set)."""
        if key in self.labels:
            return self.labels[key]
        return self.options.get(key)


class Study:
    """A checked study file (see the module docstring)."""

    def __init__(self, path, data):
        self.path = path
        self.data = data
        self.kind = "sweep"
        self.description = ""
        self.collect = []
        self.reference = None
        self.tolerance = {}
        self.cost = "wall_time_s"
        self.threads = 1
        self.plot = {}
        #: ``[{axis or option: value}]``: combinations the product leaves out
        self.exclude = []
        #: ``{name: fraction}``: a named choice per fraction of the
        #: tolerances (the cheapest case inside ``fraction`` x each one)
        self.presets = {}
        self.fixed = {}
        #: ``[(axis, values)]``: an option and its list of values, or a
        #: named axis and ``{label: {option: value}}``
        self.axes = []
        self.cases = []
        #: the scene as given, its name for ``geosph run`` and the folder
        #: ``GEOSPH_APPS`` must name (``None``: the installed scenes)
        self.scene = None
        self.scene_name = None
        self.scene_dir = None
        self.apps_dir = None
        self.module = None
        self.parser = None

    def fail(self, message):
        raise StudyError("study %s: %s" % (self.path, message))

    @property
    def varied(self):
        """The names of the varied axes, in the file's order."""
        return [a for a, _ in self.axes]

    def varied_options(self):
        """Every option some axis varies (a named axis's options too)."""
        out = []
        for axis, values in self.axes:
            names = [axis] if isinstance(values, list) else [
                k for opts in values.values() for k in opts]
            out += [n for n in names if n not in out]
        return out

    def reference_case(self):
        """The case the errors of a convergence study are taken against:
        ``reference`` or the one with the smallest ``dx``."""
        if self.reference:
            return [c for c in self.cases
                    if all(_same(c.value(k), v)
                           for k, v in self.reference.items())][0]
        return min(self.cases, key=lambda c: c.options["dx"])


def _same(a, b):
    if isinstance(a, (int, float)) and isinstance(b, (int, float)) and \
            not isinstance(a, bool) and not isinstance(b, bool):
        return math.isclose(a, b, rel_tol=1e-12, abs_tol=0.0)
    return a == b


def load(path):
    """Read and check the study file at ``path``; a :class:`Study`."""
    try:
        with open(path, "rb") as f:
            data = tomllib.load(f)
    except FileNotFoundError:
        raise StudyError("study %s: no such file" % path)
    except tomllib.TOMLDecodeError as e:
        raise StudyError("study %s: not valid TOML (%s)" % (path, e))
    s = Study(path, data)
    _check_top(s, data)
    _find_scene(s, data["scene"])
    s.parser = scene_parser(s)
    _read_options(s, data)
    _make_cases(s)
    _check_kind(s)
    return s


def _one_of(value, valid):
    """`` (did you mean X?); valid: a, b`` for a message."""
    close = difflib.get_close_matches(str(value), [str(v) for v in valid],
                                      n=1)
    hint = " (did you mean %s?)" % close[0] if close else ""
    return "%s; valid: %s" % (hint, ", ".join(str(v) for v in valid))


def _check_top(s, data):
    for key in data:
        if key not in TOP_KEYS:
            s.fail("unknown key %r%s" % (key, _one_of(key, TOP_KEYS)))
    if "scene" not in data or not isinstance(data["scene"], str):
        s.fail("no scene = \"NAME\" (a scene of geosph run, or the path of "
               "a scene file)")
    kind = data.get("kind", "sweep")
    if kind not in KINDS:
        s.fail("kind = %r is unknown; valid: %s" % (kind, ", ".join(KINDS)))
    s.kind = kind
    s.description = str(data.get("description", ""))
    collect = data.get("collect", [])
    if not isinstance(collect, list) or not all(
            isinstance(q, str) and q for q in collect):
        s.fail("collect must be a list of dotted summary.json keys, e.g. "
               "collect = [\"metrics.d_cr_over_H\"]")
    if len(set(collect)) != len(collect):
        s.fail("collect names a quantity twice")
    s.collect = list(collect)
    threads = data.get("threads", 1)
    if not isinstance(threads, int) or isinstance(threads, bool) or \
            threads < 1:
        s.fail("threads = %r: give a whole number >= 1 (OpenMP threads of "
               "each case)" % (threads,))
    s.threads = threads
    cost = data.get("cost", "wall_time_s")
    if cost not in COSTS:
        s.fail("cost = %r is unknown; valid: %s" % (cost, ", ".join(COSTS)))
    s.cost = cost
    for key in ("fixed", "vary", "reference", "tolerance", "plot"):
        if key in data and not isinstance(data[key], dict):
            s.fail("%s must be a table ([%s] or %s = {...})"
                   % (key, key, key))
    s.tolerance = _flatten(data.get("tolerance", {}))
    for q, tol in s.tolerance.items():
        if q not in s.collect:
            s.fail("tolerance names %r, which collect does not list "
                   "(collect: %s)" % (q, ", ".join(s.collect) or "nothing"))
        if not isinstance(tol, (int, float)) or isinstance(tol, bool) or \
                not tol > 0:
            s.fail("tolerance %r = %r: give a relative error > 0 (0.05 is "
                   "5 %%)" % (q, tol))
    if s.tolerance and kind != "convergence":
        s.fail("tolerance applies to kind = \"convergence\" only")
    if "reference" in data and kind != "convergence":
        s.fail("reference applies to kind = \"convergence\" only")
    exclude = data.get("exclude", [])
    if not isinstance(exclude, list) or not all(
            isinstance(e, dict) and e for e in exclude):
        s.fail("exclude must be a list of tables of varied options or axes, "
               "e.g. exclude = [{dx = 0.05, start = \"k0\"}]")
    s.exclude = [dict(e) for e in exclude]
    presets = data.get("presets", {})
    if not isinstance(presets, dict):
        s.fail("presets must be a table (presets = {fast = 1.0, balanced = "
               "0.5})")
    for name, frac in presets.items():
        if not isinstance(frac, (int, float)) or isinstance(frac, bool) or \
                not 0 < frac <= 1:
            s.fail("presets.%s = %r: give the fraction of the tolerances it "
                   "must meet, > 0 and <= 1" % (name, frac))
    if presets and not s.tolerance:
        s.fail("presets need a tolerance: each is the cheapest case inside "
               "a fraction of it")
    s.presets = {k: float(v) for k, v in presets.items()}
    plot = data.get("plot", {})
    for key in plot:
        if key not in PLOT_KEYS:
            s.fail("unknown key plot.%s%s" % (key, _one_of(key, PLOT_KEYS)))
    s.plot = dict(plot)


def _flatten(table, prefix=""):
    """A TOML table of dotted keys written unquoted (``{a.b = 1}`` is
    ``{"a": {"b": 1}}``) as ``{"a.b": 1}``."""
    out = {}
    for k, v in table.items():
        if isinstance(v, dict):
            out.update(_flatten(v, prefix + k + "."))
        else:
            out[prefix + k] = v
    return out


# -- the scene ---------------------------------------------------------------
def _find_scene(s, scene):
    from geosph.run.scenes import applications_dir, list_applications
    s.scene = scene
    if scene.endswith(".py") or os.sep in scene:
        path = scene if os.path.isabs(scene) else os.path.join(
            os.path.dirname(os.path.abspath(s.path)), scene)
        if not os.path.isfile(path):
            s.fail("scene %r: no such scene file (%s)" % (scene, path))
        with open(path) as f:
            if not any(line.startswith("DESCRIPTION") for line in f):
                s.fail("scene file %s has no DESCRIPTION line, so geosph "
                       "run does not list it as a scene (see "
                       "docs/write_your_own_scene.rst)" % path)
        s.scene_name = os.path.splitext(os.path.basename(path))[0]
        s.scene_dir = os.path.dirname(path)
        return
    apps = list_applications()
    if scene not in apps:
        s.fail("scene %r is unknown%s (a scene file is given by its path, "
               "ending in .py)" % (scene, _one_of(scene, list(apps))))
    s.scene_name = scene
    s.scene_dir = None
    s.apps_dir = applications_dir()


class _Captured(Exception):
    pass


def _scene_module(study):
    folder = study.scene_dir or study.apps_dir
    path = os.path.join(folder, study.scene_name + ".py")
    spec = importlib.util.spec_from_file_location(
        "geosph_study_scene_" + study.scene_name, path)
    mod = importlib.util.module_from_spec(spec)
    try:
        with contextlib.redirect_stdout(io.StringIO()):
            spec.loader.exec_module(mod)
    except Exception as e:
        study.fail("scene %r could not be read (%s: %s)"
                   % (study.scene, type(e).__name__, e))
    if not callable(getattr(mod, "main", None)):
        study.fail("scene %r has no main(argv)" % study.scene)
    return mod


def _help_time(study, mod):
    """``(parser, application)`` of the scene as its ``main(["-h"])``
    builds them: the parser is taken when it prints its help, the
    application from the frame that asked (``None`` if none did)."""
    from pysph.solver.application import Application
    grabbed = []

    def grab(parser, file=None):
        app, frame = None, sys._getframe(1)
        while frame is not None and app is None:
            me = frame.f_locals.get("self")
            if isinstance(me, Application):
                app = me
            frame = frame.f_back
        grabbed.append((parser, app))
        raise _Captured()

    print_help = argparse.ArgumentParser.print_help
    argparse.ArgumentParser.print_help = grab
    out = io.StringIO()
    try:
        with contextlib.redirect_stdout(out), contextlib.redirect_stderr(out):
            mod.main(["-h"])
    except (_Captured, SystemExit):
        pass
    except Exception as e:
        study.fail("scene %r could not be read (%s: %s)"
                   % (study.scene, type(e).__name__, e))
    finally:
        argparse.ArgumentParser.print_help = print_help
    if not grabbed:
        study.fail("scene %r: its main(['-h']) showed no argparse help, so "
                   "its options cannot be checked" % study.scene)
    return grabbed[0]


def scene_parser(study):
    """The argument parser of the study's scene, as ``geosph run SCENE
    -h`` builds it: the scene's ``main(["-h"])`` is called and the parser
    taken when it prints its help (nothing is set up or written)."""
    study.module = _scene_module(study)
    return _help_time(study, study.module)[0]


def check_in_scene(study, case):
    """The scene's own checks of a case's options, as a run makes them
    before its first step (a geosph application's ``check_options``: the
    ranges, the geometry against ``dx``), into a scratch folder; nothing
    is built or run.  A refusal is a :class:`StudyError` naming the
    case."""
    _, app = _help_time(study, study.module)
    if app is None or not hasattr(app, "check_options"):
        return
    out = io.StringIO()
    with tempfile.TemporaryDirectory() as scratch:
        try:
            with contextlib.redirect_stdout(out), \
                    contextlib.redirect_stderr(out):
                app.check_options(case.argv + ["-d", scratch])
        except SystemExit as e:
            if e.code not in (0, None):
                lines = [x for x in out.getvalue().splitlines()
                         if x.strip()]
                why = lines[-1] if lines else "refused (status %s)" % e.code
                why = why.replace("geosph: error: ", "")
                study.fail("case %s: %s" % (case.name, why))


# -- options and cases --------------------------------------------------------
def _action(s, key, where):
    """The parser's action of option ``key`` (``dx``, ``E``,
    ``wall-velocity``; ``wall_velocity`` too)."""
    acts = s.parser._option_string_actions
    for name in ("--" + key, "-" + key, "--" + key.replace("_", "-")):
        if name in acts:
            if name in RESERVED:
                s.fail("%s %s: the study sets %s for every case itself "
                       "(-d DIR/cases/NAME, --resume, threads = N)"
                       % (where, key, name))
            return name, acts[name]
    names = sorted({o.lstrip("-") for o in acts if o.startswith("--")})
    close = difflib.get_close_matches(key, names, n=1)
    hint = " (did you mean %s?)" % close[0] if close else ""
    s.fail("%s %s: scene %s has no option --%s%s; geosph run %s -h lists "
           "them" % (where, key, s.scene_name, key, hint, s.scene_name))


def _check_value(s, key, value, where):
    if isinstance(value, (dict, list)):
        s.fail("%s %s = %r: give one value (a list of values belongs in "
               "[vary])" % (where, key, value))
    name, act = _action(s, key, where)
    if act.nargs == 0 and not isinstance(value, bool):
        s.fail("%s %s = %r: %s is a switch; give true or false"
               % (where, key, value, name))
    if act.nargs != 0 and isinstance(value, bool):
        s.fail("%s %s = %r: %s takes a value, not true/false"
               % (where, key, value, name))
    if act.nargs != 0:
        try:
            read = act.type(_arg(value)) if act.type else _arg(value)
        except (TypeError, ValueError, argparse.ArgumentTypeError):
            s.fail("%s %s = %r: %s takes a %s" % (
                where, key, value, name,
                getattr(act.type, "__name__", "other value")))
        if act.choices is not None and read not in act.choices:
            s.fail("%s %s = %r: %s takes one of %s" % (
                where, key, value, name,
                ", ".join(str(c) for c in act.choices)))
    return name


def _read_options(s, data):
    s.fixed = dict(data.get("fixed", {}))
    for key, value in s.fixed.items():
        _check_value(s, key, value, "[fixed]")
    vary = data.get("vary", {})
    seen = {k: "[fixed]" for k in s.fixed}
    for axis, values in vary.items():
        where = "[vary] %s" % axis
        if isinstance(values, list):
            if not values:
                s.fail("%s: an empty list gives no case" % where)
            if axis in seen:
                s.fail("%s: option %s is also set in %s" % (
                    where, axis, seen[axis]))
            seen[axis] = where
            for v in values:
                _check_value(s, axis, v, "[vary]")
            if len({_fmt(v) for v in values}) != len(values):
                s.fail("%s lists a value twice" % where)
            s.axes.append((axis, list(values)))
        elif isinstance(values, dict):
            if not values or not all(isinstance(v, dict)
                                     for v in values.values()):
                s.fail("%s: a named axis is a table of named option sets, "
                       "[vary.%s.NAME] with option = value lines"
                       % (where, axis))
            if axis in seen or axis in s.parser._option_string_actions or \
                    ("--" + axis) in s.parser._option_string_actions:
                s.fail("%s: the axis name is an option of the scene; name "
                       "the axis otherwise (group, setting)" % where)
            for label, opts in values.items():
                for k, v in opts.items():
                    if k in seen and not seen[k].startswith("[vary] %s"
                                                            % axis):
                        s.fail("%s.%s: option %s is also set in %s"
                               % (where, label, k, seen[k]))
                    _check_value(s, k, v, "[vary.%s.%s]" % (axis, label))
            for k in {k for opts in values.values() for k in opts}:
                seen[k] = where
            s.axes.append((axis, {k: dict(v) for k, v in values.items()}))
        else:
            s.fail("%s = %r: give a list of values or named option sets "
                   "([vary.%s.NAME])" % (where, values, axis))


def _fmt(value):
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, float):
        return "%g" % value
    return str(value)


def _arg(value):
    """An option's value on the command line (floats exact)."""
    return repr(value) if isinstance(value, float) else str(value)


def argv_of(s, options):
    """The scene options of a case as command-line arguments."""
    argv = []
    for key, value in options.items():
        name, act = _action(s, key, "option")
        if act.nargs == 0:
            if value:
                argv.append(name)
        else:
            argv += [name, _arg(value)]
    return argv


def _make_cases(s):
    choices = []
    for axis, values in s.axes:
        if isinstance(values, list):
            choices.append([(axis, v, {axis: v}) for v in values])
        else:
            choices.append([(axis, label, opts)
                            for label, opts in values.items()])
    for e in s.exclude:
        for k in e:
            if k not in s.varied and k not in s.varied_options():
                s.fail("exclude %s: %s is not a varied option or axis "
                       "(varied: %s)" % (_inline(e), k, ", ".join(
                           s.varied + [o for o in s.varied_options()
                                       if o not in s.varied])))
    hits = [0] * len(s.exclude)
    names = {}
    for combo in itertools.product(*choices):
        labels, options = {}, dict(s.fixed)
        parts = []
        for axis, label, opts in combo:
            labels[axis] = label
            options.update(opts)
            parts.append("%s-%s" % (axis, _fmt(label)))
        left_out = [i for i, e in enumerate(s.exclude)
                    if all(_same(labels[k] if k in labels else
                                 options.get(k), v) for k, v in e.items())]
        for i in left_out:
            hits[i] += 1
        if left_out:
            continue
        name = re.sub(r"[^A-Za-z0-9.+_-]", "_", "_".join(parts)) or "case"
        if name in names:
            s.fail("cases %s and %s get the same folder name %s"
                   % (names[name], labels, name))
        names[name] = labels
        argv = argv_of(s, options)
        _parse_case(s, name, argv)
        case = Case(name, labels, options, argv)
        check_in_scene(s, case)
        s.cases.append(case)
    for e, n in zip(s.exclude, hits):
        if not n:
            s.fail("exclude %s matches no case" % _inline(e))
    if not s.cases:
        s.fail("exclude leaves no case")


def _parse_case(s, name, argv):
    """The scene's parser reads the case's options (types, choices)."""
    parser = s.parser

    def error(message):
        raise StudyError("study %s: case %s: %s" % (s.path, name, message))

    old = parser.__dict__.get("error")
    parser.error = error
    try:
        parser.parse_args(argv)
    except ValueError as e:     # an option's own check (a retired name)
        error(str(e))
    finally:
        if old is None:
            del parser.error
        else:
            parser.error = old


def _check_kind(s):
    if s.plot:
        for key, axis in s.plot.items():
            if axis not in s.varied:
                s.fail("plot.%s = %r is not a varied axis (varied: %s)"
                       % (key, axis, ", ".join(s.varied) or "none"))
    if s.kind != "convergence":
        return
    if not all(isinstance(c.options.get("dx"), (int, float))
               for c in s.cases) or "dx" not in s.varied_options():
        s.fail("kind = \"convergence\" needs a ladder of dx: [vary] dx = "
               "[...] (or named settings that each set dx)")
    if len(s.cases) < 2:
        s.fail("kind = \"convergence\" needs two cases or more")
    if s.reference is None and "reference" in s.data:
        ref = s.data["reference"]
        for k in ref:
            if k not in s.varied_options() and k not in s.varied:
                s.fail("reference %s: not a varied option or axis (varied: "
                       "%s)" % (k, ", ".join(s.varied_options())))
        hits = [c for c in s.cases
                if all(_same(c.value(k), v) for k, v in ref.items())]
        if len(hits) != 1:
            s.fail("reference %s matches %d cases%s; name exactly one"
                   % (_inline(ref), len(hits),
                      " (%s)" % ", ".join(c.name for c in hits)
                      if hits else ""))
        s.reference = dict(ref)
    if s.reference is None:
        finest = min(c.options["dx"] for c in s.cases)
        hits = [c for c in s.cases if _same(c.options["dx"], finest)]
        if len(hits) > 1:
            s.fail("%d cases have the smallest dx = %g (%s): name the "
                   "reference with reference = {...}" % (
                       len(hits), finest, ", ".join(c.name for c in hits)))


def _inline(table):
    return "{%s}" % ", ".join("%s = %r" % kv for kv in table.items())
