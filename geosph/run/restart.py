"""Nothing lost: atomic output files, a last good state, interruption and
restart.

* :func:`atomic_dump` writes a PySPH output file under a temporary name in
  ``<output>/.partial/`` and moves it into place with :func:`os.replace`
  only once it is complete (and flushed to disk), so a run killed at any
  moment leaves only complete files under the names PySPH lists.
* :func:`install_atomic_output` makes a solver write all its files so.
* The state of callbacks that carry memory between steps (for instance
  the settling criterion's peak kinetic energy) travels inside each output
  file, in an HDF5 group ``geosph`` that PySPH's ``load`` ignores; a
  restarted run gets it back (:func:`read_extra_state`).
* :class:`Snapshot` keeps a copy of the state at the start of every tenth
  step (a state the run guard has passed), so a run stopped by the guard
  can write its last good state.
* :class:`Interrupter` turns SIGTERM and SIGINT (Ctrl-C) into a clean stop
  at the next step boundary: a final output is written and the run can be
  continued from it (``--resume DIR``).
"""
import json
import os
import signal
import sys

import numpy as np
from pysph.solver.utils import dump

from geosph.core.gpu import on_device

__all__ = ["atomic_dump", "install_atomic_output", "read_extra_state",
           "Snapshot", "Interrupter", "Interrupted"]

PARTIAL = ".partial"
STATE_GROUP = "geosph"


def _with_ext(filename):
    """PySPH's naming rule: keep a given ``.hdf5``/``.npz``, else hdf5."""
    if filename.endswith((".hdf5", ".npz")):
        return filename
    return filename + ".hdf5"


def atomic_dump(filename, particles, solver_data, extra_state=None,
                mpi_comm=None, **kw):
    """:func:`pysph.solver.utils.dump` that never leaves a partial file.

    ``extra_state`` (a JSON-able dict) is stored in the file's ``geosph``
    group (HDF5 only).  Collective when ``mpi_comm`` is given; rank 0
    writes.  Returns the final path.
    """
    final = _with_ext(filename)
    folder, base = os.path.split(final)
    tmp_dir = os.path.join(folder, PARTIAL)
    rank = 0 if mpi_comm is None else mpi_comm.Get_rank()
    tmp = os.path.join(tmp_dir, "%d_%s" % (os.getpid(), base))
    if rank == 0:
        os.makedirs(tmp_dir, exist_ok=True)
    dump(tmp, particles, solver_data, mpi_comm=mpi_comm, **kw)
    if rank == 0:
        if extra_state is not None and tmp.endswith(".hdf5"):
            import h5py
            with h5py.File(tmp, "a") as f:
                g = f.require_group(STATE_GROUP)
                g.create_dataset("state", data=json.dumps(
                    extra_state, default=_plain))
        fd = os.open(tmp, os.O_RDONLY)
        try:
            os.fsync(fd)
        finally:
            os.close(fd)
        os.replace(tmp, final)
    return final


def _plain(x):
    """numpy scalars and arrays as plain JSON values."""
    if isinstance(x, np.generic):
        return x.item()
    if isinstance(x, np.ndarray):
        return x.tolist()
    raise TypeError("cannot store %r in an output file" % (x,))


def read_extra_state(path):
    """The ``extra_state`` stored by :func:`atomic_dump` (``{}`` if none)."""
    if not path.endswith(".hdf5"):
        return {}
    import h5py
    with h5py.File(path, "r") as f:
        if STATE_GROUP in f and "state" in f[STATE_GROUP]:
            raw = f[STATE_GROUP]["state"][()]
            if isinstance(raw, bytes):
                raw = raw.decode()
            return json.loads(raw)
    return {}


def install_atomic_output(solver, extra_state=None):
    """Make ``solver.dump_output`` write atomically (same names, same
    contents as PySPH's, plus ``extra_state()`` when given)."""

    def dump_output():
        if solver.disable_output:
            return
        fname = os.path.join(solver.output_directory,
                             "%s_%05d" % (solver.fname, solver.count))
        comm = None
        if solver.parallel_output_mode == "collected" and solver.in_parallel:
            comm = solver.comm
        atomic_dump(fname, solver.particles, solver._get_solver_data(),
                    extra_state=extra_state() if extra_state else None,
                    detailed_output=solver.detailed_output,
                    only_real=solver.output_only_real, mpi_comm=comm,
                    compress=solver.compress_output)

    solver.dump_output = dump_output
    return solver


