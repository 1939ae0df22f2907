"""The run folder: what a run may write into, and what it leaves there.

:class:`RunFolder` checks the output folder before any work (a fresh
folder, ``--overwrite``, ``--resume DIR``), records what was there so
that a refused run leaves it as it found it, writes ``params.json`` and
refuses to resume a run with other settings, and refuses a run whose
planned output files would not fit on the disk.
"""
import json
import math
import os
import sys
import time

import numpy as np

from geosph.core.errors import UserError
from geosph.io.files import latest_output, output_file
from geosph.run import validate
from geosph.run.options import (recorded_state,
                                resume_elsewhere, run_time_step,
                                strip_options, strip_run_location)
from geosph.run.restart import PARTIAL

__all__ = ["RunFolder", "write_json", "write_bytes", "wait_for_ranks"]


class RunFolder:
    """The output folder of ``app`` (a :class:`GeoApplication`)."""

    def __init__(self, app):
        self.app = app
        #: (path, existed, names) before set-up wrote there
        self.folder_before = None
        self.info_before = None
        #: --overwrite: remove the earlier run's files once it is known
        #: to fit
        self.clear_earlier = False

    def refuse(self, e):
        """End a run refused before its first step: the message on one
        line, the folder as it was before, exit status 2."""
        app = self.app
        if app.rank == 0:
            sys.stderr.write("geosph: error: %s\n" % e)
        # the other ranks make the folder too: rank 0 tidies once they
        # are past that (bounded wait: a rank that was not refused does
        # not come)
        wait_for_ranks(app.mpi_comm, 10.0)
        if app.rank == 0:
            self.remove_setup_files()
        sys.exit(2)

    def check_planned_outputs(self):
        """After ``app.check_options``: refuse now a run whose outputs
        would not fit on the disk (a driver checks a later stage so before
        its first stage starts)."""
        self.app._checking = True
        try:
            self.check_output_volume()
        except (UserError, ValueError) as e:
            self.refuse(e)
        finally:
            self.app._checking = False

    def check(self, o):
        """The output folder a run may write into, refused before any work:
        ``--resume DIR`` finds its file there, a restart file must be
        readable, the folder writable, and holding no earlier run's files
        (unless ``--overwrite``, which removes them once the run is known
        to fit)."""
        if o.resume:
            self.find_resume_file(o)
        if o.restart_file:
            output_file("--resume" if o.resume else
                                 "--restart-file", o.restart_file)
        self.note()
        # every rank looks before any makes it (bounded wait)
        wait_for_ranks(self.app.mpi_comm, 10.0)
        validate.writable_dir(o.output_dir)
        self.clear_earlier = False
        if not (o.restart_file or self.app.resuming):
            # refused here; with --overwrite the earlier files are removed
            # only once the run is known to fit (SafeRun.prepare)
            validate.fresh_output_dir(
                os.path.abspath(o.output_dir), self.app.fname,
                overwrite=getattr(o, "overwrite", False), remove=False,
                resume_dir=self.app._resume_dir_for(o.output_dir))
            self.clear_earlier = (getattr(o, "overwrite", False) and
                              self.app.rank == 0 and not self.app._checking)
    def find_resume_file(self, o):
        d = os.path.abspath(o.resume)
        # -d given (even as the scene's default folder) must be DIR
        given = "output_dir" in self.app.given
        if given and os.path.realpath(o.output_dir) != os.path.realpath(d):
            raise UserError(resume_elsewhere(d, os.path.abspath(
                o.output_dir)))
        last = latest_output(d, self.app.fname)
        if last is None:
            raise UserError("--resume %s: no output file %s_<step> there to "
                            "continue from" % (d, self.app.fname))
        o.restart_file = last
        if not given:
            o.output_dir = d

    def note(self):
        """What the output folder holds before this run makes it and
        PySPH's set-up writes its log, info and viewer files there (a
        refused run removes them: :meth:`_remove_setup_files`)."""
        path = os.path.abspath(self.app.options.output_dir)
        try:
            had = set(os.listdir(path))
            existed = True
        except OSError:     # not there (or removed by a refused rank 0)
            had, existed = set(), False
        self.folder_before = (path, existed, had)
        # set-up rewrites the run's info file ("completed": false, this
        # command's arguments): a refused resume puts the old one back
        try:
            with open(os.path.join(path, self.app.fname + ".info"),
                      "rb") as f:
                self.info_before = f.read()
        except OSError:
            self.info_before = None

    def remove_setup_files(self):
        """A run refused after PySPH's set-up leaves the output folder as
        it found it: the files set-up wrote (log, info, viewer script) and
        the folder, if this run made it, are removed; nothing that was
        there before."""
        import logging
        before = self.folder_before
        if before is None:
            return
        path, existed, had = before
        for h in logging.root.handlers[:]:
            name = getattr(h, "baseFilename", "")
            if os.path.dirname(os.path.abspath(name)) == path:
                h.close()
                logging.root.removeHandler(h)
        logfile = (getattr(self.app.options, "logfile", None) or
                   self.app.fname + ".log")
        info = self.info_before
        if info is not None:
            write_bytes(os.path.join(path, self.app.fname + ".info"), info)
        for name in (logfile, self.app.fname + ".info", "mayavi_config.py",
                     PARTIAL):
            f = os.path.abspath(os.path.join(path, name))
            # only what set-up added to this folder (a --logfile elsewhere
            # may be the user's own, appended to)
            if os.path.dirname(f) != path or os.path.basename(f) in had:
                continue
            try:
                os.rmdir(f) if os.path.isdir(f) else os.remove(f)
            except OSError:
                pass
        if not existed:
            try:
                os.rmdir(path)
            except OSError:
                pass

    def tidy(self):
        """Remove the (empty) folder of partial files."""
        if self.app.rank == 0:
            try:
                os.rmdir(os.path.join(self.app.output_dir, PARTIAL))
            except OSError:
                pass

    def clear_earlier_run(self):
        """``--overwrite``: remove the earlier run's files (rank 0; never
        the state this run starts from)."""
        if self.clear_earlier:
            o = self.app.options
            validate.fresh_output_dir(
                os.path.abspath(o.output_dir), self.app.fname, overwrite=True,
                remove=True, keep=(getattr(self.app, "state", None),))

    def params_json(self):
        p = self.app.run_params()
        if p is None:
            return None
        # the step (--rescale-dt, a deliberate change at a restart, is not
        # part of it)
        p = dict(p, time_step=run_time_step(self.app),
                 command=strip_run_location(
                     getattr(self.app, "command_argv", None) or
                     list(self.app.args) + list(self.app.preset_args)))
        return json.loads(json.dumps(p))

    def check_resumed_params(self):
        """Refuse to resume a run with settings other than its own."""
        o = self.app.options
        if not (o.resume or self.app.resuming):
            return
        path = os.path.join(os.path.abspath(o.output_dir), "params.json")
        now = self.params_json()
        if now is None or not os.path.exists(path):
            return
        with open(path) as f:
            then = json.load(f)
        if then.get("start") == "k0" and "k0" not in then:
            # a run recorded before the --k0 option existed has no k0:
            # it started from Jaky's
            then["k0"] = "jaky"
        diff = ["%s %s then, %s now" % (k, json.dumps(then.get(k)),
                                        json.dumps(now.get(k)))
                for k in sorted(set(then) | set(now))
                # a setting an older run did not record is not compared;
                # a preset's name is not a setting (what it chose is, and
                # is compared)
                if k not in ("command", "fidelity") and k in then
                and then.get(k) != now.get(k)]
        if diff:
            # the recorded command holds a preset's options written out:
            # without --fidelity it names that run's settings even after
            # the preset changed; --max-steps would end the resumed run
            # where the first one stopped
            command = strip_options(then.get("command", []),
                                    ("--fidelity", "--max-steps"))
            command = recorded_state(command, then.get("init_from"))
            raise UserError(
                "--resume %s: this run's settings differ from the run it "
                "would continue (%s); give that run's options: %s"
                % (self.app.resume_dir(), "; ".join(diff),
                   " ".join(command) or "see params.json"))

    def write_params(self):
        """``params.json`` of this run (rank 0, before the solve)."""
        p = self.params_json()
        if p is None or self.app.rank != 0:
            return
        write_json(self.app.output_path("params.json"), p)

    def planned_outputs(self):
        """``(files, bytes each)``: the most output files this run will
        write (PySPH's solver with the command line's ``--tf``,
        ``--timestep``, ``--max-steps``, ``--pfreq``: the first and the
        last file, one every ``pfreq`` steps and one at each output time;
        damped first steps and a restart's first file added) and their
        size (every array's output properties -- all of them with
        ``--detailed-output`` or for an array that names none -- all
        ranks, plus PySPH's metadata).  Works before the run's own solver
        exists (a driver's check of a later stage): then the scheme's
        solver and :meth:`estimate_arrays` stand in."""
        o = self.app.options
        app = self.app
        s = app.solver if app.solver is not None else app.scheme.solver
        if getattr(o, "disable_output", False) or s.disable_output:
            return 0, 0
        dt = o.time_step or s.dt
        tf = s.tf if o.final_time is None else o.final_time
        max_steps = s.max_steps if o.max_steps is None else o.max_steps
        pfreq = s.pfreq if o.freq is None else o.freq
        left = max(0, max_steps - s.count)
        steps = min(max(0.0, math.ceil((tf - s.t) / dt)) + (o.n_damp or 0),
                    left)
        # each output time costs a step (the solver shortens a step to land
        # on it): --max-steps bounds them too
        times = np.asarray(s.output_at_times, dtype=float)
        n = steps // max(1, pfreq) + min(int(((times > s.t) &
                                              (times <= tf)).sum()),
                                         left) + 2
        if o.restart_file:
            n += 1
        arrays = app.particles if app.particles else app.estimate_arrays()
        nbytes = 0
        for pa in arrays:
            props = pa.output_property_arrays
            if o.detailed_output or not props:
                props = list(pa.properties)
            # real particles: a rank's ghosts are not written
            for p in props:
                nbytes += pa.get_number_of_particles(real=True) * \
                    pa.get(p, only_real_particles=False).itemsize
        if self.app.mpi_comm is not None and self.app.particles:
            nbytes = self.app.mpi_comm.allreduce(nbytes)
        return int(n), nbytes + 65536

    def check_output_volume(self):
        """Refuse a run whose planned output files do not fit on the disk
        (a mistyped output spacing would fill it and stop mid-run).  Rank
        0, which writes the files, decides for all."""
        folder = os.path.abspath(self.app.options.output_dir)
        n, each = self.planned_outputs()
        error = None
        if self.app.rank == 0:
            fewer = ("--pfreq" if self.app.options.freq is not None
                     else self.app.output_option)
            try:
                validate.output_volume(n, each, folder, fewer=fewer)
            except UserError as e:
                error = str(e)
        if self.app.mpi_comm is not None:
            error = self.app.mpi_comm.bcast(error, root=0)
        if error:
            raise UserError(error)
        if self.app.rank == 0 and n and not self.app._checking:
            self.app._message("output: at most %d files of about %s into "
                              "%s" % (n, validate.size_text(each), folder))


def wait_for_ranks(comm, timeout):
    """Wait up to ``timeout`` s for every rank of ``comm`` to get here."""
    if comm is None or comm.Get_size() < 2:
        return
    req = comm.Ibarrier()
    t0 = time.time()
    while not req.Test() and time.time() - t0 < timeout:
        time.sleep(0.01)


def write_bytes(path, data):
    """``data`` at ``path``, written aside and moved in."""
    tmp = path + ".tmp"
    with open(tmp, "wb") as f:
        f.write(data)
    os.replace(tmp, path)


def write_json(path, data):
    """``data`` as JSON at ``path``, written aside and moved in."""
    write_bytes(path, (json.dumps(_jsonable(data), indent=2) + "\n")
                .encode())


def _jsonable(x):
    if isinstance(x, dict):
        return {str(k): _jsonable(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [_jsonable(v) for v in x]
    if isinstance(x, (np.floating,)):
        return float(x)
    if isinstance(x, (np.integer,)):
        return int(x)
    if isinstance(x, np.ndarray):
        return x.tolist()
    if isinstance(x, float) and not np.isfinite(x):
        return None
    return x
