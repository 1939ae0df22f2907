"""A run's command line, parsed once.

argparse parses the command line once (:func:`parse_once`, which also
says which options were given); a scene's ``--fidelity`` preset then
sets its options where the command line gave none of its own
(:func:`parse_run`), so a preset is a set of defaults and explicit
options win.  A driver of several stages hands each stage a copy of those
options (:func:`with_defaults`, :func:`take_options`), each a namespace
like the one argparse made.
"""
import argparse
import atexit
import io

from compyle.profile import print_profile

from geosph.run.options import add_run_options, arrange_help

__all__ = ["CommandLine", "parse_once", "parse_run", "take_options",
           "dest_of", "set_option", "with_defaults"]


#: what an option not given holds while :func:`parse_once` parses
_UNSET = object()


def parse_once(parser, argv):
    """``(options, given)``: ``argv`` parsed by ``parser`` once, and the
    set of destinations the command line gave (an option given with its
    default value is still given).  Every destination starts as a marker
    that argparse leaves where no option sets it; those then take their
    defaults, as argparse itself would give them."""
    ns = argparse.Namespace()
    dests = [a.dest for a in parser._actions if a.dest != argparse.SUPPRESS]
    for d in dests + list(parser._defaults):
        setattr(ns, d, _UNSET)
    # argparse's own parse: compyle's parser applies the options to its
    # configuration as it parses, which must wait for the real defaults
    _, extra = argparse.ArgumentParser.parse_known_args(parser, list(argv),
                                                        namespace=ns)
    if extra:
        parser.error("unrecognized arguments: %s" % " ".join(extra))
    given = {d for d, v in vars(ns).items() if v is not _UNSET}
    for d, v in parser._defaults.items():
        if getattr(ns, d) is _UNSET:
            setattr(ns, d, v)
    for a in parser._actions:
        if a.dest == argparse.SUPPRESS or getattr(ns, a.dest) is not _UNSET:
            continue
        v = a.default
        if isinstance(v, str):
            v = parser._get_value(a, v)
        if v is argparse.SUPPRESS:
            delattr(ns, a.dest)
        else:
            setattr(ns, a.dest, v)
    if hasattr(parser, "_set_config_options"):
        parser._set_config_options(ns)
    return ns, given


def parse_run(app, argv):
    """``(options, given, preset_args, preset_text)`` of ``app``'s
    command line ``argv``: parsed once (:func:`parse_once`), then the
    scene's preset applied where the command line gave no option of its
    own (``app.apply_presets``; what it chose is in ``preset_text``)."""
    o, given = parse_once(app.arg_parse, argv)
    text = io.StringIO()
    added = list(app.apply_presets(o, given, text))
    return o, frozenset(given), added, text.getvalue()


def take_options(app, options, given, args):
    """Hand ``app`` the options a driver parsed (``given``: what was set
    explicitly); ``args`` is recorded as its command line."""
    app.parsed, app.given, app.args = options, frozenset(given), list(args)


class CommandLine:
    """The command line of a geosph application (a mixin before PySPH's
    ``Application``): geosph's options on PySPH's parser, the command
    line parsed once with the scene's presets as defaults, or the
    options a driver parsed handed in (:func:`take_options`)."""

    #: the parsed options, the destinations the command line set, the
    #: words a preset added
    parsed, given, preset_args, preset_text = None, frozenset(), (), ""

    def _setup_argparse(self):
        super()._setup_argparse()
        add_run_options(self)
        arrange_help(self)

    def parse(self, argv):
        """Parse ``argv`` once, the presets as defaults: the options."""
        self.args = list(argv)
        self.parsed, self.given, self.preset_args, self.preset_text = (
            parse_run(self, self.args))
        return self.parsed

    def apply_presets(self, options, given, out):
        """Set a preset's options where ``given`` has none; returns them
        as command-line words (override)."""
        return []

    def _parse_command_line(self, force=False):
        # the options handed in, or argv parsed once
        if self.parsed is None:
            self.parse(self.args)
        self.options = argparse.Namespace(**vars(self.parsed))
        if self.options.profile:
            # PySPH's own parse does this: the run prints its profile
            atexit.unregister(print_profile)


def dest_of(parser, option):
    """The destination of ``option`` (``"--dx"``) on ``parser``."""
    return parser._option_string_actions[option].dest


def set_option(parser, options, option, value):
    """Set ``option`` on the parsed ``options`` as the command line would
    (``value`` as typed; ``None`` for a flag); returns its destination."""
    a = parser._option_string_actions[option]
    if a.nargs == 0:
        v = a.const
    else:
        v = parser._get_value(a, value if isinstance(value, str)
                              else repr(value))
        parser._check_value(a, v)
    setattr(options, a.dest, v)
    return a.dest


def with_defaults(parser, options, given, options_reset=(), **values):
    """``(options, given)`` of another stage: a copy of the parsed
    ``options`` with ``options_reset`` (option strings) at ``parser``'s
    defaults and ``values`` (destinations) set, which count as given
    (``None``: as not given)."""
    o = argparse.Namespace(**vars(options))
    given = set(given)
    for k in options_reset:
        a = parser._option_string_actions[k]
        v = a.default
        setattr(o, a.dest, parser._get_value(a, v) if isinstance(v, str)
                else v)
        given.discard(a.dest)
    for d, v in values.items():
        setattr(o, d, v)
        if v is None:
            given.discard(d)
        else:
            given.add(d)
    return o, given
