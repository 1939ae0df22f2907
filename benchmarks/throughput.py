"""Throughput benchmark: particle-steps per second of geosph against PySPH.

Scene: a 10 m x 5 m backfill at dx = 0.1 m (5,000 soil particles) on a rough
base between rough side walls (``wall_layers_needed(1.5)`` layers: 2,
408 wall particles), Table 1
Drucker-Prager soil (E = 26 MPa, nu = 0.3, rho = 2000, phi = 23.1, psi =
10.6, c = 0), gravity on, no damping, Bonet-Lok correction on, started from
a K0 stress state (``sigma_yy = -rho g depth``, ``sigma_xx = sigma_zz = K0
sigma_yy``, ``K0 = 1 - sin phi``).

Baseline: PySPH's own ``ElasticSolidsScheme`` (``pysph.sph.solid_mech.basic``;
EPEC integrator, i.e. two evaluations per step) on the same lattice: the
same 5,000 particles as an elastic block, the same wall particles as
its ``solids``, the same kernel (WendlandQuintic) and ``h = 1.5 dx``, so both
see identical neighbour lists.  It has no gravity; the block starts with a
small velocity field so the arithmetic is not all zeros.

Two modes:

* driver (default, ``python benchmarks/throughput.py [--steps N]
  [--repeats R] [--groups main,variants,scaling,load] [--wait-idle S]
  [--json PATH]``): compiles every configuration once, then runs each as
  its own subprocess, in ``R`` interleaved rounds (the fastest of each
  counts), collects the JSON each writes, prints a table, writes the
  current file ``benchmarks/results/throughput.json`` and adds the run's
  figures (``headline``) to ``benchmarks/results/throughput_history.jsonl``
  (a run of part of the benchmark, ``--only`` or ``--groups``, adds to
  the history only; ``--json PATH`` writes there instead, and nothing
  else).  Groups: ``main`` -- geosph
  serial, ``--openmp`` with 1 and 2 threads, ``mpirun -np 2`` at 5k and
  20k particles, the step as it was before the neighbour skin (search
  every step), PySPH's elastic scheme serial / 2 threads, two serial
  runs side by side and the lock-step job of ``lockstep.py`` with 1 and 2
  threads at 5k and 20k (the machine's ceilings for two independent and
  for two synchronised streams of work); ``load`` -- serial, 2 threads
  and the threads geosph chooses (``OMP_NUM_THREADS`` unset), each with
  one CPU-bound process the driver starts beside it, and the chosen
  threads on the idle machine; ``variants`` --
  kernel correction off, artificial stress on; ``scaling`` -- serial at
  80k and 320k particles (with the 5k and 20k of ``main``: the scaling
  table, with peak memory and bytes per particle).  Every run records
  wall time, CPU seconds (all threads and ranks), peak RSS, the CPU
  load of other processes during it and the CPU time the hypervisor took
  from the VM (steal, also over the timed steps alone); on a shared
  machine use ``--wait-idle 0`` and compare ratios within one run.
* single run (any PySPH option, or ``--scheme``, or under ``mpirun``)::

      python benchmarks/throughput.py --scheme geosph --openmp --steps 1000
      mpirun --allow-run-as-root -np 2 python benchmarks/throughput.py \\
          --steps 1000 --disable-output --scale 2

  runs ``--warmup`` steps (default 10) and then ``--steps`` timed steps
  (default 1000) and prints (and with ``--result PATH`` writes) the
  throughput.  ``--scale K`` makes the backfill K times as long and high
  (K^2 x 5,000 soil particles), ``--with-artificial-stress`` adds the Peng
  term to the cohesionless soil,
  and geosph's own options (``--no-kernel-correction``,
  ``--neighbour-skin``) apply.  Compilation happens in ``setup`` and is
  never timed; the timer runs between post-step callbacks, so the first
  (warm-up) steps, which build the neighbour structures, are excluded too.
"""
import argparse
import datetime
import json
import os
import platform
import shutil
import subprocess
import sys
import tempfile
import time

import numpy as np

import results_file

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(HERE)

# Scene constants (shared by both schemes).
WIDTH, HEIGHT, DX, HDX = 10.0, 5.0, 0.1, 1.5
G = 9.81


def _in_mpi():
    for k in ("OMPI_COMM_WORLD_SIZE", "PMI_SIZE", "PMIX_RANK"):
        if k in os.environ:
            return True
    return False


def _material():
    from geosph.core.materials import DruckerPrager
    return DruckerPrager(E=26e6, nu=0.3, rho=2000.0, phi=23.1, psi=10.6,
                         c=0.0)


def _size(scale=1):
    """Length and height of the backfill ``scale`` times as long and as high
    as the 10 m x 5 m one, in whole particle spacings."""
    return (DX * round(WIDTH * scale / DX), DX * round(HEIGHT * scale / DX))


def _lattice(scale=1):
    """Soil cell centres and the wall parts (base + both sides) of the
    backfill ``scale`` times as long and as high (``scale**2`` times the
    particles; the same dx, h and time step)."""
    from geosph.core.geometry import box_walls, rectangle, wall_layers_needed
    w, hgt = _size(scale)
    x, y = rectangle(0.0, w, 0.0, hgt, DX)
    parts = box_walls(w, hgt, DX, wall_layers_needed(HDX))
    return x, y, parts


# ---------------------------------------------------------------------------
# Single runs
# ---------------------------------------------------------------------------
class _Timing:
    """Post-step callback recording a wall-clock stamp after every step,
    and the CPU time and the hypervisor's steal (/proc/stat) at the first
    step, at the end of the warm-up and at the last step only
    (``process_time`` costs about 1 ms a call in an MPI process, which
    would be counted against the step)."""

    def __init__(self, marks=()):
        self.stamps = []
        self.cpu = {}
        self.steal = {}
        self.marks = set(marks)

    def __call__(self, solver):
        self.stamps.append(time.perf_counter())
        if len(self.stamps) in self.marks:
            self.cpu[len(self.stamps)] = time.process_time()
            self.steal[len(self.stamps)] = _proc_stat_busy_s()[1]


