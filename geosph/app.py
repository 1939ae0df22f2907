"""Application base for geosph scenes: options, validation, the geostatic
settling stage and the run summary.

A scene subclasses :class:`GeoApplication`, builds its particles with
:mod:`geosph.geometry`, its scheme with :class:`geosph.scheme.GeoScheme`,
and writes what it measured with :meth:`GeoApplication.write_summary`.
"""
import json
import os
import sys
import time

import numpy as np
from compyle.config import get_config
from pysph.solver.application import Application

from .guard import RunGuard, Unstable

__all__ = ["GeoApplication", "UserError"]


class UserError(ValueError):
    """Bad input: reported as one line, no traceback, exit status 2."""


class GeoApplication(Application):
    """PySPH Application with geosph's defaults and checks.

    * the neighbour-list cache is on (SPEC section 8: 1.25-1.4x);
    * a requested ``--timestep`` above the CFL bound is refused unless
      ``--allow-large-dt`` is given;
    * invalid input ends the run with a one-line message before any step.
    """

    #: one-line description shown by ``geosph run``
    description = ""

    def initialize(self):
        self.cache_nnps = True
        self._wall_start = None

    # -- options -----------------------------------------------------------
    def _setup_argparse(self):
        super()._setup_argparse()
        # passes 1-2 run on ghosts; their sums need 3 kernel radii of halo
        self.arg_parse.set_defaults(ghost_layers=3)
        self.arg_parse.add_argument(
            "--allow-large-dt", action="store_true", dest="allow_large_dt",
            default=False,
            help="accept a --timestep above the CFL bound a h / c")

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
        try:
            self.setup(argv)
        except (UserError, ValueError) as e:
            self._fail(e)
        self._wall_start = time.time()
        try:
            self.solve()
        except Unstable as e:
            self.wall_time = time.time() - self._wall_start
            self._stop_unstable(e)
        self.wall_time = time.time() - self._wall_start
        self.finish()

    def _stop_unstable(self, e):
        """Report, record how the run ended, keep the files, exit 3."""
        stats = self.run_statistics()
        if self.rank == 0:
            files = self.output_files
            sys.stderr.write("geosph: error: %s\n" % e)
            sys.stderr.write("geosph: last good output: %s\n"
                             % (files[-1] if files else "none"))
            stats.update(scene=type(self).__name__, status="unstable",
                         unstable=e.info,
                         last_good_output=files[-1] if files else None)
            self.write_summary(stats)
        sys.exit(3)

    def guarded_arrays(self):
        """Names of the arrays the run guard watches (the scheme's soils)."""
        return list(self.scheme.soils)

    def _setup_solver_callbacks(self, obj):
        super()._setup_solver_callbacks(obj)
        if obj is self and getattr(self, "_guard", None) is None:
            self._guard = RunGuard(self, self.guarded_arrays(),
                                   vmax=self.scheme.material.sound_speed)
            self.solver.add_post_step_callback(self._guard)

    def _fail(self, e):
        if self.rank == 0:
            sys.stderr.write("geosph: error: %s\n" % e)
        sys.exit(2)

    def configure_scheme(self):
        self.check_time_step()

    def _create_particles(self, particle_factory, *args, **kw):
        def factory(*a, **k):
            # GPU backends: the host values the scene set must reach the
            # device before PySPH's first pull (geosph.gpu)
            from .gpu import push_initial_state
            arrays = particle_factory(*a, **k)
            push_initial_state(arrays)
            return arrays
        super()._create_particles(factory, *args, **kw)
        # properties and output arrays the scheme needs, on every rank
        self.scheme.setup_properties(self.particles)

    def finish(self):
        """Called once after the solve on every rank (override)."""

    # -- helpers for scenes --------------------------------------------------
    def real_mask(self, pa):
        return pa.tag == 0

    def allreduce_sum(self, value):
        if self.comm is None:
            return value
        from mpi4py import MPI
        return self.comm.allreduce(value, op=MPI.SUM)

    def output_path(self, name):
        return os.path.join(self.output_dir, name)

    def write_summary(self, data, name="summary.json"):
        """Write ``data`` as JSON in the output folder (rank 0 only)."""
        if self.rank != 0:
            return None
        path = self.output_path(name)
        tmp = path + ".tmp"
        with open(tmp, "w") as f:
            json.dump(_jsonable(data), f, indent=2, sort_keys=False)
            f.write("\n")
        os.replace(tmp, path)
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
        return dict(status="completed",
                    particles=counts, particles_total=total, steps=steps,
                    dt=float(solver.dt), t_end=float(solver.t),
                    wall_time_s=wall,
                    particle_steps_per_s=(total * steps / wall
                                          if wall > 0 else None),
                    ranks=self.num_procs,
                    openmp=bool(get_config().use_openmp),
                    omp_threads=(int(os.environ.get("OMP_NUM_THREADS", 0))
                                 or os.cpu_count()) if get_config().use_openmp
                    else 1)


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
