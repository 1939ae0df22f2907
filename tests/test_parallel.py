"""Two MPI ranks reproduce a serial run (geosph.core.parallel), on both loading
scenes; the ghost exchange places the ghosts where PySPH's own exchange
does, on three ranks; a rank waiting for a late one sleeps (by default) or
polls (``--mpi-wait poll``).

The active retaining wall, coarse (dx 0.25 m) and fast (0.5 m/s, the wall
moves 0.1 m in 600 steps): the wall drags the soil, the backfill yields and
particles cross the boundary between the ranks.  Every group runs on real
particles only and the ghosts get their values by message, so a stale ghost
anywhere (a value not refreshed, a halo too thin for the skin) changes the
sums by far more than round-off.  Two skins: the default 0.1 h, and 0.02 h,
which makes the halo and the lists be rebuilt every few steps.

Tolerance: the serial and 2-rank runs sum over neighbours in other orders,
so they agree to round-off, amplified over 600 steps of plastic flow;
measured 1e-16 (positions) to 1.4e-14 (shear stress) of each field's
largest value.  1e-10 leaves four orders of magnitude for other compilers
and is far below what a stale ghost does (the test can fail: with the
ghosts' refresh after the kinematics group switched off, the positions
already differ by 4e-6 of their largest value).
"""
import os
import subprocess
import sys

import numpy as np
import pytest
from pysph.solver.utils import get_files, load
from support import mpirun

RUN = [sys.executable, "-m", "geosph.cli", "run", "retaining_wall",
       "--mode", "active", "--dx", "0.25", "--k0-start",
       "--wall-velocity", "0.5", "--wall-displacement", "0.1", "-q"]
FIELDS = ("x", "y", "u", "v", "rho", "s00", "s01", "s11", "s22",
          "eps_acc_p")


PROBE = os.path.join(os.path.dirname(os.path.abspath(__file__)),
                     "exchange_probe.py")


def run(out, extra=(), mpi=0, env=None):
    cmd = RUN + ["-d", str(out)] + list(extra)
    if mpi:
        cmd = mpirun(mpi) + cmd
    e = dict(os.environ, OMP_NUM_THREADS="1")
    e.update(env or {})
    r = subprocess.run(cmd, capture_output=True, text=True, env=e,
                       timeout=900)
    assert r.returncode == 0, r.stderr[-3000:]
    return r


def ran_on(out, ranks):
    """The run in ``out`` really used ``ranks`` MPI ranks (a run that fell
    back to serial on each rank would match the serial one trivially):
    its summary, which counts the ranks of the run's communicator, says
    so.  (The output's owner ids ``pid`` are not a witness: in two
    clean-clone CI runs some particles carried values like 597387152 even
    in the serial run; not reproduced outside CI, cause not yet found.)"""
    import json
    s = json.load(open(os.path.join(str(out), "summary.json")))
    assert s["ranks"] == ranks, s["ranks"]


def final_soil(out, fname="retaining_wall"):
    files = [f for f in get_files(str(out), fname)]
    pa = load(files[-1])["arrays"]["soil"]
    order = np.lexsort((pa.y0, pa.x0))
    return {p: pa.get(p)[order] for p in FIELDS}


@pytest.mark.parametrize("skin", ["0.1", "0.02"])
def test_two_ranks_match_serial(tmp_path, skin):
    extra = ["--neighbour-skin", skin]
    run(tmp_path / "serial", extra)
    run(tmp_path / "mpi", extra, mpi=2)
    ran_on(tmp_path / "mpi", 2)
    ran_on(tmp_path / "serial", 1)
    ref, got = final_soil(tmp_path / "serial"), final_soil(tmp_path / "mpi")
    assert len(ref["x"]) == len(got["x"]) == 800
    # the run did something: the soil moved and yielded
    assert np.abs(ref["u"]).max() > 0.1
    assert ref["eps_acc_p"].max() > 1e-3
    for p in FIELDS:
        scale = np.abs(ref[p]).max()
        assert np.abs(got[p] - ref[p]).max() <= 1e-10 * scale, p


FAULT = [sys.executable, "-m", "geosph.cli", "run", "fault_propagation",
         "--dx", "2.5", "--k0-start", "--slip", "0.5", "--slip-velocity",
         "0.5", "-q"]