def _bench_options(group, steps=1000, warmup=10):
    group.add_argument("--scheme", choices=["geosph", "elastic"],
                       default="geosph",
                       help="geosph (default) or PySPH's ElasticSolidsScheme")
    group.add_argument("--steps", type=int, default=steps,
                       help="timed steps (default %d)" % steps)
    group.add_argument("--warmup", type=int, default=warmup,
                       help="untimed steps before the timed ones "
                       "(default %d)" % warmup)
    group.add_argument("--result", default=None,
                       help="write the result as JSON to this path "
                       "(rank 0)")
    group.add_argument("--scale", type=float, default=1,
                       help="backfill SCALE times as long and high "
                       "(SCALE^2 x 5,000 soil particles; default 1; "
                       "4.47: 100k, 14.14: 1M)")
    group.add_argument("--with-artificial-stress", action="store_true",
                       dest="artificial_stress", default=False,
                       help="geosph: assemble the artificial stress too "
                       "(a c = 0 soil does not need it)")
    group.add_argument("--softening", action="store_true", default=False,
                       help="geosph: the soil softens (friction 23.1 to "
                       "20 deg between plastic strains 0.01 and 0.1: the "
                       "strain-softening law's cost)")


class _BenchMixin:
    """Timing and reporting shared by both benchmark applications."""

    def _bench_setup(self):
        o = self.options
        if o.steps < 1 or o.warmup < 0:
            raise ValueError("--steps must be >= 1 and --warmup >= 0")
        self.timing = _Timing(marks=(1, o.warmup, o.warmup + o.steps))
        self.solver.add_post_step_callback(self.timing)
        self.solver.set_max_steps(o.warmup + o.steps)
        self.solver.tf = 1e30

    def _bench_solve(self):
        t0 = time.perf_counter()
        self.solver.solve(False)
        t1 = time.perf_counter()
        o = self.options
        st = self.timing.stamps
        if len(st) != o.warmup + o.steps:
            raise RuntimeError("ran %d steps, expected %d"
                               % (len(st), o.warmup + o.steps))
        start = st[o.warmup - 1] if o.warmup > 0 else t0
        cpu = self.timing.cpu
        self._cpu_timed = cpu[o.warmup + o.steps] - cpu[max(o.warmup, 1)]
        # CPU time the hypervisor took from this VM (all its vCPUs) during
        # the timed steps
        s0 = self.timing.steal.get(max(o.warmup, 1))
        s1 = self.timing.steal.get(o.warmup + o.steps)
        self._steal_timed = (None if s0 is None or s1 is None
                             else s1 - s0)
        return st[-1] - start, t1 - t0

    def _reduce(self, value, op):
        if self.comm is None:
            return value
        from mpi4py import MPI
        return self.comm.allreduce(value, op=getattr(MPI, op))

    def _report(self, soil_name, wall_name, evaluations, extra):
        from geosph.core.gpu import on_device
        o = self.options
        timed, total = self._bench_solve()
        timed = self._reduce(timed, "MAX")
        total = self._reduce(total, "MAX")
        # CPU seconds of all processes and threads over the timed steps
        # (less sensitive to other load than the wall time), peak memory
        import resource
        cpu = self._reduce(self._cpu_timed, "SUM")
        rss = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024
        rss_total = self._reduce(rss, "SUM")
        nbytes = sum(pa.get_carray(p).get_npy_array().nbytes
                     for pa in self.particles for p in pa.properties)
        nbytes = self._reduce(nbytes, "SUM")
        counts = {}
        finite = True
        vmax = 0.0
        for pa in self.particles:
            if on_device(pa):
                pa.gpu.pull("tag", "u", "v")   # the host copy is stale
            real = pa.tag == 0
            counts[pa.name] = int(self._reduce(int(np.count_nonzero(real)),
                                               "SUM"))
            if pa.name == soil_name:
                u, v = pa.u[real], pa.v[real]
                finite = finite and bool(np.all(np.isfinite(u)) and
                                         np.all(np.isfinite(v)))
                if len(u):
                    vmax = max(vmax, float(np.sqrt(u * u + v * v).max()))
        finite = bool(self._reduce(int(not finite), "SUM") == 0)
        vmax = self._reduce(vmax, "MAX")
        n_soil = counts.get(soil_name, 0)
        n_all = sum(counts.values())
        # the distribution of the timed steps' wall times: on a VM whose
        # vCPUs are stalled now and then (benchmarks/README.md, section 3)
        # the median step says what the code does between the stalls
        st = np.diff(self.timing.stamps[max(o.warmup - 1, 0):])
        if not len(st):                     # one step, no warm-up
            st = np.array([timed])
        med = float(np.median(st))
        from compyle.config import get_config
        res = dict(
            scheme=o.scheme, steps=o.steps, warmup=o.warmup,
            evaluations_per_step=evaluations,
            particles=dict(soil=n_soil, wall=counts.get(wall_name, 0),
                           total=n_all),
            ranks=self.num_procs,
            openmp=bool(get_config().use_openmp),
            omp_num_threads=os.environ.get("OMP_NUM_THREADS"),
            cache_nnps=bool(o.cache_nnps),
            dt=float(self.solver.dt),
            timed_s=timed, solve_total_s=total,
            particle_steps_per_s=n_all * o.steps / timed,
            soil_particle_steps_per_s=n_soil * o.steps / timed,
            cpu_timed_s=cpu,
            particle_steps_per_cpu_s=n_all * o.steps / cpu if cpu else None,
            scale=o.scale, peak_rss_bytes=rss_total,
            particle_array_bytes=nbytes,
            particle_array_bytes_per_particle=nbytes / max(n_all, 1),
            finite=finite, vmax_soil=vmax,
            step_ms=dict(p50=1e3 * med,
                         p90=1e3 * float(np.percentile(st, 90)),
                         p99=1e3 * float(np.percentile(st, 99)),
                         max=1e3 * float(st.max())),
            slow_steps=int(np.count_nonzero(st > 3.0 * med)),
            slow_steps_share_of_time=float(st[st > 3.0 * med].sum() /
                                           st.sum()),
            particle_steps_per_s_median_step=n_all / med,
            steal_timed_s=self._steal_timed,
            steal_timed=(None if self._steal_timed is None else
                         self._steal_timed / (timed * (os.cpu_count() or 1))))
        res.update(extra)
        builds = getattr(self.solver.integrator, "neighbour_builds", None)
        res["neighbour_builds"] = builds() if builds else None
        if self.rank == 0:
            print("%s: %d steps, %d particles (%d soil), %.3f s -> "
                  "%.4g particle-steps/s (soil only %.4g)"
                  % (o.scheme, o.steps, n_all, n_soil, timed,
                     res["particle_steps_per_s"],
                     res["soil_particle_steps_per_s"]))
            if o.result:
                d = os.path.dirname(os.path.abspath(o.result))
                os.makedirs(d, exist_ok=True)
                with open(o.result, "w") as f:
                    json.dump(res, f, indent=2)
                    f.write("\n")
        return res


