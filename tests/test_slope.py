"""The example scene of docs/write_your_own_scene.rst: a 2 m cut slope at
45 deg.  Cohesionless with phi = 20 deg (infinite-slope factor of safety
tan 20 / tan 45 = 0.36) it fails: the crest keeps moving and speeds up.
With c = 20 kPa (Taylor's critical height for phi = 20, 45 deg is about
16 m, eight times this slope) it stands: the crest moves only by the
elastic adjustment, of the order of the self-weight settlement
rho g H^2 / (2 M) = 1.1 mm."""
import subprocess
import sys

import pytest

GEOSPH = [sys.executable, "-m", "geosph.cli", "run", "slope_self_weight"]


def test_cohesionless_steep_slope_fails(steep):
    assert steep["infinite_slope_fs_c0"] == pytest.approx(0.364, abs=1e-3)
    t, d = zip(*steep["crest_history"])
    assert t[-1] == pytest.approx(0.6, rel=1e-6)
    # hundreds of times the elastic adjustment: the slope is sliding
    assert d[-1] > 0.2
    # and it keeps going: the crest moves on over the last half, faster
    # than over the first half (a slide accelerating, not settling)
    half = min(range(len(t)), key=lambda i: abs(t[i] - t[-1] / 2))
    assert all(b > a for a, b in zip(d[half:], d[half + 1:]))
    assert d[-1] - d[half] > d[half] - d[0]
    # soil has run out past the toe onto the base
    assert steep["runout"] > 0.2


def test_cohesive_slope_stands(cohesive):
    """The cut's face loses the lateral support of the K0 state, and the
    crest moves by the elastic relief of that stress: of the size
    K0 rho g H^2 / (2 M) = 0.48 mm (K0 = nu/(1-nu), M the oedometric
    modulus); measured up to 0.29 mm (tests/regression.json), oscillating
    (no damping) about 0.15 mm.  Asserted: the largest crest movement
    between a quarter and twice that size (a slope that does not move at
    all fails, and so does one creeping by millimetres), and every soil
    particle's movement under twice it."""
    from geosph.core.materials import DruckerPrager
    m = cohesive["parameters"]["material"]
    mat = DruckerPrager(E=m["E"], nu=m["nu"], rho=m["rho"], phi=m["phi"],
                        psi=m["psi"], c=m["c"])
    H = cohesive["parameters"]["height"]
    relief = (m["nu"] / (1.0 - m["nu"])) * m["rho"] * 9.81 * H ** 2 / (
        2.0 * mat.M)
    assert relief == pytest.approx(0.48e-3, rel=0.01)
    t, d = zip(*cohesive["crest_history"])
    assert t[-1] == pytest.approx(0.6, rel=1e-6)
    assert 0.25 * relief < max(d) < 2.0 * relief, (max(d), relief)
    assert cohesive["max_displacement"] < 2.0 * relief
    assert cohesive["runout"] < 0.125 / 2 + 1e-9   # nothing past the toe


def test_bad_angle_is_one_line_error(tmp_path):
    r = subprocess.run(GEOSPH + ["-d", str(tmp_path), "--angle", "95"],
                       capture_output=True, text=True, timeout=300)
    assert r.returncode == 2
    assert "geosph: error: --angle 95 is invalid" in r.stderr
    assert "Traceback" not in r.stderr
