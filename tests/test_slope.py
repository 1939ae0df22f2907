"""The example scene of docs/write_your_own_scene.rst: a 2 m cut slope at
45 deg.  Cohesionless with phi = 20 deg (infinite-slope factor of safety
tan 20 / tan 45 = 0.36) it fails: the crest keeps moving and speeds up.
With c = 20 kPa (Taylor's critical height for phi = 20, 45 deg is about
16 m, eight times this slope) it stands: the crest moves only by the
elastic adjustment, of the order of the self-weight settlement
rho g H^2 / (2 M) = 1.1 mm."""
import json
import os
import subprocess
import sys

import pytest

GEOSPH = [sys.executable, "-m", "geosph.cli", "run", "slope_self_weight"]
# coarse and short: dx = 0.125 m (16 particles over the height), 0.6 s
COARSE = ["--dx", "0.125", "--tf", "0.6", "--pfreq", "400", "-q"]


def run(out, *args):
    env = dict(os.environ, OMP_NUM_THREADS="1")
    r = subprocess.run(GEOSPH + ["-d", str(out)] + COARSE + list(args),
                       capture_output=True, text=True, env=env, timeout=600)
    assert r.returncode == 0, r.stderr[-3000:]
    with open(out / "summary.json") as f:
        return json.load(f)


@pytest.fixture(scope="module")
def steep(tmp_path_factory):
    return run(tmp_path_factory.mktemp("steep"))


@pytest.fixture(scope="module")
def cohesive(tmp_path_factory):
    return run(tmp_path_factory.mktemp("cohesive"), "--cohesion", "20e3")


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
    t, d = zip(*cohesive["crest_history"])
    assert t[-1] == pytest.approx(0.6, rel=1e-6)
    assert max(d) < 5e-3                   # a few times 1.1 mm
    assert cohesive["max_displacement"] < 5e-3
    assert cohesive["runout"] < 0.125 / 2 + 1e-9   # nothing past the toe


def test_bad_angle_is_one_line_error(tmp_path):
    r = subprocess.run(GEOSPH + ["-d", str(tmp_path), "--angle", "95"],
                       capture_output=True, text=True, timeout=300)
    assert r.returncode == 2
    assert "geosph: error: --angle 95 is invalid" in r.stderr
    assert "Traceback" not in r.stderr
