"""The application base of geosph scenes.

A scene subclasses :class:`GeoApplication`, builds its particles with
:mod:`geosph.core.geometry` and its scheme with
:class:`geosph.core.scheme.GeoScheme`, and writes what it measured with
:meth:`GeoApplication.write_summary`.  The class is PySPH's
``Application`` with geosph's hooks; the work is done by collaborators:
the command line (:mod:`geosph.run.command_line`, parsed once, and the
run options of :mod:`geosph.run.options`), the output folder
(:class:`~geosph.run.folder.RunFolder`), the safety net of the solve
(:class:`~geosph.run.safety.SafeRun`), the printed lines
(:mod:`geosph.run.messages`) and the run's statistics
(:mod:`geosph.run.statistics`).
"""
import os
import time
import warnings

from pysph.solver.application import Application

from geosph.core.errors import UserError
from geosph.core.gpu import push_initial_state
from geosph.core.parallel import allreduce_sum, set_mpi_wait
from geosph.run.compiles import compiles, watch_compiles
from geosph.io.viewer import write_config
from geosph.run.folder import RunFolder, write_json
from geosph.run.guard import RunGuard, Unstable, padded_box
from geosph.run.messages import report
from geosph.run.command_line import CommandLine
from geosph.run.options import check_run_options, check_time_step
from geosph.run.progress import attach_progress
from geosph.run.restart import Interrupted
from geosph.run.safety import SafeRun
from geosph.run.statistics import run_statistics
from geosph.run.threads import ThreadCount

__all__ = ["GeoApplication"]

# PySPH 1.0b2's output writer makes empty datasets without a dtype, which
# h5py 3 warns about on every run; the files are right
warnings.filterwarnings(
    "ignore", message="Creating a dataset without passing data or dtype")


