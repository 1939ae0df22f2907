"""Stability at the extremes: a matrix of material, time-step and loading
settings (published in docs/robustness.rst).

Each case runs a small real scene (PySPH code generation, real output)
and asserts, at every probe (every 10 steps) or every output file:

* no NaN or Inf in positions, velocities, stresses;
* every stress on or inside the Drucker-Prager surface:
  ``F / (||s|| + alpha |I1| + k_c) <= 1e-9`` (the return mapping is the
  last operation on the stress of a step, so only round-off may remain);
* no soil particle inside or through a wall, in every case: no centre
  more than ``PENETRATION = 0.25 dx`` beyond a wall face (the first wall
  row is 0.5 dx beyond it; the wall cases: beyond the mobile wall's face,
  the far wall or the base);
* continuity: the density of every particle is ``rho0 exp(-eps_vol)``
  to ``CONTINUITY_REL = 8 %`` of the largest ``|eps_vol|`` (the step
  multiplies rho by ``1 - dt tr d`` and adds ``dt tr d`` to eps_vol: they
  differ by the sum of ``(dt tr d)^2 / 2``, at most half the largest
  ``|dt tr d|`` times the strain, which these extreme steps make large;
  measured up to 5.3 % (E = 1e5, eps_vol 0.08, where the soil settles
  into the wall contact's range) and 3.2 % (eps_vol 0.07) in the
  elastic block cases, 0.35-0.67 % in the passive push at 10 m/s, eps_vol
  0.71, under 0.002 % at the slower walls; a density that missed
  continuity would be off by all of it);
* the soil's mass and particle count those of the scene as made (the
  column: ``(width / dx) x (height / dx)`` particles of ``rho dx^2``;
  the wall cases: the first output's): no particle lost or gained;
* energy: an elastic block released from rest, undamped, never has more
  total energy (kinetic + elastic + gravitational) than at release, to
  within 1 % of the gravitational work done on it (artificial viscosity
  may only take energy away); the moving-wall cases keep every speed
  below ``SPEED_BOUND = 2.5 v_wall``: the wall's compression wave doubles
  the particle speed where it reflects at the free surface, and the
  numerical reflection overshoots that by up to 8 % (the soil reaches
  2.15 v_wall in the passive push at 10 m/s, 1.4-1.8 v_wall at 0.1 and
  0.001 m/s, 0.036 v_wall behind the active wall at 10 m/s, which the
  soil cannot follow); a backfill that collapsed (free fall from 1.25 m:
  4.9 m/s, 4,900 v_wall at 0.001 m/s) or a wave that grew fails.

Cases the scheme cannot run are refused before the first step with the
limit and what would work (``test_rejected``).
"""
import glob
import json
import os
import subprocess
import sys

import numpy as np
import pytest
from pysph.solver.utils import load

HERE = os.path.dirname(os.path.abspath(__file__))
PROBE = os.path.join(HERE, "extreme_probe.py")
YIELD_TOL = 1e-9
PENETRATION = 0.25
ENERGY_DRIFT = 0.01
CONTINUITY_REL = 0.08
SPEED_BOUND = 2.5
G = 9.81


def env():
    e = dict(os.environ)
    e["OMP_NUM_THREADS"] = "1"
    return e


def probe(tmp_path, args, timeout=900):
    out = tmp_path / "out"
    cmd = [sys.executable, PROBE, "-d", str(out), "-q", "--dx", "0.2",
           "--height", "2", "--probe-every", "10"] + list(args)
    r = subprocess.run(cmd, capture_output=True, text=True, env=env(),
                       timeout=timeout)
    assert r.returncode == 0, r.stderr[-3000:]
    with open(out / "probe.json") as f:
        return json.load(f)


def check_probe(data, energy):
    rows = data["rows"]
    assert len(rows) >= 10
    for r in rows:
        assert r["finite"], r
        assert r["f_max"] <= YIELD_TOL, r
        assert r["penetration"] <= PENETRATION, r
        assert r["continuity"] <= CONTINUITY_REL * r["eps_vol"] + 1e-12, r
        assert r["count"] == data["count0"], r
        assert r["mass"] == pytest.approx(data["mass0"], rel=1e-12), r
    if energy:
        e0 = data["e0"]
        total = np.array([r["ke"] + r["elastic"] + r["grav"] for r in rows])
        work = e0 - min(r["grav"] for r in rows)
        assert work > 0
        assert (total - e0).max() <= ENERGY_DRIFT * work, (
            (total - e0).max() / work)
        # the block did move: the energy check is not vacuous
        assert max(r["ke"] for r in rows) > 1e-3 * work


