"""Validation runs at the paper's resolution (slow; ``pytest -m slow``).

Retaining wall, active, Table 1, dx = 0.1 m, wall speed 0.01 m/s, 0.16 m
of wall movement (about 120,000 steps of 6,700 particles).  The paper
reports a band at 53.1 deg at the surface (Arthur 53.43 deg), localisation
from about 0.01 m and the band fully traced at about 0.08 m.  Passive, the
same at 0.8 m (20 m of backfill): 36.2 deg, traced at 0.65 m.
"""
import json
import math
import os
import subprocess
import sys

import numpy as np
import pytest

pytestmark = pytest.mark.slow


@pytest.fixture(scope="module")
def active_wall(tmp_path_factory):
    """Active wall at the paper's setting (dx 0.1 m, 0.01 m/s to 0.16 m)."""
    d = str(tmp_path_factory.mktemp("active"))
    env = dict(os.environ, OMP_NUM_THREADS="2")
    r = subprocess.run([sys.executable, "-m", "geosph.cli", "run",
                        "retaining_wall", "--openmp", "-q", "-d", d],
                       capture_output=True, text=True, env=env, timeout=7200)
    assert r.returncode == 0, r.stderr[-3000:]
    return json.load(open(os.path.join(d, "summary.json")))


def test_active_retaining_wall_paper_resolution(active_wall):
    s = active_wall
    m, ref = s["metrics"], s["references"]
    # the paper's 53.1 to within 2 deg: excludes Roscoe (50.30) and
    # Coulomb (56.55)
    assert abs(m["band_angle_surface_deg"] - 53.1) < 2.0
    assert abs(m["band_angle_surface_deg"] - ref["arthur_angle"]) < \
        abs(m["band_angle_surface_deg"] - ref["coulomb_angle"])
    assert m["localisation_onset_displacement"] <= 0.02
    # the band deforms from the toe to the surface within 10 mm; a contour
    # of its accumulated plastic strain at 0.05 / 0.08 / 0.1 shows it from
    # the toe to near the surface at 0.045 / 0.075 / 0.10 m (a paper-setting
    # run, benchmarks/results/band_contour_trace.json), about the paper's
    # "fully traced after 0.08 m" at 0.08
    level = m["strain_traced_displacement"]
    assert m["fully_traced_displacement"] <= 0.0101
    assert level["0.05"] < 0.08 <= level["0.1"] * (1 + 1e-3)
    assert abs(level["0.08"] - 0.08) <= 0.0101
    assert abs(m["Pn_final"] - ref["coulomb_Pn"]) < 0.15 * ref["coulomb_Pn"]
    # on the soil still against the wall (it subsides 13 cm) P_n is at the
    # kinematic bound of the friction it mobilises: 0.4 % above, measured
    assert 0.99 < m["Kn_retained_final"] / \
        ref["kinematic_Kn_mobilised_delta"] < 1.02
    # and on the subsided backfill itself (its measured surface, the
    # particles' weights) at or above the kinematic lower bound at every
    # quarter of the movement: measured 1.007-1.015; under 1 only by the
    # spread of the searches (0.1-0.4 %) or the discretisation
    ratios = [b["Pn"] / b["bound_Pn"] for b in s["deformed_bound"]]
    assert len(ratios) == 4
    assert 0.995 < min(ratios) and max(ratios) < 1.03


def test_active_band_nearer_arthur_at_dx_005(tmp_path):
    """Where the resolution tells Arthur's angle from Roscoe's: at dx =
    0.05 m (20,000 soil particles, 243,000 steps at the paper's 0.01 m/s;
    about 25 min on 2 threads) the band reaches the surface at 52.5 deg
    (docs/validation.rst), nearer Arthur's 53.43 than Roscoe's 50.30 or
    Coulomb's 56.55 (neighbours excluded: Roscoe, Coulomb).  At dx 0.1 it
    lies midway (51.9), at the CI's dx 0.25 at Roscoe's angle (50.9)."""
    d = str(tmp_path)
    env = dict(os.environ, OMP_NUM_THREADS="2")
    r = subprocess.run([sys.executable, "-m", "geosph.cli", "run",
                        "retaining_wall", "--openmp", "-q", "--dx", "0.05",
                        "-d", d], capture_output=True, text=True, env=env,
                       timeout=14400)
    assert r.returncode == 0, r.stderr[-3000:]
    s = json.load(open(os.path.join(d, "summary.json")))
    angle, ref = s["metrics"]["band_angle_surface_deg"], s["references"]
    gaps = {k: abs(angle - ref[k]) for k in ("arthur_angle", "roscoe_angle",
                                             "coulomb_angle")}
    assert min(gaps, key=gaps.get) == "arthur_angle", (angle, gaps)


