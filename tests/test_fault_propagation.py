"""Fault propagation scene (paper section 5) at CI size.

One settled layer (dx = 2.5 m, 16 rows) is loaded by a 60-degree fault in
extension (2 m of slip) and in contraction (10 m), at 0.25 m/s.  Most
checks are kinematic and hold at any resolution: far from the fault the
layer rides rigidly on its block, so the hanging-wall surface moves by the
vertical slip ``U = d sin(dip)`` and the foot-wall surface stays put; the
band grows from the fault tip; a reverse fault needs more slip to rupture
the surface than a normal fault of the same dip (the paper's Figure 8);
the marker layers stay continuous away from the band.  The surface band
angle is checked as the paper describes it: near Roscoe first, then, in
contraction, turning towards Coulomb as the slip grows.
"""
import json
import math
import os
import subprocess
import sys

import numpy as np
import pytest
from scipy.stats import spearmanr

from support import shared

GEOSPH = [sys.executable, "-m", "geosph.cli"]
DX = 2.5
ENV = dict(os.environ, OMP_NUM_THREADS="1")


def run(*args, check=True):
    r = subprocess.run(GEOSPH + ["run", "fault_propagation"] + list(args),
                       capture_output=True, text=True, env=ENV, timeout=900)
    if check:
        assert r.returncode == 0, r.stdout[-2000:] + r.stderr[-3000:]
    return r


def vertical_slip(summary):
    p = summary["params"]
    return p["slip"] * math.sin(math.radians(p["dip"])) / p["height"]


def test_extension_hanging_wall_goes_down(extension):
    s, _ = extension
    m, u = s["metrics"], vertical_slip(s)
    # the far hanging-wall surface drops with its block: U within 2 %
    # (measured 0.3 %; the kinematics only -- what the soil decides is
    # tested below, test_extension_band_shears_at_constant_volume)
    assert m["dy_hanging_far_over_H"] == pytest.approx(-u, rel=0.02)
    # the far foot-wall surface moves less than a tenth of that
    assert abs(m["dy_foot_far_over_H"]) < 0.1 * u


def test_extension_band_shears_at_constant_volume(extension):
    """What the flow rule decides: with psi = 0 the plastic flow of the
    Drucker-Prager soil is isochoric, so in the band (particles above half
    the 99th percentile of the accumulated plastic strain at the last
    output) the volumetric strain stays at its elastic size while the
    plastic shear grows.  The ratio |eps_vol| / eps_acc_p there is
    measured 0.010 (median); associated flow (psi = phi, the neighbouring
    flow rule) gives ``3 a / sqrt(1 + 3 a^2)`` with ``a`` the cone's
    dilatancy coefficient at psi = phi, 0.84 for phi = 30.  Asserted: under
    a tenth of the associated value, and a band that has sheared (eps_acc_p
    of its particles above 0.05)."""
    from pysph.solver.utils import get_files, load as load_file
    from geosph.core.materials import DruckerPrager
    s, d = extension
    m = s["params"]["material"]
    soil = load_file(get_files(str(d), "fault_propagation")[-1])[
        "arrays"]["soil"]
    band = soil.eps_acc_p > 0.5 * np.percentile(soil.eps_acc_p, 99)
    assert band.sum() >= 20 and np.median(soil.eps_acc_p[band]) > 0.05
    ratio = float(np.median(np.abs(soil.eps_vol[band]) /
                            soil.eps_acc_p[band]))
    a = DruckerPrager(E=m["E"], nu=m["nu"], rho=m["rho"], phi=m["phi"],
                      psi=m["phi"], c=m["c"]).alpha_psi
    associated = 3.0 * a / math.sqrt(1.0 + 3.0 * a * a)
    assert m["psi"] == 0.0 and associated > 0.5
    assert ratio < 0.1 * associated, (ratio, associated)


def test_contraction_hanging_wall_goes_up(contraction):
    s, _ = contraction
    m, u = s["metrics"], vertical_slip(s)
    # U within 2 % (measured 0.7 %)
    assert m["dy_hanging_far_over_H"] == pytest.approx(u, rel=0.02)
    assert abs(m["dy_foot_far_over_H"]) < 0.1 * u