#: elastic (cohesion 1 MPa), undamped: energy bounded
ELASTIC = {
    "nu=0.0": ["--nu", "0.0"],
    "nu=0.3": ["--nu", "0.3"],
    "nu=0.45": ["--nu", "0.45"],
    "nu=0.49": ["--nu", "0.49"],
    "E=1e5": ["--E", "1e5", "--cohesion", "1e9"],
    "E=1e10": ["--E", "1e10"],
    "cfl=0.05": ["--cfl", "0.05"],
    "cfl=0.5": ["--cfl", "0.5"],
}
#: the default suite runs the extremes; the rest is marked slow (~4 s each)
FAST = {"nu=0.49", "E=1e5", "E=1e10", "cfl=0.5", "phi=0,c=5kPa (Tresca)",
        "phi=45,psi=45,c=0 (associated)", "phi=23,psi=0,c=0"}


def cases(table):
    return [k if k in FAST else pytest.param(k, marks=pytest.mark.slow)
            for k in table]


@pytest.mark.parametrize("case", cases(ELASTIC))
def test_elastic_block_energy_bounded(tmp_path, case):
    data = probe(tmp_path, ELASTIC[case] + ["--undamped", "--max-steps",
                                            "600", "--ke-ratio", "1e-15"])
    check_probe(data, energy=True)


#: plastic settling (damped, as in a geostatic stage): stress on or
#: inside the yield surface, nothing through the walls
PLASTIC = {
    "phi=0,c=5kPa (Tresca)": ["--phi", "0", "--psi", "0", "--cohesion",
                              "5e3"],
    "phi=23,psi=0,c=0": ["--phi", "23", "--psi", "0", "--cohesion", "0"],
    "phi=23,psi=23,c=0 (associated)": ["--phi", "23", "--psi", "23",
                                       "--cohesion", "0"],
    "phi=45,psi=0,c=0": ["--phi", "45", "--psi", "0", "--cohesion", "0"],
    "phi=45,psi=45,c=0 (associated)": ["--phi", "45", "--psi", "45",
                                       "--cohesion", "0"],
    "c=1e9 (elastic)": ["--cohesion", "1e9"],
    "c=0,nu=0.49": ["--cohesion", "0", "--nu", "0.49"],
    "c=0,E=1e5": ["--cohesion", "0", "--E", "1e5"],
}


@pytest.mark.parametrize("case", cases(PLASTIC))
def test_plastic_settling_stays_admissible(tmp_path, case):
    data = probe(tmp_path, PLASTIC[case] + ["--max-steps", "600"])
    check_probe(data, energy=False)


@pytest.mark.slow
def test_long_run_elastic_block(tmp_path):
    """10^5 steps of an undamped 4 x 4 particle block."""
    out = tmp_path / "out"
    cmd = [sys.executable, PROBE, "-d", str(out), "-q", "--dx", "0.25",
           "--width", "1", "--height", "1", "--undamped", "--probe-every",
           "500", "--max-steps", "100000", "--tf", "1e9", "--ke-ratio",
           "1e-300", "--pfreq", "50000"]
    r = subprocess.run(cmd, capture_output=True, text=True, env=env(),
                       timeout=3600)
    assert r.returncode == 0, r.stderr[-3000:]
    data = json.load(open(out / "probe.json"))
    assert data["rows"][-1]["step"] == 100000
    check_probe(data, energy=True)


# -- wall speed: the retaining wall from a K0 state, tiny -----------------
WALL = ["--dx", "0.25", "--length", "2.5", "--height", "1.25",
        "--k0-start", "-q", "--outputs", "10"]
STEPS = 1500          # each speed runs about this many steps
DT = 0.1 * 1.5 * 0.25 / np.sqrt(26e6 / 2000.0)