def _geosph_app():
    from geosph.run.app import GeoApplication
    from geosph.core.geometry import soil_array, wall_array
    from geosph.core.scheme import GeoScheme

    class GeosphThroughput(_BenchMixin, GeoApplication):
        description = "throughput benchmark: 10 m x 5 m K0 backfill"

        def add_user_options(self, group):
            _bench_options(group)

        def create_scheme(self):
            return GeoScheme(soils=["soil"], walls=["wall"],
                             material=_material(), dx=DX, hdx=HDX,
                             gravity=(0.0, -G), kernel_correction=True,
                             rough_walls=["wall"])

        def consume_user_options(self):
            if self.options.artificial_stress:
                self.scheme.artificial_stress = True
            if self.options.softening:
                from geosph.core.material_file import Softening
                mat = self.scheme.material
                self.scheme.set_materials([mat], [Softening(
                    20.0, min(mat.psi, 20.0), 0.0, 0.01, 0.1)])

        def configure_scheme(self):
            super().configure_scheme()
            self.scheme.configure_solver(tf=1e30, pfreq=10 ** 9)

        def create_particles(self):
            mat = self.scheme.material
            hdx = self.scheme.hdx
            x, y, parts = _lattice(self.options.scale)
            k0 = mat.k0_jaky
            syy = -mat.rho * G * (_size(self.options.scale)[1] - y)
            soil = soil_array("soil", x, y, mat, DX, hdx,
                              stress=(k0 * syy, syy, k0 * syy, 0.0))
            wall = wall_array("wall", parts, mat.rho, DX, hdx)
            return [soil, wall]

        def run(self, argv=None):
            try:
                self.setup(argv)
                self._bench_setup()
                # the step a user's run takes: with the snapshot of the
                # last good state and the signal check
                self.safety.prepare()
            except ValueError as e:
                self._fail(e)
            mat = self.scheme.material
            return self._report("soil", "wall", 1, dict(
                kernel="WendlandQuintic", hdx=self.scheme.hdx, dx=DX,
                kernel_correction=self.scheme.kernel_correction,
                artificial_stress=self.scheme.uses_artificial_stress(),
                softening=self.scheme.softens,
                neighbour_skin=self.scheme.neighbour_skin,
                material=mat.as_dict(), k0=mat.k0_jaky))

    return GeosphThroughput(fname="throughput_geosph")


def _elastic_app():
    from pysph.base.kernels import WendlandQuintic
    from pysph.solver.application import Application
    from pysph.sph.solid_mech.basic import (
        ElasticSolidsScheme, get_particle_array_elastic_dynamics)

    mat = _material()

    class ElasticThroughput(_BenchMixin, Application):

        def add_user_options(self, group):
            _bench_options(group)

        def create_scheme(self):
            return ElasticSolidsScheme(elastic_solids=["solid"],
                                       solids=["wall"], dim=2)

        def configure_scheme(self):
            # the same CFL step as geosph (eq. 44 with a = 0.1)
            dt = mat.critical_dt(HDX * DX, 0.1)
            self.scheme.configure_solver(kernel=WendlandQuintic(dim=2),
                                         dt=dt, tf=1e30, pfreq=10 ** 9)

        def create_particles(self):
            x, y, parts = _lattice(self.options.scale)
            m = mat.rho * DX * DX
            consts = dict(E=mat.E, nu=mat.nu, rho_ref=mat.rho)
            solid = get_particle_array_elastic_dynamics(
                name="solid", x=x, y=y, m=m, h=HDX * DX, rho=mat.rho,
                constants=consts)
            # a small smooth velocity field (1 cm/s), zero at the walls
            solid.u[:] = 0.01 * np.sin(np.pi * x / WIDTH) * \
                np.sin(np.pi * y / HEIGHT)
            solid.v[:] = 0.01 * np.sin(2 * np.pi * x / WIDTH) * \
                np.sin(np.pi * y / HEIGHT)
            xw = np.concatenate([p[0] for p in parts.values()])
            yw = np.concatenate([p[1] for p in parts.values()])
            wall = get_particle_array_elastic_dynamics(
                name="wall", x=xw, y=yw, m=m, h=HDX * DX, rho=mat.rho,
                constants=consts)
            return [solid, wall]

        def run(self, argv=None):
            self.setup(argv)
            self._bench_setup()
            return self._report("solid", "wall", 2, dict(
                kernel="WendlandQuintic", hdx=HDX, dx=DX,
                integrator="EPECIntegrator", material=dict(
                    E=mat.E, nu=mat.nu, rho=mat.rho)))

    return ElasticThroughput(fname="throughput_elastic")


def run_single(argv):
    p = argparse.ArgumentParser(add_help=False)
    p.add_argument("--scheme", default="geosph")
    known, _ = p.parse_known_args(argv)
    if known.scheme == "elastic":
        app = _elastic_app()
    else:
        app = _geosph_app()
    return app.run(argv)


# ---------------------------------------------------------------------------
# Driver
# ---------------------------------------------------------------------------
def _cfg(key, label, scheme="geosph", threads=1, openmp=False, ranks=1,
         extra=(), scale=1, group="main", copies=1, competitor=False):
    """A configuration; ``threads=None``: ``OMP_NUM_THREADS`` unset, so
    geosph chooses the thread count (geosph.run.threads);
    ``competitor``: one CPU-bound process runs beside it, started and
    stopped by the driver."""
    return dict(key=key, label=label, scheme=scheme, threads=threads,
                openmp=openmp, ranks=ranks, extra=list(extra), scale=scale,
                group=group, copies=copies, competitor=competitor)


