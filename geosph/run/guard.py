"""Run guard: stop an unstable run with a message naming where and when.

Every step (it costs a few vectorised checks against a step's neighbour
loops) the guard looks at the real particles of the watched arrays for
NaN/Inf in positions, velocities and stresses, for a speed above
``vmax`` (default: the material's sound speed -- a soil particle moving at
the speed of sound is a run that has gone wrong), and for a particle
outside ``box`` (the scene's domain, generously padded: a particle that
has left it has passed through a wall or been flung off).  It runs before
PySPH writes that step's output, so the files on disk are all from good
states.  On a GPU backend the same three checks run on the device, one
reduction a step (:func:`_device_bad`); the values are fetched only when
it finds something, to name the particle.
"""
import math

import numpy as np
from compyle.api import annotate
from compyle.profile import profile_ctx

from geosph.core.gpu import device_reduction, on_device

__all__ = ["RunGuard", "Unstable", "padded_box"]


def padded_box(particles, pad=1.0, comm=None):
    """The bounding box ``(xmin, xmax, ymin, ymax)`` of all particles in
    ``particles``, widened on each side by ``pad`` times its larger side
    (the default domain of the escape check)."""
    lo, hi = [np.inf, np.inf], [-np.inf, -np.inf]
    for pa in particles:
        if len(pa.x):
            lo = [min(lo[0], pa.x.min()), min(lo[1], pa.y.min())]
            hi = [max(hi[0], pa.x.max()), max(hi[1], pa.y.max())]
    if comm is not None:
        from mpi4py import MPI
        lo = [comm.allreduce(float(v), op=MPI.MIN) for v in lo]
        hi = [comm.allreduce(float(v), op=MPI.MAX) for v in hi]
    size = max(hi[0] - lo[0], hi[1] - lo[1])
    return (lo[0] - pad * size, hi[0] + pad * size,
            lo[1] - pad * size, hi[1] + pad * size)


class Unstable(RuntimeError):
    """Raised by :class:`RunGuard`; ``info`` says where and when."""

    def __init__(self, info):
        self.info = info
        super().__init__(
            "run became unstable at t = %(t).6g s (step %(step)d): %(array)s "
            "particle %(index)d at (%(x).4g, %(y).4g) m has %(quantity)s = "
            "%(value)s" % info)


@annotate(i="int", doublep="x, y, u, v, s00, s01, s11, s22",
          double="vmax2, x0, x1, y0, y1", return_="double")
def _device_bad(i, x, y, u, v, s00, s01, s11, s22, vmax2, x0, x1, y0, y1):
    """1 for a particle the guard must stop on, else 0 (device side; the
    host side is :meth:`RunGuard._array_problem`).  NaN and Inf survive the
    sum (Inf - Inf is NaN); a NaN fails every comparison, hence the sum."""
    t = x[i] + y[i] + u[i] + v[i] + s00[i] + s01[i] + s11[i] + s22[i]
    bad = 0.0
    if t != t or t > 1e300 or t < -1e300:
        bad = 1.0
    if u[i] * u[i] + v[i] * v[i] > vmax2:
        bad = 1.0
    if x[i] < x0 or x[i] > x1 or y[i] < y0 or y[i] > y1:
        bad = 1.0
    return bad