def wall_run(tmp_path, mode, speed):
    out = tmp_path / "out"
    disp = min(0.5, speed * STEPS * DT)
    cmd = [sys.executable, "-m", "geosph.cli", "run", "retaining_wall",
           "-d", str(out), "--mode", mode, "--wall-velocity", str(speed),
           "--wall-displacement", "%.6g" % disp] + WALL
    r = subprocess.run(cmd, capture_output=True, text=True, env=env(),
                       timeout=1800)
    assert r.returncode == 0, r.stderr[-3000:]
    from geosph.core.materials import DruckerPrager
    mat = DruckerPrager(E=26e6, nu=0.3, rho=2000.0, phi=23.1, psi=10.6, c=0)
    files = sorted(glob.glob(str(out / "retaining_wall_*.hdf5")))
    assert len(files) >= 5
    rho0 = None
    count0 = mass0 = None
    for f in files:
        arrays = load(f)["arrays"]
        soil, wall = arrays["soil"], arrays["wall"]
        if count0 is None:
            count0, mass0 = len(soil.x), float(soil.m.sum())
        assert len(soil.x) == count0, f
        assert float(soil.m.sum()) == pytest.approx(mass0, rel=1e-12), f
        order = np.lexsort((soil.y0, soil.x0))
        # continuity from the loading's start (its eps_vol starts at 0 from
        # the settled density)
        rho0 = soil.rho[order] if rho0 is None else rho0
        err = soil.rho[order] / (rho0 * np.exp(-soil.eps_vol[order])) - 1.0
        assert np.abs(err).max() <= CONTINUITY_REL * np.abs(
            soil.eps_vol).max() + 1e-12, (f, np.abs(err).max())
        for p in ("x", "y", "u", "v", "s00", "s01", "s11", "s22"):
            assert np.isfinite(soil.get(p)).all(), (f, p)
        F = np.array([mat.yield_function(*s) for s in zip(
            soil.s00, soil.s11, soil.s22, soil.s01)])
        I1 = soil.s00 + soil.s11 + soil.s22
        assert (F / (np.abs(F) + mat.alpha_phi * np.abs(I1) + 1.0)).max() \
            <= YIELD_TOL
        mobile = wall.part == 1
        face = wall.x[mobile].max() + 0.5 * 0.25  # the soil side of the wall
        tol = PENETRATION * 0.25
        assert soil.x.min() > face - tol, f
        assert soil.x.max() < 2.5 + tol and soil.y.min() > -tol, f
        vmax = np.sqrt(soil.u ** 2 + soil.v ** 2).max()
        assert vmax < SPEED_BOUND * speed, (f, vmax)


@pytest.mark.parametrize("mode,speed", [
    ("passive", 10.0),
    pytest.param("active", 10.0, marks=pytest.mark.slow),
    pytest.param("active", 0.1, marks=pytest.mark.slow),
    pytest.param("active", 0.001, marks=pytest.mark.slow),
    pytest.param("passive", 0.001, marks=pytest.mark.slow)])
def test_wall_speed(tmp_path, mode, speed):
    wall_run(tmp_path, mode, speed)


REJECT = [
    ("geostatic_column", ["--nu", "0.5"], "0 <= nu < 0.5"),
    ("geostatic_column", ["--cfl", "0.6"], "valid: 0 < cfl <= 0.5"),
    ("geostatic_column", ["--phi", "23", "--psi", "30"],
     "--psi 30 exceeds --phi 23"),
    ("geostatic_column", ["--timestep", "1e-3"], "use dt <= "),
    ("retaining_wall", ["--wall-velocity", "12"],
     "use <= 11.4 m/s, or a stiffer material"),
]


@pytest.mark.parametrize("scene,args,needle", REJECT)
def test_rejected_before_the_first_step(tmp_path, capsys, scene, args,
                                        needle):
    from geosph.cli import _load, applications_dir
    mod = _load(os.path.join(applications_dir(), scene + ".py"))
    with pytest.raises(SystemExit) as e:
        mod.main(["-d", str(tmp_path)] + args)
    err = capsys.readouterr().err
    assert e.value.code == 2 and err.startswith("geosph: error: ")
    assert needle in err
    assert not glob.glob(str(tmp_path / "*.hdf5"))