def _configs(ranks):
    """Every configuration the driver knows; ``group`` selects them:
    ``main`` (the headline numbers and their baselines), ``variants``
    (correction off, artificial stress on), ``scaling`` (particle count)."""
    omp = dict(threads=2, openmp=True)
    old = ["--neighbour-skin", "0"]     # the step as it was: search per step
    c = [
        _cfg("geosph_serial", "geosph serial"),
        _cfg("geosph_omp1", "geosph --openmp, 1 thread", openmp=True),
        _cfg("geosph_omp2", "geosph --openmp, 2 threads", **omp),
        _cfg("geosph_mpi%d" % ranks, "geosph mpirun -np %d" % ranks,
             ranks=ranks),
        _cfg("geosph_noskin_serial", "geosph serial, search every step",
             extra=old),
        _cfg("geosph_noskin_omp2", "geosph 2 thr, search every step",
             extra=old, **omp),
        _cfg("elastic_serial", "PySPH elastic serial", "elastic"),
        _cfg("elastic_omp2", "PySPH elastic --openmp, 2 thr", "elastic",
             **omp),
        _cfg("elastic_cache_omp2", "PySPH elastic omp2 +cache", "elastic",
             extra=["--cache-nnps"], **omp),
        _cfg("geosph_serial_20k", "geosph serial, 20k", scale=2),
        _cfg("geosph_mpi%d_20k" % ranks, "geosph mpirun -np %d, 20k" % ranks,
             ranks=ranks, scale=2),
        _cfg("geosph_omp2_20k", "geosph 2 threads, 20k", scale=2, **omp),
        # the machine's own ceiling for two streams of work: two serial runs
        # side by side share nothing but the hardware (their rates summed)
        _cfg("two_serial_copies", "2 serial runs side by side", copies=2),
        _cfg("two_serial_copies_20k", "2 serial runs side by side, 20k",
             scale=2, copies=2),
        # the ceiling for threads or ranks that meet within every step: a
        # lock-step job with geosph's loop structure and no overhead, 1 and
        # 2 threads (lockstep.py)
        _cfg("lockstep_serial", "lock-step ceiling job, 1 thread",
             "lockstep"),
        _cfg("lockstep_omp2", "lock-step ceiling job, 2 threads",
             "lockstep", **omp),
        _cfg("lockstep_serial_20k", "lock-step ceiling job, 1 thr, 20k",
             "lockstep", scale=2),
        _cfg("lockstep_omp2_20k", "lock-step ceiling job, 2 thr, 20k",
             "lockstep", scale=2, **omp),
        _cfg("nocorr_serial", "geosph serial, no correction",
             extra=["--no-kernel-correction"], group="variants"),
        _cfg("nocorr_omp2", "geosph 2 thr, no correction",
             extra=["--no-kernel-correction"], group="variants", **omp),
        _cfg("as_serial", "geosph serial, artificial stress",
             extra=["--with-artificial-stress"], group="variants"),
        _cfg("as_omp2", "geosph 2 thr, artificial stress",
             extra=["--with-artificial-stress"], group="variants", **omp),
        _cfg("softening_serial", "geosph serial, strain softening",
             extra=["--softening"], group="variants"),
        _cfg("softening_omp2", "geosph 2 thr, strain softening",
             extra=["--softening"], group="variants", **omp),
        # the ranks waiting the way MPI does (polling all the time) instead
        # of geosph's poll-then-sleep (geosph.core.parallel)
        _cfg("geosph_mpi%d_poll" % ranks, "geosph mpirun -np %d, MPI's "
             "waiting" % ranks, ranks=ranks, extra=["--mpi-wait", "poll"],
             group="variants"),
        _cfg("geosph_mpi%d_20k_poll" % ranks, "geosph mpirun -np %d, 20k, "
             "MPI's waiting" % ranks, ranks=ranks, scale=2,
             extra=["--mpi-wait", "poll"], group="variants"),
    ]
    # a machine that is not idle: one other CPU-bound process beside the
    # run (a second case of a study, a compile), and the threads geosph
    # chooses from the cores free, idle and beside it
    load = dict(group="load", competitor=True)
    c += [
        _cfg("load_serial", "geosph serial, 1 other process", **load),
        _cfg("load_omp2", "geosph 2 threads, 1 other process", threads=2,
             openmp=True, **load),
        _cfg("load_omp_auto", "geosph --openmp (threads chosen), 1 other",
             threads=None, openmp=True, **load),
        _cfg("idle_omp_auto", "geosph --openmp (threads chosen), idle",
             threads=None, openmp=True, group="load"),
    ]
    # 5k and 20k serial are in "main"
    for k in (4, 8):
        c.append(_cfg("scaling_%dk" % (5 * k * k), "geosph serial, %dk"
                      % (5 * k * k), scale=k, group="scaling"))
    return c


#: the serial runs that make the scaling table, by scene scale
SCALING_KEYS = {1: "geosph_serial", 2: "geosph_serial_20k", 4: "scaling_80k",
                8: "scaling_320k"}


def _command(scheme, openmp, ranks, steps, warmup, result, outdir, extra,
             scale=1):
    if scheme == "lockstep":    # the machine's ceiling (lockstep.py)
        cmd = [sys.executable, os.path.join(HERE, "lockstep.py"),
               "--steps", str(steps), "--warmup", str(warmup),
               "--scale", str(scale)]
        return cmd + (["--result", result] if result else [])
    cmd = [sys.executable, os.path.abspath(__file__), "--scheme", scheme,
           "--steps", str(steps), "--warmup", str(warmup),
           "--disable-output", "-q", "-d", outdir, "--scale", str(scale)]
    if result:
        cmd += ["--result", result]
    cmd.append("--openmp" if openmp else "--no-openmp")
    cmd += extra
    if ranks > 1:
        cmd = ["mpirun", "--allow-run-as-root", "-np", str(ranks),
               "-x", "OMP_NUM_THREADS"] + cmd
    return cmd


def _proc_stat_busy_s():
    """``(busy, steal)``: CPU-seconds all CPUs of this VM spent busy since
    boot, and the seconds the hypervisor took them away for other guests
    (the ``steal`` column of /proc/stat; a stolen vCPU does not run, so
    that is not counted as busy); ``(None, None)`` where unreadable."""
    try:
        with open("/proc/stat") as f:
            v = [float(x) for x in f.readline().split()[1:]]
        steal = v[7] if len(v) > 7 else 0.0
        busy = sum(v[:7]) - v[3] - v[4]
        tck = os.sysconf("SC_CLK_TCK")
        return busy / tck, steal / tck
    except (OSError, ValueError, IndexError):
        return None, None


def _children_cpu_s():
    import resource
    r = resource.getrusage(resource.RUSAGE_CHILDREN)
    return r.ru_utime + r.ru_stime


#: the competing process of the ``load`` group: one core kept busy
COMPETITOR = [sys.executable, "-c", "while True: pass"]


def _run(cmd, threads, timeout, competitor=False):
    """Run ``cmd``; returns (rc, stdout, stderr, wall, foreign, steal),
    where ``foreign`` is the CPU used by other processes during the run and
    ``steal`` the CPU time the hypervisor took from this VM, both as
    fractions of all CPUs over the run (load checks: close to 0 on a
    quiet machine; with ``competitor`` the competing process counts as
    foreign load).  ``threads=None`` leaves ``OMP_NUM_THREADS`` unset."""
    env = dict(os.environ)
    env.pop("OMP_NUM_THREADS", None)
    if threads is not None:
        env["OMP_NUM_THREADS"] = str(threads)
    env.setdefault("PYTHONPATH", ROOT)
    rival = subprocess.Popen(COMPETITOR) if competitor else None
    try:
        return _timed_run(cmd, env, timeout)
    finally:
        if rival is not None:
            rival.kill()
            rival.wait()


