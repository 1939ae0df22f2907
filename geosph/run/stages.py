"""The two-stage driver: a geostatic (settling) stage, then the loading.

A geosph scene is run by one command that first settles the soil under
gravity (damped, ended on kinetic energy, saved to
``DIR/geostatic/settled_state.hdf5``) and then loads it in ``DIR``.
``--init-from DIR`` skips the settling and starts from a saved state;
``--k0-start`` skips it and starts from a K0 stress state.  The scene
class (a :class:`geosph.run.staged.StagedApplication`) is built as
``cls(stage, state=..., fname=...)`` with ``stage`` one of ``"settle"``
and ``"load"``; every option is checked before the first stage starts.
"""
import os
import sys


from geosph.run.command_line import take_options, with_defaults
from geosph.run.options import resume_elsewhere
from geosph.core.errors import UserError
from geosph.io.files import latest_output, other_scene

__all__ = ["run_two_stage", "state_file", "saved_state_complete"]

#: options that belong to the loading only: the settling takes its own
#: defaults of them (``-o``: the loading's file name, checked to be the
#: scene's)
_SETTLE_DROPS = ("--tf", "--pfreq", "--max-steps", "-o")


def state_file(path):
    """The state file a ``--init-from`` argument names (a folder holding
    ``settled_state.hdf5``, or the file itself)."""
    if os.path.isdir(path):
        path = os.path.join(path, "settled_state.hdf5")
    return path


def run_two_stage(cls, argv, fname, default_dir):
    """Run scene ``cls``: settle (unless ``--init-from``/``--k0-start``),
    then load; returns the loading application.

    The command line is parsed once, by the loading's parser with the
    scene's ``--fidelity`` preset as defaults; both stages get those
    options.  Every option is checked, as the loading stage will see it,
    before the settling starts.  ``--resume DIR`` continues an
    interrupted run: the settling if it had not finished, then the
    loading.
    """
    argv = list(argv)
    if "-h" in argv or "--help" in argv:
        cls("load", fname=fname).run(argv)
        return None
    check = cls("load", fname=fname)
    try:
        o = check.parse(argv)
    except UserError as e:
        _refuse(e)
    out = os.path.abspath(o.output_dir if "output_dir" in check.given
                          else o.resume or default_dir)
    made = not os.path.isdir(out)
    try:
        return _run_stages(cls, check, out, fname)
    except SystemExit as e:
        # refused (status 2): the stages removed what they wrote; the top
        # folder goes too if this command made it and it is empty
        if e.code == 2 and made and _rank0():
            try:
                os.rmdir(out)
            except OSError:
                pass
        raise


def _run_stages(cls, check, out, fname):
    o, given = check.parsed, check.given
    # what the run records as its command: the user's, the preset's words
    command = check.args + check.preset_args
    load, load_given = with_defaults(check.arg_parse, o, given - {"resume"},
                                     output_dir=out, resume=None)
    settle_dir = os.path.join(out, "geostatic")
    if o.resume:
        _check_resume(o.resume, out, settle_dir, fname)
    state = None
    if o.init_from:
        state = state_file(o.init_from)
    elif not o.k0_start:
        state = os.path.join(settle_dir, "settled_state.hdf5")
    check.state = state
    # the loading continues only if it had written output
    check.resuming = bool(o.resume and latest_output(out, fname))
    take_options(check, load, load_given, command)
    check.check_options()
    check.folder.check_planned_outputs()
    if o.init_from and not os.path.exists(state):
        _refuse("no geostatic state at %s" % state)
    if _rank0():
        sys.stdout.write(check.preset_text)
    if not (o.init_from or o.k0_start):
        if not (o.resume and saved_state_complete(state)):
            settle = cls("settle", fname="geostatic")
            resume = (settle_dir if o.resume and
                      latest_output(settle_dir, "geostatic") else None)
            extra = {"resume": resume} if resume else {}
            s, s_given = with_defaults(settle.arg_parse, load, load_given,
                                       _SETTLE_DROPS, output_dir=settle_dir,
                                       **extra)
            # its params.json records the command the user gave
            take_options(settle, s, s_given, command)
            settle.command_argv = command
            settle.run(command)
    app = cls("load", state=state, fname=fname)
    if o.resume and latest_output(out, fname):
        load, load_given = with_defaults(app.arg_parse, load, load_given,
                                         resume=out)
    take_options(app, load, load_given, command)
    app.command_argv = command
    app.run(command)
    return app


def _check_resume(resume, out, settle_dir, fname):
    """``--resume DIR`` of a two-stage run: DIR holds something of a run
    of this scene to continue."""
    if os.path.realpath(resume) != os.path.realpath(out):
        _refuse(resume_elsewhere(os.path.abspath(resume), out))
    if not os.path.isdir(out):
        _refuse("--resume %s: %s (give the folder of the run to continue)"
                % (out, "a file, not a folder" if os.path.exists(out)
                   else "no such folder"))
    other = other_scene(out, fname)
    if other and not latest_output(out, fname):
        _refuse("--resume %s: this folder holds a run of %s, not of %s"
                % (out, other, fname))
    if (latest_output(out, fname) or latest_output(settle_dir, "geostatic")
            or saved_state_complete(os.path.join(settle_dir,
                                                 "settled_state.hdf5"))):
        return
    _refuse("--resume %s: no output of a %s run there to continue "
            "(neither %s_<step> files nor a geostatic/ stage)"
            % (out, fname, fname))


def _rank0():
    """Whether this process is rank 0 (the driver runs before any
    application has its communicator)."""
    return os.environ.get("OMPI_COMM_WORLD_RANK", "0") == "0"


def _refuse(message):
    """Bad input of the driver: one line (from rank 0), exit status 2."""
    if _rank0():
        sys.stderr.write("geosph: error: %s\n" % message)
    sys.exit(2)


def saved_state_complete(path):
    """A saved geostatic state and its metadata are both there."""
    return os.path.exists(path) and os.path.exists(
        os.path.splitext(path)[0] + ".json")


