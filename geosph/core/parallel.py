"""Ghost particles under MPI: a thin halo kept across steps, refreshed by
message instead of recomputed.

PySPH's parallel manager rebuilds the whole halo every step (bin, migrate,
find the export cells, send every property), and a group that remote
particles need must then run on them too (``real=False``); for geosph's
three passes that means a halo of three kernel radii, and PySPH's cells
make it several more (``benchmarks/README.md``: at 20,000 particles each
of two ranks held 4,400 ghosts beside 10,400 real particles, and the
rebuild took two-thirds as long as the evaluation).

Here the soil's groups run on real particles only, and the owners send
the values the next group reads to the ranks that hold copies:

1. at the start of a step, those properties any equation reads from a
   neighbour (its ``s_`` arguments) that the integrator has just advanced
   (positions, velocities, density: the stress was sent after the group
   that computed it);
2. after each real-particle group but the last, those of them that the
   group's equations write (the ``d_`` arrays their source assigns to).

A soil ghost is only ever read as a neighbour, so it then holds its
owner's values whenever it is read.  The walls' groups are short and run
on the ghost walls too (``real=False``): with the halo two kernel radii
(plus the skin) deep, every ghost wall a real particle can read has all
its soil neighbours on the rank and computes its owner's values, so the
ranks need not meet after those groups (the start-of-step refresh also
carries what those groups read on their own particles and do not
compute: the walls' prescribed motion, normals, friction; see
:meth:`geosph.core.scheme.GeoScheme.get_equations`).  The halo (which
particles are ghosts, and where they sit in the arrays) is rebuilt with
PySPH's parallel manager only when the Verlet skin of the neighbour lists
is used up (some particle anywhere has moved half the skin since the last
rebuild, :class:`SkinCheck`); between rebuilds the neighbour lists are
kept too.  Two ranks reproduce a serial run to round-off
(``tests/test_parallel.py``).

How a rank waits for the others (``--mpi-wait``, :func:`set_mpi_wait`):
Open MPI's blocking calls poll without pause until the message is there,
so a rank that arrives first keeps its CPU busy for as long as the other
is late.  On a VM the hypervisor then takes more CPU time from the guest
(steal), and a stalled rank stalls the other at the next exchange.  By
default geosph's exchanges and reductions poll for at most
:data:`SPIN_S` and then sleep :data:`NAP_S` between polls
(:func:`wait_all`, :func:`allreduce`: the ghost refreshes, the skin
check, the run guard and the periodic checks); ``--mpi-wait poll`` keeps
MPI's own waiting, which PySPH's own collective steps (the halo rebuild,
every few hundred steps; writing output) always use.  On the
2-core VM of ``benchmarks/README.md`` (section 3, "MPI: sleeping while
waiting") two ranks lost 3-18 % of the CPUs to steal in the timed steps
with MPI's waiting and 0-8 % with geosph's; their mean rate at 5,000
and 20,000 particles was 0.98-1.23x that with MPI's waiting (the median
ratio over the rounds of each of five interleaved runs, 34 rounds).

Why one long module: the MPI halo is one mechanism -- what each group
writes, what the ghosts need, the exchange, the waits and the skin check
-- and each part reads the others' bookkeeping.
"""
import inspect
import time

import numpy as np
from compyle.profile import profile_ctx

__all__ = ["GhostExchange", "GroupSync", "written_props", "source_props",
           "stepped_props", "ghost_inputs", "restrict", "SkinCheck",
           "order_real_particles", "set_mpi_wait", "wait_all", "allreduce",
           "MPI_WAIT_MODES"]

#: ``sleep``: poll for up to :data:`SPIN_S`, then sleep between polls;
#: ``poll``: MPI's own waiting (polls until done)
MPI_WAIT_MODES = ("sleep", "poll")
#: longest a waiting rank polls before it starts to sleep (s): longer than
#: the usual difference in arrival between ranks within a step
SPIN_S = 3e-3
#: sleep between polls after that (s; the kernel adds its timer slack)
NAP_S = 5e-5
_mpi_wait = "sleep"