def _timed_run(cmd, env, timeout):
    (b0, s0), c0 = _proc_stat_busy_s(), _children_cpu_s()
    t0 = time.time()
    try:
        p = subprocess.run(cmd, env=env, cwd=ROOT, capture_output=True,
                           text=True, timeout=timeout)
        rc, out, err = p.returncode, p.stdout, p.stderr
    except subprocess.TimeoutExpired as e:
        rc, out, err = "timeout", e.stdout or "", e.stderr or ""
        if isinstance(out, bytes):
            out = out.decode(errors="replace")
        if isinstance(err, bytes):
            err = err.decode(errors="replace")
    wall = time.time() - t0
    (b1, s1), c1 = _proc_stat_busy_s(), _children_cpu_s()
    foreign = steal = None
    if b0 is not None and b1 is not None and wall > 0:
        ncpu = wall * (os.cpu_count() or 1)
        foreign = max(0.0, ((b1 - b0) - (c1 - c0)) / ncpu)
        steal = max(0.0, (s1 - s0) / ncpu)
    return rc, out, err, wall, foreign, steal


def _git_commit():
    """``HEAD`` of the checkout, with ``+dirty`` for uncommitted changes
    under geosph/ or in this script (what the timed runs execute)."""
    try:
        head = subprocess.run(["git", "rev-parse", "--short", "HEAD"],
                              cwd=ROOT, capture_output=True, text=True,
                              timeout=20).stdout.strip()
        dirty = subprocess.run(["git", "status", "--porcelain", "geosph",
                                "benchmarks/throughput.py"], cwd=ROOT,
                               capture_output=True, text=True,
                               timeout=20).stdout.strip()
        return (head + ("+dirty" if dirty else "")) or None
    except (OSError, subprocess.SubprocessError):
        return None


def _cpu_busy(interval=1.0):
    """Fraction of all CPUs busy over ``interval`` seconds (/proc/stat)."""
    def read():
        with open("/proc/stat") as f:
            v = [float(x) for x in f.readline().split()[1:]]
        idle = v[3] + (v[4] if len(v) > 4 else 0.0)
        return sum(v), idle
    try:
        t0, i0 = read()
        time.sleep(interval)
        t1, i1 = read()
    except (OSError, ValueError, IndexError):
        return None
    return 1.0 - (i1 - i0) / max(t1 - t0, 1e-9)


def _wait_idle(limit_s, threshold=0.15):
    """Wait (up to ``limit_s``) until the machine is idle; returns the
    last busy fraction seen."""
    t_end = time.time() + limit_s
    busy = _cpu_busy()
    warned = False
    while busy is not None and busy > threshold and time.time() < t_end:
        if not warned:
            print("machine busy (%.0f%% of all CPUs); waiting up to %.0f s "
                  "for it to go idle ..." % (100 * busy, limit_s),
                  flush=True)
            warned = True
        time.sleep(4.0)
        busy = _cpu_busy()
    return busy


def _fmt(x, spec="%.3g"):
    return "-" if x is None else spec % x


