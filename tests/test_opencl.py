"""The retaining-wall scene on PySPH's OpenCL backend (double precision)
gives the Cython result.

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


def _opencl_device():
    """Name of the first OpenCL device, or None and why not."""
    try:
        import pyopencl as cl
    except ImportError as e:
        return None, "pyopencl is not installed (%s)" % e
    try:
        devs = [d for p in cl.get_platforms() for d in p.get_devices()]
    except Exception as e:   # no ICD / no platform: pyopencl raises
        return None, "no OpenCL platform (%s)" % e
    if not devs:
        return None, "no OpenCL device"
    return devs[0].name.strip(), None


def _run(d, extra):
    cmd = [sys.executable, "-m", "geosph.cli", "run", "retaining_wall",
           "--dx", "0.2", "--k0-start", "--max-steps", str(STEPS),
           "--pfreq", str(STEPS), "-q", "-d", d] + extra
    env = dict(os.environ, OMP_NUM_THREADS="1", PYOPENCL_COMPILER_OUTPUT="0")
    return subprocess.run(cmd, capture_output=True, text=True, cwd=ROOT,
                          timeout=1200, env=env)


def _final(d):
    from pysph.solver.utils import load
    f = sorted(glob.glob(os.path.join(d, "retaining_wall_*.hdf5")))[-1]
    arrays = load(f)["arrays"]
    return arrays["soil"], arrays["wall"], f


def test_opencl_matches_cython(tmp_path):
    name, why = _opencl_device()
    if name is None:
        pytest.skip(why)
    c = _run(str(tmp_path / "cython"), [])
    assert c.returncode == 0, c.stderr[-3000:]
    o = _run(str(tmp_path / "opencl"), ["--opencl", "--use-double"])
    assert o.returncode == 0, o.stderr[-3000:]
    sc, wc, fc = _final(str(tmp_path / "cython"))
    so, wo, fo = _final(str(tmp_path / "opencl"))
    assert os.path.basename(fc) == os.path.basename(fo)   # same step
    # the GPU search may order particles and neighbours differently: match
    # soil particles by their initial position
    ic = np.lexsort((sc.x0, sc.y0))
    io = np.lexsort((so.x0, so.y0))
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
