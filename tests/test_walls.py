"""Soil stays out of walls: soft soil collapsing on a floor and dropped
onto one (tests/collapse_probe.py, a scene built as a user builds one).

The stress boundary alone (the wall stress extrapolated from the soil)
let soft soil through a wall: at the foot of the collapsing column of Bui
et al. (2008) (E = 0.84 MPa) a particle sank 0.3 dx into a rough floor
within 0.07 s, on until it lost its neighbours and fell out of the
domain; dropped into a box at E = 0.1 MPa, soil left it through the
corner.  :class:`geosph.core.equations.WallContact` keeps it out.  Each test
asserts, at every probe (every 10 or 25 steps): no soil centre more than
``PENETRATION = 0.25 dx`` beyond a wall face (the first wall row lies
0.5 dx beyond it), the soil's mass and particle count as at the start,
the run completed (the guard did not stop it), the soil came to rest,
and the deposit against what the material allows.
"""
import json
import os
import subprocess
import sys

import numpy as np
import pytest

HERE = os.path.dirname(os.path.abspath(__file__))
PROBE = os.path.join(HERE, "collapse_probe.py")
PENETRATION = 0.25
#: the soil of Bui et al. (2008)'s collapse (aluminium bars)
BUI = ["--E", "0.84e6", "--nu", "0.3", "--rho", "2650", "--phi", "19.8",
       "--psi", "0", "--cohesion", "0"]


def run(tmp_path, args, every=25):
    out = tmp_path / "out"
    env = dict(os.environ, OMP_NUM_THREADS="1")
    cmd = [sys.executable, PROBE, "-d", str(out), "-q", "--probe-every",
           str(every)] + list(args)
    r = subprocess.run(cmd, capture_output=True, text=True, env=env,
                       timeout=900)
    with open(out / "probe.json") as f:
        data = json.load(f)
    # the guard stops a run whose soil left the domain (exit 3)
    assert r.returncode == 0 and data["status"] == "completed", (
        data["status"], r.stderr[-2000:])
    return data


def check_walls(data, n0, right_wall=False):
    """No soil centre beyond a wall face by more than PENETRATION dx at
    any probe; mass and count constant; at rest at the end."""
    rows = data["rows"]
    assert len(rows) >= 100
    for r in rows:
        assert r["below"] <= PENETRATION, (r["t"], r["below"], r["low"])
        assert r["beyond_left"] <= PENETRATION, (r["t"], r["beyond_left"])
        if right_wall:
            assert r["beyond_right"] <= PENETRATION, r["t"]
        assert r["count"] == n0
        assert r["mass"] == rows[0]["mass"]
    ke = np.array([r["ke"] for r in rows])
    assert ke[-1] < 1e-3 * ke.max(), ke[-1] / ke.max()


def surface(data, dx, width=0.02):
    """Top of the deposit in columns ``width`` wide: ``(x centre, height
    of the highest soil centre + dx/2)`` of each column that holds soil."""
    x, y = np.array(data["x"]), np.array(data["y"])
    k = np.floor(x / width).astype(int)
    cols = np.unique(k)
    return (cols + 0.5) * width, np.array([y[k == c].max() + 0.5 * dx
                                           for c in cols])


def test_soft_collapse_on_rough_floor_stays_above_it(tmp_path):
    """Bui et al. (2008)'s collapse, 0.2 m x 0.1 m against a free-slip
    wall on a rough floor, dx = 4 mm (1,250 particles), 0.6 s: at rest by
    0.55 s.  Measured: no centre more than 0.16 dx beyond the floor face
    (without the contact a particle at x = 0.27 m sank 0.25 dx into the
    floor by 0.34 s, lost its neighbours at 0.47 s and fell; the guard
    ended the run at 0.84 s); the deposit 0.0976 m high at the wall, 99 %
    of the soil within 0.374 m of the wall, a few scattered particles to
    0.45 m (the same with three wall layers instead of two).  Checked against the experiment's deposit, about 0.3 m long
    and nearly the initial 0.1 m high at the wall, and a surface no
    steeper than the friction angle allows."""
    dx = 0.004
    data = run(tmp_path, BUI + ["--dx", str(dx), "--length", "0.6",
                                "--tf", "0.6"])
    check_walls(data, n0=50 * 25)
    runout = float(np.quantile(data["x"], 0.99))
    assert 0.25 < runout < 0.42, runout
    assert 0.085 < data["height_at_wall"] <= 0.1, data["height_at_wall"]
    xs, top = surface(data, dx)
    slope = -np.diff(top) / np.diff(xs)
    assert slope.max() < np.tan(np.radians(19.8)) + 0.1, slope.max()


def test_soft_collapse_on_free_slip_floor_stays_above_it(tmp_path):
    """The same column on a free-slip floor, dx = 5 mm, in a box closed
    0.4 m from the left wall by a free-slip wall (on a frictionless floor
    nothing else stops a cohesionless soil): the soil runs into the right
    wall, sloshes back and is at rest by 0.65 s.  Measured: no centre
    more than 0.17 dx beyond the floor face or a side wall; the
    deposit's surface 0.032-0.064 m high, 0.050 m on average: the column's
    area 0.02 m^2 over the 0.4 m box (the density changes by less than
    the 5 % tolerance).  Without the contact a particle crossed the
    floor."""
    dx = 0.005
    data = run(tmp_path, BUI + ["--dx", str(dx), "--floor", "free",
                                "--length", "0.4", "--right-wall",
                                "--tf", "0.7"])
    check_walls(data, n0=40 * 20, right_wall=True)
    xs, top = surface(data, dx)
    assert abs(top.mean() - 0.05) < 0.05 * 0.05, top.mean()
    assert top.max() < 0.1


def test_soft_soil_dropped_into_a_box_stays_in_it(tmp_path):
    """A 0.1 m cohesionless block of the softest soil the material checks
    accept (E = 0.1 MPa, as in the extremes matrix), dropped 0.05 m onto
    a rough floor inside a free-slip box 0.6 m wide, dx = 5 mm: it hits
    the floor at 1 m/s (0.14 of its sound speed), spreads over the box's
    floor (0.03-0.04 m deep) and is at rest by 0.75 s.  Without the contact soil left the box through its corner
    (0.66 dx beyond the floor face at 0.43 s) and the guard ended the
    run at 0.75 s; measured with it: no centre more than 0.17 dx beyond
    the floor face, 0.03 dx beyond the side walls."""
    dx = 0.005
    data = run(tmp_path, ["--E", "1e5", "--rho", "2000", "--cohesion", "0",
                          "--dx", str(dx), "--width", "0.1", "--height",
                          "0.1", "--drop", "0.05", "--x0", "0.25",
                          "--length", "0.6", "--right-wall", "--tf", "0.9"],
               every=10)
    check_walls(data, n0=20 * 20, right_wall=True)
    # it fell: the block hit the floor and spread over it
    assert max(r["ke"] for r in data["rows"]) > 0.4 * 20 * 20 * 2000 * \
        dx * dx * 9.81 * 0.05
    assert np.max(data["y"]) < 0.1