@pytest.fixture(scope="module")
def passive_wall(tmp_path_factory):
    """Passive wall at the paper's setting (0.01 m/s to 0.8 m, 608,000
    steps of 10,670 particles: 96 min on 2 threads)."""
    d = str(tmp_path_factory.mktemp("passive"))
    env = dict(os.environ, OMP_NUM_THREADS="2")
    r = subprocess.run([sys.executable, "-m", "geosph.cli", "run",
                        "retaining_wall", "--mode", "passive", "--openmp",
                        "--fine-until", "0.1", "-q", "-d", d],
                       capture_output=True, text=True, env=env, timeout=14400)
    assert r.returncode == 0, r.stderr[-3000:]
    with open(os.path.join(d, "summary.json")) as f:
        return json.load(f)


def test_passive_retaining_wall_paper_resolution(passive_wall):
    """The limit force and the band reaching the surface as the paper
    describes (a paper-setting run gave P_n 907.6 kN/m, Coulomb 909.8; the
    band at the surface 31.8 deg, traced at 0.05 m:
    benchmarks/results/passive_band_turn.json, band_contour_trace.json).
    As in the paper ("the normal passive force slightly overshoots the
    NAVFAC solution", the
    wedge growing as the surface heaves) P_n at 0.8 m lies above the
    small-deformation limit of the level backfill (the limit-analysis
    upper bound, 831.3 kN/m, reached at 0.3 m), and below 1.05 times
    Coulomb's plane wedge.  On the heaved backfill the upper bound rises
    with the heave and the force tracks it: under it at every quarter of
    the movement (Radenkovic's first theorem: the soil with psi < phi
    cannot exceed the associated soil's bound), by a nearly constant
    fraction (measured 0.935-0.941)."""
    m, ref = passive_wall["metrics"], passive_wall["references"]
    assert ref["upper_bound_Pn"] < m["Pn_final"] < 1.05 * ref["coulomb_Pn"]
    ratios = [b["Pn"] / b["bound_Pn"] for b in passive_wall["deformed_bound"]]
    assert len(ratios) == 4
    assert 0.90 < min(ratios) and max(ratios) < 1.0
    assert max(ratios) - min(ratios) < 0.02
    assert m["Pn_final"] > 3 * ref["at_rest_jaky_Pn"]
    assert m["fully_traced_displacement"] is not None
    assert 25.0 < m["band_angle_surface_deg"] < ref["roscoe_angle"]
    # the pushed wall needs about twice the pulled wall's movement for a
    # contour of the band's strain to show it from the toe to near the
    # surface (0.05 / 0.08 / 0.1 at 0.10 / 0.15 / 0.20 m against 0.045 /
    # 0.075 / 0.10 m in the paper-setting runs of
    # benchmarks/results/band_contour_trace.json; outputs every 25 mm
    # after 0.1 m); the 0.5 contour arrives at 0.525 m, before
    # the paper's 0.65 m
    level = m["strain_traced_displacement"]
    assert 0.08 < level["0.05"] < 0.13 and 0.15 < level["0.1"] < 0.25
    assert level["0.5"] is not None and 0.45 < level["0.5"] < 0.65


