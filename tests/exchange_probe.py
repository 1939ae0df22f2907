"""A probe for tests/test_parallel.py (not collected by pytest); run it
under ``mpirun -np N``: ``exchange_probe.py MODE order`` or
``exchange_probe.py MODE late``, MODE one of geosph.core.parallel's wait modes.

``order``: each rank makes a particle array of real particles and ghost slots and an
export list in the form PySPH's parallel manager leaves it (particles in
no order of destination, some of them sent to several ranks), and fills
the ghost slots twice: with Zoltan's own exchange (``ZComm.Comm_Do``, the
one PySPH places the ghosts with) and with
:class:`geosph.core.parallel.GhostExchange` in the wait mode given as the first
argument.  Rank 0 prints ``OK <rank> <ghosts>`` for every rank where the
two agree exactly (``DIFFER`` where not, and that rank exits 1).

``late``: rank 1 sends rank 0 a message and then a second one after
sleeping 0.5 s, which rank 0 waits for with
:func:`geosph.core.parallel.wait_all`, then both reduce with
:func:`geosph.core.parallel.allreduce` after rank 1 sleeps another 0.5 s;
rank 0 prints ``WAIT <wall s> <cpu s>`` of its two waits.
"""
import sys

import numpy as np
from cyarray.carray import IntArray, UIntArray
from mpi4py import MPI
from pysph.base.utils import get_particle_array
from pyzoltan.core.zoltan_comm import ZComm

from geosph.core.parallel import (GhostExchange, allreduce, set_mpi_wait,
                                  wait_all)

comm = MPI.COMM_WORLD
rank, size = comm.Get_rank(), comm.Get_size()
set_mpi_wait(sys.argv[1])


def late():
    import time
    buf = np.zeros(4)
    comm.Barrier()
    if rank == 1:
        time.sleep(0.5)
        comm.Send(np.arange(4.0), dest=0, tag=5)
        time.sleep(0.5)
        total = allreduce(comm, 1.0, MPI.SUM)
    elif rank == 0:
        w0, c0 = time.perf_counter(), time.process_time()
        wait_all([comm.Irecv(buf, source=1, tag=5)])
        total = allreduce(comm, 1.0, MPI.SUM)
        wall = time.perf_counter() - w0
        cpu = time.process_time() - c0
        assert np.array_equal(buf, np.arange(4.0)) and total == size, total
        print("WAIT %.4f %.4f" % (wall, cpu))
    else:
        total = allreduce(comm, 1.0, MPI.SUM)
    sys.exit(0)


if sys.argv[2] == "late":
    late()
rng = np.random.default_rng(17 + rank)
n_local = 40 + 7 * rank
# every particle goes to 0-2 other ranks, the list shuffled
ids, procs = [], []
for i in range(n_local):
    others = [r for r in range(size) if r != rank]
    for p in rng.permutation(others)[:rng.integers(0, 3)]:
        ids.append(i)
        procs.append(int(p))
perm = rng.permutation(len(ids))
ids = np.array(ids, dtype=np.uint32)[perm]
procs = np.array(procs, dtype=np.int32)[perm]
zc = ZComm(comm, 99, len(ids), procs)
n_remote = zc.nreturn

pa = get_particle_array(name="soil", x=np.zeros(n_local + n_remote),
                        y=np.zeros(n_local + n_remote))
# the sending rank and the local index, in two columns of a stride-2 array
pa.add_property("tag2", stride=2)
x = pa.x
x[:n_local] = 1000.0 * rank + np.arange(n_local)
pa.tag2[:2 * n_local] = np.repeat(x[:n_local], 2) * np.tile([1.0, -1.0],
                                                              n_local)

# Zoltan's own placement of the ghosts
ref = np.empty(n_remote)
zc.set_nbytes(8)
zc.Comm_Do(np.ascontiguousarray(x[ids]), ref)


class Exchange:                      # what PySPH's parallel manager holds
    def __init__(self):
        self.pa = pa
        self.exportParticleLocalids = UIntArray(len(ids))
        self.exportParticleLocalids.set_data(ids)
        self.exportParticleProcs = IntArray(len(procs))
        self.exportParticleProcs.set_data(procs)
        self.num_local, self.num_remote = n_local, n_remote
        self.lb_props = ["x", "tag2"]


class Manager:
    def __init__(self):
        self.comm = comm
        self.pa_exchanges = [Exchange()]


ex = GhostExchange(Manager())
ex.rebuild()
ex.refresh({"soil": ["x", "tag2"]})
got = pa.x[n_local:]
got2 = pa.tag2[2 * n_local:].reshape(-1, 2)
ok = (np.array_equal(got, ref) and np.array_equal(got2[:, 0], ref) and
      np.array_equal(got2[:, 1], -ref) and n_remote > 0)
# one line from rank 0: the verdict and ghost count of every rank
every = comm.gather((bool(ok), int(n_remote)), root=0)
if rank == 0:
    print(" ".join("%s %d %d" % ("OK" if k else "DIFFER", r, n)
                   for r, (k, n) in enumerate(every)))
sys.exit(0 if ok else 1)