def set_mpi_wait(mode):
    """How this process waits for messages from here on: one of
    :data:`MPI_WAIT_MODES`."""
    global _mpi_wait
    if mode not in MPI_WAIT_MODES:
        raise ValueError("MPI wait mode %r is invalid; valid: %s"
                         % (mode, ", ".join(MPI_WAIT_MODES)))
    _mpi_wait = mode


def wait_all(requests):
    """Wait for the MPI ``requests`` to complete, the way
    :func:`set_mpi_wait` chose."""
    from mpi4py import MPI
    if _mpi_wait == "poll":
        MPI.Request.Waitall(requests)
        return
    t0 = time.perf_counter()
    while not MPI.Request.Testall(requests):
        if time.perf_counter() - t0 > SPIN_S:
            time.sleep(NAP_S)


def allreduce(comm, value, op):
    """``comm.allreduce`` of one number (returned as a float), waiting as
    :func:`wait_all` does."""
    send = np.array([float(value)])
    recv = np.empty(1)
    wait_all([comm.Iallreduce(send, recv, op=op)])
    return float(recv[0])


def allreduce_sum(comm, value):
    """``value`` summed over the ranks of ``comm`` (``value`` itself when
    ``comm`` is ``None``: one process); an integer stays an integer."""
    if comm is None:
        return value
    from mpi4py import MPI
    total = allreduce(comm, value, MPI.SUM)
    return int(total) if isinstance(value, (int, np.integer)) else total


_METHODS = ("initialize", "initialize_pair", "loop", "loop_all",
            "post_loop", "reduce")
_STAGES = ("stage1", "stage2", "stage3", "initialize")


def _args(e, prefix, methods=_METHODS):
    names = set()
    for meth in methods:
        f = getattr(e, meth, None)
        if f is not None:
            names.update(a[len(prefix):] for a in inspect.signature(f)
                         .parameters if a.startswith(prefix) and
                         a != prefix + "idx")
    return names


def _writes(e, methods=_METHODS):
    """The ``d_`` arrays the methods of ``e`` assign to (``d_p[i] = ...``,
    ``d_p[i] += ...``), read from their source; a ``d_`` array passed to a
    call counts as written too.  Falls back to every ``d_`` argument when
    the source cannot be read."""
    import ast
    import textwrap
    names = set()
    for meth in methods:
        f = getattr(e, meth, None)
        if f is None:
            continue
        try:
            tree = ast.parse(textwrap.dedent(inspect.getsource(f)))
        except (OSError, TypeError, SyntaxError):
            names.update(_args(e, "d_", (meth,)))
            continue
        for node in ast.walk(tree):
            targets = []
            if isinstance(node, ast.Assign):
                targets = node.targets
            elif isinstance(node, ast.AugAssign):
                targets = [node.target]
            elif isinstance(node, ast.Call):
                targets = [a for a in node.args if isinstance(a, ast.Name)]
            for t in targets:
                if isinstance(t, ast.Subscript):
                    t = t.value
                if isinstance(t, ast.Name) and t.id.startswith("d_") and \
                        t.id != "d_idx":
                    names.add(t.id[2:])
    return names


#: MPI tag base of the refresh messages (distinct from PySPH's own tags)
_TAG = 7700


def written_props(group):
    """``{array name: [property, ...]}`` that the equations of ``group``
    write on their destination (:func:`_writes`)."""
    out = {}
    for e in group.equations:
        out.setdefault(e.dest, set()).update(_writes(e))
    return {k: sorted(v) for k, v in out.items()}


def source_props(groups):
    """``{array name: [property, ...]}`` that the equations of ``groups``
    read from their sources (every ``s_`` argument), with the positions and
    smoothing lengths the neighbour search uses."""
    out = {}
    for g in groups:
        for e in g.equations:
            for src in e.sources or ():
                out.setdefault(src, {"x", "y", "z", "h"}).update(
                    _args(e, "s_"))
    return {k: sorted(v) for k, v in out.items()}


def stepped_props(steppers):
    """``{array name: [property, ...]}`` that the integrator steps of
    ``steppers`` (``{array name: IntegratorStep}``) write: between two
    evaluations only these change."""
    return {k: sorted(_writes(st, _STAGES)) for k, st in steppers.items()}


