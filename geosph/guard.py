"""Run guard: stop an unstable run with a message naming where and when.

Every step (it costs a few vectorised checks against a step's neighbour
loops) the guard looks at the real particles of the watched arrays for
NaN/Inf in positions, velocities and stresses, and for a speed above
``vmax`` (default: the material's sound speed -- a soil particle moving at
the speed of sound is a run that has gone wrong).  It runs before PySPH
writes that step's output, so the files on disk are all from good states.
"""
import numpy as np

__all__ = ["RunGuard", "Unstable"]


class Unstable(RuntimeError):
    """Raised by :class:`RunGuard`; ``info`` says where and when."""

    def __init__(self, info):
        self.info = info
        super().__init__(
            "run became unstable at t = %(t).6g s (step %(step)d): %(array)s "
            "particle %(index)d at (%(x).4g, %(y).4g) m has %(quantity)s = "
            "%(value)s" % info)


class RunGuard:
    props = ("x", "y", "u", "v", "s00", "s01", "s11", "s22")

    def __init__(self, app, arrays, vmax):
        self.app = app
        self.arrays = list(arrays)
        self.vmax = float(vmax)

    def _where(self, pa, i):
        """Index (global id under MPI), position of local particle ``i``."""
        idx = int(pa.gid[i]) if self.app.num_procs > 1 else int(i)
        return idx, float(pa.x[i]), float(pa.y[i])

    def _local_problem(self):
        for pa in self.app.particles:
            if pa.name not in self.arrays:
                continue
            real = np.flatnonzero(pa.tag == 0)
            for p in self.props:
                if p not in pa.properties:
                    continue
                a = pa.get(p, only_real_particles=False)[real]
                bad = ~np.isfinite(a)
                if bad.any():
                    k = int(np.argmax(bad))
                    return (pa.name,) + self._where(pa, real[k]) + (
                        p, repr(float(a[k])))
            speed2 = pa.u[real] ** 2 + pa.v[real] ** 2
            if len(speed2) and speed2.max() > self.vmax ** 2:
                k = int(np.argmax(speed2))
                return (pa.name,) + self._where(pa, real[k]) + (
                    "speed (limit %.4g m/s)" % self.vmax,
                    "%.4g m/s" % np.sqrt(speed2[k]))
        return None

    def __call__(self, solver):
        problem = self._local_problem()
        comm = self.app.comm
        if comm is not None:
            found = [p for p in comm.allgather(problem) if p is not None]
            problem = found[0] if found else None
        if problem is not None:
            name, index, x, y, quantity, value = problem
            raise Unstable(dict(t=solver.t + solver.dt, step=solver.count + 1,
                                array=name, index=index, x=x, y=y,
                                quantity=quantity, value=value))
