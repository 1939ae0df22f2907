"""Validation runs at the paper's resolution (slow; ``pytest -m slow``).

Retaining wall, active, Table 1, dx = 0.1 m, wall speed 0.01 m/s, 0.16 m
of wall movement (about 120,000 steps of 6,700 particles).  The paper
reports a band at 53.1 deg at the surface (Arthur 53.43 deg), localisation
from about 0.01 m and the band fully traced at about 0.08 m.
"""
import json
import os
import subprocess
import sys

import pytest

pytestmark = pytest.mark.slow


def test_active_retaining_wall_paper_resolution(tmp_path):
    d = str(tmp_path)
    env = dict(os.environ, OMP_NUM_THREADS="2")
    r = subprocess.run([sys.executable, "-m", "geosph.cli", "run",
                        "retaining_wall", "--openmp", "-q", "-d", d],
                       capture_output=True, text=True, env=env, timeout=7200)
    assert r.returncode == 0, r.stderr[-3000:]
    s = json.load(open(os.path.join(d, "summary.json")))
    m, ref = s["metrics"], s["references"]
    assert abs(m["band_angle_surface_deg"] - 53.1) < 2.0
    assert abs(m["band_angle_surface_deg"] - ref["arthur_angle"]) < \
        abs(m["band_angle_surface_deg"] - ref["coulomb_angle"])
    assert m["localisation_onset_displacement"] <= 0.02
    assert abs(m["Pn_final"] - ref["coulomb_Pn"]) < 0.15 * ref["coulomb_Pn"]