@pytest.mark.parametrize("which", shared("extension", "contraction"))
def test_band_starts_at_fault_tip(which, request):
    s, _ = request.getfixturevalue(which)
    start = s["metrics"]["band_start"]
    # the largest plastic strain of the lower half is within one smoothing
    # length of the tip (h = 1.5 dx), not at a side wall or mid-layer
    assert start["distance_to_tip"] < 1.5 * DX, start


def test_band_climbs_from_the_tip_with_slip(contraction):
    """The paper: localisation starts at the corner of the basement and
    then propagates upwards with increasing slip.  Before the critical
    slip the deforming band joined to the tip (``band_climb_over_H``, the
    starting height of its highest particle over the top row's) rises
    with the slip: rank correlation above 0.8 (measured 0.98 over the 14
    outputs with a band), under a quarter of the layer at its first
    output (0.03) and past half at the last before d_cr (0.80).  A band
    that appeared whole, or one read from a field that does not grow from
    the tip, fails.  (The normal fault's crosses the layer within 0.2 m,
    two outputs: too fast to follow at this output spacing.)"""
    s = contraction[0]
    d_cr = s["metrics"]["d_cr"]
    rows = [(r["slip"], r["band_climb_over_H"]) for r in s["per_output"]
            if r["slip"] < d_cr - 1e-9 and r["band_climb_over_H"] is not None]
    assert len(rows) >= 8, rows
    slip, climb = np.array(rows).T
    assert spearmanr(slip, climb)[0] > 0.8, rows
    assert climb[0] < 0.25 and climb[-1] > 0.5, rows


def test_reverse_fault_needs_more_slip_to_rupture(extension, contraction):
    de = extension[0]["metrics"]["d_cr"]
    dc = contraction[0]["metrics"]["d_cr"]
    assert de is not None and dc is not None
    # more than two output spacings apart, so not an artefact of sampling
    assert dc > de + 2 * extension[0]["metrics"]["d_cr_resolution"]
    # the same read from contours of the accumulated plastic strain, as a
    # figure shows the band reaching the surface: at 0.01 / 0.02 / 0.05
    # measured 0.4 / 0.7 / 1.3 m in extension, 1.7 / 2.1 / 2.7 m in
    # contraction (the extension run stops at 2 m, so 0.1 is not reached)
    ce = extension[0]["metrics"]["d_cr_contour"]
    cc = contraction[0]["metrics"]["d_cr_contour"]
    for level in ("0.01", "0.02", "0.05"):
        assert ce[level] is not None and cc[level] is not None, (ce, cc)
        assert cc[level] > ce[level] + \
            2 * extension[0]["metrics"]["d_cr_resolution"], (level, ce, cc)


@pytest.mark.parametrize("which", shared("extension", "contraction"))
def test_marker_layers_continuous_away_from_band(which, request):
    s, _ = request.getfixturevalue(which)
    # neighbouring columns' layer interfaces differ by less than dx
    assert s["metrics"]["marker_jump_final"] < DX


def angles(summary, lo=0.0, hi=100.0):
    """Surface band angles of the outputs with ``lo <= U/H [%] < hi``."""
    out = [r["theta_deg"] for r in summary["per_output"]
           if r["theta_deg"] is not None and lo <= r["U_over_H_pct"] < hi]
    assert len(out) >= 5, "only %d outputs with a surface band angle at " \
        "U/H in [%g, %g) %%" % (len(out), lo, hi)
    return out


# The surface angle of one output scatters by about 5 deg (a few band
# particles more or less in a 2.5 m slice), with single outliers of up to
# 20 deg, so the checks below read medians over outputs.  Measured at this
# setting (docs/validation.rst, "The same checks at CI size"): extension
# 46.9 deg over its 19 outputs (all before U = 4.3 % H; the first five
# 52-60, then mostly 45-50: it falls towards Roscoe 45 from near Coulomb
# 60, not the paper's order); contraction 51 deg before U = 10 % H (with
# outputs of 57-59 near the fault's 60-deg dip at 5.4-5.8 % H) and 33 deg
# over the 7 outputs from U = 15 % H (21-54 deg; the last three 21-26,
# past Coulomb 30); the same turn at 0.5 m/s, at dx 2 m
# (fault_study.json) and at dx 1 m (the slow validation).