def ghost_inputs(groups):
    """``{array name: [property, ...]}`` that the groups run on ghosts too
    (``real=False``) read on their own destination particles (their
    ``d_`` arguments) and that none of them computes: a ghost must hold
    its owner's values of these for its own result to be its owner's."""
    reads, computed = {}, {}
    for g in groups:
        if g.real:
            continue
        for e in g.equations:
            reads.setdefault(e.dest, set()).update(_args(e, "d_"))
            computed.setdefault(e.dest, set()).update(_writes(e))
    return {k: sorted(v - computed[k]) for k, v in reads.items()
            if v - computed[k]}


def restrict(props, allowed):
    """``props`` keeping only the properties in ``allowed`` (both
    ``{array: [property, ...]}``)."""
    out = {}
    for k, v in props.items():
        keep = [p for p in v if p in allowed.get(k, ())]
        if keep:
            out[k] = keep
    return out


class GroupSync:
    """The ``post`` callable of a group: refresh the ghosts' copies of what
    the group wrote.  Does nothing until an exchange is attached (serial
    runs, GPU runs)."""

    def __init__(self, props):
        self.props = props
        self.exchange = None

    def __call__(self):
        if self.exchange is not None:
            self.exchange.refresh(self.props)


def order_real_particles(particles, cell):
    """Put the real particles of every array in cell order (cells of side
    ``cell``, columns of cells one after the other), the ghosts staying
    after them; returns, per array, ``new_index[old_index]`` of the real
    particles.

    Zoltan's migration leaves a rank's arrays in the order particles
    arrived and holes were filled (at 5,000 particles on two ranks the
    mean index distance between neighbours was 283 on one rank against
    62 in the serial lattice order), and the neighbour loops then miss
    the cache; called after a halo rebuild, before the neighbour lists
    are built."""
    from cyarray.carray import LongArray
    out = []
    for pa in particles:
        n = pa.get_number_of_particles(real=True)
        total = pa.get_number_of_particles()
        if n < 2:
            out.append(np.arange(n))
            continue
        x, y = pa.x[:n], pa.y[:n]
        ix = np.floor((x - x.min()) / cell).astype(np.int64)
        iy = np.floor((y - y.min()) / cell).astype(np.int64)
        order = np.lexsort((y, iy, ix))
        full = np.concatenate([order, np.arange(n, total)]).astype(np.int64)
        idx = LongArray(len(full))
        idx.set_data(full)
        for name, arr in pa.properties.items():
            arr.align_array(idx, pa.stride.get(name, 1))
        new = np.empty(n, dtype=np.int64)
        new[order] = np.arange(n)
        out.append(new)
    return out