def test_two_ranks_match_serial_on_the_fault_scene(tmp_path):
    """The other scene: the hanging wall and its side wall move along the
    fault (285 steps, 960 soil particles); measured 2e-16 (positions) to
    4e-14 (velocities) of each field's largest value."""
    for name, mpi in (("serial", 0), ("mpi", 2)):
        cmd = FAULT + ["-d", str(tmp_path / name)]
        if mpi:
            cmd = mpirun(2) + cmd
        r = subprocess.run(cmd, capture_output=True, text=True, timeout=900,
                           env=dict(os.environ, OMP_NUM_THREADS="1"))
        assert r.returncode == 0, r.stderr[-3000:]
    ran_on(tmp_path / "mpi", 2)
    ref = final_soil(tmp_path / "serial", "fault_propagation")
    got = final_soil(tmp_path / "mpi", "fault_propagation")
    assert len(ref["x"]) == len(got["x"]) == 960
    assert np.abs(ref["v"]).max() > 0.1          # the block is moving
    for p in FIELDS:
        scale = np.abs(ref[p]).max()
        assert np.abs(got[p] - ref[p]).max() <= 1e-10 * scale, p


def test_refresh_sends_what_changed(monkeypatch):
    """What the ghosts receive under MPI, read from the equations' and the
    integrator steps' source: at the start of a step what the integrator
    advanced (the stress went out after the kinematics group computed it),
    and for the ghost walls, on which the walls' groups run too, what those
    groups read on their own particles and do not compute (prescribed
    motion, normals, friction); after the kinematics only the new stress --
    not the properties a loop merely reads (``d_u`` there), nor the rates
    and matrices no neighbour reads; nothing after the walls' groups.
    (Leaving ``rho`` out of the start-of-step set, or making the halo one
    kernel radius deep instead of two, makes test_two_ranks_match_serial
    fail.)"""
    from geosph.core.materials import DruckerPrager
    from geosph.core.parallel import written_props
    from geosph.core.scheme import GeoScheme
    import geosph.core.scheme
    # assemble as on two ranks (MPI may already be initialised, serially,
    # by an earlier test of this pytest run)
    monkeypatch.setattr(geosph.core.scheme, "_mpi_size", lambda: 2)
    m = DruckerPrager(rho=1700.0, E=12e6, nu=0.3, phi=30.0, psi=0.0, c=0.0)
    sc = GeoScheme(["soil"], ["wall"], m, 0.1)
    groups = sc.get_equations()
    assert sc.ghost_step_props == {
        "soil": ["rho", "u", "v", "x", "y"],
        "wall": ["au", "av", "mu", "nx", "ny", "uw", "vw", "x", "y"]}
    # walls' velocity, soil kinematics, walls' stress, momentum; only the
    # kinematics is followed by an exchange
    assert [g.real for g in groups] == [False, True, False, True]
    assert [None if g.post is None else g.post.props for g in groups] == [
        None, {"soil": ["s00", "s01", "s11", "s22"]}, None, None]
    assert len(sc.ghost_syncs) == 1
    kin = written_props(groups[1])["soil"]
    assert "s00" in kin and "eps_acc_p" in kin and "u" not in kin


def test_cell_order_keeps_ghosts_and_renumbers():
    """order_real_particles: real particles in cell order, every property
    moved with them, the ghosts untouched, and ``new_index[old]`` right
    (the ghost exchange maps PySPH's export lists with it)."""
    from pysph.base.utils import get_particle_array
    from geosph.core.parallel import order_real_particles
    rng = np.random.default_rng(3)
    x, y = rng.uniform(0, 4, 60), rng.uniform(0, 2, 60)
    pa = get_particle_array(name="soil", x=x, y=y, h=0.1, m=np.arange(60.0))
    pa.tag[50:] = 2                       # the last ten are ghosts
    pa.align_particles()
    before = {p: pa.get(p).copy() for p in ("x", "y", "m", "tag")}
    new, = order_real_particles([pa], 0.5)
    for p, old in before.items():
        got = pa.get(p)
        assert np.array_equal(got[new], old[:50]), p
        assert np.array_equal(got[50:], old[50:]), p
    cells = np.floor((pa.x[:50] - pa.x[:50].min()) / 0.5)
    assert np.all(np.diff(cells) >= 0)    # columns of cells in order


