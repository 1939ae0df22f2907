"""geosph on PySPH's OpenCL backend: the retaining-wall scene (from K0,
from a saved state, resumed, the whole default path) and the fault scene
give the Cython result; the per-step callbacks (run guard, settling
criterion, snapshot) read the device; an unstable run stops where the
Cython run does.  Runs are in double precision, geosph's default on GPU
backends (single precision would miss the tolerances here).

Runs on whatever OpenCL device is present (on a CPU-only machine Debian's
``pocl-opencl-icd`` driver); skipped, with the reason, when pyopencl or an
OpenCL device is missing.
"""
import glob
import os
import subprocess
import sys

import numpy as np
import pytest

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
STEPS = 40


def _need_opencl():
    """Skip the test, saying why, unless an OpenCL device is there (the
    check ``--opencl`` makes before a run)."""
    from geosph.core.errors import UserError
    from geosph.run.validate import gpu_backend
    try:
        gpu_backend(opencl=True)
    except UserError as e:
        pytest.skip(str(e))


def _run(d, extra, scene="retaining_wall", dx="0.2"):
    cmd = [sys.executable, "-m", "geosph.cli", "run", scene,
           "--dx", dx, "--max-steps", str(STEPS),
           "--pfreq", str(STEPS), "-q", "-d", d] + extra
    env = dict(os.environ, OMP_NUM_THREADS="1", PYOPENCL_COMPILER_OUTPUT="0")
    return subprocess.run(cmd, capture_output=True, text=True, cwd=ROOT,
                          timeout=1200, env=env)


def _final(d):
    from pysph.solver.utils import load
    f = sorted(glob.glob(os.path.join(d, "retaining_wall_*.hdf5")))[-1]
    arrays = load(f)["arrays"]
    return arrays["soil"], arrays["wall"], f


@pytest.mark.parametrize("start", ["k0", "settled"])
def test_opencl_matches_cython(tmp_path, start):
    """From a K0 state, and from a settled state read from its file (the
    scene's default path: settle, save, load)."""
    _need_opencl()
    cython = str(tmp_path / "cython")
    if start == "k0":
        c = _run(cython, ["--k0-start"])
        gpu_start = ["--k0-start"]
    else:
        # the Cython run settles first; the OpenCL run loads its state
        c = _run(cython, [])
        gpu_start = ["--init-from", os.path.join(cython, "geostatic")]
    assert c.returncode == 0, c.stderr[-3000:]
    o = _run(str(tmp_path / "opencl"), ["--opencl"] + gpu_start)
    assert o.returncode == 0, o.stderr[-3000:]
    sc, wc, fc = _final(str(tmp_path / "cython"))
    so, wo, fo = _final(str(tmp_path / "opencl"))
    assert os.path.basename(fc) == os.path.basename(fo)   # same step
    # the GPU search may order particles and neighbours differently: match
    # soil particles by their reference position
    ic, io = _matched(sc), _matched(so)
    assert len(ic) == len(io) == 1250
    scale = np.abs(sc.s11).max()
    assert scale > 5e4                  # a loaded backfill (rho g H ~ 1e5)
    # after 40 steps the mobile wall has moved and the soil follows it
    assert np.abs(sc.u).max() > 1e-4
    # only the order of floating-point sums differs (as between serial,
    # OpenMP and MPI runs: tests/test_geostatic_column.py)
    for p in ("s00", "s11", "s22", "s01"):
        diff = np.abs(so.get(p)[io] - sc.get(p)[ic]).max()
        assert diff < 1e-9 * scale, (p, diff)
    for p in ("x", "y"):
        assert np.abs(so.get(p)[io] - sc.get(p)[ic]).max() < 1e-12, p
    for p in ("u", "v"):
        assert np.abs(so.get(p)[io] - sc.get(p)[ic]).max() < 1e-10, p