def test_passive_deforming_band_turns(passive_wall):
    """The band deforming at each output turns from near Roscoe towards
    Coulomb and past it as the wedge heaves (the paper's order for the
    fault's band).  The paper-setting run of
    benchmarks/results/passive_band_turn.json gives medians
    37.8 deg over the first third of the traced outputs (0.055-0.15 m),
    30.0 over the last (0.525-0.8 m), 28.6 at 0.8 m; Arthur's 36.58 passed
    at about 0.16 m, Coulomb's 33.45 at about 0.28 m."""
    ref = passive_wall["references"]
    a = [b["band_angle_deg"] for b in passive_wall["band_history"]
         if b["band_angle_deg"] is not None]
    k = len(a) // 3
    early, late = float(np.median(a[:k])), float(np.median(a[-k:]))
    assert ref["arthur_angle"] - 1.0 < early < ref["roscoe_angle"] + 1.0
    assert late < ref["coulomb_angle"] - 1.5
    assert early - late > 5.0
    # from the principal stress axis nearest the horizontal, which tilts
    # from -1.1 to -11.4 deg as the wedge heaves, the band keeps Roscoe's
    # angle: 39.0-40.7 deg, median 39.7 (Roscoe 39.70)
    rel = [b["band_angle_deg"] - b["principal_tilt_deg"]
           for b in passive_wall["band_history"]
           if b.get("principal_tilt_deg") is not None]
    assert abs(np.median(rel) - ref["roscoe_angle"]) < 1.5
    assert max(rel) - min(rel) < 3.0


@pytest.mark.xfail(strict=True, reason="measured 31.8 deg at the paper's "
                   "setting (fit x(y); 28.3 at 5x speed, fit y(x)); the "
                   "paper reports 36.2, which the deforming band has at "
                   "0.15-0.2 m; from the principal stress axis the band "
                   "keeps Roscoe's 39.7 (test_passive_deforming_band_turns)")
def test_passive_band_angle_near_the_paper(passive_wall):
    m = passive_wall["metrics"]
    assert abs(m["band_angle_surface_deg"] - 36.2) < 2.0


# -- fault propagation (paper section 5) ------------------------------------
# Paper resolution (dx = 1 m, 6,000 soil particles) at 10x the paper's slip
# velocity (0.1 m/s; the balanced preset, 0.1 m of d_cr and 2.0 deg from
# the paper's setting in benchmarks/fault_study.py tradeoff),
# one settled layer shared by the three runs.  Paper: d_cr = 1.0 m for the
# 30-degree reverse fault; surface angle near Roscoe at first, then near
# Arthur (U = 15-60 % H); 60-degree faults at 12 m of slip: surface drop
# about 45 % H (extension), rise about 39 % H (contraction).

def _fault(tmp, *args):
    # GEOSPH_THREADS=1 on a busy machine (oversubscribed OpenMP stalls)
    threads = os.environ.get("GEOSPH_THREADS", "2")
    env = dict(os.environ, OMP_NUM_THREADS=threads)
    omp = ["--openmp"] if int(threads) > 1 else []
    r = subprocess.run([sys.executable, "-m", "geosph.cli", "run",
                        "fault_propagation", "-q", "--dx", "1",
                        "--slip-velocity", "0.1"] + omp + list(args) +
                       ["-d", str(tmp)], capture_output=True, text=True,
                       env=env, timeout=7200)
    assert r.returncode == 0, r.stderr[-3000:]
    with open(os.path.join(str(tmp), "summary.json")) as f:
        return json.load(f)


@pytest.fixture(scope="module")
def fault_state(tmp_path_factory):
    d = tmp_path_factory.mktemp("fault_state")
    _fault(d, "--slip", "0.1", "--slip-velocity", "1")
    return str(d / "geostatic")


_RUNS = {}


def _fault_run(key, tmp_path_factory, state, *args):
    """One run per case, shared by the tests that read it."""
    if key not in _RUNS:
        _RUNS[key] = _fault(tmp_path_factory.mktemp(key), *args,
                            "--init-from", state)
    return _RUNS[key]


@pytest.fixture(scope="module")
def contraction_30(fault_state, tmp_path_factory):
    return _fault_run("c30", tmp_path_factory, fault_state, "--regime",
                      "contraction", "--dip", "30", "--slip", "12")


