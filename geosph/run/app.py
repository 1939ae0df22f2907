"""Application base for geosph scenes: options, validation, the geostatic
settling stage and the run summary.

A scene subclasses :class:`GeoApplication`, builds its particles with
:mod:`geosph.core.geometry`, its scheme with :class:`geosph.core.scheme.GeoScheme`,
and writes what it measured with :meth:`GeoApplication.write_summary`.
"""
import argparse
import json
import math
import os
import sys
import time
import warnings

import numpy as np
from compyle.config import get_config
from pysph.solver.application import Application

from geosph.run import validate
from geosph.run.guard import RunGuard, Unstable, padded_box
from geosph.core.parallel import MPI_WAIT_MODES, SPIN_S, set_mpi_wait
from geosph.run.progress import (add_progress_options, attach_progress,
                                 reached_end)
from geosph.run.restart import (PARTIAL, Interrupted, Interrupter, Snapshot,
                                install_atomic_output, read_extra_state)
from geosph.io.files import latest_output, output_file
from geosph.core.errors import UserError


#: PySPH's start-up lines that geosph's own lines restate: logged, not
#: printed ("No of particles:" blocks too)
BANNER_LOGGED_ONLY = ("Generating output in ", "Run took: ")


class _CompileCounter(object):
    """Counts the generated modules compyle compiles in this process."""

    def __init__(self):
        self.count = 0


_COMPILES = _CompileCounter()


def _watch_compiles():
    """Count compiles where compyle decides them (``ExtModule.build``
    compiles when forced or when its module is missing or stale), so the
    count does not depend on the log level."""
    from compyle.ext_module import ExtModule
    if getattr(ExtModule.build, "geosph_counts", False):
        return
    build = ExtModule.build

    def counted_build(self, force=False):
        if force or self.should_recompile():
            _COMPILES.count += 1
        return build(self, force)
    counted_build.geosph_counts = True
    ExtModule.build = counted_build


def setup_line(seconds, compiled):
    """The set-up line geosph prints: its time, and whether it compiled
    generated code (on any rank)."""
    text = "geosph: set up in %.1f s" % seconds
    if compiled:
        text += (" (compiling the equations: a first run of this code or "
                 "build; later runs reuse the compiled modules)")
    return text

__all__ = ["GeoApplication", "UserError", "option_value", "resume_elsewhere",
           "strip_options", "strip_run_location"]

# PySPH 1.0b2's output writer makes empty datasets without a dtype, which
# h5py 3 warns about on every run; the files are right
warnings.filterwarnings(
    "ignore", message="Creating a dataset without passing data or dtype")


def strip_options(argv, names, flags=()):
    """``argv`` without the options in ``names`` and their values, and
    without the flags (options without a value) in ``flags``."""
    out, skip = [], False
    for a in argv or ():
        if skip:
            skip = False
            continue
        key = a.split("=")[0]
        if key in names:
            skip = "=" not in a
            continue
        if key in flags:
            continue
        out.append(a)
    return out


def option_value(argv, *names):
    """The value ``argv`` gives the option ``names`` (the last one given,
    in any of argparse's spellings), or ``None`` where it gives none: an
    option given with its default value is still given."""
    p = argparse.ArgumentParser(add_help=False, allow_abbrev=False)
    p.add_argument(*names, dest="value", default=None)
    return p.parse_known_args(list(argv or ()))[0].value


def strip_run_location(argv):
    """``argv`` without the options that say where a run writes or what
    it continues (``-d``, ``--directory``, ``--resume``, ``--overwrite``):
    the options that make a run what it is."""
    return strip_options(argv, ("-d", "--directory", "--resume"),
                         flags=("--overwrite",))


def _recorded_state(argv, init_from):
    """``argv`` with the folder of its ``--init-from`` replaced by the
    absolute state file ``params.json`` recorded (the path as typed was
    relative to where that run was started)."""
    if (not init_from or not os.path.isabs(init_from)
            or option_value(argv, "--init-from") is None):
        return list(argv)
    return ["--init-from", init_from] + strip_options(argv, ("--init-from",))


def resume_elsewhere(resume, output_dir):
    """The message refusing ``--resume DIR`` with ``-d`` another folder
    (the run's earlier files, its settings and its analysis are in DIR)."""
    return ("--resume %s continues the run in that folder and writes into "
            "it; -d %s names another one: leave -d out (or give -d %s)"
            % (resume, output_dir, resume))


