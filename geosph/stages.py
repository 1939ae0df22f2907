"""Two-stage runs: a geostatic (settling) stage, then the loading.

A geosph scene is run by one command that first settles the soil under
gravity (damped, ended on kinetic energy, saved to
``DIR/geostatic/settled_state.hdf5``) and then loads it in ``DIR``.
``--init-from DIR`` skips the settling and starts from a saved state;
``--k0-start`` skips it and starts from a K0 stress state.  The scene
class is built as ``cls(stage, state=..., fname=...)`` with ``stage`` one
of ``"settle"`` and ``"load"``.
"""
import argparse
import json
import os
import sys

import numpy as np

from . import fidelity
from .app import GeoApplication, UserError
from .restart import latest_output
from .settle import KineticEnergySettling, check_state, load_state, save_state

__all__ = ["StagedApplication", "run_two_stage", "strip_options",
           "state_file", "merge_summary", "write_params",
           "output_schedule"]

#: options that belong to one stage only and are not passed to the other
_SETTLE_DROPS = ("--tf", "--pfreq", "--max-steps", "-d", "--directory")


def _known(argv):
    p = argparse.ArgumentParser(add_help=False)
    p.add_argument("-d", "--directory", dest="output_dir", default=None)
    p.add_argument("--init-from", dest="init_from", default=None)
    p.add_argument("--k0-start", dest="k0_start", action="store_true")
    p.add_argument("--resume", dest="resume", default=None)
    known, _ = p.parse_known_args(argv)
    return known


def strip_options(argv, names):
    """``argv`` without the options in ``names`` and their values."""
    out, skip = [], False
    for a in argv:
        if skip:
            skip = False
            continue
        key = a.split("=")[0]
        if key in names:
            skip = "=" not in a
            continue
        out.append(a)
    return out


def state_file(path):
    """The state file a ``--init-from`` argument names (a folder holding
    ``settled_state.hdf5``, or the file itself)."""
    if os.path.isdir(path):
        path = os.path.join(path, "settled_state.hdf5")
    return path


def run_two_stage(cls, argv, fname, default_dir):
    """Run scene ``cls``: settle (unless ``--init-from``/``--k0-start``),
    then load; returns the loading application.  ``fname`` names the
    scene in :data:`geosph.fidelity.PRESETS` (``--fidelity``).

    Every option is checked, as the loading stage will see it, before the
    settling starts.  ``--resume DIR`` continues an interrupted run:
    the settling if it had not finished, then the loading.
    """
    argv = list(argv)
    if "-h" in argv or "--help" in argv:
        cls("load", fname=fname).run(argv)
        return None
    if fname in fidelity.PRESETS:
        # --fidelity LEVEL: the preset's options where argv has none
        rank0 = os.environ.get("OMPI_COMM_WORLD_RANK", "0") == "0"
        try:
            argv = fidelity.expand_argv(fname, argv,
                                        out=sys.stdout if rank0 else None)
        except UserError as e:
            sys.stderr.write("geosph: error: %s\n" % e)
            sys.exit(2)
    known = _known(argv)
    out = os.path.abspath(known.output_dir or known.resume or default_dir)
    base_argv = strip_options(argv, ("-d", "--directory", "--resume"))
    load_argv = base_argv + ["-d", out]
    cls("load", fname=fname).check_options(load_argv)
    settle_dir = os.path.join(out, "geostatic")
    state = None
    if known.init_from:
        state = state_file(known.init_from)
        if not os.path.exists(state):
            sys.stderr.write("geosph: error: no geostatic state at %s\n"
                             % state)
            sys.exit(2)
    elif not known.k0_start:
        state = os.path.join(settle_dir, "settled_state.hdf5")
        if not (known.resume and os.path.exists(state)):
            settle_argv = strip_options(base_argv, _SETTLE_DROPS) + [
                "-d", settle_dir]
            if known.resume and latest_output(settle_dir, "geostatic"):
                settle_argv += ["--resume", settle_dir]
            cls("settle", fname="geostatic").run(settle_argv)
    if known.resume and latest_output(out, fname):
        load_argv += ["--resume", out]
    app = cls("load", state=state, fname=fname)
    app.run(load_argv)
    return app