def test_gpu_with_several_ranks_is_refused(tmp_path):
    """PySPH's parallel manager moves particles on the host only (with
    device arrays it stops with a traceback in its first update): two
    ranks with ``--opencl`` stop at once with one line, exit 2, nothing
    made."""
    cmd = mpirun(2) \
        + RUN + ["-d", str(tmp_path / "out"), "--opencl"]
    r = subprocess.run(cmd, capture_output=True, text=True, timeout=300,
                       env=dict(os.environ, OMP_NUM_THREADS="1"))
    assert r.returncode == 2, r.stderr[-3000:]
    lines = [l for l in r.stderr.splitlines() if l.startswith("geosph:")]
    assert lines == ["geosph: error: --opencl / --cuda run on one process; "
                     "this run has 2 MPI ranks: run the GPU on one rank, or "
                     "the ranks without --opencl / --cuda"], r.stderr
    assert "Traceback" not in r.stderr
    assert not (tmp_path / "out").exists()


def mpirun_probe(ranks, *args):
    r = subprocess.run(mpirun(ranks) + [sys.executable, PROBE] +
                       list(args), capture_output=True, text=True,
                       env=dict(os.environ, OMP_NUM_THREADS="1"),
                       timeout=300)
    assert r.returncode == 0, r.stdout[-2000:] + r.stderr[-2000:]
    return r.stdout.split()


@pytest.mark.parametrize("mode", ["sleep", "poll"])
def test_ghost_exchange_places_ghosts_as_zoltan_does(mode):
    """geosph's exchange (mpi4py messages, one per pair of ranks) fills the
    ghost slots in the order PySPH's own exchange (Zoltan's) put the
    ghosts there: by sending rank, each rank's in export order.  Three
    ranks, every rank sending to both others, the export list shuffled and
    some particles sent to two ranks, a plain and a stride-2 property: the
    values must be equal, not close (they are copies).  Grouping the sends
    by export order instead of by rank, or posting the ranks in reverse
    order, makes every rank differ."""
    words = mpirun_probe(3, mode, "order")
    assert sorted(words[0::3]) == ["OK"] * 3, words
    assert all(int(n) > 0 for n in words[2::3])


def test_a_waiting_rank_sleeps_unless_told_to_poll():
    """Rank 0 waits 1 s for rank 1 (a message, then a reduction).  With
    MPI's own waiting it polls all that time (measured 0.999 s of CPU);
    with geosph's default it polls 3 ms and then sleeps between polls
    (measured 0.24 s of CPU: every 50 us sleep costs this VM about 40 us
    of CPU to wake from).  Sleeping must cost under 0.5 s, and polling at
    least twice what sleeping does; polling's own CPU time is not bounded
    from below, because on a busy machine (the suite's other worker, other
    jobs) the polling rank gets only part of a CPU (0.33 s measured with
    four processes on two cores, against 0.08 s sleeping).  The wall time
    shows both waited for rank 1."""
    cpu = {}
    for mode in ("sleep", "poll"):
        words = mpirun_probe(2, mode, "late")
        assert words[0] == "WAIT", words
        wall, cpu[mode] = float(words[1]), float(words[2])
        assert 0.99 < wall < 5.0, (mode, wall)
    assert cpu["sleep"] < 0.5, cpu
    assert cpu["poll"] > 2.0 * cpu["sleep"], cpu


def test_announced_output_size_counts_real_particles_only(tmp_path):
    """Before the run, the size of each output file is announced (and the
    disk checked against it): on 2 ranks it is the serial one, within the
    few hundred bytes of metadata -- the ranks' ghosts are not written
    (counted, they made a 147 kB file 207 kB)."""
    import re
    said = []
    for np_ in (1, 2):
        cmd = [sys.executable, "-m", "geosph.cli", "run", "geostatic_column",
               "-d", str(tmp_path / str(np_)), "--width", "2", "--height",
               "2", "--dx", "0.1", "--tf", "0.002"]
        if np_ > 1:
            cmd = mpirun(np_) + cmd
        r = subprocess.run(cmd, capture_output=True, text=True, timeout=600,
                           env=dict(os.environ, OMP_NUM_THREADS="1"))
        assert r.returncode == 0, r.stderr[-3000:]
        m = re.search(r"output: at most \d+ files of about ([\d.]+) kB",
                      r.stdout)
        assert m, r.stdout
        said.append(float(m.group(1)))
    files = sorted((tmp_path / "2").glob("geostatic_column_0_*.hdf5"))
    written = os.path.getsize(files[-1]) / 1e3
    assert abs(said[1] - said[0]) <= 1.0, said
    assert abs(said[1] - written) < 0.1 * written, (said, written)