def half_gaps(r, *others):
    """Half the gap from Roscoe's angle to the nearest of ``others`` on
    each side: ``(below, above)``, the window that tells Roscoe from them."""
    ro = r["roscoe_angle"]
    below = [ro - a for a in others if a < ro]
    above = [a - ro for a in others if a > ro]
    return (0.5 * min(below) if below else 90.0,
            0.5 * min(above) if above else 90.0)


def test_extension_surface_angle_near_roscoe_before_u_10(extension):
    """The paper: the band reaches the surface at the Roscoe angle first.
    The normal fault's median before U = 10 % H (all its outputs) is
    within half the gap from Roscoe (45) to Arthur (52.5): 3.75 deg, so a
    band at Arthur's or Coulomb's (60) angle, or along the fault's 60-deg
    dip, fails (neighbours excluded: Arthur, Coulomb, the dip).  Measured:
    tests/regression.json, fault_extension.theta_median_before_U10_deg."""
    s, _ = extension
    extension_at_roscoe(float(np.median(angles(s, hi=10.0))),
                        s["references"], s["params"]["dip"])


def extension_at_roscoe(angle, r, dip):
    """Within the smaller half gap from Roscoe to Arthur, Coulomb or the
    fault's dip."""
    window = min(half_gaps(r, r["arthur_angle"], r["coulomb_angle"], dip))
    assert abs(angle - r["roscoe_angle"]) < window, (angle, r)


def contraction_early_window(angle, r, dip):
    """Between half the gap to Arthur below Roscoe and half the gap to the
    fault's dip above it."""
    below, above = half_gaps(r, r["arthur_angle"], r["coulomb_angle"], dip)
    assert r["roscoe_angle"] - below < angle < r["roscoe_angle"] + above, \
        (angle, r)


def test_angle_windows_exclude_the_neighbouring_references():
    """The angle windows above, fed the neighbouring reference (or the
    fault's dip), fail."""
    from geosph.analysis.references import (arthur_angle, coulomb_angle,
                                            roscoe_angle)
    for active, check in ((True, extension_at_roscoe),
                          (False, contraction_early_window)):
        r = dict(coulomb_angle=coulomb_angle(30.0, active),
                 roscoe_angle=roscoe_angle(0.0, active),
                 arthur_angle=arthur_angle(30.0, 0.0, active))
        check(r["roscoe_angle"], r, 60.0)
        for wrong in (r["arthur_angle"], r["coulomb_angle"], 60.0):
            with pytest.raises(AssertionError):
                check(wrong, r, 60.0)


def test_extension_band_steepest_first(extension):
    """Not the paper's order: the normal fault's first surface angles are
    the steepest (52-60 deg, near Coulomb's 60) and the band then settles
    near Roscoe's 45.  Asserted explicitly, not through a median: the
    first third of the outputs with an angle has a median more than
    half the Roscoe-Arthur gap (3.75 deg) above the last third's, and the
    last third's is within that half gap of Roscoe (neighbour excluded:
    a band that stays at its first angle, or steepens)."""
    s, _ = extension
    r = s["references"]
    a = angles(s)
    k = len(a) // 3
    first, last = float(np.median(a[:k])), float(np.median(a[-k:]))
    below, above = half_gaps(r, r["arthur_angle"], r["coulomb_angle"])
    assert first - last > above, (first, last)
    assert abs(last - r["roscoe_angle"]) < min(below, above), last


def test_contraction_surface_angle_before_u_10(contraction):
    """The reverse fault's first band (median before U = 10 % H) reaches
    the surface steeper than Roscoe (45; measured about 51, outputs of
    57-59 near the fault's 60-deg dip): inside the window from half the
    gap to Arthur's passive angle (37.5) below Roscoe to half the gap to
    the fault's dip above it, 41.25-52.5 deg, which a band at Arthur's or
    Coulomb's (30) angle, or one that follows the fault plane, fails
    (neighbours excluded: Arthur, Coulomb, the dip).  Measured:
    tests/regression.json, fault_contraction.theta_median_before_U10_deg."""
    s, _ = contraction
    contraction_early_window(float(np.median(angles(s, hi=10.0))),
                             s["references"], s["params"]["dip"])