class StagedApplication(GeoApplication):
    """A scene run as a settling stage then a loading stage.

    ``stage`` is ``"settle"`` or ``"load"``; ``state`` the saved geostatic
    state a loading starts from (``None``: the scene builds its particles).
    Subclasses give ``state_metadata()`` (what a state must match to be
    reused) and read :attr:`damping` when they build their scheme.
    """

    #: damping factor ``xi`` of the settling stage (paper eq. 46)
    settling_damping = 0.1

    def __init__(self, stage, state=None, **kw):
        if stage not in ("settle", "load"):
            raise ValueError("stage %r is not 'settle' or 'load'" % stage)
        self.stage = stage
        self.state = state
        super().__init__(**kw)

    @property
    def damping(self):
        return self.settling_damping if self.stage == "settle" else 0.0

    def state_metadata(self):
        """Scene, material and geometry a saved state records."""
        raise NotImplementedError

    def load_saved_state(self):
        """Particle arrays of :attr:`state`, refused (:class:`UserError`)
        when it was made for another scene, material or geometry."""
        arrays, meta = load_state(self.state)
        try:
            check_state(meta, self.state_metadata())
        except ValueError as e:
            raise UserError(str(e))
        return arrays

    def create_tools(self):
        if self.stage == "settle":
            self.settling = KineticEnergySettling(
                self, self.scheme.soils, ke_ratio=self.options.ke_ratio)
            self.solver.add_post_step_callback(self.settling)
        return []

    #: label of the amount of loading shown in the progress lines
    loading_label = "loading"

    def loading_amount(self):
        """``(rate, total)`` of the loading stage (e.g. wall speed [m/s]
        and final wall movement [m])."""
        raise NotImplementedError

    def progress_quantity(self, t):
        """Live quantity of :mod:`geosph.progress`: the amount of loading
        while loading (the default, KE/KE_peak, while settling)."""
        if self.stage != "load":
            return None
        rate, total = self.loading_amount()
        d = rate * t
        return self.loading_label, d, d / total

    def finish(self):
        """After the solve (every rank): the settled state, or the
        scene's results (:meth:`finish_loading`, rank 0)."""
        stats = self.run_statistics()
        if self.rank != 0:
            return
        if self.stage == "settle":
            self.save_settled_state(stats)
        else:
            self.finish_loading(stats)

    def finish_loading(self, stats):
        """Analyse the loading stage and write its summary (override)."""

    def save_settled_state(self, stats):
        """End of the settling stage (rank 0): history and saved state."""
        meta = self.state_metadata()
        self.settling.write_history(self.output_path("settling.csv"))
        meta["settling"] = dict(self.settling.report(), **stats)
        save_state(self.output_files[-1],
                   self.output_path("settled_state.hdf5"), meta)


def merge_summary(directory, summary):
    """Update ``DIR/summary.json`` with ``summary`` (the run's counts and
    timings are kept) after a re-analysis; returns the merged dict."""
    path = os.path.join(directory, "summary.json")
    if os.path.exists(path):
        with open(path) as f:
            old = json.load(f)
        old.update(summary)
        summary = old
    tmp = path + ".tmp"
    with open(tmp, "w") as f:
        json.dump(summary, f, indent=2)
    os.replace(tmp, path)
    return summary


def write_params(directory, params):
    """Write a run's parameters as ``DIR/params.json`` (what the analysis
    of its files needs to know)."""
    with open(os.path.join(directory, "params.json"), "w") as f:
        json.dump(params, f, indent=2)


def output_schedule(total, every, fine_until):
    """Amounts of loading (slip, wall displacement) at which a loading stage
    writes output: every ``every / 5`` up to ``fine_until`` (to resolve
    what happens early: onset, critical slip), then every ``every``, and
    the final ``total``."""
    fine = every / 5.0
    a = np.arange(1, int(np.floor(min(fine_until, total) / fine + 1e-9)) + 1)
    s = list(a * fine)
    start = s[-1] if s else 0.0
    n = int(np.floor((total - start) / every + 1e-9))
    s += list(start + every * np.arange(1, n + 1))
    if not s or total - s[-1] > 1e-9 * total:
        s.append(total)
    return np.array(s)
