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
  [--repeats R] [--json PATH]``): compiles every configuration once, then
  runs each as its own subprocess (serial, ``--openmp`` with 1 and 2
  threads, ``mpirun -np 2``, and the baseline serial / 2 threads, with and
  without ``--cache-nnps``), collects the JSON each writes, prints a table
  and writes ``benchmarks/results/throughput.json``.
* single run (any PySPH option, or ``--scheme``, or under ``mpirun``)::

      python benchmarks/throughput.py --scheme geosph --openmp --steps 1000
      mpirun --allow-run-as-root -np 2 python benchmarks/throughput.py \\
          --steps 1000 --disable-output

  runs ``--warmup`` steps (default 10) and then ``--steps`` timed steps
  (default 1000) and prints (and with ``--result PATH`` writes) the
  throughput.  Compilation happens in ``setup`` and is never timed; the
  timer runs between post-step callbacks, so the first (warm-up) steps,
  which build the neighbour structures, are excluded too.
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

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(HERE)
DEFAULT_JSON = os.path.join(HERE, "results", "throughput.json")

# Scene constants (shared by both schemes).
WIDTH, HEIGHT, DX, HDX = 10.0, 5.0, 0.1, 1.5
G = 9.81


def _in_mpi():
    for k in ("OMPI_COMM_WORLD_SIZE", "PMI_SIZE", "PMIX_RANK"):
        if k in os.environ:
            return True
    return False


def _material():
    from geosph.materials import DruckerPrager
    return DruckerPrager(E=26e6, nu=0.3, rho=2000.0, phi=23.1, psi=10.6,
                         c=0.0)


def _lattice():
    """Soil cell centres and the wall parts (base + both sides)."""
    from geosph.geometry import box_walls, rectangle, wall_layers_needed
    x, y = rectangle(0.0, WIDTH, 0.0, HEIGHT, DX)
    parts = box_walls(WIDTH, HEIGHT, DX, wall_layers_needed(HDX))
    return x, y, parts


# ---------------------------------------------------------------------------
# Single runs
# ---------------------------------------------------------------------------
class _Timing:
    """Post-step callback recording a wall-clock stamp after every step."""

    def __init__(self):
        self.stamps = []

    def __call__(self, solver):
        self.stamps.append(time.perf_counter())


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


