"""The runner and bad input: one clear line, no traceback, non-zero exit,
nothing run."""
import os
import subprocess
import sys

import pytest

GEOSPH = [sys.executable, "-m", "geosph.cli"]


def geosph(*args):
    return subprocess.run(GEOSPH + list(args), capture_output=True,
                          text=True, timeout=300)


def test_run_lists_scenes():
    r = geosph("run")
    assert r.returncode == 0
    assert "geostatic_column" in r.stdout and "oedometer" in r.stdout


def test_unknown_scene():
    r = geosph("run", "no_such_scene")
    assert r.returncode == 2 and "no scene 'no_such_scene'" in r.stderr


@pytest.mark.parametrize("args,needle", [
    (["--nu", "0.5"], "nu (Poisson's ratio) = 0.5 is invalid"),
    (["--E", "-1"], "E (Young's modulus) = -1 is invalid"),
    (["--phi", "95"], "phi (friction angle) = 95"),
    (["--psi", "30"], "0 <= psi <= phi = 23.1"),
    (["--cohesion", "-1"], "c (cohesion) = -1"),
    (["--rho", "0"], "rho (density) = 0"),
    (["--timestep", "1e-3"], "exceeds the CFL bound"),
    (["--dx", "0.4"], "--width = 1 m holds only 2 particles"),
    (["--width", "0.2"], "holds only 2 particles"),
    (["--dx", "-0.1"], "--dx -0.1 is invalid; valid: > 0 m"),
    (["--cfl", "3"], "--cfl 3 is invalid"),
])
def test_bad_input_stops_before_any_step(tmp_path, args, needle):
    out = tmp_path / "out"
    r = geosph("run", "geostatic_column", "-d", str(out), *args)
    assert r.returncode == 2, r.stderr
    assert needle in r.stderr
    assert "Traceback" not in r.stderr
    lines = [l for l in r.stderr.splitlines() if l.startswith("geosph: error")]
    assert len(lines) == 1
    # no step was taken: no particle output written
    assert not out.exists() or not [f for f in os.listdir(out)
                                    if f.endswith(".hdf5")]


def test_large_dt_can_be_forced(tmp_path):
    r = geosph("run", "geostatic_column", "-d", str(tmp_path), "-q",
               "--timestep", "1.5e-4", "--allow-large-dt", "--max-steps", "5")
    assert r.returncode == 0, r.stderr[-2000:]


def test_unstable_run_stops_with_where_and_when_and_keeps_good_output(tmp_path):
    """A step 23x above the CFL bound, forced: the guard stops the run,
    names time, step, array, particle and quantity, exits 3, and every
    output file left is a finite state."""
    import json
    import glob
    import numpy as np
    from pysph.solver.utils import load
    r = geosph("run", "geostatic_column", "-d", str(tmp_path), "-q",
               "--timestep", "3e-3", "--allow-large-dt", "--pfreq", "5")
    assert r.returncode == 3, r.stderr[-2000:]
    assert "run became unstable at t = " in r.stderr
    assert "soil particle" in r.stderr and "Traceback" not in r.stderr
    s = json.load(open(tmp_path / "summary.json"))
    assert s["status"] == "unstable" and s["unstable"]["array"] == "soil"
    files = sorted(glob.glob(str(tmp_path / "geostatic_column_*.hdf5")))
    assert s["last_good_output"] == files[-1]
    for f in files:
        soil = load(f)["arrays"]["soil"]
        assert np.isfinite(soil.s11).all()
        assert np.sqrt(soil.u ** 2 + soil.v ** 2).max() < 114.1