# -- the per-step callbacks see the device's values --------------------------
# Between outputs only the device holds the current state; each test puts a
# value on the device that the host copy does not have, so a callback that
# read the host would miss it.

@pytest.fixture
def device_soil():
    """A 10 x 5 lattice of soil on the OpenCL device (double precision),
    host and device alike and clean."""
    _need_opencl()
    from compyle.config import get_config
    from pysph.base.utils import get_particle_array
    cfg = get_config()
    old = cfg.use_double
    cfg.use_double = True
    x, y = np.meshgrid(np.arange(10) * 0.1, np.arange(5) * 0.1)
    pa = get_particle_array(name="soil", x=x.ravel(), y=y.ravel(),
                            m=np.full(50, 20.0), backend="opencl")
    for p in ("s00", "s01", "s11", "s22"):
        pa.add_property(p)
    pa.u[:] = 0.3
    pa.v[:] = -0.2
    pa.s11[:] = -1e4
    pa.gpu.push()
    yield pa
    cfg.use_double = old


def _on_device_only(pa, prop, index, value):
    """Set ``prop[index]`` on the device; the host copy keeps its value."""
    dev = getattr(pa.gpu, prop)
    a = dev.get()
    a[index] = value
    dev.set(a)
    assert pa.get(prop)[index] != value or np.isnan(value)


class _App:
    num_procs = 1
    mpi_comm = None
    allreduce_sum = staticmethod(lambda v: v)

    def __init__(self, particles):
        self.particles = particles


class _Solver:
    t, dt, count = 0.5, 1e-4, 41


@pytest.mark.parametrize("prop,value,quantity", [
    ("s01", np.nan, "s01"), ("x", np.inf, "x"),
    ("u", 150.0, "speed (limit 100 m/s)"),
    ("y", 7.5, "position (outside the domain x in [-1, 2], y in [-1, 2] m)"),
])
def test_guard_reads_the_device(device_soil, prop, value, quantity):
    from geosph.run.guard import RunGuard, Unstable
    guard = RunGuard(_App([device_soil]), ["soil"], vmax=100.0,
                     box=(-1.0, 2.0, -1.0, 2.0))
    guard(_Solver())                       # clean: passes
    _on_device_only(device_soil, prop, 23, value)
    with pytest.raises(Unstable) as e:
        guard(_Solver())
    info = e.value.info
    assert info["index"] == 23 and info["step"] == 42
    assert info["quantity"] == quantity


def test_kinetic_energy_is_summed_on_the_device(device_soil):
    from geosph.run.settle import KineticEnergySettling
    ke = KineticEnergySettling(_App([device_soil]), ["soil"])
    # host: u = 0.3, v = -0.2 everywhere; the device gets a faster particle
    # and a ghost (tag 1) that must not count
    _on_device_only(device_soil, "u", 7, 2.0)
    _on_device_only(device_soil, "tag", 9, 1)
    expect = 0.5 * 20.0 * (48 * (0.3 ** 2 + 0.2 ** 2) + (2.0 ** 2 + 0.2 ** 2))
    assert ke.kinetic_energy() == pytest.approx(expect, rel=1e-12)


def test_snapshot_copies_the_device_state(device_soil):
    from geosph.run.restart import Snapshot
    device_soil.set_output_arrays(["x", "y", "u", "v", "m", "s11"])
    snap = Snapshot(_App([device_soil]))
    _on_device_only(device_soil, "s11", 4, -3e4)
    snap(_Solver())
    # a later step changes the device state; the snapshot keeps the old one
    _on_device_only(device_soil, "s11", 4, -5e4)
    (copy,) = snap.arrays()
    assert copy.s11[4] == -3e4 and copy.s11[5] == -1e4
    assert np.allclose(copy.u, 0.3) and len(copy.x) == 50