def _steps_for(cfg, steps):
    """Timed steps of a configuration: about the same particle-steps at
    every scale (at least 20 steps)."""
    return max(20, steps // (cfg["scale"] ** 2))


def _run_config(cfg, a, tmp, tries):
    res_path = os.path.join(tmp, "%s_%d.json" % (cfg["key"], tries))
    cmd = _command(cfg["scheme"], cfg["openmp"], cfg["ranks"],
                   _steps_for(cfg, a.steps), a.warmup, res_path,
                   os.path.join(tmp, cfg["key"]), cfg["extra"], cfg["scale"])
    busy = _wait_idle(a.wait_idle) if a.wait_idle > 0 else _cpu_busy(0.5)
    print("running %-36s ..." % cfg["label"], end="", flush=True)
    if cfg.get("copies", 1) > 1:
        return _run_copies(cfg, a, tmp, tries, busy)
    rc, out, err, dur, foreign, steal = _run(cmd, cfg["threads"], a.timeout,
                                             cfg.get("competitor", False))
    if rc == 0 and os.path.exists(res_path):
        with open(res_path) as f:
            res = json.load(f)
        res["cpu_busy_before"] = busy
        res["foreign_cpu_during"] = foreign
        res["steal_during"] = steal
        # the load group's own competitor is the load it measures
        res["disturbed"] = (foreign or 0.0) > (
            0.6 if cfg.get("competitor") else 0.1)
        print(" %6.2f s timed, %.4g p-steps/s, %.4g per CPU-s, at the "
              "median step %.4g, %d steps > 3x median, steal %.0f%% "
              "(%.0f%% in the timed steps)%s"
              % (res["timed_s"], res["particle_steps_per_s"],
                 res["particle_steps_per_cpu_s"] or 0.0,
                 res["particle_steps_per_s_median_step"],
                 res["slow_steps"], 100 * (steal or 0.0),
                 100 * (res.get("steal_timed") or 0.0),
                 "  (other load %.0f%%)" % (100 * foreign)
                 if res["disturbed"] else ""))
        return res, None
    print(" FAILED (rc=%s)" % rc)
    return None, dict(command=" ".join(cmd), returncode=rc,
                      stderr_tail=err[-3000:], stdout_tail=out[-1500:])


def _run_copies(cfg, a, tmp, tries, busy):
    """Several identical runs at once; their rates are summed."""
    env = dict(os.environ, OMP_NUM_THREADS=str(cfg["threads"]))
    env.setdefault("PYTHONPATH", ROOT)
    procs, paths = [], []
    s0, t0 = _proc_stat_busy_s()[1], time.time()
    for k in range(cfg["copies"]):
        path = os.path.join(tmp, "%s_%d_%d.json" % (cfg["key"], tries, k))
        cmd = _command(cfg["scheme"], cfg["openmp"], cfg["ranks"],
                       _steps_for(cfg, a.steps), a.warmup, path,
                       os.path.join(tmp, "%s_%d" % (cfg["key"], k)),
                       cfg["extra"], cfg["scale"])
        procs.append(subprocess.Popen(cmd, env=env, cwd=ROOT,
                                      stdout=subprocess.DEVNULL,
                                      stderr=subprocess.PIPE, text=True))
        paths.append(path)
    errs = [p.communicate(timeout=a.timeout)[1] for p in procs]
    s1, wall = _proc_stat_busy_s()[1], time.time() - t0
    if any(p.returncode != 0 for p in procs) or not all(
            os.path.exists(x) for x in paths):
        print(" FAILED")
        return None, dict(copies=cfg["copies"], stderr_tail=[
            e[-1500:] for e in errs])
    rs = [json.load(open(x)) for x in paths]
    res = dict(rs[0])
    res["particle_steps_per_s"] = sum(r["particle_steps_per_s"] for r in rs)
    res["particle_steps_per_s_median_step"] = sum(
        r["particle_steps_per_s_median_step"] for r in rs)
    # the step-time distribution of each copy (not the first one's alone)
    for k in ("step_ms", "slow_steps", "slow_steps_share_of_time"):
        res[k] = [r[k] for r in rs]
    res["particle_steps_per_cpu_s"] = None
    res["copies_particle_steps_per_s"] = [r["particle_steps_per_s"]
                                          for r in rs]
    res["cpu_busy_before"] = busy
    res["foreign_cpu_during"] = None
    res["steal_during"] = (None if s0 is None or s1 is None else
                           max(0.0, (s1 - s0) / (wall * (os.cpu_count()
                                                         or 1))))
    res["disturbed"] = False
    print(" %.4g p-steps/s together (%s), steal %.0f%%" % (
        res["particle_steps_per_s"], ", ".join(
            "%.4g" % r for r in res["copies_particle_steps_per_s"]),
        100 * (res["steal_during"] or 0.0)))
    return res, None


def run_driver(argv):
    p = argparse.ArgumentParser(
        description="geosph throughput benchmark driver (see module doc)",
        allow_abbrev=False)   # a mistyped option is an error, not a guess
    p.add_argument("--steps", type=int, default=1000,
                   help="timed steps per run at 5k particles; larger scenes "
                   "run about the same particle-steps (default 1000)")
    p.add_argument("--warmup", type=int, default=10,
                   help="untimed steps before the timed ones (default 10)")
    p.add_argument("--repeats", type=int, default=2,
                   help="rounds over all configurations (interleaved, so "
                   "other load hits all alike); the fastest counts "
                   "(default 2)")
    p.add_argument("--np", type=int, default=2, dest="ranks",
                   help="MPI ranks for the mpirun rows (default 2)")
    p.add_argument("--timeout", type=float, default=900.0,
                   help="seconds allowed per subprocess (default 900)")
    p.add_argument("--json", default=None,
                   help="write the results here instead (default: %s, "
                   "replaced by a whole run, and a line of %s)"
                   % (os.path.relpath(results_file.current_path(
                       "throughput"), ROOT), os.path.relpath(
                       results_file.history_path("throughput"), ROOT)))
    p.add_argument("--wait-idle", type=float, default=600.0,
                   help="before each timed run wait up to this many seconds "
                   "for other load to go away (default 600; 0 on a shared "
                   "machine)")
    p.add_argument("--groups", default="main,variants,scaling,load",
                   help="configuration groups to run (default all: "
                   "main,variants,scaling,load)")
    p.add_argument("--only", default=None,
                   help="comma-separated config keys to run")
    a = p.parse_args(argv)

    configs = _configs(a.ranks)
    groups = set(a.groups.split(","))
    known = {c["group"] for c in configs}
    if groups - known:
        p.error("--groups %s: no such group; valid: %s"
                % (",".join(sorted(groups - known)), ",".join(sorted(known))))
    configs = [c for c in configs if c["group"] in groups]
    if a.only:
        keep = set(a.only.split(","))
        keys = {c["key"] for c in configs}
        if keep - keys:
            p.error("--only %s: no such configuration in groups %s; valid: "
                    "%s" % (",".join(sorted(keep - keys)),
                            ",".join(sorted(groups)), ",".join(sorted(keys))))
        configs = [c for c in configs if c["key"] in keep]
    whole = not a.only and groups == known
    git_commit = _git_commit()
    tmp = tempfile.mkdtemp(prefix="geosph_throughput_")
    runs = {c["key"]: [] for c in configs}
    failures = {}
    try:
        # 1. compile every distinct module once (never timed)
        compiled = set()
        for c in configs:
            eqs = tuple(x for x in c["extra"] if x in (
                "--no-kernel-correction", "--with-artificial-stress"))
            ck = (c["scheme"], c["openmp"], c["ranks"] > 1, eqs)
            if ck in compiled:
                continue
            compiled.add(ck)
            print("compiling %s (openmp=%s, mpi=%s %s) ..."
                  % (c["scheme"], c["openmp"], c["ranks"] > 1,
                     " ".join(eqs)), flush=True)
            rc, out, err, dur, _, _ = _run(
                _command(c["scheme"], c["openmp"], c["ranks"], 1, 0, None,
                         os.path.join(tmp, "compile"), list(eqs)), 1,
                a.timeout)
            if rc != 0:
                print("  compile run failed (rc=%s):\n%s" % (rc, err[-2000:]))
        # 2. timed runs, interleaved rounds
        for r in range(max(a.repeats, 1)):
            print("round %d of %d" % (r + 1, a.repeats), flush=True)
            for c in configs:
                if c["key"] in failures:
                    continue
                res, fail = _run_config(c, a, tmp, r)
                if fail:
                    failures[c["key"]] = fail
                else:
                    runs[c["key"]].append(res)
    finally:
        shutil.rmtree(tmp, ignore_errors=True)

    results = {}
    for c in configs:
        rs = runs[c["key"]]
        if not rs:
            continue
        best = dict(max(rs, key=lambda x: x["particle_steps_per_s"]))
        best.update(label=c["label"], group=c["group"],
                    omp_num_threads=str(c["threads"]),
                    command=" ".join(_command(
                        c["scheme"], c["openmp"], c["ranks"],
                        _steps_for(c, a.steps), a.warmup, None, "OUT",
                        c["extra"], c["scale"])),
                    all_particle_steps_per_s=[
                        x["particle_steps_per_s"] for x in rs],
                    all_particle_steps_per_s_median_step=[
                        x.get("particle_steps_per_s_median_step")
                        for x in rs],
                    all_steal_timed=[x.get("steal_timed") for x in rs],
                    best_particle_steps_per_s_median_step=max(
                        x.get("particle_steps_per_s_median_step") or 0.0
                        for x in rs),
                    best_particle_steps_per_cpu_s=max(
                        x["particle_steps_per_cpu_s"] or 0.0 for x in rs),
                    disturbed_runs=sum(x["disturbed"] for x in rs),
                    max_foreign_cpu_during=max(
                        [x.get("foreign_cpu_during") or 0.0 for x in rs]),
                    steal_during=[x.get("steal_during") for x in rs])
        results[c["key"]] = best

    def rate(k, cpu=False, median=False):
        if k not in results:
            return None
        if median:
            return results[k]["best_particle_steps_per_s_median_step"]
        return results[k]["best_particle_steps_per_cpu_s" if cpu
                          else "particle_steps_per_s"]

    def ratio(a_, b_, cpu=False, median=False):
        x, y = rate(a_, cpu, median), rate(b_, cpu, median)
        return x / y if x and y else None

    mpi = "geosph_mpi%d" % a.ranks
    summary = dict(
        geosph_over_elastic_serial=ratio("geosph_serial", "elastic_serial"),
        geosph_over_elastic_omp2=ratio("geosph_omp2", "elastic_omp2"),
        geosph_over_elastic_cache_omp2=ratio("geosph_omp2",
                                             "elastic_cache_omp2"),
        geosph_openmp2_speedup=ratio("geosph_omp2", "geosph_serial"),
        geosph_openmp2_speedup_20k=ratio("geosph_omp2_20k",
                                         "geosph_serial_20k"),
        geosph_openmp1_over_serial=ratio("geosph_omp1", "geosph_serial"),
        machine_two_stream_ceiling=ratio("two_serial_copies",
                                         "geosph_serial"),
        machine_two_stream_ceiling_20k=ratio("two_serial_copies_20k",
                                             "geosph_serial_20k"),
        geosph_mpi_speedup_5k=ratio(mpi, "geosph_serial"),
        geosph_mpi_speedup_20k=ratio(mpi + "_20k", "geosph_serial_20k"),
        mpi_sleep_over_poll_5k=ratio(mpi, mpi + "_poll"),
        mpi_sleep_over_poll_20k=ratio(mpi + "_20k", mpi + "_20k_poll"),
        skin_over_search_every_step_serial=ratio(
            "geosph_serial", "geosph_noskin_serial"),
        skin_over_search_every_step_omp2=ratio(
            "geosph_omp2", "geosph_noskin_omp2"),
        skin_over_search_every_step_serial_cpu=ratio(
            "geosph_serial", "geosph_noskin_serial", cpu=True),
        no_correction_over_correction_serial=ratio("nocorr_serial",
                                                   "geosph_serial"),
        artificial_stress_over_without_serial=ratio("as_serial",
                                                    "geosph_serial"),
        softening_over_without_serial=ratio("softening_serial",
                                            "geosph_serial"),
        softening_over_without_omp2=ratio("softening_omp2", "geosph_omp2"),
        elastic_openmp2_speedup=ratio("elastic_omp2", "elastic_serial"),
        # the same from the median step of each run (the VM's stalls left
        # out: what the code reaches between them)
        geosph_openmp2_speedup_median_step=ratio(
            "geosph_omp2", "geosph_serial", median=True),
        geosph_mpi_speedup_20k_median_step=ratio(
            mpi + "_20k", "geosph_serial_20k", median=True),
        machine_two_stream_ceiling_20k_median_step=ratio(
            "two_serial_copies_20k", "geosph_serial_20k", median=True),
        # a job with geosph's loops, neighbour gathers and step length and
        # nothing else (lockstep.py): what such a code reaches here now
        machine_lockstep_ceiling=ratio("lockstep_omp2", "lockstep_serial"),
        machine_lockstep_ceiling_20k=ratio("lockstep_omp2_20k",
                                           "lockstep_serial_20k"),
        machine_lockstep_ceiling_median_step=ratio(
            "lockstep_omp2", "lockstep_serial", median=True),
        machine_lockstep_ceiling_20k_median_step=ratio(
            "lockstep_omp2_20k", "lockstep_serial_20k", median=True),
    )
    s_ = summary

    def share(x, y):
        return s_[x] / s_[y] if s_[x] and s_[y] else None

    # a machine that is not idle (the load group)
    summary.update(
        loaded_openmp2_over_serial=ratio("load_omp2", "load_serial"),
        loaded_openmp_chosen_over_serial=ratio("load_omp_auto",
                                               "load_serial"),
        idle_openmp_chosen_speedup=ratio("idle_omp_auto", "geosph_serial"))
    summary.update(
        geosph_openmp2_share_of_lockstep_ceiling=share(
            "geosph_openmp2_speedup", "machine_lockstep_ceiling"),
        geosph_mpi_20k_share_of_lockstep_ceiling=share(
            "geosph_mpi_speedup_20k", "machine_lockstep_ceiling_20k"))

    def per_round(a_, b_):
        xs = [x["particle_steps_per_s"] for x in runs.get(a_, [])]
        ys = [y["particle_steps_per_s"] for y in runs.get(b_, [])]
        return [x / y for x, y in zip(xs, ys)] or None

    # every round's own ratio (its runs follow each other within minutes)
    summary["per_round"] = dict(
        openmp2_speedup=per_round("geosph_omp2", "geosph_serial"),
        mpi_speedup_20k=per_round(mpi + "_20k", "geosph_serial_20k"),
        lockstep_ceiling=per_round("lockstep_omp2", "lockstep_serial"),
        lockstep_ceiling_20k=per_round("lockstep_omp2_20k",
                                       "lockstep_serial_20k"))
    r_omp = rate("geosph_omp2")
    summary["targets"] = dict(
        omp2_at_least_1_5M=None if r_omp is None else r_omp >= 1.5e6,
        openmp_speedup_at_least_1_7=None if s_["geosph_openmp2_speedup"]
        is None else s_["geosph_openmp2_speedup"] >= 1.7,
        mpi2_20k_at_least_1_6=None if s_["geosph_mpi_speedup_20k"] is None
        else s_["geosph_mpi_speedup_20k"] >= 1.6,
        # --openmp as geosph runs it: 1.7x serial when idle, and no slower
        # than 0.95x serial beside one other CPU-bound process
        openmp_idle_at_least_1_7=None
        if s_["idle_openmp_chosen_speedup"] is None
        else s_["idle_openmp_chosen_speedup"] >= 1.7,
        openmp_loaded_at_least_0_95=None
        if s_["loaded_openmp_chosen_over_serial"] is None
        else s_["loaded_openmp_chosen_over_serial"] >= 0.95)
    # the same two ratios between the VM's stalls (benchmarks/README.md,
    # section 3); the targets above count the stalls
    summary["targets_at_the_median_step"] = dict(
        openmp_speedup_at_least_1_7=None
        if s_["geosph_openmp2_speedup_median_step"] is None
        else s_["geosph_openmp2_speedup_median_step"] >= 1.7,
        mpi2_20k_at_least_1_6=None
        if s_["geosph_mpi_speedup_20k_median_step"] is None
        else s_["geosph_mpi_speedup_20k_median_step"] >= 1.6)
    # scaling: cost per particle-step and memory against particle count
    scaling = []
    for k in (1, 2, 4, 8):
        r = results.get(SCALING_KEYS[k])
        if r:
            scaling.append(dict(
                particles=r["particles"]["total"],
                particle_steps_per_s=r["particle_steps_per_s"],
                us_per_particle_step=1e6 / r["particle_steps_per_s"],
                particle_steps_per_cpu_s=r["best_particle_steps_per_cpu_s"],
                peak_rss_bytes=r["peak_rss_bytes"],
                particle_array_bytes_per_particle=r[
                    "particle_array_bytes_per_particle"]))
    if len(scaling) > 1:
        lo, hi = scaling[0], scaling[-1]
        summary["peak_rss_bytes_per_particle_marginal"] = (
            (hi["peak_rss_bytes"] - lo["peak_rss_bytes"]) /
            (hi["particles"] - lo["particles"]))
    busy = [x.get("foreign_cpu_during") or 0.0 for rs in runs.values()
            for x in rs]
    steal = [x["steal_during"] for rs in runs.values() for x in rs
             if x.get("steal_during") is not None]
    out = dict(
        benchmark="geosph throughput",
        date=datetime.datetime.now().astimezone().isoformat(
            timespec="seconds"),
        machine=dict(platform=platform.platform(),
                     python=platform.python_version(),
                     cpu_count=os.cpu_count(),
                     cpu_model=results_file.cpu_model(),
                     hostname=platform.node(),
                     other_load_mean=(sum(busy) / len(busy) if busy
                                      else None),
                     other_load_max=max(busy) if busy else None,
                     steal_mean=(sum(steal) / len(steal) if steal
                                 else None),
                     steal_max=max(steal) if steal else None),
        settings=dict(steps=a.steps, warmup=a.warmup, repeats=a.repeats,
                      width=WIDTH, height=HEIGHT, dx=DX, hdx=HDX,
                      groups=sorted(groups)),
        results=results, summary=summary, scaling=scaling,
        failures=failures)
    try:
        import pysph
        out["machine"]["pysph"] = pysph.__version__
    except Exception:
        pass
    out["code"] = dict(commit=git_commit, commit_after=_git_commit())
    path = results_file.save("throughput", out, a.json,
                             figures=headline(out), current=whole)
    _print_tables(out, configs, path)
    return out


#: what a configuration's entry says of its set-up rather than measures
#: (the same for every run of that key): left out of the history line
_SETUP_KEYS = frozenset((
    "command", "label", "group", "scheme", "material", "kernel", "hdx",
    "dx", "kernel_correction", "artificial_stress", "neighbour_skin", "k0",
    "evaluations_per_step", "cache_nnps", "openmp", "omp_num_threads",
    "ranks", "scale", "warmup", "integrator", "loops", "work_per_loop"))


def headline(out):
    """The figures of a driver run that its history line keeps: every
    configuration's measured rates (each round's too), times, memory and
    steal, the summary ratios and targets, the scaling table, the failed
    keys and the code measured; the set-up of each configuration
    (``_configs``) and the commands are left out."""
    results = {}
    for key, r in out["results"].items():
        r = {k: v for k, v in r.items() if k not in _SETUP_KEYS}
        if isinstance(r.get("particles"), dict):
            r["particles"] = r["particles"].get("total")
        results[key] = r
    st = out.get("settings", {})
    return dict(settings=dict(steps=st.get("steps"),
                              repeats=st.get("repeats"),
                              groups=st.get("groups")),
                results=results, summary=out.get("summary"),
                scaling=out.get("scaling"),
                failures={k: f.get("returncode") for k, f in
                          (out.get("failures") or {}).items()},
                code=out.get("code"))


def _print_tables(out, configs, path):
    results, s = out["results"], out["summary"]
    print()
    m = out["machine"]
    print("%s, %s CPUs, %s; other load during the runs: mean %s, max %s "
          "of all CPUs; taken by the hypervisor (steal): mean %s, max %s"
          % (m["cpu_model"], m["cpu_count"], out["date"],
             _fmt(m["other_load_mean"], "%.2f"),
             _fmt(m["other_load_max"], "%.2f"),
             _fmt(m.get("steal_mean"), "%.2f"),
             _fmt(m.get("steal_max"), "%.2f")))
    hdr = "%-36s %7s %5s %6s %10s %10s %8s" % (
        "configuration", "parts", "thr", "steps", "p-steps/s",
        "per CPU-s", "RSS MB")
    print(hdr)
    print("-" * len(hdr))
    for c in configs:
        r = results.get(c["key"])
        if r:
            print("%-36s %7d %5s %6d %10.4g %10.4g %8.0f" % (
                c["label"], r["particles"]["total"],
                "%dx%s" % (c["ranks"], c["threads"] or "auto"), r["steps"],
                r["particle_steps_per_s"],
                r["best_particle_steps_per_cpu_s"],
                (r["peak_rss_bytes"] or 0) / 2 ** 20))
        else:
            print("%-36s %s" % (c["label"], "FAILED" if c["key"] in
                                out["failures"] else "not run"))
    print()
    for k, v in s.items():
        if k == "per_round":
            for q, xs in v.items():
                if xs:
                    print("%-44s %s" % ("per round: " + q, ", ".join(
                        "%.3g" % x for x in xs)))
        elif not k.startswith("targets"):
            print("%-44s %s" % (k, _fmt(v, "%.3g")))
    print("targets: %s" % s["targets"])
    print("targets at the median step: %s" % s["targets_at_the_median_step"])
    if out["scaling"]:
        print("\nscaling (serial): particles, us per particle-step, "
              "peak RSS MB, particle-array bytes per particle")
        for r in out["scaling"]:
            print("  %8d %8.3f %8.0f %8.0f" % (
                r["particles"], r["us_per_particle_step"],
                r["peak_rss_bytes"] / 2 ** 20,
                r["particle_array_bytes_per_particle"]))
    for key, f in out["failures"].items():
        print("\n%s FAILED (rc=%s): %s\n%s" % (key, f["returncode"],
                                                f["command"],
                                                f["stderr_tail"][-1500:]))
    print("\nwrote %s" % (path or "the history only (part of the "
                            "benchmark)"))


def main(argv=None):
    argv = sys.argv[1:] if argv is None else argv
    driver_opts = {"--steps", "--warmup", "--repeats", "--np", "--timeout",
                   "--json", "--only", "--wait-idle", "--groups", "-h",
                   "--help", "--driver"}
    names = [x.split("=", 1)[0] for x in argv if x.startswith("-")]
    # an option of the driver alone (--repeats, --only, ...) means the
    # driver, whose parser then names a mistyped option as unknown
    driver_only = driver_opts - {"--steps", "--warmup", "-h", "--help",
                                 "--driver"}
    single = _in_mpi() or "--scheme" in names or (
        any(n not in driver_opts for n in names) and
        not any(n in driver_only for n in names))
    if single and "--driver" not in names:
        run_single(argv)
    else:
        run_driver([x for x in argv if x != "--driver"])


if __name__ == "__main__":
    main()