class GeoApplication(CommandLine, Application):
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

    #: properties of the scene's own the soils' output files carry
    soil_outputs = ()

    def initialize(self):
        self.cache_nnps = True
        self._wall_start = None
        self._checking = False
        self.folder = RunFolder(self)
        self.safety = SafeRun(self)

    def _process_command_line(self):
        """Checks common to every scene, before the scene's own; then, for
        a resumed run, that its settings are those of the run it
        continues."""
        self.check_run_options(self.options)
        set_mpi_wait(self.options.mpi_wait)
        super()._process_command_line()
        self.folder.check_resumed_params()

    #: set by a driver that checks the options of a stage it will resume
    #: (:func:`geosph.run.stages.run_two_stage`)
    resuming = False

    def run_params(self):
        """The settings the results depend on (JSON), ``params.json``,
        compared on a resume; ``None``: not recorded (override)."""
        return None

    def check_run_options(self, o):
        """PySPH's run options and the output folder (before any work)."""
        check_run_options(self, o)
        self.folder.check(o)

    def _resume_dir_for(self, output_dir):
        """The folder ``--resume`` names to continue a run writing into
        ``output_dir`` (a stage of a two-stage run: the top folder)."""
        return os.path.abspath(output_dir)

    def resume_dir(self):
        """The folder ``--resume`` names to continue this run."""
        return self._resume_dir_for(self.output_dir)

    def run(self, argv=None):
        """Set up and solve; bad input ends with one line and status 2."""
        watch_compiles()
        self._compiles_at_start = compiles()
        try:
            self.setup(argv)
            self.safety.restore_restart_state()
            if self.safety.nothing_to_continue():
                return
            self.safety.prepare()
        except (UserError, ValueError) as e:
            self._fail(e)
        self.folder.write_params()
        # the run's step (the solver's own shrinks to land on output times
        # and on the final time)
        self._step_dt = float(self.solver.dt)
        self._wall_start = time.time()
        self.safety.interrupter.install()
        try:
            self.solve()
        except Unstable as e:
            self.wall_time = time.time() - self._wall_start
            self._stop_unstable(e)
        except Interrupted as e:
            self.wall_time = time.time() - self._wall_start
            self.safety.stop_interrupted(e)
        finally:
            self.safety.interrupter.restore()
        self.wall_time = time.time() - self._wall_start
        self._progress.finish(self.solver)
        self.finish()
        self.folder.tidy()

    def _stop_unstable(self, e):
        """The guard stopped the run: last good state, summary, exit 3
        (a scene may add to it)."""
        self.safety.stop_unstable(e)

    def estimate_arrays(self):
        """Particle arrays like this run's, for :meth:`planned_outputs`
        before the run makes its own (the scene's particles with the
        scheme's properties; a staged scene's geometry, not its saved
        state, which may not exist yet)."""
        arrays = self.create_particles()
        self.scheme.setup_properties(arrays)
        return arrays

    def check_options(self, argv=None):
        """Check ``argv`` (or the options a driver handed in) as :meth:`run`
        would, making no particles: a driver checks every stage first."""
        if argv is not None:
            self.parsed = None
            self.set_args(argv)
        self._checking = True
        try:
            self._parse_command_line(force=True)
            self._process_command_line()
        except (UserError, ValueError) as e:
            self._fail(e)
        finally:
            self._checking = False

    def guarded_arrays(self):
        """Names of the arrays the run guard watches (the scheme's soils)."""
        return list(self.scheme.soils)

    def domain_box(self):
        """``(xmin, xmax, ymin, ymax)`` no soil particle may leave: the
        particles' box widened by its larger side (override)."""
        return padded_box(self.particles, pad=1.0, comm=self.mpi_comm)

    def solve(self):
        """PySPH's ``Application.solve`` without its progress bar (geosph's
        progress lines say how far a stage is); a test in ``test_cli.py``
        fails if PySPH's own ``solve`` changes what it does."""
        start = time.time()
        self.solver.solve(show_progress=False)
        took = time.time() - start
        self._message("Run took: %.5f secs" % took)
        self._write_info(self.info_filename, completed=True, cpu_time=took)
        self._stop_interfaces()
        self._write_profile_info()

    def _message(self, msg):
        """Print a message once, as "geosph: ..." (:mod:`~.messages`)."""
        report(self, msg)

    def _setup_solver_callbacks(self, obj):
        super()._setup_solver_callbacks(obj)
        if obj is self and getattr(self, "_guard", None) is None:
            self._guard = RunGuard(self, self.guarded_arrays(),
                                   vmax=self.scheme.material.sound_speed,
                                   box=self.domain_box())
            self.solver.add_post_step_callback(self._guard)
            self._progress = attach_progress(self)
            self._threads = ThreadCount.wanted(self)
            if self._threads is not None:
                self.solver.add_post_step_callback(self._threads)

    def _setup_parallel_manager_and_initial_load_balance(self):
        super()._setup_parallel_manager_and_initial_load_balance()
        pm = getattr(self, "parallel_manager", None)
        if pm is not None:
            # Zoltan accepts 10 % imbalance by default: every rank waits for
            # the slowest at each exchange, so ask for 2 %
            pm.pz.Zoltan_Set_Param("IMBALANCE_TOL", "1.02")

    def _fail(self, e):
        """Bad input: one line, the folder as it was, exit status 2."""
        self.folder.refuse(e)

    def configure_scheme(self):
        """Refuse a ``--timestep`` above the CFL bound (a scene that
        overrides this calls it first)."""
        check_time_step(self)

    def _create_particles(self, particle_factory, *args, **kw):
        def factory(*a, **k):
            # GPU backends: the host values the scene set must reach the
            # device before PySPH's first pull (geosph.core.gpu)
            arrays = particle_factory(*a, **k)
            push_initial_state(arrays)
            return arrays
        super()._create_particles(factory, *args, **kw)
        if self.options.restart_file:
            self.safety.restart_step()
        # properties and output arrays the scheme needs, on every rank
        self.scheme.setup_properties(self.particles)
        for pa in self.particles:
            if pa.name in self.scheme.soils and self.soil_outputs:
                pa.add_output_arrays(list(self.soil_outputs))

    def customize_output(self):
        """Write the ``pysph view`` configuration (:mod:`geosph.io.viewer`)."""
        write_config(self)

    def finish(self):
        """Called once after the solve on every rank (override)."""

    def real_mask(self, pa):
        """Mask of the particles this rank owns (not ghosts)."""
        return pa.tag == 0

    @property
    def mpi_comm(self):
        """The communicator of a parallel run, ``None`` on one process (a
        collective on one rank is pure cost)."""
        comm = getattr(self, "comm", None)
        if comm is None or comm.Get_size() < 2:
            return None
        return comm

    def allreduce_sum(self, value):
        """``value`` summed over the MPI ranks (itself in a serial run)."""
        return allreduce_sum(self.mpi_comm, value)

    def output_path(self, name):
        """``name`` inside the run's output folder."""
        return os.path.join(self.output_dir, name)

    def scene_name(self):
        """The scene's name (``geosph run NAME``, the summaries)."""
        return self.fname

    def write_summary(self, data, name="summary.json"):
        """Write ``data`` as JSON in the output folder (rank 0 only)."""
        if self.rank != 0:
            return None
        path = self.output_path(name)
        write_json(path, data)
        return path

    def run_statistics(self):
        """Particle counts, steps, wall time and particle-steps per second
        (collective: every rank calls it)."""
        return run_statistics(self)