def test_saved_state_is_reset_in_an_opencl_run(device_soil, tmp_path):
    """The settled state an ``--opencl`` run saves has its accumulators
    reset: the arrays it reads back live on the device, and writing them
    pulls the device copy over the host's."""
    from compyle.config import get_config
    from pysph.solver.utils import dump, load
    from geosph.run.settle import save_state
    pa = device_soil
    for p in ("eps_acc_p", "eps_vol", "ux", "uy", "x0", "y0"):
        pa.add_property(p)
    pa.eps_acc_p[:] = 0.02
    pa.ux[:] = 1e-3
    pa.x0[:] = pa.x - 1e-3
    pa.y0[:] = pa.y
    pa.gpu.push()
    out = str(tmp_path / "geostatic_00100.hdf5")
    dump(out, [pa], dict(t=0.5, dt=1e-4, count=100), detailed_output=True)
    cfg = get_config()
    old = cfg.use_opencl
    cfg.use_opencl = True            # as in the run: files load on the device
    try:
        save_state(out, str(tmp_path / "settled_state.hdf5"), {})
    finally:
        cfg.use_opencl = old
    s = load(str(tmp_path / "settled_state.hdf5"))["arrays"]["soil"]
    assert np.all(s.eps_acc_p == 0.0) and np.all(s.ux == 0.0)
    assert np.array_equal(s.x0, s.x) and np.allclose(s.x, pa.x)


def _matched(pa):
    """Order of the soil particles by reference position (to 1e-6 m: two
    runs' settled positions differ by round-off)."""
    return np.lexsort((np.round(pa.x0, 6), np.round(pa.y0, 6)))


@pytest.mark.slow
def test_opencl_settles_and_loads_as_cython(tmp_path):
    """The scene's default path on OpenCL: the settling stage ends by its
    kinetic-energy criterion at the Cython run's step, the saved state has
    its accumulators reset, and the loading from it gives the Cython
    result (about a minute on pocl)."""
    _need_opencl()
    from pysph.solver.utils import load
    runs = {}
    for key, extra in (("cython", []), ("opencl", ["--opencl"])):
        d = str(tmp_path / key)
        r = _run(d, extra)
        assert r.returncode == 0, r.stderr[-3000:]
        geo = sorted(glob.glob(os.path.join(d, "geostatic",
                                            "geostatic_*.hdf5")))
        runs[key] = (os.path.basename(geo[-1]),
                     load(os.path.join(d, "geostatic", "settled_state.hdf5")
                          )["arrays"]["soil"], _final(d)[0])
    assert runs["opencl"][0] == runs["cython"][0]     # settled at one step
    for k in (1, 2):                                  # the state, the final
        sc, so = runs["cython"][k], runs["opencl"][k]
        ic, io = _matched(sc), _matched(so)
        scale = np.abs(sc.s11).max()
        for p in ("s00", "s11", "s22", "s01"):
            assert np.abs(so.get(p)[io] - sc.get(p)[ic]).max() < 1e-9 * scale
        for p in ("x", "y", "x0", "y0"):
            assert np.abs(so.get(p)[io] - sc.get(p)[ic]).max() < 1e-12, p
        # plastic strain: none in the saved state, the same after loading
        assert np.abs(so.eps_acc_p[io] - sc.eps_acc_p[ic]).max() < 1e-12
    assert np.all(runs["opencl"][1].eps_acc_p == 0.0)
    assert runs["cython"][2].eps_acc_p.max() > 1e-6   # the wall has yielded it


