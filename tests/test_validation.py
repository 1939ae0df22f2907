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


# -- fault propagation (paper section 5) ------------------------------------
# Paper resolution (dx = 1 m, 6,000 soil particles) at 10x the paper's slip
# velocity (0.1 m/s; the reference of benchmarks/fault_study.py tradeoff),
# one settled layer shared by the three runs.  Paper: d_cr = 1.0 m for the
# 30-degree reverse fault; surface angle near Roscoe at first, then near
# Arthur (U = 15-60 % H); 60-degree faults at 12 m of slip: surface drop
# about 45 % H (extension), rise about 39 % H (contraction).

def _fault(tmp, *args):
    env = dict(os.environ, OMP_NUM_THREADS="2")
    r = subprocess.run([sys.executable, "-m", "geosph.cli", "run",
                        "fault_propagation", "--openmp", "-q", "--dx", "1",
                        "--slip-velocity", "0.1"] + list(args) +
                       ["-d", str(tmp)], capture_output=True, text=True,
                       env=env, timeout=7200)
    assert r.returncode == 0, r.stderr[-3000:]
    with open(os.path.join(str(tmp), "summary.json")) as f:
        return json.load(f)


@pytest.fixture(scope="module")
def fault_state(tmp_path_factory):
    d = tmp_path_factory.mktemp("fault_state")
    _fault(d, "--slip", "0.1")
    return str(d / "geostatic")


def test_fault_contraction_30_critical_slip_and_angle(fault_state, tmp_path):
    s = _fault(tmp_path, "--regime", "contraction", "--dip", "30",
               "--slip", "12", "--init-from", fault_state)
    m, ref = s["metrics"], s["references"]
    # within half the paper's value (the band's arrival is read with a
    # threshold rule of our own, and the loading is 10x faster)
    assert abs(m["d_cr"] - 1.0) <= 0.5 + m["d_cr_resolution"]
    early = [r["theta_deg"] for r in s["per_output"]
             if r["theta_deg"] is not None and r["U_over_H_pct"] < 10]
    late = [r["theta_deg"] for r in s["per_output"]
            if r["theta_deg"] is not None and r["U_over_H_pct"] >= 12.5]
    e, l = sum(early) / len(early), sum(late) / len(late)
    # the band turns from the Roscoe angle towards the Arthur angle
    assert abs(e - ref["roscoe_angle"]) < abs(e - ref["coulomb_angle"])
    assert abs(l - ref["arthur_angle"]) < abs(e - ref["arthur_angle"]) + 1.0


@pytest.mark.parametrize("regime,paper", [("extension", -0.45),
                                          ("contraction", 0.39)])
def test_fault_60_surface_change_at_12m(regime, paper, fault_state,
                                        tmp_path):
    s = _fault(tmp_path, "--regime", regime, "--dip", "60", "--slip", "12",
               "--init-from", fault_state)
    m = s["metrics"]
    change = m["dy_min_over_H"] if regime == "extension" else \
        m["dy_max_over_H"]
    assert abs(change - paper) < 0.10, change