class GhostExchange:
    """Refresh the ghosts of every particle array from their owners, using
    the export lists of PySPH's last halo rebuild.

    ``pm`` is PySPH's parallel manager.  After every ``pm.update()`` call
    :meth:`rebuild`; then :meth:`refresh` sends, for each array, the chosen
    floating-point properties of the exported particles in one message per
    array and pair of ranks and writes them over the ghost slots, in the
    order PySPH's own exchange put the ghosts there (by sending rank; tested
    against Zoltan's exchange on three ranks in ``tests/test_parallel.py``).
    The messages are plain MPI sends and receives, waited for by
    :func:`wait_all`; Zoltan's exchange, which PySPH uses, begins each one
    with a reduction over all ranks.
    """

    def __init__(self, pm, step_props=None):
        self.pm = pm
        #: what :meth:`refresh_all` sends (``None``: every floating-point
        #: property)
        self.step_props = step_props
        self.plans = []

    def rebuild(self, renumber=None):
        """New plans after a halo rebuild; ``renumber``: per array,
        ``new_index[old_index]`` of real particles reordered since PySPH
        made its export lists (:func:`order_real_particles`)."""
        comm = self.pm.comm
        size = comm.Get_size()
        self.plans = []
        for k, ex in enumerate(self.pm.pa_exchanges):
            pa = ex.pa
            idx = ex.exportParticleLocalids.get_npy_array().astype(np.int64)
            if renumber is not None:
                idx = renumber[k][idx]
            procs = ex.exportParticleProcs.get_npy_array().astype(np.int64)
            # PySPH's exchange (Zoltan's) sent each rank its particles in
            # export order and put what arrived in order of the sending
            # rank: the same order here
            order = np.argsort(procs, kind="stable")
            nsend = np.bincount(procs, minlength=size)
            nrecv = np.array(comm.alltoall([int(c) for c in nsend]))
            if nrecv.sum() != ex.num_remote:
                raise RuntimeError(
                    "ghost exchange of %r: %d ghosts expected, %d sent"
                    % (pa.name, ex.num_remote, nrecv.sum()))
            doubles = [p for p in ex.lb_props
                       if pa.properties[p].get_c_type() == "double"]
            self.plans.append(dict(pa=pa, idx=idx[order], tag=_TAG + k,
                                   nsend=nsend, nrecv=nrecv,
                                   nlocal=int(ex.num_local),
                                   nremote=int(ex.num_remote),
                                   doubles=doubles))

    def refresh_all(self):
        """The start-of-step refresh: :attr:`step_props`, or every
        floating-point property of every ghost."""
        if self.step_props is not None:
            self.refresh(self.step_props)
        else:
            self.refresh({p["pa"].name: p["doubles"] for p in self.plans})

    def refresh(self, props):
        """``props``: ``{array name: [property, ...]}``.  Collective: every
        rank calls it with the same ``props``."""
        for plan in self.plans:
            names = props.get(plan["pa"].name)
            if not names:
                continue
            pa = plan["pa"]
            cols = []
            for name in names:
                if name not in pa.properties:
                    continue
                arr = pa.properties[name].get_npy_array()
                stride = pa.stride.get(name, 1)
                cols.append((arr, stride))
            if not cols:
                continue
            width = sum(s for _, s in cols)
            idx, n0, nr = plan["idx"], plan["nlocal"], plan["nremote"]
            send = np.empty((len(idx), width))
            c = 0
            for arr, s in cols:
                if s == 1:
                    send[:, c] = arr[idx]
                else:
                    send[:, c:c + s] = arr.reshape(-1, s)[idx]
                c += s
            recv = np.empty((nr, width))
            with profile_ctx("GhostExchange.exchange"):  # waits for the owner
                self._exchange(plan, send, recv)
            c = 0
            for arr, s in cols:
                if s == 1:
                    arr[n0:n0 + nr] = recv[:, c]
                else:
                    arr.reshape(-1, s)[n0:n0 + nr] = recv[:, c:c + s]
                c += s

    def _exchange(self, plan, send, recv):
        """Rows of ``send`` (grouped by destination rank, in rank order) to
        the ranks that hold them as ghosts; ``recv`` is filled in order of
        the sending rank."""
        comm, tag = self.pm.comm, plan["tag"]
        requests = []
        for rows, buf, post in ((plan["nrecv"], recv, comm.Irecv),
                                (plan["nsend"], send, comm.Isend)):
            start = 0
            for rank, n in enumerate(rows):
                if n:
                    requests.append(post(buf[start:start + n], rank, tag))
                    start += n
        wait_all(requests)


class SkinCheck:
    """Whether any real particle on any rank has moved half the skin since
    the halo and the neighbour lists were built (collective under MPI)."""

    def __init__(self, comm, skin_length):
        self.comm = comm
        self.limit2 = (0.5 * skin_length) ** 2
        self.ref = None
        self.builds = 0

    def stale(self, particles):
        moved = 1.0 if self.ref is None else 0.0
        if self.ref is not None:
            for pa, (x0, y0) in zip(particles, self.ref):
                n = len(x0)
                if n != pa.get_number_of_particles(real=True):
                    moved = 1.0
                    break
                if n:
                    d2 = (pa.x[:n] - x0) ** 2 + (pa.y[:n] - y0) ** 2
                    if d2.max() >= self.limit2:
                        moved = 1.0
                        break
        if self.comm is not None:
            from mpi4py import MPI
            with profile_ctx("SkinCheck.allreduce"):
                moved = allreduce(self.comm, moved, MPI.MAX)
        return moved > 0.0

    def remember(self, particles):
        ref = []
        for pa in particles:
            n = pa.get_number_of_particles(real=True)
            ref.append((pa.x[:n].copy(), pa.y[:n].copy()))
        self.ref = ref
        self.builds += 1
