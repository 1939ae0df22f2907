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
import argparse
import io
import os
import sys


from geosph.run import fidelity
from geosph.run.options import resume_elsewhere, strip_options
from geosph.core.errors import UserError
from geosph.io.files import latest_output, other_scene

__all__ = ["run_two_stage", "state_file", "saved_state_complete"]

#: options that belong to one stage only and are not passed to the other
#: (``-o``: the loading's file name, checked to be the scene's)
_SETTLE_DROPS = ("--tf", "--pfreq", "--max-steps", "-d", "--directory",
                 "-o", "--fname")


def _known(argv):
    # options matched in full (``--k0`` is not ``--k0-start``)
    p = argparse.ArgumentParser(add_help=False, allow_abbrev=False)
    p.add_argument("-d", "--directory", dest="output_dir", default=None)
    p.add_argument("--init-from", dest="init_from", default=None)
    p.add_argument("--k0-start", dest="k0_start", action="store_true")
    p.add_argument("--resume", dest="resume", default=None)
    known, _ = p.parse_known_args(argv)
    return known


def state_file(path):
    """The state file a ``--init-from`` argument names (a folder holding
    ``settled_state.hdf5``, or the file itself)."""
    if os.path.isdir(path):
        path = os.path.join(path, "settled_state.hdf5")
    return path


def run_two_stage(cls, argv, fname, default_dir):
    """Run scene ``cls``: settle (unless ``--init-from``/``--k0-start``),
    then load; returns the loading application.  ``fname`` names the
    scene in :data:`geosph.run.fidelity.PRESETS` (``--fidelity``).

    Every option is checked, as the loading stage will see it, before the
    settling starts.  ``--resume DIR`` continues an interrupted run:
    the settling if it had not finished, then the loading.
    """
    argv = list(argv)
    if "-h" in argv or "--help" in argv:
        cls("load", fname=fname).run(argv)
        return None
    # --fidelity LEVEL: the preset's options where argv has none; what it
    # chose is printed once every option has been checked (a refused run
    # prints its one line and nothing else)
    chosen = io.StringIO()
    if fname in fidelity.PRESETS:
        try:
            argv = fidelity.expand_argv(fname, argv, out=chosen)
        except UserError as e:
            _refuse(e)
    known = _known(argv)
    out = os.path.abspath(known.output_dir or known.resume or default_dir)
    made = not os.path.isdir(out)
    try:
        return _run_stages(cls, argv, known, out, fname,
                           chosen.getvalue() if _rank0() else "")
    except SystemExit as e:
        # refused (status 2): the stages removed what they wrote; the top
        # folder goes too if this command made it and it is empty
        if e.code == 2 and made and _rank0():
            try:
                os.rmdir(out)
            except OSError:
                pass
        raise


def _run_stages(cls, argv, known, out, fname, chosen=""):
    base_argv = strip_options(argv, ("-d", "--directory", "--resume"))
    load_argv = base_argv + ["-d", out]
    settle_dir = os.path.join(out, "geostatic")
    if known.resume:
        _check_resume(known.resume, out, settle_dir, fname)
    state = None
    if known.init_from:
        state = state_file(known.init_from)
    elif not known.k0_start:
        state = os.path.join(settle_dir, "settled_state.hdf5")
    check = cls("load", state=state, fname=fname)
    # the loading continues only if it had written output
    check.resuming = bool(known.resume and latest_output(out, fname))
    check.check_options(load_argv)
    check.folder.check_planned_outputs()
    if known.init_from and not os.path.exists(state):
        _refuse("no geostatic state at %s" % state)
    sys.stdout.write(chosen)
    if not (known.init_from or known.k0_start):
        if not (known.resume and saved_state_complete(state)):
            settle_argv = strip_options(base_argv, _SETTLE_DROPS) + [
                "-d", settle_dir]
            if known.resume and latest_output(settle_dir, "geostatic"):
                settle_argv += ["--resume", settle_dir]
            settle = cls("settle", fname="geostatic")
            # its params.json records the command the user gave
            settle.command_argv = argv
            settle.run(settle_argv)
    if known.resume and latest_output(out, fname):
        load_argv += ["--resume", out]
    app = cls("load", state=state, fname=fname)
    app.command_argv = argv
    app.run(load_argv)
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


