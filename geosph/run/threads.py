"""OpenMP threads that fit the cores the machine has free.

A ``--openmp`` run's threads meet at a barrier after every loop of every
step.  When another CPU-bound process shares the machine, one of the
threads waits for a core at each of those barriers, and the run can go
slower than a serial one (``benchmarks/throughput.py --groups load``
measures it, with a competing process of its own).  :class:`ThreadCount` watches, every few seconds of the
run, how much CPU the other processes take (from ``/proc/stat``, less
this process's own time) and asks OpenMP for as many threads as there are
cores left (at least one): all of them on an idle machine, one less for
each busy process beside it.  The results do not depend on the thread
count (the loops are the same; every thread count gives the same
numbers).

It acts only where the thread count is geosph's to choose: ``--openmp``
without ``OMP_NUM_THREADS`` in the environment, one MPI rank, the CPU
backend.
"""
import ctypes
import ctypes.util
import os
import time

__all__ = ["ThreadCount", "free_cores", "cpu_busy_s"]


def cpu_busy_s(path="/proc/stat"):
    """CPU-seconds all CPUs have been busy since boot (user, nice,
    system, irq, softirq), or ``None`` where the file cannot be read."""
    try:
        with open(path) as f:
            v = [float(x) for x in f.readline().split()[1:8]]
    except (OSError, ValueError):
        return None
    return (sum(v) - v[3] - v[4]) / os.sysconf("SC_CLK_TCK")


def own_cpu_s():
    """CPU-seconds this process has used, all its threads."""
    t = os.times()
    return t.user + t.system


def free_cores(busy, own, wall, cores):
    """Cores left to this process when, over ``wall`` seconds, all CPUs
    were busy ``busy`` CPU-seconds of which ``own`` were this process's:
    the others' load rounded up from a third of a core, at least one
    core left."""
    others = max(0.0, busy - own) / wall
    taken = int(others + 2.0 / 3.0)
    return max(1, cores - taken)


def _libgomp():
    name = ctypes.util.find_library("gomp") or "libgomp.so.1"
    try:
        return ctypes.CDLL(name)
    except OSError:
        return None


class ThreadCount:
    """Post-step callback: every :attr:`every_s` seconds of wall time, the
    OpenMP thread count for the cores the other processes leave free
    (between 1 and ``threads``, the count the run started with)."""

    #: wall-clock seconds between two looks at the machine's load, and
    #: before the first (soon: a busy machine costs most at its start)
    every_s = 2.0
    first_s = 0.5

    def __init__(self, threads, lib=None, clock=time.time,
                 busy=cpu_busy_s, own=own_cpu_s):
        self.most = self.threads = int(threads)
        self.lib = lib if lib is not None else _libgomp()
        self.clock, self.busy, self.own = clock, busy, own
        self.changes = []
        self._last = None
        self._looked = False

    def __call__(self, solver):
        now = self.clock()
        if self._last is None:
            self._last = (now, self.busy(), self.own())
            return
        t0, b0, o0 = self._last
        if now - t0 < (self.first_s if not self._looked else self.every_s):
            return
        self._looked = True
        b1, o1 = self.busy(), self.own()
        self._last = (now, b1, o1)
        if b0 is None or b1 is None or self.lib is None:
            return
        n = min(self.most, free_cores(b1 - b0, o1 - o0, now - t0,
                                      os.cpu_count() or 1))
        if n != self.threads:
            self.lib.omp_set_num_threads(n)
            self.threads = n
            self.changes.append((int(solver.count), n))

    @classmethod
    def wanted(cls, app):
        """A :class:`ThreadCount` for ``app``'s run where geosph chooses
        the thread count, else ``None``."""
        from compyle.config import get_config
        o = app.options
        if (not get_config().use_openmp or "OMP_NUM_THREADS" in os.environ
                or app.num_procs > 1 or getattr(o, "with_opencl", False)
                or getattr(o, "with_cuda", False)):
            return None
        lib = _libgomp()
        if lib is None:
            return None
        return cls(lib.omp_get_max_threads(), lib=lib)