class _BenchMixin:
    """Timing and reporting shared by both benchmark applications."""

    def _bench_setup(self):
        o = self.options
        if o.steps < 1 or o.warmup < 0:
            raise ValueError("--steps must be >= 1 and --warmup >= 0")
        self.timing = _Timing()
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
        return st[-1] - start, t1 - t0

    def _reduce(self, value, op):
        if self.comm is None:
            return value
        from mpi4py import MPI
        return self.comm.allreduce(value, op=getattr(MPI, op))

    def _report(self, soil_name, wall_name, evaluations, extra):
        o = self.options
        timed, total = self._bench_solve()
        timed = self._reduce(timed, "MAX")
        total = self._reduce(total, "MAX")
        counts = {}
        finite = True
        vmax = 0.0
        for pa in self.particles:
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
            finite=finite, vmax_soil=vmax)
        res.update(extra)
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
    from geosph.app import GeoApplication
    from geosph.geometry import soil_array, wall_array
    from geosph.scheme import GeoScheme

    class GeosphThroughput(_BenchMixin, GeoApplication):
        description = "throughput benchmark: 10 m x 5 m K0 backfill"

        def add_user_options(self, group):
            _bench_options(group)

        def create_scheme(self):
            return GeoScheme(soils=["soil"], walls=["wall"],
                             material=_material(), dx=DX, hdx=HDX,
                             gravity=(0.0, -G), kernel_correction=True)

        def configure_scheme(self):
            super().configure_scheme()
            self.scheme.configure_solver(tf=1e30, pfreq=10 ** 9)

        def create_particles(self):
            mat = self.scheme.material
            hdx = self.scheme.hdx
            x, y, parts = _lattice()
            k0 = mat.k0_jaky
            syy = -mat.rho * G * (HEIGHT - y)
            soil = soil_array("soil", x, y, mat, DX, hdx,
                              stress=(k0 * syy, syy, k0 * syy, 0.0))
            wall = wall_array("wall", parts, mat.rho, DX, hdx)
            return [soil, wall]

        def run(self, argv=None):
            try:
                self.setup(argv)
                self._bench_setup()
            except ValueError as e:
                self._fail(e)
            mat = self.scheme.material
            return self._report("soil", "wall", 1, dict(
                kernel="WendlandQuintic", hdx=self.scheme.hdx, dx=DX,
                kernel_correction=self.scheme.kernel_correction,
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
            x, y, parts = _lattice()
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
def _cpu_model():
    try:
        with open("/proc/cpuinfo") as f:
            for line in f:
                if line.startswith("model name"):
                    return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or None


def _configs(ranks):
    """(key, label, scheme, threads, openmp, ranks, extra PySPH options)"""
    return [
        ("geosph_serial", "geosph serial", "geosph", 1, False, 1, []),
        ("geosph_omp1", "geosph --openmp, 1 thread", "geosph", 1, True, 1,
         []),
        ("geosph_omp2", "geosph --openmp, 2 threads", "geosph", 2, True, 1,
         []),
        ("geosph_mpi%d" % ranks, "geosph mpirun -np %d" % ranks, "geosph",
         1, False, ranks, []),
        ("elastic_serial", "PySPH elastic serial", "elastic", 1, False, 1,
         []),
        ("elastic_omp2", "PySPH elastic --openmp, 2 thr", "elastic", 2,
         True, 1, []),
        ("elastic_cache_serial", "PySPH elastic serial +cache", "elastic",
         1, False, 1, ["--cache-nnps"]),
        ("elastic_cache_omp2", "PySPH elastic omp2 +cache", "elastic", 2,
         True, 1, ["--cache-nnps"]),
    ]


def _command(scheme, openmp, ranks, steps, warmup, result, outdir, extra):
    cmd = [sys.executable, os.path.abspath(__file__), "--scheme", scheme,
           "--steps", str(steps), "--warmup", str(warmup),
           "--disable-output", "-q", "-d", outdir]
    if result:
        cmd += ["--result", result]
    cmd.append("--openmp" if openmp else "--no-openmp")
    cmd += extra
    if ranks > 1:
        cmd = ["mpirun", "--allow-run-as-root", "-np", str(ranks),
               "-x", "OMP_NUM_THREADS"] + cmd
    return cmd


def _proc_stat_busy_s():
    """CPU-seconds all CPUs spent busy since boot (/proc/stat)."""
    try:
        with open("/proc/stat") as f:
            v = [float(x) for x in f.readline().split()[1:]]
        busy = sum(v[:8]) - v[3] - (v[4] if len(v) > 4 else 0.0)
        return busy / os.sysconf("SC_CLK_TCK")
    except (OSError, ValueError, IndexError):
        return None


def _children_cpu_s():
    import resource
    r = resource.getrusage(resource.RUSAGE_CHILDREN)
    return r.ru_utime + r.ru_stime


def _run(cmd, threads, timeout):
    """Run ``cmd``; returns (rc, stdout, stderr, wall, foreign), where
    ``foreign`` is the CPU used by other processes during the run, as a
    fraction of all CPUs (a load check: should be close to 0)."""
    env = dict(os.environ)
    env["OMP_NUM_THREADS"] = str(threads)
    env.setdefault("PYTHONPATH", ROOT)
    b0, c0 = _proc_stat_busy_s(), _children_cpu_s()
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
    b1, c1 = _proc_stat_busy_s(), _children_cpu_s()
    foreign = None
    if b0 is not None and b1 is not None and wall > 0:
        foreign = max(0.0, ((b1 - b0) - (c1 - c0)) /
                      (wall * (os.cpu_count() or 1)))
    return rc, out, err, wall, foreign


def _git_commit():
    """``HEAD`` of the checkout, with ``+dirty`` for uncommitted changes
    under geosph/ or benchmarks/."""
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


def run_driver(argv):
    p = argparse.ArgumentParser(
        description="geosph throughput benchmark driver (see module doc)")
    p.add_argument("--steps", type=int, default=1000,
                   help="timed steps per run (default 1000)")
    p.add_argument("--warmup", type=int, default=10,
                   help="untimed steps before the timed ones (default 10)")
    p.add_argument("--repeats", type=int, default=2,
                   help="timed runs per configuration; the fastest counts "
                   "(default 2)")
    p.add_argument("--np", type=int, default=2, dest="ranks",
                   help="MPI ranks for the mpirun row (default 2)")
    p.add_argument("--timeout", type=float, default=900.0,
                   help="seconds allowed per subprocess (default 900)")
    p.add_argument("--json", default=DEFAULT_JSON,
                   help="where to write the results (default %s)"
                   % os.path.relpath(DEFAULT_JSON, ROOT))
    p.add_argument("--wait-idle", type=float, default=600.0,
                   help="before each timed run wait up to this many seconds "
                   "for other load to go away (default 600)")
    p.add_argument("--only", default=None,
                   help="comma-separated config keys to run (default all)")
    a = p.parse_args(argv)

    configs = _configs(a.ranks)
    if a.only:
        keep = set(a.only.split(","))
        configs = [c for c in configs if c[0] in keep]
    git_commit = _git_commit()
    tmp = tempfile.mkdtemp(prefix="geosph_throughput_")
    results, failures = {}, {}
    try:
        # 1. compile every distinct module once (never timed)
        compiled = set()
        for key, label, scheme, threads, openmp, ranks, extra in configs:
            # an MPI run builds a module of its own
            ck = (scheme, openmp, ranks > 1)
            if ck in compiled:
                continue
            compiled.add(ck)
            print("compiling %s (openmp=%s, mpi=%s) ..."
                  % (scheme, openmp, ranks > 1), flush=True)
            rc, out, err, dur, _ = _run(
                _command(scheme, openmp, ranks, 1, 0, None,
                         os.path.join(tmp, "compile"), []), 1, a.timeout)
            if rc != 0:
                print("  compile run failed (rc=%s):\n%s" % (rc, err[-2000:]))
        # 2. timed runs
        for key, label, scheme, threads, openmp, ranks, extra in configs:
            runs = []
            # a run disturbed by other load (> 10 % of the CPUs) is
            # repeated, up to 3 extra tries; the fastest clean run counts
            clean, tries = 0, 0
            while clean < max(a.repeats, 1) and tries < a.repeats + 3:
                res_path = os.path.join(tmp, "%s_%d.json" % (key, tries))
                tries += 1
                cmd = _command(scheme, openmp, ranks, a.steps, a.warmup,
                               res_path, os.path.join(tmp, key), extra)
                busy = _wait_idle(a.wait_idle)
                print("running %-32s [%d/%d] ..." % (label, clean + 1,
                                                     a.repeats),
                      end="", flush=True)
                rc, out, err, dur, foreign = _run(cmd, threads, a.timeout)
                if rc == 0 and os.path.exists(res_path):
                    with open(res_path) as f:
                        res = json.load(f)
                    res["cpu_busy_before"] = busy
                    res["foreign_cpu_during"] = foreign
                    disturbed = (foreign or 0.0) > 0.1
                    res["disturbed"] = disturbed
                    runs.append(res)
                    clean += not disturbed
                    print(" %.2f s timed, %.4g p-steps/s%s"
                          % (res["timed_s"], res["particle_steps_per_s"],
                             "  (other load %.0f%%: repeating)"
                             % (100 * foreign) if disturbed else ""))
                else:
                    print(" FAILED (rc=%s)" % rc)
                    failures[key] = dict(
                        command=" ".join(cmd), returncode=rc,
                        stderr_tail=err[-3000:], stdout_tail=out[-1500:])
                    break
            if runs and any(not x["disturbed"] for x in runs):
                all_runs = runs
                runs = [x for x in runs if not x["disturbed"]]
            else:
                all_runs = runs
            if runs:
                best = max(runs, key=lambda x: x["particle_steps_per_s"])
                best = dict(best)
                best["label"] = label
                best["omp_num_threads"] = str(threads)
                best["command"] = " ".join(_command(
                    scheme, openmp, ranks, a.steps, a.warmup, None, "OUT",
                    extra))
                best["all_particle_steps_per_s"] = [
                    x["particle_steps_per_s"] for x in all_runs]
                best["disturbed_runs"] = sum(x["disturbed"]
                                             for x in all_runs)
                best["max_cpu_busy_before"] = max(
                    [x.get("cpu_busy_before") or 0.0 for x in runs])
                best["max_foreign_cpu_during"] = max(
                    [x.get("foreign_cpu_during") or 0.0 for x in runs])
                results[key] = best
    finally:
        shutil.rmtree(tmp, ignore_errors=True)

    def rate(k):
        return results[k]["particle_steps_per_s"] if k in results else None

    def ratio(a_, b_):
        x, y = rate(a_), rate(b_)
        return x / y if x and y else None

    mpi_key = "geosph_mpi%d" % a.ranks
    summary = dict(
        geosph_over_elastic_serial=ratio("geosph_serial", "elastic_serial"),
        geosph_over_elastic_omp2=ratio("geosph_omp2", "elastic_omp2"),
        geosph_over_elastic_cache_serial=ratio("geosph_serial",
                                               "elastic_cache_serial"),
        geosph_over_elastic_cache_omp2=ratio("geosph_omp2",
                                             "elastic_cache_omp2"),
        geosph_openmp2_speedup=ratio("geosph_omp2", "geosph_serial"),
        geosph_openmp1_over_serial=ratio("geosph_omp1", "geosph_serial"),
        geosph_mpi_speedup=ratio(mpi_key, "geosph_serial"),
        elastic_openmp2_speedup=ratio("elastic_omp2", "elastic_serial"),
    )
    r_omp = rate("geosph_omp2")
    summary["target_1e6_with_2_threads"] = (None if r_omp is None
                                            else r_omp >= 1e6)
    rs = [summary["geosph_over_elastic_serial"],
          summary["geosph_over_elastic_omp2"]]
    summary["target_2x_elastic"] = (None if None in rs
                                    else min(rs) >= 2.0)
    out = dict(
        benchmark="geosph throughput",
        date=datetime.datetime.now().astimezone().isoformat(
            timespec="seconds"),
        machine=dict(platform=platform.platform(),
                     python=platform.python_version(),
                     cpu_count=os.cpu_count(), cpu_model=_cpu_model(),
                     hostname=platform.node()),
        settings=dict(steps=a.steps, warmup=a.warmup, repeats=a.repeats,
                      width=WIDTH, height=HEIGHT, dx=DX, hdx=HDX),
        results=results, summary=summary, failures=failures)
    try:
        import pysph
        out["machine"]["pysph"] = pysph.__version__
    except Exception:
        pass
    out["code"] = dict(commit=git_commit, commit_after=_git_commit())
    counts = sorted(set(r["particles"]["total"] for r in results.values()))
    if len(counts) > 1:
        out["warning"] = ("the particle count changed between runs (%s): "
                          "the code changed while measuring" % counts)
    os.makedirs(os.path.dirname(os.path.abspath(a.json)), exist_ok=True)
    with open(a.json, "w") as f:
        json.dump(out, f, indent=2)
        f.write("\n")

    # readable table
    print()
    print("%s, %s CPUs, %s" % (out["machine"]["cpu_model"],
                               out["machine"]["cpu_count"], out["date"]))
    print("%d timed steps (+%d warm-up), best of %d"
          % (a.steps, a.warmup, a.repeats))
    hdr = "%-32s %7s %6s %5s %8s %12s %12s" % (
        "configuration", "parts", "evals", "thr", "time s",
        "p-steps/s", "soil p-st/s")
    print(hdr)
    print("-" * len(hdr))
    for key, label, scheme, threads, openmp, ranks, extra in configs:
        if key in results:
            r = results[key]
            print("%-32s %7d %6d %5s %8.3f %12.4g %12.4g" % (
                label, r["particles"]["total"], r["evaluations_per_step"],
                "%dx%d" % (ranks, threads), r["timed_s"],
                r["particle_steps_per_s"], r["soil_particle_steps_per_s"]))
        else:
            print("%-32s %s" % (label, "FAILED" if key in failures
                                else "not run"))
    print()
    s = summary
    print("geosph / PySPH elastic, serial      : %s" %
          _fmt(s["geosph_over_elastic_serial"], "%.2fx"))
    print("geosph / PySPH elastic, 2 threads   : %s" %
          _fmt(s["geosph_over_elastic_omp2"], "%.2fx"))
    print("  (vs elastic with --cache-nnps)    : serial %s, 2 threads %s" %
          (_fmt(s["geosph_over_elastic_cache_serial"], "%.2fx"),
           _fmt(s["geosph_over_elastic_cache_omp2"], "%.2fx")))
    print("geosph OpenMP speed-up (2 thr/serial): %s  (1 thr/serial %s)" %
          (_fmt(s["geosph_openmp2_speedup"], "%.2fx"),
           _fmt(s["geosph_openmp1_over_serial"], "%.2fx")))
    print("geosph MPI speed-up (%d ranks/serial): %s" %
          (a.ranks, _fmt(s["geosph_mpi_speedup"], "%.2fx")))
    print("PySPH elastic OpenMP speed-up        : %s" %
          _fmt(s["elastic_openmp2_speedup"], "%.2fx"))
    def met(v):
        return "n/a" if v is None else ("met" if v else "NOT met")
    print("targets: >= 1e6 p-steps/s with 2 threads: %s; >= 2x elastic "
          "(serial and 2 threads): %s" % (met(s["target_1e6_with_2_threads"]),
                                          met(s["target_2x_elastic"])))
    if out.get("warning"):
        print("WARNING: " + out["warning"])
    loaded = [results[k]["label"] for k in results
              if results[k].get("max_cpu_busy_before", 0) > 0.15 or
              results[k].get("max_foreign_cpu_during", 0) > 0.1]
    if loaded:
        print("WARNING: other load on the machine before: %s"
              % ", ".join(loaded))
    for key, f in failures.items():
        print("\n%s FAILED (rc=%s): %s\n%s" % (key, f["returncode"],
                                                f["command"],
                                                f["stderr_tail"][-1500:]))
    print("\nwrote %s" % a.json)
    return out


def main(argv=None):
    argv = sys.argv[1:] if argv is None else argv
    driver_opts = {"--steps", "--warmup", "--repeats", "--np", "--timeout",
                   "--json", "--only", "--wait-idle", "-h", "--help",
                   "--driver"}
    names = [x.split("=", 1)[0] for x in argv if x.startswith("-")]
    single = _in_mpi() or "--scheme" in names or any(
        n not in driver_opts for n in names)
    if single and "--driver" not in names:
        run_single(argv)
    else:
        run_driver([x for x in argv if x != "--driver"])


if __name__ == "__main__":
    main()
