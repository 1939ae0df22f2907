"""A bonded rough wall clamps: the oscillating plate (``applications/
oscillating_plate.py``) held at one end by a rigid wall block, rough and
bonded (``GeoScheme(bonded_walls=...)``), is a cantilever.

The plate is the benchmark's (0.2 m x 0.02 m, E = 2 MPa, nu = 0.3975,
rho = 1000 kg/m^3) or, where a test must stay short, half as long (0.1 m:
a quarter of the steps and half the particles); beam theory uses the
plane-strain modulus ``E / (1 - nu^2)``.  Each run is single-threaded and
takes 10-70 s on the 2-core test machine.  The spacings are coarse (5 and
10 particles across the plate), where the bulk's own error is large (the
plate free at both ends is 26 % slow at 5 particles across, 9 % at 10),
so the bounds here are those of these spacings.  Each test quotes what
the wall gave with its stress extrapolated from the soil (a rough wall
not bonded, ``--wall-contact rough``), against which it fails.  A bonded
wall's scheme damps the odd-even mode of the plate's columns, which the
clamp excites at the root (the hourglass viscosity,
``geosph.core.equations.HourglassViscosity``); without it the clamped
plate's period did not converge.  The tests on the dx = 2 mm and 1 mm
plates are marked slow, so the default suite keeps its time.  The
figures quoted are those of ``benchmarks/results/
clamp_convergence.json`` (``python benchmarks/clamp_convergence.py``).
"""
import json
import os
import subprocess
import sys

import pytest

sys.path.insert(0, os.path.join(os.path.dirname(os.path.dirname(
    os.path.abspath(__file__))), "applications"))
from oscillating_plate import beam_period  # noqa: E402

GEOSPH = [sys.executable, "-m", "geosph.cli", "run", "oscillating_plate"]
_RUNS = {}


def plate(tmp_path_factory, **kw):
    """Run the plate (cached per module) and return its summary."""
    key = tuple(sorted(kw.items()))
    if key not in _RUNS:
        out = tmp_path_factory.mktemp("plate")
        args = ["-q", "-d", str(out)]
        for k, v in kw.items():
            args += ["--" + k.replace("_", "-"), str(v)]
        env = dict(os.environ, OMP_NUM_THREADS="1")
        r = subprocess.run(GEOSPH + args, capture_output=True, text=True,
                           env=env, timeout=600)
        with open(out / "summary.json") as f:
            s = json.load(f)
        s["returncode"] = r.returncode
        s["stderr"] = r.stderr[-2000:]
        s["folder"] = str(out)
        _RUNS[key] = s
    return _RUNS[key]


def test_root_does_not_slide_along_the_wall(tmp_path_factory):
    """No slip: the plate's first column, against the wall face, moves
    along the wall by under 5 % of dx (0.020 dx measured at dx = 4 mm;
    the root of a cantilever moves by ~1e-3 dx there).  With the wall's
    stress extrapolated from the soil the root columns slid 0.20 dx in an
    alternating pattern (0.28 dx at dx = 2 mm)."""
    s = plate(tmp_path_factory, length=0.1, dx=0.004, periods=1.3)
    assert s["status"] == "completed", s["stderr"]
    assert s["root_slip_m"] < 0.05 * 0.004
    # the plate did bend: the slip is small against a real deflection
    # (the tip swings 7.3 mm: 89 times the slip; 9 times unbonded)
    assert s["tip_amplitude_m"] > 50 * s["root_slip_m"]


@pytest.mark.slow
def test_clamped_period_against_beam_theory(tmp_path_factory):
    """The half-length plate (0.1 m, slenderness 5) at dx = 2 mm (10
    particles across): period 16.2 % above Euler-Bernoulli's 0.0635 s
    (Timoshenko's shear and rotary inertia add about 3 % at this
    slenderness, the bulk's coarse thickness most of the rest); with the
    extrapolated wall stress it was 17.9 %, with the root sliding 0.28
    dx.  The bound is that of this spacing: 17 %."""
    s = plate(tmp_path_factory, length=0.1, dx=0.002, periods=1.3)
    assert s["status"] == "completed", s["stderr"]
    theory = beam_period(0.1, 0.02, 2e6, 0.3975, 1000.0)
    assert s["theory_period_s"] == pytest.approx(theory)
    assert s["period_s"] is not None
    # slower than the beam (SPH at 10 particles across is too soft), and
    # within the bound of this spacing
    assert 0.0 < s["relative_error"] < 0.17
    assert s["root_slip_m"] < 0.05 * 0.002