def test_contraction_band_turns_towards_coulomb(contraction):
    """The paper: with more slip the reverse fault's band turns from Roscoe
    (45) towards Coulomb (30).  From U = 15 % H its median angle is within
    half the Coulomb-Arthur gap of Coulomb and more than 10 deg below the
    early one (measured 18 deg;
    twice the scatter of one output).  It ends past Coulomb (21-26 deg over
    the last three outputs), which the medians do not test."""
    s, _ = contraction
    r = s["references"]
    early = float(np.median(angles(s, hi=10.0)))
    late = float(np.median(angles(s, lo=15.0)))
    # within half the Coulomb-Arthur gap (3.75 deg) of Coulomb: excludes
    # Arthur (37.5) and Roscoe (45)
    half = 0.5 * abs(r["arthur_angle"] - r["coulomb_angle"])
    assert abs(late - r["coulomb_angle"]) < half, (late, r)
    assert early - late > 10.0, (early, late)


def test_contraction_turn_is_mostly_the_stress_axes(contraction):
    """The expressions give a band's angle from the principal stress axes,
    which tilt as the surface folds into a monocline.  Measured from the
    axis nearest the horizontal in the band (``theta_to_principal_deg``),
    the reverse fault's band turns by less than half its turn from the
    horizontal: measured 40.7 -> 37.0 deg against 51.0 -> 32.8 (medians
    before U = 10 % H and from 15 % H); at dx 2 m 41.3 -> 43.7 against
    48.8 -> 31.5 (benchmarks/results/fault_band_axes.json).  A tilt of the
    wrong sign, or none, fails."""
    s, _ = contraction
    rows = s["per_output"]

    def median(key, lo, hi):
        v = [r[key] for r in rows if r["theta_to_principal_deg"] is not None
             and lo <= r["U_over_H_pct"] < hi]
        assert len(v) >= 5, (key, lo, hi, v)
        return float(np.median(v))

    turn = median("theta_deg", 0, 10) - median("theta_deg", 15, 100)
    axes = (median("theta_to_principal_deg", 0, 10)
            - median("theta_to_principal_deg", 15, 100))
    assert turn > 10.0 and abs(axes) < 0.5 * turn, (turn, axes)


def test_which_band_is_read_matters_in_contraction_only(
        extension, contraction):
    """Each output reads the surface band twice: the zone deforming now
    (``theta_deg``) and the band of the accumulated plastic strain, by
    the same rule (``theta_accumulated_deg``: above 0.3 of its 99th
    percentile, joined to the tip; a figure of ``eps_acc_p`` of the
    paper's kind).  Over the outputs with both, the normal fault's two
    readings lie a median 1.5 deg apart (dx 2 m: 2.2): its band stays
    where it formed.  The reverse fault's lie 7.9 deg apart (dx 2 m: 7.9):
    early the accumulated band is flatter, and from U = 15 % H the
    deforming band moves into the foot wall and flattens while the
    accumulated strain still holds the earlier band, until the new one
    passes the threshold.  Asserted: extension under 4 deg, contraction
    over 5 deg (one output's scatter, see above).  Two readings that were
    the same field fail the contraction check; an accumulated band that
    wandered from a band in place fails the extension one."""
    def apart(summary):
        d = [abs(r["theta_accumulated_deg"] - r["theta_deg"])
             for r in summary["per_output"]
             if r["theta_deg"] is not None
             and r["theta_accumulated_deg"] is not None]
        assert len(d) >= 10, d
        return float(np.median(d))

    assert apart(extension[0]) < 4.0
    assert apart(contraction[0]) > 5.0


def test_reverse_band_flatter_than_normal_band(extension, contraction):
    """A passive (contraction) band reaches the surface flatter than an
    active (extension) one over a fault of the same dip: measured 33
    against 46.9 deg; the limit states' own difference is phi = 30 deg
    (Coulomb), 0 for psi = 0 (Roscoe)."""
    normal = float(np.median(angles(extension[0])))
    reverse = float(np.median(angles(contraction[0], lo=15.0)))
    assert reverse < normal - 5.0, (reverse, normal)