def test_opencl_resume_continues_exactly(tmp_path):
    """``--resume`` on OpenCL (the arrays come from an output file, as a
    saved state's do) gives the uninterrupted run's state (to round-off)."""
    _need_opencl()
    from pysph.solver.utils import load
    gpu = ["--opencl", "--k0-start", "--pfreq", str(STEPS // 2)]
    whole, parts = str(tmp_path / "whole"), str(tmp_path / "parts")
    for d, extra in ((whole, []), (parts, ["--max-steps", str(STEPS // 2)]),
                     (parts, ["--resume", parts])):
        r = _run(d, gpu + extra)
        assert r.returncode == 0, r.stderr[-3000:]
    name = "retaining_wall_%05d.hdf5" % STEPS
    a = load(os.path.join(whole, name))["arrays"]["soil"]
    b = load(os.path.join(parts, name))["arrays"]["soil"]
    ia, ib = _matched(a), _matched(b)
    assert len(ia) == len(ib) == 1250
    # bit for bit here, usually; the GPU search does not promise one order
    # of the neighbours from run to run, so round-off is allowed (as
    # against Cython above)
    scale = np.abs(a.s11).max()
    for p in ("s00", "s11", "s22", "s01"):
        assert np.abs(a.get(p)[ia] - b.get(p)[ib]).max() < 1e-9 * scale, p
    for p, tol in (("x", 1e-12), ("y", 1e-12), ("u", 1e-10), ("v", 1e-10),
                   ("eps_acc_p", 1e-12)):
        assert np.abs(a.get(p)[ia] - b.get(p)[ib]).max() < tol, p
    assert np.abs(a.u).max() > 1e-4           # it moved


def test_opencl_unstable_run_stops_where_cython_does(tmp_path):
    """A time step 23x above the CFL bound (as in tests/test_cli.py): on
    OpenCL the guard, reading the device, stops at the Cython run's step
    with the same particle (by position), quantity and value, exit 3."""
    _need_opencl()
    import json
    infos = []
    for key, extra in (("cython", []), ("opencl", ["--opencl"])):
        d = str(tmp_path / key)
        r = subprocess.run(
            [sys.executable, "-m", "geosph.cli", "run", "geostatic_column",
             "-d", d, "-q", "--timestep", "3e-3", "--allow-large-dt",
             "--pfreq", "5"] + extra, capture_output=True, text=True,
            cwd=ROOT, timeout=600,
            env=dict(os.environ, PYOPENCL_COMPILER_OUTPUT="0"))
        assert r.returncode == 3, r.stderr[-3000:]
        infos.append(json.load(open(os.path.join(d, "summary.json")))[
            "unstable"])
    c, o = infos
    assert (o["step"], o["quantity"]) == (c["step"], c["quantity"])
    assert o["x"] == pytest.approx(c["x"], abs=1e-9)
    assert o["y"] == pytest.approx(c["y"], abs=1e-9)
    assert float(o["value"].split()[0]) == pytest.approx(
        float(c["value"].split()[0]), rel=1e-6)


def test_opencl_fault_matches_cython(tmp_path):
    """The fault scene (its moving footwall and fault walls) on OpenCL gives
    the Cython state after 40 steps from K0 (dx = 4 m: 380 soil
    particles)."""
    _need_opencl()
    from pysph.solver.utils import load
    out = {}
    for key, extra in (("cython", []), ("opencl", ["--opencl"])):
        d = str(tmp_path / key)
        # (dx 4 m does not divide the default 150 m: 38 particles along)
        r = _run(d, ["--k0-start", "--length", "152"] + extra,
                 scene="fault_propagation", dx="4")
        assert r.returncode == 0, r.stderr[-3000:]
        out[key] = load(os.path.join(d, "fault_propagation_%05d.hdf5"
                                     % STEPS))["arrays"]["soil"]
    sc, so = out["cython"], out["opencl"]
    ic, io = _matched(sc), _matched(so)
    assert len(ic) == len(io) == 380
    assert np.abs(sc.u).max() > 1e-3            # the footwall has moved
    scale = np.abs(sc.s11).max()
    for p in ("s00", "s11", "s22", "s01"):
        assert np.abs(so.get(p)[io] - sc.get(p)[ic]).max() < 1e-9 * scale, p
    for p in ("x", "y"):
        assert np.abs(so.get(p)[io] - sc.get(p)[ic]).max() < 1e-11, p
    for p in ("u", "v"):
        assert np.abs(so.get(p)[io] - sc.get(p)[ic]).max() < 1e-10, p
