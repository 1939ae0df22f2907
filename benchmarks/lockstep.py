"""The machine's own ceiling for a parallel speed-up: a lock-step job.

``lockstep.c`` does per step what one geosph step does to its threads and
to the memory, with nothing else: fifteen OpenMP loops over the
throughput scene's particle count, each ended by a barrier -- two
neighbour loops that gather from the 28 lattice neighbours of every item
(like the kinematics and momentum passes; the same neighbour count as
geosph's lists) and thirteen short per-item loops (the initialize,
post_loop, walls and integrator loops), in the order of a geosph step; a
static schedule, no serial part, no imbalance, no Python.  Its speed-up
from 1 to 2 threads is the most a code of this loop structure can reach
on this machine at that moment: each stall of either vCPU stops both at
the next barrier, every barrier costs what it costs on this VM, and both
threads share the caches and memory of the host
(``benchmarks/README.md``, section 3).  The throughput driver runs it
beside geosph in every round (rows ``lockstep_*``) and reports geosph's
speed-ups as a share of it.

Single run (``OMP_NUM_THREADS`` sets the threads)::

    OMP_NUM_THREADS=2 python benchmarks/lockstep.py [--scale K]
        [--steps N] [--warmup W] [--result PATH]

``--scale K`` uses the particle count and lattice height of the
throughput scene at scale K (5,408 items 50 high at 1, 20,808 items 100
high at 2) and ``--steps`` the same as the throughput rows'; the
arithmetic per step is fixed so that one thread takes about as long per
step as geosph serial (3.5-4 ms at 5k on this machine).  The program is
compiled once with the C compiler Python was built with (``-O2
-fopenmp``, as PySPH compiles) into ``~/.cache/geosph``.
"""
import argparse
import hashlib
import json
import os
import shutil
import subprocess
import sys
import sysconfig

HERE = os.path.dirname(os.path.abspath(__file__))
SOURCE = os.path.join(HERE, "lockstep.c")

#: the loops of a step, in a geosph step's order: ``pW`` a neighbour loop
#: (W multiply-adds per neighbour and output), ``eW`` a per-item loop (W
#: per item and array).  geosph's step: the walls' and soil's initialize
#: loops, the wall-soil loop and the walls' post_loop, the kinematics
#: pass, the soil-wall loop, the stress update, the walls pass (3 loops),
#: the momentum pass's initialize, the momentum pass, its soil-wall loop
#: and the integrator (2 arrays)
LOOPS = ("e4",) * 4 + ("p6",) + ("e4",) * 6 + ("p6",) + ("e4",) * 3


def particles(scale=1):
    """Particles of the throughput scene at ``scale`` (soil and walls), and
    the height of its soil lattice in particles."""
    if HERE not in sys.path:
        sys.path.insert(0, HERE)
    import throughput as tp
    x, _, parts = tp._lattice(scale)
    n = int(x.size + sum(len(p[0]) for p in parts.values()))
    return n, int(round(tp._size(scale)[1] / tp.DX))


def build(cache=None):
    """Compile ``lockstep.c`` (once per version of the source); returns the
    executable's path.  Raises ``FileNotFoundError`` when there is no C
    compiler and ``RuntimeError`` with the compiler's message when the
    compilation fails."""
    with open(SOURCE, "rb") as f:
        tag = hashlib.sha1(f.read()).hexdigest()[:12]
    cache = cache or os.path.join(os.path.expanduser("~"), ".cache",
                                  "geosph")
    exe = os.path.join(cache, "lockstep-%s" % tag)
    if os.path.exists(exe):
        return exe
    os.makedirs(cache, exist_ok=True)
    cc = (sysconfig.get_config_var("CC") or "cc").split()[0]
    if not shutil.which(cc):
        cc = "cc"
    if not shutil.which(cc):
        raise FileNotFoundError("no C compiler (%s) to build %s"
                                % (cc, SOURCE))
    tmp = exe + ".%d" % os.getpid()
    p = subprocess.run([cc, "-O2", "-fopenmp", "-o", tmp, SOURCE],
                       capture_output=True, text=True)
    if p.returncode != 0:
        raise RuntimeError("compiling %s with %s failed:\n%s"
                           % (SOURCE, cc, p.stderr[-2000:]))
    os.replace(tmp, exe)
    return exe


def run(scale=1, steps=1000, warmup=10, exe=None):
    """One timed run; returns the throughput driver's result keys."""
    exe = exe or build()
    n, ny = particles(scale)
    p = subprocess.run([exe, str(n), str(ny), str(steps), str(warmup),
                        ",".join(LOOPS)],
                       capture_output=True, text=True, check=True)
    r = json.loads(p.stdout)
    ncpu = os.cpu_count() or 1
    ps = n * r["steps"]
    median_ms = r["step_ms"]["p50"]
    return dict(
        scheme="lockstep", steps=r["steps"], warmup=warmup,
        threads=r["threads"], loops_per_step=r["loops_per_step"],
        loops=list(LOOPS), neighbours_per_item=r["pairs"] / n, scale=scale,
        particles=dict(total=n, soil=n, wall=0),
        timed_s=r["timed_s"], cpu_timed_s=r["cpu_timed_s"],
        particle_steps_per_s=ps / r["timed_s"],
        particle_steps_per_cpu_s=ps / r["cpu_timed_s"]
        if r["cpu_timed_s"] > 0 else None,
        step_ms=r["step_ms"], slow_steps=r["slow_steps"],
        slow_steps_share_of_time=r["slow_steps_share_of_time"],
        particle_steps_per_s_median_step=n / (1e-3 * median_ms),
        steal_timed_s=r["steal_timed_s"] if r["steal_timed_s"] >= 0
        else None,
        steal_timed=r["steal_timed_s"] / (ncpu * r["timed_s"])
        if r["steal_timed_s"] >= 0 else None,
        checksum=r["checksum"],
        peak_rss_bytes=1024 * r["peak_rss_kb"] if r["peak_rss_kb"] > 0
        else None,
        particle_array_bytes_per_particle=8.0 * 8)     # 8 arrays of doubles


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--scale", type=int, default=1)
    p.add_argument("--steps", type=int, default=1000)
    p.add_argument("--warmup", type=int, default=10)
    p.add_argument("--result", default=None,
                   help="write the result as JSON here")
    a = p.parse_args(argv)
    if a.scale < 1 or a.steps < 1 or a.warmup < 0:
        p.error("valid: --scale >= 1, --steps >= 1, --warmup >= 0")
    res = run(a.scale, a.steps, a.warmup)
    print("lockstep: %d threads, %d steps, %d items: %.4g item-steps/s "
          "(%.4g at the median step), %d steps > 3x median, steal %.1f%%"
          % (res["threads"], res["steps"], res["particles"]["total"],
             res["particle_steps_per_s"],
             res["particle_steps_per_s_median_step"], res["slow_steps"],
             100 * (res["steal_timed"] or 0.0)))
    if a.result:
        with open(a.result, "w") as f:
            json.dump(res, f, indent=1)
    return res


if __name__ == "__main__":
    main()