def test_outputs_and_profile(contraction):
    s, d = contraction
    for f in ("surface_profile.csv", "fields.png", "stress.png",
              "profiles.png", "band_angle.png", "band_growth.png",
              "params.json"):
        assert (d / f).exists(), f
    rows = np.genfromtxt(d / "surface_profile.csv", delimiter=",",
                         names=True)
    last = rows[rows["slip_m"] == rows["slip_m"].max()]
    # the CSV holds the same surface as the metrics
    assert last["dy_over_H"].max() == pytest.approx(
        s["metrics"]["dy_max_over_H"], rel=1e-4)
    assert s["status"] == "completed"


def test_bad_input(state, tmp_path):
    r = run("--dip", "95", "-d", str(tmp_path / "a"), check=False)
    assert r.returncode == 2 and "--dip 95" in r.stderr
    r = run("--regime", "contraction", "--dip", "30", "--slip", "200",
            "--dx", str(DX), "--init-from", state, "-d",
            str(tmp_path / "b"), check=False)
    assert r.returncode == 2 and "--slip" in r.stderr
    # a fault moving faster than a tenth of the sound speed is refused
    r = run("--slip-velocity", "50", "-d", str(tmp_path / "v"), check=False)
    assert r.returncode == 2 and "sound speed" in r.stderr
    # a state settled with c = 0 is refused for a cohesive layer
    r = run("--dx", str(DX), "--cohesion", "100e3", "--init-from", state,
            "-d", str(tmp_path / "c"), check=False)
    assert r.returncode == 2 and "material" in r.stderr
    # what differs is named, not two whole dicts
    assert "another material (c 0.0 then, 100000.0 now)" in r.stderr


def test_rerun_into_the_same_folder(state):
    """A second run into the folder of a finished run is refused with
    nothing touched (its files would be mixed into the new analysis);
    with ``--overwrite`` it settles and loads afresh."""
    d = os.path.dirname(state)
    before = os.path.getmtime(os.path.join(state, "settled_state.hdf5"))
    r = run("--dx", str(DX), "--slip", "0.1", "--slip-velocity", "1", "-d",
            d, check=False)
    assert r.returncode == 2
    assert "already holds" in r.stderr and "--overwrite" in r.stderr
    assert os.path.getmtime(os.path.join(state, "settled_state.hdf5")) == \
        before
    run("--dx", str(DX), "--slip", "0.1", "--slip-velocity", "1", "-d", d,
        "--overwrite")
    with open(os.path.join(state, "settled_state.json")) as f:
        meta = json.load(f)
    assert meta["settling"]["settled"]
    assert os.path.getmtime(os.path.join(state, "settled_state.hdf5")) > \
        before


def test_output_schedule():
    """Five times finer up to fine_until, then regular, ending on the
    total (shared by the fault slip and the retaining wall's movement)."""
    from geosph.run.staged import output_schedule
    s = output_schedule(12.0, 0.5, 3.0)
    assert np.allclose(s[:30], 0.1 * np.arange(1, 31))
    assert np.allclose(np.diff(s[29:]), 0.5) and s[-1] == pytest.approx(12)
    assert np.allclose(output_schedule(1.0, 0.3, 0.0), [0.3, 0.6, 0.9, 1.0])


def test_band_increment_follows_particles_not_file_order():
    """An MPI run's output files hold each rank's particles in turn and
    particles change rank between outputs, so the plastic strain gained
    between two outputs is taken particle by particle, matched by start
    position: the same two states in another order give the same
    increments (subtracting by index gave the 2-rank CI-size contraction
    run a critical slip 0.7 m off the serial run's, whose fields agree to
    round-off)."""
    from types import SimpleNamespace
    from geosph.analysis.fault import band_increment
    rng = np.random.default_rng(5)
    x0, y0 = np.meshgrid(np.arange(10.0), np.arange(4.0))
    x0, y0 = x0.ravel(), y0.ravel()
    before = rng.random(x0.size)
    after = before + rng.random(x0.size)
    old = SimpleNamespace(x0=x0, y0=y0, eps_acc_p=before)
    mixed = rng.permutation(x0.size)
    new = SimpleNamespace(x0=x0[mixed], y0=y0[mixed], eps_acc_p=after[mixed])
    np.testing.assert_allclose(band_increment(new, old),
                               (after - before)[mixed], rtol=0, atol=1e-15)