class RunGuard:
    """Post-step check that stops an unstable run (NaN/Inf, runaway speed,
    a particle leaving the domain box) with where and when."""
    props = ("x", "y", "u", "v", "s00", "s01", "s11", "s22")

    def __init__(self, app, arrays, vmax, box=None):
        self.app = app
        self.arrays = list(arrays)
        self.vmax = float(vmax)
        self.box = box

    def _where(self, pa, i):
        """Index (global id under MPI), position of local particle ``i``."""
        idx = int(pa.gid[i]) if self.app.num_procs > 1 else int(i)
        return idx, float(pa.x[i]), float(pa.y[i])

    def _local_problem(self):
        for pa in self.app.particles:
            if pa.name not in self.arrays:
                continue
            problem = self._array_problem(pa)
            if problem is not None:
                return problem
        return None

    def _order(self, problem):
        """Where ``problem`` comes in the order a serial run reports in:
        the array, then the check (a non-finite value by property, the
        speed, the box), then the particle (the fastest one for the speed,
        the lowest index otherwise)."""
        names = [pa.name for pa in self.app.particles]
        name, index, x, y, quantity, value = problem
        if quantity in self.props:
            check, within = self.props.index(quantity), index
        elif quantity.startswith("speed"):
            check, within = len(self.props), -float(value.split()[0])
        else:
            check, within = len(self.props) + 1, index
        return (names.index(name), check, within)

    def first_problem(self, problems):
        """Of the problems the ranks found (``None``: none on that rank),
        the one a serial run of the same state would report."""
        found = [p for p in problems if p is not None]
        return min(found, key=self._order) if found else None

    def _array_problem(self, pa):
        """The first problem of one array (real particles), or ``None``.
        Fast path: one reduction or two per property -- the extremes of
        positions and velocities (NaN propagates through them, and they
        are what the speed and box checks need), the sum of the stresses
        (NaN and Inf survive a sum); the exact particle is looked for only
        when something is wrong."""
        n = pa.get_number_of_particles(real=True)    # real ones come first
        if n == 0:
            return None
        if on_device(pa):
            if not self._device_problem(pa):
                return None
            pa.gpu.pull()          # something is wrong: find it on the host
        ext = {}
        for p in self.props:
            if p not in pa.properties:
                continue
            a = pa.properties[p].get_npy_array()[:n]
            if p in ("x", "y", "u", "v"):
                ext[p] = lo, hi = float(a.min()), float(a.max())
                finite = math.isfinite(lo) and math.isfinite(hi)
            else:
                finite = math.isfinite(a.sum())
            if not finite:
                bad = ~np.isfinite(a)
                if bad.any():
                    k = int(np.argmax(bad))
                    return (pa.name,) + self._where(pa, k) + (
                        p, repr(float(a[k])))
        umax = max(-ext["u"][0], ext["u"][1], -ext["v"][0], ext["v"][1])
        if umax > self.vmax / np.sqrt(2.0):
            u = pa.properties["u"].get_npy_array()[:n]
            v = pa.properties["v"].get_npy_array()[:n]
            speed2 = u ** 2 + v ** 2
            if speed2.max() > self.vmax ** 2:
                k = int(np.argmax(speed2))
                return (pa.name,) + self._where(pa, k) + (
                    "speed (limit %.4g m/s)" % self.vmax,
                    "%.4g m/s" % np.sqrt(speed2[k]))
        if self.box is not None:
            x0, x1, y0, y1 = self.box
            if (ext["x"][0] < x0 or ext["x"][1] > x1 or ext["y"][0] < y0 or
                    ext["y"][1] > y1):
                x = pa.properties["x"].get_npy_array()[:n]
                y = pa.properties["y"].get_npy_array()[:n]
                out = (x < x0) | (x > x1) | (y < y0) | (y > y1)
                k = int(np.argmax(out))
                return (pa.name,) + self._where(pa, k) + (
                    "position (outside the domain x in [%.4g, %.4g], "
                    "y in [%.4g, %.4g] m)" % tuple(self.box),
                    "(%.4g, %.4g) m" % (x[k], y[k]))
        return None

    def _device_problem(self, pa):
        """Whether any particle of ``pa`` fails a check, on the device."""
        big = 1e300                    # no box: nothing is outside
        x0, x1, y0, y1 = self.box if self.box is not None else (
            -big, big, -big, big)
        g = pa.gpu
        red = device_reduction(_device_bad, "max(a, b)", pa.backend)
        return red(g.x, g.y, g.u, g.v, g.s00, g.s01, g.s11, g.s22,
                   self.vmax ** 2, x0, x1, y0, y1) > 0.0

    def __call__(self, solver):
        problem = self._local_problem()
        comm = self.app.mpi_comm
        if comm is not None:
            # one small reduction; the details travel only when needed
            from mpi4py import MPI
            from geosph.core.parallel import allreduce
            with profile_ctx("RunGuard.allreduce"):
                bad = allreduce(comm, problem is not None, MPI.MAX) > 0.0
            if bad:
                # the one a serial run would name, not rank 0's
                problem = self.first_problem(comm.allgather(problem))
        if problem is not None:
            name, index, x, y, quantity, value = problem
            raise Unstable(dict(t=solver.t + solver.dt, step=solver.count + 1,
                                array=name, index=index, x=x, y=y,
                                quantity=quantity, value=value))