@pytest.mark.slow
def test_clamp_converges(tmp_path_factory):
    """Halving dx (4 mm -> 2 mm -> 1 mm, 5 -> 10 -> 20 particles across)
    the period's error falls (33.9 % -> 16.2 % -> 10.7 % measured), and
    from 4 to 2 mm so does the root's slip in units of dx (0.020 -> 0.019
    dx; 0.031 dx at 1 mm): the clamp's effect converges.  Without the
    hourglass viscosity the error rose again at 1 mm, to 22.0 %, the
    clamp growing the odd-even mode from the root; with the extrapolated
    wall stress the slip grew from 0.20 to 0.28 dx (41 % and 0.48 dx at
    1 mm): the wall's grip did not converge.  The 1 mm run takes about
    4 minutes."""
    coarse = plate(tmp_path_factory, length=0.1, dx=0.004, periods=1.3)
    fine = plate(tmp_path_factory, length=0.1, dx=0.002, periods=1.3)
    finest = plate(tmp_path_factory, length=0.1, dx=0.001, periods=1.3)
    # the coarse run's 1.3 beam periods hold one zero crossing
    assert coarse["period_s"] is not None and fine["period_s"] is not None
    assert fine["relative_error"] < coarse["relative_error"] - 0.05
    assert fine["root_slip_m"] / 0.002 < coarse["root_slip_m"] / 0.004
    assert finest["status"] == "completed", finest["stderr"]
    assert 0.0 < finest["relative_error"] < fine["relative_error"] - 0.03
    assert finest["root_slip_m"] < 0.05 * 0.001


def test_large_amplitude_runs_to_the_end(tmp_path_factory):
    """PySPH's amplitude (Vf = 0.05: the tip swings by about 0.1 m, half
    the plate's length) at dx = 4 mm runs to its end, 1.3 beam periods;
    with the extrapolated wall stress the plate's tip corner particle was
    ejected at t = 0.13 s and the run guard stopped the run (exit 3).  At
    dx = 2 mm with the paper's artificial stress (0.2) the plate broke
    about 2 cm from the wall, the tension growing an odd-even mode; the
    plate's 0.5 holds it together to the end there
    (benchmarks/results/plate_tension.json,
    test_tension_grows_no_odd_even_mode)."""
    s = plate(tmp_path_factory, length=0.2, dx=0.004, vf=0.05,
              periods=1.3)
    assert s["returncode"] == 0, s["stderr"]
    assert s["status"] == "completed"
    assert s["t_end"] == pytest.approx(1.3 * s["theory_period_s"])
    assert s["period_s"] is not None
    assert s["tip_amplitude_m"] > 0.05


def test_tension_grows_no_odd_even_mode(tmp_path_factory):
    """PySPH's amplitude at dx = 2 mm for the first fifth of a period: the
    root's fibres in tension (223 kPa measured), and the columns' rotations
    stay on a smooth bending line (odd-even index 0.001 measured).  With
    the paper's artificial stress the index passed 0.01 at t = 0.023 s
    (0.056 by the end: the tensile instability), without any at 0.013 s
    (benchmarks/results/plate_tension.json)."""
    from pysph.solver.utils import get_files, load
    from geosph.analysis.plate import column_rotations, odd_even_index
    s = plate(tmp_path_factory, length=0.2, dx=0.002, vf=0.05, periods=0.2,
              pfreq=2000)
    assert s["status"] == "completed", s["stderr"]
    worst, tension = 0.0, 0.0
    for f in get_files(s["folder"], "oscillating_plate")[1:]:
        p = load(f)["arrays"]["plate"]
        worst = max(worst, odd_even_index(column_rotations(p, 0.002)))
        tension = max(tension, float(p.s00.max()))
    assert tension > 150e3
    assert worst < 0.01


@pytest.mark.slow
def test_clamp_leaves_no_odd_even_mode(tmp_path_factory):
    """A quarter period in (0.29 beam periods), at dx = 1 mm, the columns
    of the half-length plate rotate along a smooth bending line: their
    odd-even index (``geosph.analysis.plate.odd_even_index``) is
    0.024 with the hourglass viscosity; without it the clamp grew
    the mode from the root to 0.14 (the plate free at both ends,
    for the same time: 0.001)."""
    from pysph.solver.utils import get_files, load
    from geosph.analysis.plate import column_rotations, odd_even_index
    s = plate(tmp_path_factory, length=0.1, dx=0.001, periods=0.29)
    assert s["status"] == "completed", s["stderr"]
    last = get_files(s["folder"], "oscillating_plate")[-1]
    p = load(last)["arrays"]["plate"]
    assert odd_even_index(column_rotations(p, 0.001)) < 0.05