class GeoApplication(Application):
    """PySPH Application with geosph's defaults and checks.

    * the neighbour-list cache is on (one search serves every group);
    * a requested ``--timestep`` above the CFL bound is refused unless
      ``--allow-large-dt`` is given;
    * invalid input ends the run with a one-line message before any step;
    * output files are written atomically; the run guard stops an unstable
      run (exit 3) and writes the last good state; SIGTERM/Ctrl-C stop at a
      step boundary with a final output (exit 128 + signal number), and
      ``--resume DIR`` continues from the last output in ``DIR``;
    * ``summary.json`` says how the run ended (``status``).
    """

    #: one-line description shown by ``geosph run``
    description = ""
    #: whether the scene reads its own output files (its analysis, the
    #: settled state): then ``--disable-output`` is refused
    needs_output = False
    #: the option that spaces this scene's output files (named when the
    #: planned outputs would not fit on the disk)
    output_option = "--pfreq"

    def initialize(self):
        self.cache_nnps = True
        self._wall_start = None
        self._checking = False

    # -- options -----------------------------------------------------------
    def _setup_argparse(self):
        super()._setup_argparse()
        # the ghosts are refreshed by message (geosph.core.parallel) and the
        # walls' groups also run on ghost walls, so the halo needs two
        # kernel radii (plus the skin): two layers of cells one kernel
        # radius wide (the halo is rebuilt rarely, so the partition is
        # rebalanced at every rebuild)
        # OpenMP: each thread takes one contiguous block of every array in
        # every loop (PySPH's default hands out chunks of 64 on demand), so
        # a thread finds its particles and most of their neighbours in its
        # own cache from one loop to the next and the short per-particle
        # loops cost no chunk hand-out (benchmarks/README.md, section 3:
        # 6-16 % a step at 5k particles with 2 threads, 4-22 % at 20k)
        # GPU backends always in double precision: in single precision a
        # position near 10 m is resolved to 1e-6 m, about what a particle
        # moves in one step at the paper's wall speed (0.01 m/s x 1.3e-4 s
        # at dx = 0.1 m), so slow loading would be lost to round-off
        self.arg_parse.set_defaults(ghost_layers=2, parallel_scale_factor=1.0,
                                    lb_freq=1, omp_schedule="static",
                                    use_double=True)
        self.arg_parse.add_argument(
            "--allow-large-dt", action="store_true", dest="allow_large_dt",
            default=False,
            help="accept a --timestep above the CFL bound a h / c")
        self.arg_parse.add_argument(
            "--mpi-wait", choices=MPI_WAIT_MODES, default="sleep",
            dest="mpi_wait",
            help="how an MPI rank waits for the others: 'sleep' polls for "
            "up to %g ms, then sleeps between polls (default: on a VM a "
            "rank polling for a late one makes the hypervisor take more CPU "
            "time, geosph.core.parallel); 'poll' uses MPI's own waiting"
            % (1e3 * SPIN_S))
        add_progress_options(self.arg_parse)
        self.arg_parse.add_argument(
            "--resume", default=None, dest="resume", metavar="DIR",
            help="continue the run whose output is in DIR from its last "
            "output file, writing into DIR (with the same options)")
        self.arg_parse.add_argument(
            "--overwrite", action="store_true", default=False,
            dest="overwrite",
            help="delete the output files of an earlier run in the output "
            "folder before starting (without it such a folder is refused)")
        # options are matched in full: an abbreviation would slip past
        # geosph's own reading of argv (--fidelity, the two-stage driver)
        self.arg_parse.allow_abbrev = False
        parser = self.arg_parse
        # PySPH's usage line and description name a script and
        # "/path/to/your/python %prog": say how a geosph scene is run
        parser.prog = "geosph run %s" % self.fname
        parser.formatter_class = HelpFormatter
        what = self.description[:1].upper() + self.description[1:]
        parser.description = (
            "%s. In parallel: mpirun -np 2 geosph run %s [options] (MPI "
            "ranks), or --openmp (threads)." % (what, self.fname))

        def error(message):
            # argparse's own errors (unknown option, bad number): one line
            if self.rank == 0:
                sys.stderr.write("geosph: error: %s (-h lists the options)\n"
                                 % message)
            sys.exit(2)
        parser.error = error

    def _process_command_line(self):
        """Checks common to every scene, before the scene's own; then, for
        a resumed run, that its settings are those of the run it
        continues."""
        self.check_run_options(self.options)
        set_mpi_wait(self.options.mpi_wait)
        super()._process_command_line()
        self.check_resumed_params()

    #: set by a driver that checks the options of a stage it will resume
    #: (:func:`geosph.run.stages.run_two_stage`)
    resuming = False

    def run_params(self):
        """The settings of this run that its results depend on (a dict
        that JSON can hold), written to ``params.json`` before the solve
        and compared with it when the run is resumed; ``None``: not
        recorded (override)."""
        return None

    def _params_json(self):
        p = self.run_params()
        if p is None:
            return None
        # the step (--rescale-dt, a deliberate change at a restart, is not
        # part of it)
        p = dict(p, time_step=self.run_time_step(),
                 command=strip_run_location(
                     getattr(self, "command_argv", None) or self.args))
        return json.loads(json.dumps(p))

    def check_resumed_params(self):
        """Refuse to resume a run with settings other than its own."""
        o = self.options
        if not (o.resume or self.resuming):
            return
        path = os.path.join(os.path.abspath(o.output_dir), "params.json")
        now = self._params_json()
        if now is None or not os.path.exists(path):
            return
        with open(path) as f:
            then = json.load(f)
        if then.get("start") == "k0" and "k0" not in then:
            then["k0"] = "jaky"     # the only K0 before --k0 (2026-12-13)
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
            command = _recorded_state(command, then.get("init_from"))
            raise UserError(
                "--resume %s: this run's settings differ from the run it "
                "would continue (%s); give that run's options: %s"
                % (self.resume_dir(), "; ".join(diff),
                   " ".join(command) or "see params.json"))

    def write_params(self):
        """``params.json`` of this run (rank 0, before the solve)."""
        p = self._params_json()
        if p is None or self.rank != 0:
            return
        write_json(self.output_path("params.json"), p)

    def _resume_dir_for(self, output_dir):
        """The folder ``--resume`` names to continue a run writing into
        ``output_dir`` (a stage of a two-stage run: the top folder)."""
        return os.path.abspath(output_dir)

    def resume_dir(self):
        """The folder ``--resume`` names to continue this run."""
        return self._resume_dir_for(self.output_dir)

    def check_run_options(self, o):
        """PySPH's run options and the output folder (before any work)."""
        if o.final_time is not None:
            validate.positive("--tf", o.final_time, "s")
        if o.freq is not None:
            validate.at_least("--pfreq", o.freq, 1)
        if o.max_steps is not None:
            # a run of no step has nothing to write or analyse
            validate.at_least("--max-steps", o.max_steps, 1)
        if getattr(o, "kernel", None) not in (None, "WendlandQuintic"):
            # wall layers, neighbour skin and the analyses assume its
            # support of 2 h
            raise UserError("--kernel %s is not supported; geosph uses "
                            "WendlandQuintic (support 2 h: the wall layers "
                            "and the analyses are laid out for it)"
                            % o.kernel)
        if getattr(o, "adaptive_timestep", None):
            raise UserError("--adaptive-timestep is not supported; geosph "
                            "steps at the CFL bound dt = a h / c (eq. 44; "
                            "--cfl sets a)")
        validate.positive("--rescale-dt", getattr(o, "rescale_dt", 1.0))
        if getattr(o, "rescale_dt", 1.0) > 1.0 and not getattr(
                o, "allow_large_dt", False):
            raise UserError("--rescale-dt %g makes the restart's time step "
                            "larger than the CFL bound it was written with; "
                            "valid: 0 < rescale <= 1 (or --allow-large-dt)"
                            % o.rescale_dt)
        if self.needs_output and getattr(o, "disable_output", False):
            fewer = ("--pfreq" if self.output_option == "--pfreq" else
                     "--pfreq or %s" % self.output_option)
            raise UserError("--disable-output: this scene reads its output "
                            "files for its results; use %s to write fewer"
                            % fewer)
        self.check_pysph_options(o)
        every = getattr(o, "progress_every", 10.0)
        if every is not None and not every >= 0:
            raise UserError("--progress-every %g is invalid; valid: >= 0 s"
                            % every)
        if getattr(o, "cfl", None) is not None:
            validate.cfl_factor(o.cfl)
        validate.exclusive(o, "--resume", "--restart-file")
        validate.omp_schedule(getattr(o, "omp_schedule", None))
        opencl = getattr(o, "with_opencl", False)
        cuda = getattr(o, "with_cuda", False)
        if (opencl or cuda) and self.num_procs > 1:
            # PySPH 1.0b2's parallel manager moves particles on the host
            # only (with device arrays it stops in its first update)
            raise UserError("--opencl / --cuda run on one process; this run "
                            "has %d MPI ranks: run the GPU on one rank, or "
                            "the ranks without --opencl / --cuda"
                            % self.num_procs)
        validate.gpu_backend(opencl=opencl, cuda=cuda)
        if getattr(o, "ghost_layers", 2) < 2:
            # the walls' groups run on ghost walls (GeoScheme.get_equations)
            raise UserError("--ghost-layers %g is too thin for geosph; valid: "
                            ">= 2 (the walls' values on a rank's ghosts are "
                            "computed from soil up to two kernel radii away)"
                            % o.ghost_layers)
        if o.resume:
            self._find_resume_file(o)
        if o.restart_file:
            output_file("--resume" if o.resume else
                                 "--restart-file", o.restart_file)
        self._note_output_folder()
        # every rank looks before any makes it (bounded wait)
        _wait_for_ranks(self.mpi_comm, 10.0)
        validate.writable_dir(o.output_dir)
        self._clear_earlier = False
        if not (o.restart_file or self.resuming):
            # refused here; with --overwrite the earlier files are removed
            # only once the run is known to fit (_prepare_safe_run)
            validate.fresh_output_dir(
                os.path.abspath(o.output_dir), self.fname,
                overwrite=getattr(o, "overwrite", False), remove=False,
                resume_dir=self._resume_dir_for(o.output_dir))
            self._clear_earlier = (getattr(o, "overwrite", False) and
                                   self.rank == 0 and not self._checking)

    #: the neighbour searches a geosph run may use on the CPU (each ran a
    #: scene with the neighbour skin; the stratified ones lay out their
    #: cells when built, before the skin widens the search, and crash)
    CPU_SEARCHES = ("ll", "box", "sh", "esh", "ci", "sfc", "tree",
                    "comp_tree")

    def check_pysph_options(self, o):
        """PySPH options a geosph scene cannot honour, refused by name."""
        fname = getattr(o, "fname", self.fname)
        if fname != self.fname:
            # the analyses, --resume and --init-from find the files by name
            raise UserError("-o/--fname %s is not supported: this scene "
                            "names its output files %s_<step> and its "
                            "analysis reads them by that name; give another "
                            "folder with -d DIR instead" % (fname, self.fname))
        if getattr(o, "post_process", None):
            raise UserError("--post-process is not supported by geosph "
                            "scenes; 'geosph analyse NAME DIR' recomputes a "
                            "scene's results from its output files")
        if getattr(o, "n_damp", None) is not None:
            validate.at_least("--n-damp", o.n_damp, 0)
        gpu = getattr(o, "with_opencl", False) or getattr(o, "with_cuda",
                                                          False)
        nnps = getattr(o, "nnps", "ll")
        if not gpu and nnps not in self.CPU_SEARCHES:
            why = ("runs on a GPU backend only (with --opencl or --cuda)"
                   if nnps == "gpu_octree" else
                   "is not supported (its cells are laid out before "
                   "geosph widens the search by the neighbour skin)")
            raise UserError("--nnps %s %s; valid on the CPU: %s (default ll)"
                            % (nnps, why, ", ".join(self.CPU_SEARCHES)))
        logfile = getattr(o, "logfile", None)
        if logfile:
            folder = os.path.dirname(os.path.join(
                os.path.abspath(o.output_dir), logfile))
            if folder != os.path.abspath(o.output_dir) and \
                    not os.path.isdir(folder):
                raise UserError("--logfile %s: folder %s does not exist"
                                % (logfile, folder))

    def clear_earlier_run(self):
        """``--overwrite``: remove the earlier run's files (rank 0; never
        the state this run starts from)."""
        if getattr(self, "_clear_earlier", False):
            o = self.options
            validate.fresh_output_dir(
                os.path.abspath(o.output_dir), self.fname, overwrite=True,
                remove=True, keep=(getattr(self, "state", None),))

    def _find_resume_file(self, o):
        d = os.path.abspath(o.resume)
        # -d given (even as the scene's default folder) must be DIR
        given = option_value(self.args, "-d", "--directory") is not None
        if given and os.path.realpath(o.output_dir) != os.path.realpath(d):
            raise UserError(resume_elsewhere(d, os.path.abspath(
                o.output_dir)))
        last = latest_output(d, self.fname)
        if last is None:
            raise UserError("--resume %s: no output file %s_<step> there to "
                            "continue from" % (d, self.fname))
        o.restart_file = last
        if not given:
            o.output_dir = d

    def run_time_step(self):
        """The step this command asks for: ``--timestep`` (checked against
        the CFL bound by :meth:`check_time_step`) or the bound itself."""
        dt = self.options.time_step
        return float(dt if dt is not None else self.scheme.get_timestep())

    def check_time_step(self):
        """Validate ``--timestep`` against the scheme's CFL bound."""
        dt = self.options.time_step
        if dt is None:
            return
        s = self.scheme
        s.material.check_dt(dt, s.h, s.cfl,
                            override=self.options.allow_large_dt)

    # -- running -------------------------------------------------------------
    def run(self, argv=None):
        """Set up and solve; bad input ends with one line and status 2."""
        _watch_compiles()
        self._compiles_at_start = _COMPILES.count
        try:
            self.setup(argv)
            self._restore_restart_state()
            if self._nothing_to_continue():
                return
            self._prepare_safe_run()
        except (UserError, ValueError) as e:
            self._fail(e)
        self.write_params()
        # the run's step (the solver's own shrinks to land on output times
        # and on the final time)
        self._step_dt = float(self.solver.dt)
        self._wall_start = time.time()
        self._interrupter.install()
        try:
            self.solve()
        except Unstable as e:
            self.wall_time = time.time() - self._wall_start
            self._stop_unstable(e)
        except Interrupted as e:
            self.wall_time = time.time() - self._wall_start
            self._stop_interrupted(e)
        finally:
            self._interrupter.restore()
        self.wall_time = time.time() - self._wall_start
        self._progress.finish(self.solver)
        self.finish()
        self._tidy()

    def _nothing_to_continue(self):
        """A resumed run that already reached its end (its final time, or
        the --max-steps given) has no step to make: say so and leave its
        folder as it was -- output files, summary, figures and the wall
        time of the run that made them (exit status 0: the run is done)."""
        s = self.solver
        if not self.options.restart_file:
            return False
        at_end = reached_end(s)
        if not (at_end or s.count >= s.max_steps):
            return False
        if at_end:
            why = "reached its end (t = %g s, step %d)" % (s.t, s.count)
            hint = ""
        else:
            why = ("made the %d steps --max-steps allows (t = %g s of "
                   "%g s)" % (s.max_steps, s.t, s.tf))
            hint = "; give a larger --max-steps to go on"
        if self.rank == 0:
            print("geosph: nothing to continue: the run in %s already %s; "
                  "its output and summary are left as they are%s"
                  % (self.resume_dir(), why, hint))
        _wait_for_ranks(self.mpi_comm, 10.0)
        if self.rank == 0:
            self._remove_setup_files()
        return True

    def _tidy(self):
        """Remove the (empty) folder of partial files."""
        if self.rank == 0:
            try:
                os.rmdir(os.path.join(self.output_dir, PARTIAL))
            except OSError:
                pass

    # -- nothing lost ------------------------------------------------------
    def _stateful_callbacks(self):
        """Callbacks carrying memory between steps (``get_state`` and
        ``set_state``), keyed by class name and position."""
        s = self.solver
        cbs = [c for c in s.pre_step_callbacks + s.post_step_callbacks
               if hasattr(c, "get_state") and hasattr(c, "set_state")]
        return {"%s_%d" % (type(c).__name__, i): c for i, c in enumerate(cbs)}

    def _extra_state(self):
        return dict(scene=type(self).__name__, callbacks={
            k: c.get_state() for k, c in self._stateful_callbacks().items()})

    def _restore_restart_state(self):
        """A restarted run: the file's scene checked, and the memory of
        the callbacks restored (a settling that had ended restores the end
        time it set)."""
        restart = self.options.restart_file
        if not restart:
            return
        state = read_extra_state(restart) if self.rank == 0 else None
        if self.mpi_comm is not None:
            state = self.mpi_comm.bcast(state, root=0)
        scene = state.get("scene")
        if scene not in (None, type(self).__name__):
            raise UserError("%s was written by scene %s, not %s; resume "
                            "it with that scene" % (restart, scene,
                                                    type(self).__name__))
        cbs = self._stateful_callbacks()
        for k, v in state.get("callbacks", {}).items():
            if k in cbs:
                cbs[k].set_state(v)

    def _prepare_safe_run(self):
        """Atomic output, callback state from a restart file, the snapshot
        of the last good state and the signal handling."""
        solver = self.solver
        self.check_output_volume()
        self.clear_earlier_run()
        install_atomic_output(solver, self._extra_state)
        if self.options.restart_file:
            self._message("continuing from %s (t = %g s, step %d)"
                          % (self.options.restart_file, solver.t,
                             solver.count))
        if self.comm is not None:
            # PySPH's command manager (interactive control) broadcasts every
            # step under MPI; geosph does not use it: every 100th step
            solver.command_interval = max(solver.command_interval, 100)
        #: the step this process started from (non-zero when resumed)
        self._start_count = int(solver.count)
        self._interrupter = Interrupter(self.mpi_comm)
        self._snapshot = Snapshot(self)
        solver.add_pre_step_callback(self._interrupter)
        solver.add_pre_step_callback(self._snapshot)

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
        o = self.options
        s = self.solver if self.solver is not None else self.scheme.solver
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
        arrays = self.particles if self.particles else self.estimate_arrays()
        nbytes = 0
        for pa in arrays:
            props = pa.output_property_arrays
            if o.detailed_output or not props:
                props = list(pa.properties)
            # real particles: a rank's ghosts are not written
            for p in props:
                nbytes += pa.get_number_of_particles(real=True) * \
                    pa.get(p, only_real_particles=False).itemsize
        if self.mpi_comm is not None and self.particles:
            nbytes = self.mpi_comm.allreduce(nbytes)
        return int(n), nbytes + 65536

    def estimate_arrays(self):
        """Particle arrays like this run's, for :meth:`planned_outputs`
        before the run makes its own (the scene's particles with the
        scheme's properties; a staged scene's geometry, not its saved
        state, which may not exist yet)."""
        arrays = self.create_particles()
        self.scheme.setup_properties(arrays)
        return arrays

    def check_output_volume(self):
        """Refuse a run whose planned output files do not fit on the disk
        (a mistyped output spacing would fill it and stop mid-run).  Rank
        0, which writes the files, decides for all."""
        folder = os.path.abspath(self.options.output_dir)
        n, each = self.planned_outputs()
        error = None
        if self.rank == 0:
            fewer = ("--pfreq" if self.options.freq is not None
                     else self.output_option)
            try:
                validate.output_volume(n, each, folder, fewer=fewer)
            except UserError as e:
                error = str(e)
        if self.mpi_comm is not None:
            error = self.mpi_comm.bcast(error, root=0)
        if error:
            raise UserError(error)
        if self.rank == 0 and n and not self._checking:
            self._message("output: at most %d files of about %s into %s"
                          % (n, validate.size_text(each), folder))

    def _stop_interrupted(self, e):
        """Write the current (step-boundary) state, record, exit 128+sig."""
        self.solver.dump_output()
        stats = self.run_statistics()
        if self.rank == 0:
            last = latest_output(self.output_dir, self.fname)
            sys.stderr.write("geosph: %s at t = %g s, step %d; state written "
                             "to %s; continue with --resume %s (and the "
                             "same options)\n"
                             % (e, self.solver.t, self.solver.count, last,
                                self.resume_dir()))
            stats.update(scene=self.scene_name(), status="interrupted",
                         signal=signal_name(e.signum), last_output=last,
                         resume="--resume %s" % self.resume_dir())
            self.write_summary(stats)
        self._tidy()
        sys.exit(128 + e.signum)

    def check_options(self, argv):
        """Parse and check ``argv`` as :meth:`run` would, without making
        particles (for a driver that runs several stages: all options are
        checked before the first stage starts)."""
        self.set_args(argv)
        self._checking = True
        try:
            self._parse_command_line(force=True)
            self._process_command_line()
        except (UserError, ValueError) as e:
            self._fail(e)
        finally:
            self._checking = False

    def check_planned_outputs(self):
        """After :meth:`check_options`: refuse now a run whose outputs
        would not fit on the disk (a driver checks a later stage so before
        its first stage starts)."""
        self._checking = True
        try:
            self.check_output_volume()
        except (UserError, ValueError) as e:
            self._fail(e)
        finally:
            self._checking = False

    def _stop_unstable(self, e):
        """Report, write the last good state (the latest snapshot: at
        most ``Snapshot.every`` steps before the failing one), record how
        the run ended, exit 3."""
        self._snapshot.write(self.solver, self._snapshot.extra_state)
        stats = self.run_statistics()
        if self.rank == 0:
            last = latest_output(self.output_dir, self.fname)
            sys.stderr.write("geosph: error: %s\n" % e)
            sys.stderr.write("geosph: last good state: %s\n" % last)
            stats.update(scene=self.scene_name(), status="unstable",
                         unstable=e.info, last_good_output=last)
            self.write_summary(stats)
        self._tidy()
        sys.exit(3)

    def guarded_arrays(self):
        """Names of the arrays the run guard watches (the scheme's soils)."""
        return list(self.scheme.soils)

    def domain_box(self):
        """``(xmin, xmax, ymin, ymax)`` no soil particle may leave: by
        default the box of all particles widened by its larger side on
        every side (scenes with far-moving parts override)."""
        return padded_box(self.particles, pad=1.0, comm=self.mpi_comm)

    def solve(self):
        """PySPH's solve without its progress bar: geosph's own lines
        (``geosph/progress.py``) say how far a stage is, and on a terminal
        the bar's last frame would stay between them."""
        solver = self.solver
        solve = solver.solve
        solver.solve = lambda show_progress=True: solve(show_progress=False)
        try:
            super().solve()
        finally:
            del solver.solve

    def _message(self, msg):
        """PySPH's messages: printed by rank 0 only (PySPH prints ranks 0
        and 1, the same lines twice, each behind "Rank N:"); every rank
        still logs them.  Its start-up banner, which geosph's own lines
        restate (the folder, the particle counts, the run's time), is
        logged only; its set-up time is printed as one geosph line that
        says when the equations were compiled in it; every printed line
        begins with "geosph:"."""
        from pysph.solver.application import logger
        compiled = None
        if msg.startswith("Setup took: "):
            # every rank says this at the same point of the set-up; the
            # rank that compiled may not be rank 0
            compiled = _COMPILES.count > getattr(self, "_compiles_at_start",
                                                 _COMPILES.count)
            if self.mpi_comm is not None:
                compiled = bool(self.mpi_comm.allreduce(int(compiled)))
        if self.num_procs > 1 and self.rank != 0:
            logger.info("Rank %d: %s" % (self.rank, msg))
            return
        if msg.startswith(BANNER_LOGGED_ONLY) or "No of particles:" in msg:
            logger.info(msg)
            return
        if compiled is not None:
            logger.info(msg)
            if not self.options.quiet:
                print(setup_line(float(msg.split()[2]), compiled))
            return
        if not msg.startswith("geosph") and "\n" not in msg:
            msg = "geosph: " + msg
        # printed once, so without PySPH's "Rank 0:" under MPI
        logger.info(msg)
        if not self.options.quiet:
            print(msg)

    def _setup_solver_callbacks(self, obj):
        super()._setup_solver_callbacks(obj)
        if obj is self and getattr(self, "_guard", None) is None:
            self._guard = RunGuard(self, self.guarded_arrays(),
                                   vmax=self.scheme.material.sound_speed,
                                   box=self.domain_box())
            self.solver.add_post_step_callback(self._guard)
            self._progress = attach_progress(self)

    def _setup_parallel_manager_and_initial_load_balance(self):
        super()._setup_parallel_manager_and_initial_load_balance()
        pm = getattr(self, "parallel_manager", None)
        if pm is not None:
            # Zoltan accepts 10 % imbalance by default: every rank waits for
            # the slowest at each exchange, so ask for 2 %
            pm.pz.Zoltan_Set_Param("IMBALANCE_TOL", "1.02")

    def _fail(self, e):
        if self.rank == 0:
            sys.stderr.write("geosph: error: %s\n" % e)
        # the other ranks make the folder too: rank 0 tidies once they
        # are past that (bounded wait: a rank that was not refused does
        # not come)
        _wait_for_ranks(self.mpi_comm, 10.0)
        if self.rank == 0:
            self._remove_setup_files()
        sys.exit(2)

    def _note_output_folder(self):
        """What the output folder holds before this run makes it and
        PySPH's set-up writes its log, info and viewer files there (a
        refused run removes them: :meth:`_remove_setup_files`)."""
        path = os.path.abspath(self.options.output_dir)
        try:
            had = set(os.listdir(path))
            existed = True
        except OSError:     # not there (or removed by a refused rank 0)
            had, existed = set(), False
        self._folder_before = (path, existed, had)
        # set-up rewrites the run's info file ("completed": false, this
        # command's arguments): a refused resume puts the old one back
        try:
            with open(os.path.join(path, self.fname + ".info"), "rb") as f:
                self._info_before = f.read()
        except OSError:
            self._info_before = None

    def _remove_setup_files(self):
        """A run refused after PySPH's set-up leaves the output folder as
        it found it: the files set-up wrote (log, info, viewer script) and
        the folder, if this run made it, are removed; nothing that was
        there before."""
        import logging
        before = getattr(self, "_folder_before", None)
        if before is None:
            return
        path, existed, had = before
        for h in logging.root.handlers[:]:
            name = getattr(h, "baseFilename", "")
            if os.path.dirname(os.path.abspath(name)) == path:
                h.close()
                logging.root.removeHandler(h)
        logfile = getattr(self.options, "logfile", None) or self.fname + ".log"
        info = getattr(self, "_info_before", None)
        if info is not None:
            write_bytes(os.path.join(path, self.fname + ".info"), info)
        for name in (logfile, self.fname + ".info", "mayavi_config.py",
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

    def configure_scheme(self):
        self.check_time_step()

    def _create_particles(self, particle_factory, *args, **kw):
        def factory(*a, **k):
            # GPU backends: the host values the scene set must reach the
            # device before PySPH's first pull (geosph.core.gpu)
            from geosph.core.gpu import push_initial_state
            arrays = particle_factory(*a, **k)
            push_initial_state(arrays)
            return arrays
        super()._create_particles(factory, *args, **kw)
        if self.options.restart_file:
            s = self.solver
            if self.mpi_comm is not None:
                # PySPH sets the restart time and step on rank 0 only;
                # every rank must take the same steps
                s.t, s.dt, s.count = self.mpi_comm.bcast(
                    (float(s.t), float(s.dt), int(s.count)), root=0)
            # the step is this command's (--timestep, checked against the
            # CFL bound, or the bound), not the file's: that one may be a
            # step shortened to land on an output or the old final time
            s.dt = self.run_time_step() * float(
                getattr(self.options, "rescale_dt", 1.0) or 1.0)
        # properties and output arrays the scheme needs, on every rank
        self.scheme.setup_properties(self.particles)

    def customize_output(self):
        """Write the ``pysph view`` configuration (:mod:`geosph.io.viewer`)."""
        from geosph.io.viewer import write_config
        write_config(self)

    def finish(self):
        """Called once after the solve on every rank (override)."""

    # -- helpers for scenes --------------------------------------------------
    def real_mask(self, pa):
        """Mask of the particles this rank owns (not ghosts)."""
        return pa.tag == 0

    @property
    def mpi_comm(self):
        """The communicator of a parallel run, ``None`` on one process
        (PySPH sets ``comm`` whenever mpi4py is installed; a collective on
        one rank is pure cost)."""
        comm = getattr(self, "comm", None)
        if comm is None or comm.Get_size() < 2:
            return None
        return comm

    def allreduce_sum(self, value):
        """``value`` summed over the MPI ranks (itself in a serial run)."""
        comm = self.mpi_comm
        if comm is None:
            return value
        from mpi4py import MPI
        from geosph.core.parallel import allreduce
        total = allreduce(comm, value, MPI.SUM)     # waits as --mpi-wait says
        return int(total) if isinstance(value, (int, np.integer)) else total

    def output_path(self, name):
        """``name`` inside the run's output folder."""
        return os.path.join(self.output_dir, name)

    def scene_name(self):
        """The scene's name, as ``geosph run NAME`` and every summary give
        it."""
        return self.fname

    def write_summary(self, data, name="summary.json"):
        """Write ``data`` as JSON in the output folder (rank 0 only)."""
        if self.rank != 0:
            return None
        path = self.output_path(name)
        write_json(path, data)
        return path

    def run_statistics(self):
        """Particle counts, steps, wall time and particle-steps per second."""
        solver = self.solver
        counts = {}
        for pa in self.particles:
            counts[pa.name] = int(self.allreduce_sum(
                int(np.count_nonzero(self.real_mask(pa)))))
        total = sum(counts.values())
        wall = getattr(self, "wall_time", None) or 0.0
        steps = int(solver.count)
        # a resumed run's wall time is this process's: so is its rate
        done = steps - getattr(self, "_start_count", 0)
        # a run cut short by --max-steps did not reach its end time: its
        # results are those of a partial loading
        short = steps >= solver.max_steps and not reached_end(solver)
        out = dict(status="stopped_at_max_steps" if short else "completed",
                   particles=counts, particles_total=total, steps=steps)
        if short:
            out["t_planned"] = float(solver.tf)
        if done != steps:
            out["steps_this_run"] = done
        out.update(dt=getattr(self, "_step_dt", None) or float(solver.dt),
                   t_end=float(solver.t),
                   wall_time_s=wall,
                   particle_steps_per_s=(total * done / wall
                                         if wall > 0 else None),
                   ranks=self.num_procs,
                   openmp=bool(get_config().use_openmp),
                   omp_threads=(int(os.environ.get("OMP_NUM_THREADS", 0))
                                or os.cpu_count()) if get_config().use_openmp
                   else 1)
        return out


class HelpFormatter(argparse.ArgumentDefaultsHelpFormatter):
    """PySPH's help formatter, which adds ``(default: ...)`` to every
    option, without the defaults that say nothing or mislead: ``None``
    (an option whose default the scene or scheme decides, and whose help
    says it), the switch that turns an on-by-default option off (it
    showed ``--no-kernel-correction ... (default: True)``), and a help
    that already names its default."""

    def _get_help_string(self, action):
        text = action.help or ""
        if (action.default is None or "(default" in text or
                isinstance(action, argparse._StoreFalseAction)):
            return text
        return super()._get_help_string(action)


def _wait_for_ranks(comm, timeout):
    """Wait up to ``timeout`` s for every rank of ``comm`` to get here."""
    if comm is None or comm.Get_size() < 2:
        return
    req = comm.Ibarrier()
    t0 = time.time()
    while not req.Test() and time.time() - t0 < timeout:
        time.sleep(0.01)


def signal_name(signum):
    import signal
    return signal.Signals(signum).name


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