class Snapshot:
    """Pre-step callback: every :attr:`every` steps (and at the first) a
    copy of every array's output properties (real particles) and of ``t``,
    ``dt``, ``count`` -- a state the run guard passed (it checks every
    step), written by :meth:`write` if a later step goes wrong.  The copy
    goes into buffers kept between copies; on a GPU backend it is a copy
    on the device (the host copy is stale between outputs), fetched only
    by :meth:`write`."""

    #: steps between two copies.  A copy is a plain memory copy of all
    #: output properties, 0.04-0.09 ms at 5,000 particles (4 % of a step
    #: with 2 threads, benchmarks/README.md); every tenth step it costs
    #: nothing measurable, and the state written after a failure is at
    #: most this many steps before the failing one (the guard still names
    #: the exact step)
    every = 10

    def __init__(self, app):
        self.app = app
        self.buffers = None
        self.solver_data = None
        self.extra_state = None

    def __call__(self, solver):
        if self.buffers is not None and solver.count % self.every:
            return
        old = self.buffers or {}
        bufs = {}
        for pa in self.app.particles:
            n = pa.get_number_of_particles(real=True)
            props = list(pa.output_property_arrays) or list(pa.properties)
            if on_device(pa):
                bufs[pa.name] = dict(n=n, device={
                    p: pa.gpu.get_device_array(p).copy() for p in props})
                continue
            b = old.get(pa.name)
            if b is None or b["n"] != n or set(b["data"]) != set(props):
                b = dict(n=n, data={
                    p: np.empty(n, dtype=pa.get(p, only_real_particles=False)
                                .dtype) for p in props})
            for p, buf in b["data"].items():
                buf[:] = pa.properties[p].get_npy_array()[:n]
            bufs[pa.name] = b
        self.buffers = bufs
        self.solver_data = dict(t=solver.t, dt=solver.dt, count=solver.count)
        # the callbacks' memory as it was at this step, so that a run
        # resumed from the snapshot does not count the later steps twice
        safety = getattr(self.app, "safety", None)
        self.extra_state = (_copied(safety.extra_state()) if safety
                            else None)

    def arrays(self):
        """The snapshot as particle arrays (``None`` if there is none)."""
        from pysph.base.utils import get_particle_array
        if self.buffers is None:
            return None
        out = []
        for pa in self.app.particles:
            b = self.buffers[pa.name]
            if "device" in b:
                b = dict(n=b["n"], data={p: a.get()[:b["n"]]
                                         for p, a in b["device"].items()})
            copy = get_particle_array(name=pa.name, **b["data"])
            for k, v in pa.constants.items():
                copy.add_constant(k, v.get_npy_array().copy())
            copy.set_output_arrays(list(b["data"]))
            out.append(copy)
        return out

    def write(self, solver, extra_state=None):
        """Write the snapshot as the regular output of its step; returns
        the path (rank 0) or ``None`` if there is no snapshot."""
        arrays = self.arrays()
        if arrays is None:
            return None
        fname = os.path.join(solver.output_directory, "%s_%05d" % (
            solver.fname, self.solver_data["count"]))
        comm = solver.comm if solver.in_parallel else None
        return atomic_dump(fname, arrays, self.solver_data,
                           extra_state=extra_state, mpi_comm=comm,
                           only_real=True)


def _copied(x):
    """``x`` with its dicts and lists copied (their items are numbers,
    strings and tuples, which do not change)."""
    if isinstance(x, dict):
        return {k: _copied(v) for k, v in x.items()}
    if isinstance(x, list):
        if x and not isinstance(x[0], (dict, list)):
            return list(x)          # a history of tuples: a plain copy
        return [_copied(v) for v in x]
    return x


class Interrupted(RuntimeError):
    """A stop asked for by a signal; ``signum`` says which."""

    def __init__(self, signum):
        self.signum = signum
        super().__init__("run interrupted by %s"
                         % signal.Signals(signum).name)


class Interrupter:
    """SIGTERM/SIGINT set a flag; the pre-step callback (under MPI every
    rank agrees through one reduction every :attr:`every` steps) raises
    :class:`Interrupted` at the next (agreed) step boundary, where ``t``
    and ``count`` match the particles.  A second
    signal stops at once (the default action)."""

    SIGNALS = (signal.SIGTERM, signal.SIGINT)

    def __init__(self, comm=None):
        self.comm = comm
        self.signum = 0
        self._old = {}

    def _handler(self, signum, frame):
        if self.signum:  # second signal: give up waiting, at once and quietly
            sys.stderr.write("geosph: %s again: stopped without a final "
                             "output; --resume continues from the last one "
                             "written\n" % signal.Signals(signum).name)
            os._exit(128 + signum)
        self.signum = signum

    def install(self):
        """Catch SIGTERM and SIGINT (the old handlers are kept)."""
        for s in self.SIGNALS:
            try:
                self._old[s] = signal.signal(s, self._handler)
            except ValueError:  # not the main thread
                pass
        return self

    def restore(self):
        """Put the old signal handlers back."""
        for s, h in self._old.items():
            signal.signal(s, h)
        self._old = {}

    #: under MPI the ranks agree on a signal every this many steps (a
    #: reduction every step would be one more meeting point of the ranks)
    every = 10

    def __call__(self, solver):
        signum = self.signum
        if self.comm is not None:
            if solver.count % self.every:
                return
            from mpi4py import MPI
            from geosph.core.parallel import allreduce
            signum = int(allreduce(self.comm, signum, MPI.MAX))
        if signum:
            raise Interrupted(signum)