@pytest.mark.xfail(strict=True, reason="measured 1.9 m at dx 1 m, 0.1 m/s "
                   "(and 1.9-2.1 m at every setting of the trade-off study): "
                   "the paper's 1.0 m is not reproduced; docs/validation.rst")
def test_fault_contraction_30_critical_slip_paper(contraction_30):
    m = contraction_30["metrics"]
    # within half the paper's value (our threshold rule, 10x faster loading)
    assert abs(m["d_cr"] - 1.0) <= 0.5 + m["d_cr_resolution"]


def test_fault_contraction_30_contour_reaches_surface_later(contraction_30):
    """Read from a figure of the accumulated plastic strain, the band
    reaches the surface no sooner than 1.6 m at any level: the 0.001
    contour joins the tip to the surface at 1.6-1.7 m, 0.01 at 2.1 m (dx
    1 m at 0.1 m/s and at the paper's 0.01 m/s; d_cr 1.9 and 2.0 m;
    read from the runs of ``benchmarks/fault_study.py tradeoff``), so the
    paper's 1.0 m is not a matter of reading such a figure."""
    m = contraction_30["metrics"]
    assert m["d_cr_contour"]["0.01"] >= m["d_cr"]
    assert m["d_cr_contour"]["0.001"] > 1.0 + 3 * m["d_cr_resolution"]


def test_fault_contraction_30_band_rotates(contraction_30):
    s = contraction_30
    ref = s["references"]
    early = [r["theta_deg"] for r in s["per_output"]
             if r["theta_deg"] is not None and r["U_over_H_pct"] < 10]
    late = [r["theta_deg"] for r in s["per_output"]
            if r["theta_deg"] is not None and r["U_over_H_pct"] >= 12.5]
    e, l = sum(early) / len(early), sum(late) / len(late)
    # first nearer Roscoe than Coulomb, then turning towards Coulomb by
    # more than the scatter of single outputs (about 5 deg)
    assert abs(e - ref["roscoe_angle"]) < abs(e - ref["coulomb_angle"])
    assert e - l > 5.0


@pytest.fixture(scope="module", params=["extension", "contraction"])
def fault_60(request, fault_state, tmp_path_factory):
    regime = request.param
    s = _fault_run("r60" + regime, tmp_path_factory, fault_state,
                   "--regime", regime, "--dip", "60", "--slip", "12")
    m = s["metrics"]
    change = m["dy_min_over_H"] if regime == "extension" else \
        m["dy_max_over_H"]
    return regime, change


def test_fault_60_surface_moves_with_block(fault_60):
    regime, change = fault_60
    u = 12.0 * math.sin(math.radians(60.0)) / 40.0
    # the far surface rides on its block: -U (extension), +U (contraction)
    assert abs(change - (-u if regime == "extension" else u)) < 0.02


@pytest.mark.xfail(strict=True, reason="the paper's -45 % and +39 % of H "
                   "exceed the vertical slip U = 26 % H that a rigid block "
                   "gives; geosph measures -26.3 % / +26.2 % (dx 2 m)")
def test_fault_60_surface_change_paper(fault_60):
    regime, change = fault_60
    paper = -0.45 if regime == "extension" else 0.39
    assert abs(change - paper) < 0.10, change


@pytest.mark.parametrize("case,fixture", [
    pytest.param(c, f, marks=pytest.mark.shares(f)) for c, f in (
        ("paper_wall_active", "active_wall"),
        ("paper_wall_passive", "passive_wall"),
        ("paper_fault_contraction", "contraction_30"))])
def test_paper_setting_numbers_hold(case, fixture, request):
    """The paper-setting runs' numbers against tests/regression_paper.json,
    as the CI-size runs' against tests/regression.json."""
    from regression import PAPER_REFERENCE, compare, headline, \
        load_reference
    summary = request.getfixturevalue(fixture)
    ref = load_reference(PAPER_REFERENCE)
    bad = compare(case, headline(case, summary), ref, complete=False)
    assert not bad, "\n".join(bad)
