"""The retaining-wall scene at a coarse, CI-sized setting (dx = 0.25 m,
wall speed 0.05 m/s): physics checks against the limit states.  The
paper-resolution validation is in ``test_validation.py`` (slow)."""
import json
import os
import subprocess
import sys

import numpy as np
import pytest

from geosph.core.materials import DruckerPrager
from support import shared

GEOSPH = [sys.executable, "-m", "geosph.cli"]
COARSE = ["--dx", "0.25", "--wall-velocity", "0.05", "-q"]


def geosph(*args, timeout=1800):
    env = dict(os.environ, OMP_NUM_THREADS="1")
    return subprocess.run(GEOSPH + list(args), capture_output=True,
                          text=True, timeout=timeout, env=env)


def forces(d):
    data = np.genfromtxt(os.path.join(d, "wall_force.csv"), delimiter=",",
                         names=True)
    return data["wall_displacement_m"], data["Pn_N_per_m"], data["Pv_N_per_m"]


def active_band_at_roscoe(angle, ref):
    """At this spacing the band reaches the surface at Roscoe's angle:
    within half the Roscoe-Arthur gap (1.56 deg) of Roscoe's 50.30, which
    excludes Arthur (53.43) and Coulomb (56.55)."""
    half = 0.5 * (ref["arthur_angle"] - ref["roscoe_angle"])
    assert abs(angle - ref["roscoe_angle"]) < half, (angle, ref)


def test_active_band_reaches_surface_at_roscoe_angle_at_ci_size(active):
    """The active band's angle at the surface after 0.16 m.  dx = 0.25 m
    cannot tell the paper's Arthur angle from Roscoe's: the band is about
    2 h = 0.75 m wide, three particles, and its angle rises with
    refinement by about as much as the 3.1-deg gap between the two --
    50.9 deg here (tests/regression.json), 51.9 at dx 0.1 (midway,
    test_validation.py), 52.5 at dx 0.05 (nearer Arthur,
    test_validation.py::test_active_band_nearer_arthur_at_dx_005).  So at
    this size the test pins the band at Roscoe's angle (excluding Arthur
    and Coulomb), and the slow tests check the paper's angle where the
    resolution tells them apart."""
    d, s = active
    m, ref = s["metrics"], s["references"]
    angle = m["band_angle_surface_deg"]
    assert angle is not None                       # it reached the surface
    active_band_at_roscoe(angle, ref)
    # the band localises at once (first output, 5 mm; the paper: 0.01 m)
    # and is traced through the backfill soon after (10 mm measured)
    assert m["localisation_onset_displacement"] <= 0.0101
    assert m["fully_traced_displacement"] is not None and \
        m["fully_traced_displacement"] <= 0.05
    for f in ("fields.png", "wall_force.png", "band.png", "band_angle.png"):
        assert os.path.exists(os.path.join(d, f))   # content: tests below


def test_active_force_on_retained_height_meets_kinematic_bound(active):
    """A consistency check of the force with limit analysis: at 0.16 m
    the backfill has subsided at the wall, and P_n on the height of soil
    still against it, P_n / (gamma H_r^2 / 2), is at the curved
    mechanism's kinematic lower bound at the wall friction the force
    mobilises (a level, quasi-static backfill of that height and friction
    angle cannot hold itself with less); the no-slip wall mobilises
    nearly phi, more than the references' 0.79 phi.  At this coarse
    setting (20 particles over H) the force sits 1.9 % below the bound
    (at dx = 0.1 it is 0.4 % above, and H_r, read to
    about dx/4, carries about 1 % on its own there): 4 % is allowed, about
    the 2.6 % P_n moves between dx 0.2 and 0.05 in the trade-off study,
    with a margin.  The bound would be 3 % higher at the references'
    delta, and the force on the full height 5 % lower."""
    d, s = active
    m, ref = s["metrics"], s["references"]
    kn, bound = m["Kn_retained_final"], ref["kinematic_Kn_mobilised_delta"]
    print("Kn on H_r %.4f, bound %.4f, H_r %.3f m, delta %.2f deg" % (
        kn, bound, m["retained_height_final"],
        m["delta_mobilised_final_deg"]))
    assert 0.96 * bound < kn < 1.04 * bound
    assert 0.79 * 23.1 < m["delta_mobilised_final_deg"] <= 23.1 + 0.5
    assert 0.95 * 5.0 < m["retained_height_final"] < 5.0
    hr = np.genfromtxt(os.path.join(d, "wall_force.csv"), delimiter=",",
                       names=True)["retained_height_m"]
    assert hr[0] == pytest.approx(5.0, abs=0.05) and hr[-1] < hr[0]


def test_active_force_meets_the_bound_of_the_subsided_backfill(active):
    """The same check without the level-backfill idealisation: the curved
    mechanism's kinematic lower bound on each quarter's deformed state (the
    measured, subsided surface; the blocks' weights from the particles; the
    mobilised wall friction).  By the kinematic theorem and Radenkovic's
    first theorem the limit force of this soil (psi < phi) is at or above
    it.  Measured 0.986-1.001 at this coarse setting and 1.007-1.015 at dx
    = 0.1 (the coarse force is low by its discretisation, about the 2.6 %
    P_n moves between dx 0.2 and 0.05 in the trade-off study): 3 % below is
    allowed.  Above, 5 %: a bound further under the force would say the
    search missed the curved mechanism (the level one is 1.1 % above
    Coulomb's plane) or the surface was misread."""
    d, s = active
    rows = s["deformed_bound"]
    assert [round(b["wall_displacement"], 3) for b in rows] == [
        0.04, 0.08, 0.12, 0.16]
    for b in rows:
        assert 0.97 < b["Pn"] / b["bound_Pn"] < 1.05, b
    # the soil against the wall subsides, and the bound falls with it
    assert rows[-1]["wall_height"] < rows[0]["wall_height"] < 5.0
    assert rows[-1]["bound_Pn"] < rows[0]["bound_Pn"]


def test_summary_records_the_run_time_step(active):
    """summary.json's dt is the run's CFL step a h / c (eq. 44), not the
    solver's last step, shortened to land on the final time: the steps
    span t_end at that dt (to a few shortened steps onto output times)."""
    d, s = active
    p = s["parameters"]
    material = DruckerPrager(E=26e6, nu=0.3, rho=2000, phi=23.1, psi=10.6,
                             c=0)   # Table 1
    h = p["hdx"] * p["dx"]
    assert s["dt"] == pytest.approx(material.critical_dt(h, p["cfl"]),
                                    rel=1e-12)
    assert abs(s["steps"] - s["t_end"] / s["dt"]) < 40


def active_force_near_coulomb(pn, ref):
    """The active force after 0.16 m lies within half the Coulomb-Rankine
    gap of Coulomb's (89.5 kN/m; 8.2 % below it, tests/regression.json:
    the backfill has subsided at the wall), which excludes Rankine's smooth
    wall (107.0) and every at-rest value (105-149)."""
    half = 0.5 * abs(ref["rankine_Pn"] - ref["coulomb_Pn"])
    assert abs(pn - ref["coulomb_Pn"]) < half, (pn, ref["coulomb_Pn"])
    assert pn < ref["at_rest_elastic_Pn"]


def test_active_force_drops_below_at_rest_smoothly(active):
    d, s = active
    disp, pn, pv = forces(d)
    assert len(pn) >= 33 and disp[-1] == pytest.approx(0.16, rel=1e-3)
    ref = s["references"]
    # starts near the at-rest value, ends below it, near Coulomb's
    assert pn[0] > 0.9 * ref["at_rest_jaky_Pn"]
    assert pn[-1] < 0.7 * pn[0]
    active_force_near_coulomb(pn[-1], ref)
    # the soil drags the wall down; no sign flips from noise
    assert np.all(pn > 0) and np.all(pv[1:] > 0)
    # ... with Coulomb's vertical force P_a sin(delta), within 15 % (measured
    # 9.6 % above it at this coarse setting): excludes a smooth wall's 0
    assert abs(pv[-1] - ref["coulomb_Pv"]) < 0.15 * ref["coulomb_Pv"]
    # readable: after the drop, the curve stays within 3 % of a smooth
    # (quadratic) trend -- at 5x the paper's wall speed and dx = 0.25 m the
    # elastic waves leave about +-2 % early on
    late = disp > 0.02
    for f in (pn, pv):
        trend = np.polyval(np.polyfit(disp[late], f[late], 2), disp[late])
        assert np.abs(f[late] - trend).max() < 0.03 * f[late].mean()


def test_analyse_recomputes_from_files(active):
    d, s = active
    r = geosph("analyse", "retaining_wall", d)
    assert r.returncode == 0, r.stderr[-2000:]
    s2 = json.load(open(os.path.join(d, "summary.json")))
    assert s2["metrics"] == s["metrics"]
    # the run's summary records the parameters params.json holds, which
    # are what the analysis reads back (the step and the command too)
    assert s2["parameters"] == s["parameters"]
    assert "time_step" in s["parameters"] and "command" in s["parameters"]
    assert "band angle at the surface" in r.stdout
    assert "K_n on the retained height %.3f m: %.4f" % (
        s["metrics"]["retained_height_final"],
        s["metrics"]["Kn_retained_final"]) in r.stdout
    # geosph's lines, as a run's are
    out = r.stdout.splitlines()
    assert out and all(l.startswith("geosph: ") for l in out), out
    assert "Warning" not in r.stderr, r.stderr[-2000:]


def test_state_from_another_geometry_is_refused(active, tmp_path):
    d, s = active
    r = geosph("run", "retaining_wall", "--mode", "passive", "--init-from",
               os.path.join(d, "geostatic"), "-d", str(tmp_path), *COARSE)
    assert r.returncode == 2
    assert "made with length = 10.0, this run has length = 20.0" in r.stderr


def early_and_late(summary):
    """Medians of the deforming band's surface angle over the first and
    the last third of the outputs where it is traced (one output's angle
    scatters by about 1 deg, the first traced one by more)."""
    a = [b["band_angle_deg"] for b in summary["band_history"]
         if b["band_angle_deg"] is not None]
    assert len(a) >= 9, a
    k = len(a) // 3
    return float(np.median(a[:k])), float(np.median(a[-k:]))


def from_principal_axis(summary):
    """The deforming band's angle from the principal stress axis nearest
    the horizontal, at each output that has it."""
    return [b["band_angle_deg"] - b["principal_tilt_deg"]
            for b in summary["band_history"]
            if b.get("principal_tilt_deg") is not None]


@pytest.mark.parametrize("mode", shared("active", "passive"))
def test_band_keeps_roscoe_angle_to_principal_axes(mode, request):
    """The Coulomb, Arthur and Roscoe expressions give a band's angle from
    the principal stress axes.  Measured from the axis nearest the
    horizontal in the band, geosph's deforming band keeps Roscoe's angle
    (45 -/+ psi/2: 50.3 active, 39.7 passive) in both modes, while that
    axis tilts by up to 7 deg in the heaving passive wedge: medians 50.4
    and 39.7 deg here, 50.8 and 39.7 at the paper's setting (dx 0.05-0.25
    m: 50.4-51.2 and 39.6-40.6).  Asserted: the median within 1.5 deg of
    Roscoe (half the 3.1-deg gap to Arthur, which the paper reports for
    the band measured from the horizontal), the first and last third of
    the movement within 1.5 deg of each other."""
    _, s = request.getfixturevalue(mode)
    a = from_principal_axis(s)
    assert len(a) >= 9, a
    k = len(a) // 3
    assert abs(np.median(a) - s["references"]["roscoe_angle"]) < 1.5
    assert abs(np.median(a[:k]) - np.median(a[-k:])) < 1.5


def test_active_band_does_not_turn(active):
    """Pulled away, the band deforming at each output keeps its angle: the
    medians of the first and last third of the movement differ by less
    than 1.5 deg (measured 0.7; 51.2-52.8 deg at the paper's setting),
    where the passive band turns by 4.0 deg over 0.4 m (below)."""
    early, late = early_and_late(active[1])
    assert abs(early - late) < 1.5, (early, late)


def test_passive_band_turns_from_roscoe_towards_coulomb(passive):
    """Pushed in, the deforming band turns flatter as the wedge heaves:
    37-39.5 deg from 0.06 to 0.16 m (between Arthur's 36.58 and Roscoe's
    39.7), 36.6 at 0.18 m, 33.1 at 0.4 m (Coulomb 33.45); at the paper's
    setting it goes on to 28.6 deg at 0.8 m (docs/validation.rst), the
    order the paper finds for the fault's band.  Measured here: medians
    37.5 over the first third of the 18 outputs with an angle, 33.6 over
    the last (one output, 0.2 m, where the band's upper part moves
    inwards, gives 56.8); asserted: the first between Arthur - 1 and
    Roscoe + 1, the last under Arthur - 1 (by 2.0 deg), a turn of more
    than 2.5 deg (measured 4.0; the active band turns by 0.7)."""
    _, s = passive
    ref = s["references"]
    early, late = early_and_late(s)
    assert ref["arthur_angle"] - 1.0 < early < ref["roscoe_angle"] + 1.0
    assert late < ref["arthur_angle"] - 1.0
    assert early - late > 2.5, (early, late)


#: the passive force's discretisation error: P_n moves 2.6 % between dx
#: 0.2 and 0.05 m in the trade-off study (benchmarks/results/
#: retaining_wall_tradeoff.json), so the CI-size force may lie that far
#: under the lower bound
PASSIVE_DX_ERROR = 0.026


def passive_force_in_bracket(pn, ref):
    """The passive force at the end of the push lies in the limit-analysis
    bracket of ``geosph.analysis.earth_pressure`` (lower bound from a statically
    admissible field, upper bound from the four-block mechanism, both at
    the references' wall friction), the lower edge widened by the
    discretisation error.  The bracket (772-831 kN/m at Table 1) excludes
    the neighbouring references: Rankine's smooth wall (562) below,
    Coulomb's plane wedge (910), which overestimates the passive force,
    above."""
    lo = ref["lower_bound_Pn"] * (1.0 - PASSIVE_DX_ERROR)
    hi = ref["upper_bound_Pn"]
    assert lo < pn < hi, (pn, lo, hi)
    assert not lo < ref["rankine_Pn"] < hi
    assert not lo < ref["coulomb_Pn"] < hi


def test_passive_force_rises_above_at_rest(passive):
    d, s = passive
    disp, pn, pv = forces(d)
    assert pn[-1] > 1.5 * pn[0]
    assert np.all(pn > 0)
    # the rise is steady: every output to 0.2 m pushes harder than the one
    # before (later the force grows by 1-2 % per 0.1 m, less than its
    # scatter from one output to the next)
    first = disp <= 0.2 + 1e-6
    assert np.all(np.diff(pn[1:][first[1:]]) > 0)
    assert np.all(np.diff(pn[::5]) > 0)
    # the soil pushes the rough wall up (P_v < 0)
    # with a shear/normal ratio below the soil's tan(phi)
    ref, m = s["references"], s["metrics"]
    passive_force_in_bracket(pn[-1], ref)
    assert pv[-1] < 0 and -pv[-1] / pn[-1] < np.tan(np.radians(23.1))
    # a band localises within the first two outputs (0.02 m each)
    assert m["localisation_onset_displacement"] <= 0.0401
    # the heaved backfill's upper bound (associated soil, the wall friction
    # the force mobilises) rises above the level one with the heave; the
    # soil, whose flow is not associated, cannot exceed it (Radenkovic's
    # first theorem); how far under, the theorem does not say: measured
    # 0.931-0.943 from 0.1 to 0.4 m here (0.918 at 0.06 m), 0.935-0.941
    # from 0.2 to 0.8 m at the paper's setting, so 0.90 is asserted from
    # the measurements
    heave = s["deformed_bound"]
    # at the first output (every 0.02 m) at or past each quarter of 0.4 m
    assert [round(b["wall_displacement"], 3) for b in heave] == [
        0.1, 0.2, 0.3, 0.4]
    last = heave[-1]
    assert last["wall_height"] > 5.0 + 0.5 * 0.25
    assert last["bound_Pn"] > ref["upper_bound_Pn"]
    assert 0.90 < m["Pn_over_deformed_bound_final"] < 1.0
    assert all(b["Pn"] < b["bound_Pn"] for b in heave)


@pytest.mark.parametrize("angle", [53.1, 36.2])
def test_band_angle_fit_is_not_flattened_by_scattered_centres(angle):
    """Band centres are measured as x in slices of fixed height y: their
    scatter is in x.  The fit is x(y), so the angle is unbiased: over 300
    bands of centres scattered 0.1 m about a line at the paper's active
    (53.1 deg) and passive (36.2 deg) angles the mean is within 0.2 deg
    of the true angle.  The earlier fit y(x) was flattened by the scatter
    (least squares against a noisy x): 1.4 deg at 53.1, 0.4 at 36.2."""
    from geosph.analysis.retaining_wall import band_angle
    H, dx = 5.0, 0.1
    y = np.arange(0.05 * H, 0.95 * H, dx) + 0.5 * dx
    rng = np.random.default_rng(7)
    got, old = [], []
    for _ in range(300):
        x = 1.0 + y / np.tan(np.radians(angle)) + rng.normal(0, 0.1, y.size)
        pts = np.c_[x, y]
        a, (d, c) = band_angle(pts, H)
        got.append(a)
        sel = (y > 0.5 * H) & (y < 0.9 * H)
        b = np.polyfit(x[sel], y[sel], 1)[0]
        old.append(np.degrees(np.arctan(abs(b))))
        # the line returned is the one fitted: x = c + d y through the data
        assert np.abs(c + d * y[sel] - x[sel]).mean() < 0.2
    assert abs(np.mean(got) - angle) < 0.2, np.mean(got)
    assert angle - np.mean(old) > 0.3         # the bias the fit removes


def test_outputs_are_evenly_spaced_to_the_last(tmp_path):
    """--outputs N: the loading's files are one every ceil(per/dt) steps
    and the last one at the end, none a few steps before it.  0.002 m at
    0.01 m/s with dx 0.25 is 609 steps, 152.03 steps an output: rounding
    down wrote steps 152 ... 608 and 609, a near-copy."""
    from pysph.solver.utils import get_files
    d = str(tmp_path / "rw")
    r = geosph("run", "retaining_wall", "--mode", "active", "--dx", "0.25",
               "--wall-displacement", "0.002", "--wall-velocity", "0.01",
               "--outputs", "4", "-q", "--k0-start", "-d", d)
    assert r.returncode == 0, r.stderr[-3000:]
    steps = [int(f.rsplit("_", 1)[1].split(".")[0]) for f in get_files(d)]
    assert steps == [0, 153, 306, 459, 609], steps


@pytest.mark.parametrize("k0", ["jaky", "material", "0.7"])
def test_k0_start_is_the_lithostatic_state(tmp_path, k0):
    """--k0-start: sigma_v = -rho g depth at every particle,
    sigma_xx = sigma_zz = K0 sigma_v, no shear, the soil at rest -- in the
    first output file, before any step (a factor in gravity, a missing
    sigma_zz or another K0 shows).  K0: by default the material's own, the
    ratio on Table 1's cone, 0.5403 (the soil's elastic nu/(1-nu) = 0.43
    lies outside it at every depth; a settled column rests at 0.5401,
    test_geostatic_column); ``--k0 jaky`` 1 - sin(phi) = 0.6077; or the
    number given.  params.json records the choice."""
    from pysph.solver.utils import get_files, load
    d = str(tmp_path / "k0")
    # the number in the --k0=VALUE form (the driver must not read it as an
    # abbreviation of --k0-start)
    extra = {"material": [], "jaky": ["--k0", "jaky"], "0.7": ["--k0=0.7"]}[k0]
    r = geosph("run", "retaining_wall", "--mode", "active", "--k0-start",
               "--max-steps", "1", "-d", d, *(COARSE + extra))
    assert r.returncode == 0, r.stderr[-3000:]
    soil = load(get_files(d)[0])["arrays"]["soil"]
    mat = DruckerPrager(E=26e6, nu=0.3, rho=2000.0, phi=23.1, psi=10.6, c=0)
    sv = -mat.rho * 9.81 * (5.0 - soil.y)
    ratio = {"jaky": 1.0 - np.sin(np.radians(23.1)), "material": 0.54034,
             "0.7": 0.7}[k0]
    np.testing.assert_allclose(soil.s11, sv, rtol=1e-12)
    np.testing.assert_allclose(soil.s00, ratio * sv, rtol=1e-4)
    np.testing.assert_allclose(soil.s22, soil.s00, rtol=1e-12)
    assert np.all(soil.s01 == 0) and np.all(soil.u == 0) and \
        np.all(soil.v == 0)
    assert sv.min() < -0.9 * mat.rho * 9.81 * 5.0    # the deepest particles
    params = json.load(open(os.path.join(d, "params.json")))
    assert params["start"] == "k0"
    assert params["k0"] == (0.7 if k0 == "0.7" else k0)


def test_heaved_bound_of_a_level_lattice_and_a_dilated_heave():
    """The passive bound priced with particles: a level lattice (dx = H/50)
    gives the level mechanism's force (0.02 % off: cells cut by the
    blocks' edges); the same particles lifted into a heave without mass
    added (dilated near the wall) push harder than the level backfill but
    less than that heaved surface filled with soil of the initial density
    would."""
    from pysph.base.utils import get_particle_array
    from geosph.analysis.earth_pressure import passive_upper_bound
    from geosph.analysis.retaining_wall import G, deformed_bound
    dx, H, L, phi = 0.1, 5.0, 20.0, 23.1
    delta = 0.79 * phi
    x, y = np.meshgrid(np.arange(dx / 2, L, dx), np.arange(dx / 2, H, dx))
    x, y = x.ravel(), y.ravel()
    level = get_particle_array(name="soil", x=x, y=y, m=2000 * dx * dx)
    b = deformed_bound(level, 0.0, dx, L, phi, delta)
    ref = passive_upper_bound(phi, delta, n=4, depth_limit=0.0) * (
        0.5 * 2000 * G * H * H)
    assert b["wall_height"] == pytest.approx(H)
    assert b["Pn"] == pytest.approx(ref, rel=1e-3)
    assert b["Kn"] * 0.5 * 2000 * G * H * H == pytest.approx(ref, rel=1e-3)
    lift = 1.0 + 0.1 * np.exp(-(x / 6.0) ** 2)
    heaved = get_particle_array(name="soil", x=x, y=y * lift,
                                m=2000 * dx * dx)
    b = deformed_bound(heaved, 0.0, dx, L, phi, delta)
    assert b["wall_height"] > 1.09 * H
    full = b["Kn"] * 0.5 * 2000 * G * b["wall_height"] ** 2
    assert ref < b["Pn"] < 0.99 * full


def test_band_chain_passes_over_strays_but_not_a_second_band():
    """The trace's chain (geosph.analysis.retaining_wall.band_chain) on synthetic centres
    of a 30-degree band (dx 0.1, h 0.15, H 5, centres scattered by 0.05 m):
    a stray centre at the bottom (the pushed wall's toe) or in the middle is
    passed over and the band counts as traced (a chain that had to start
    from the lowest centre would let the toe's stray cut off the whole band);
    a band whose upper fifth is a second band 1 m away, or with three
    slices in the middle off it, is not traced."""
    from geosph.analysis.retaining_wall import band_chain, traced_fraction
    H, dx, h = 5.0, 0.1, 0.15
    y = np.arange(0.05 * H, 0.95 * H, dx) + 0.5 * dx
    rng = np.random.default_rng(3)
    x = 2.0 + y / np.tan(np.radians(30.0)) + rng.normal(0.0, 0.05, len(y))
    band = np.column_stack([x, y])
    inside = int(np.count_nonzero((y >= 0.1 * H) & (y < 0.9 * H)))
    assert traced_fraction(band, H, dx, h) == 1.0
    stray = band.copy()
    lowest = np.flatnonzero(y >= 0.1 * H)[0]
    stray[lowest, 0] -= 1.5                # at the wall's toe
    stray[len(y) // 2, 0] += 2.0           # one off the line mid-height
    chain = band_chain(stray, H, dx, h)
    assert lowest not in chain and len(y) // 2 not in chain
    assert len(chain) == inside - 2
    assert traced_fraction(stray, H, dx, h) > 0.9
    two = band.copy()
    two[y > 0.7 * H, 0] -= 1.0             # the upper part another band
    assert traced_fraction(two, H, dx, h) < 0.9
    # three slices in the middle off the band: the chain may not pass over
    # more than one slice, so the band is broken in two
    gap = band.copy()
    k = np.flatnonzero(y >= 0.5 * H)[0]
    gap[k:k + 3, 0] -= 1.0
    assert traced_fraction(gap, H, dx, h) < 0.6


def test_strain_traced_is_the_band_a_contour_plot_shows():
    """geosph.analysis.retaining_wall.strain_traced on a synthetic backfill (H 5 m, dx
    0.1, h 0.15): a straight 52-degree band of Gaussian profile (0.2 m)
    whose accumulated plastic strain falls from 0.1 at the toe to 0.05 at
    the surface, as a band loaded from its toe does.  A contour at 0.05
    shows it from the toe to above 82 % of H (the 90 % of the slices from
    10 % to 90 % of H the trace asks for): traced; at 0.08 it ends at 35-40 %
    of H, at 0.1 nowhere: not traced.  The same strain spread evenly over
    the backfill concentrates nowhere: no band at any level."""
    from types import SimpleNamespace
    from geosph.analysis.retaining_wall import strain_traced
    H, L, dx, h = 5.0, 10.0, 0.1, 0.15
    x, y = np.meshgrid(np.arange(0.5 * dx, L, dx), np.arange(0.5 * dx, H, dx))
    x, y = x.ravel(), y.ravel()
    along = 1.0 - 0.5 * y / H
    off = x - (1.0 + y / np.tan(np.radians(52.0)))
    band = 0.1 * along * np.exp(-0.5 * (off / 0.2) ** 2)

    def soil(eps):
        return SimpleNamespace(x=x, y=y, y0=y, eps_acc_p=eps)

    assert strain_traced(soil(band), 0.0, L, H, dx, h,
                         levels=(0.02, 0.05, 0.08, 0.1)) == [
        True, True, False, False]
    assert strain_traced(soil(np.full_like(x, 0.2)), 0.0, L, H, dx, h,
                         levels=(0.02, 0.1)) == [False, False]
    # a level is the contour at that level, whatever the field's peak: the
    # band three times as strong (0.3 at the toe, 0.15 at the surface) and
    # its lowest 1.5 m three times more again puts half the field's 99th
    # percentile, the band detector's own threshold, at 0.28; the band is
    # above 0.15 from the toe to the surface (traced) and above 0.2 only
    # to 67 % of H (not)
    strong = 3.0 * band * np.where(y < 1.5, 3.0, 1.0)
    assert strain_traced(soil(strong), 0.0, L, H, dx, h,
                         levels=(0.15, 0.2)) == [True, False]


def test_surface_angle_only_for_a_band():
    """geosph.analysis.retaining_wall.surface_angle on the synthetic backfill of the
    test above: the 52-degree band gives 52 deg (within 1.5: a straight
    line fitted to slice centres); the same band grown from the toe to
    only a quarter of H (a band still forming, or a backfill that has
    barely yielded) and the strain spread evenly give no angle, though a
    line can be fitted to the centres of the first (it has specks of
    strain near the surface)."""
    from types import SimpleNamespace
    from geosph.analysis.retaining_wall import (band_angle, band_centres,
                                                surface_angle)
    H, L, dx, h = 5.0, 10.0, 0.1, 0.15
    x, y = np.meshgrid(np.arange(0.5 * dx, L, dx), np.arange(0.5 * dx, H, dx))
    x, y = x.ravel(), y.ravel()
    off = x - (1.0 + y / np.tan(np.radians(52.0)))
    band = 0.1 * np.exp(-0.5 * (off / 0.2) ** 2)

    def soil(eps):
        return SimpleNamespace(x=x, y=y, y0=y, eps_acc_p=eps)

    angle, line, pts, thr, share = surface_angle(soil(band), 0.0, L, H, dx, h)
    assert abs(angle - 52.0) < 1.5 and share > 0.9, (angle, share)
    # ... with specks of strain near the surface, whose centres a line
    # fits (what was reported before)
    specks = np.where((y > 0.5 * H) & (np.arange(len(x)) % 37 == 0), 0.1,
                      0.0)
    short = np.where(y < 0.25 * H, band, 0.0) + specks
    angle, line, pts, thr, share = surface_angle(soil(short), 0.0, L, H,
                                                 dx, h)
    assert angle is None and line is None and share < 0.5, share
    assert band_angle(band_centres(soil(short), 0.0, L, H, dx, h)[0],
                      H)[0] is not None
    even = np.full_like(x, 0.05)
    assert surface_angle(soil(even), 0.0, L, H, dx, h)[0] is None


def test_band_shows_in_a_strain_contour_long_after_it_deforms(active, passive):
    """The band deforms from the toe to the surface within 10 mm of wall
    movement (the trace of the strain increment, fully_traced), but a
    contour of the accumulated plastic strain shows it that far only once
    the slip along it has built the strain up, and it grows from the toe,
    where the strain builds up fastest, towards the surface, as the paper
    describes its band (the soil above the band yields too, so the slip is
    not that of a rigid wedge, uniform along the band).  Once the band has
    formed its strain grows about in proportion to the wall's movement, so
    each level is reached at a movement about in proportion to it.
    Measured here: active 0.02 / 0.05 / 0.08 at 0.035 / 0.075 / 0.12 m
    (2.14x and 1.60x for levels 2.5x and 1.6x apart), passive 0.05 / 0.08
    at 0.14 / 0.18 m; at the paper's setting active 0.045 m at 0.05 and
    0.075 m at 0.08 (the paper's band is fully traced at 0.08 m).
    Asserted: the 0.05 contour arrives at least 3x later than the
    deforming band's trace (7.5x measured); from level to level the
    movement grows by 0.6-1.4 times the ratio of the levels (0.86 and 1.00
    measured; the band's formation -- onset 0.005 m, trace 0.010 m --
    lowers it, and the 5 mm output spacing quantises 0.035 m by 15 %);
    the pushed wall needs at least 1.3x the pulled wall's movement at
    each level (1.87x and 1.50x measured).  1.3x is what the mean slip alone gives: a rigid wedge on
    a band at 36 deg slips 1.24 times the wall's movement, at 52 deg 1.62
    times; the paper, and the Terzaghi and Princeton tests it cites: the
    passive band needs more movement."""
    ma, mp = active[1]["metrics"], passive[1]["metrics"]
    la, lp = ma["strain_traced_displacement"], mp["strain_traced_displacement"]
    assert None not in (la["0.02"], la["0.05"], la["0.08"]), la
    assert None not in (lp["0.05"], lp["0.08"]), lp
    assert la["0.05"] >= 3.0 * ma["fully_traced_displacement"]
    for lo, hi in (("0.02", "0.05"), ("0.05", "0.08")):
        growth = (la[hi] / la[lo]) / (float(hi) / float(lo))
        assert 0.6 < growth < 1.4, (lo, hi, la)
    for level in ("0.05", "0.08"):
        assert lp[level] > 1.3 * la[level], (level, la, lp)


def _figures_of(directory, tmp_path, monkeypatch):
    """The analysis of a copy of ``directory`` with every figure it saves
    kept: ``{file name: matplotlib Figure}`` and the summary."""
    import shutil
    import matplotlib.figure
    from geosph.analysis.retaining_wall import analyse
    copy = tmp_path / "run"
    shutil.copytree(directory, copy)
    figures = {}
    save = matplotlib.figure.Figure.savefig

    def keep(self, fname, *args, **kw):
        figures[os.path.basename(str(fname))] = self
        return save(self, fname, *args, **kw)

    monkeypatch.setattr(matplotlib.figure.Figure, "savefig", keep)
    summary = analyse(str(copy))
    return figures, summary


def _sph_line(ax):
    lines = [l for l in ax.lines if l.get_label() == "SPH"]
    assert len(lines) == 1, [l.get_label() for l in ax.lines]
    return np.asarray(lines[0].get_xdata()), np.asarray(lines[0].get_ydata())


@pytest.mark.parametrize("mode", shared("active", "passive"))
def test_force_figure_plots_the_force_file(mode, request, tmp_path,
                                           monkeypatch):
    """wall_force.png shows what wall_force.csv holds: the SPH curves of
    both panels are the file's P_n and P_v (kN/m) against its wall
    displacement, read back from the figure's own line data; the panels'
    ranges hold the whole curve and the Coulomb line sits at the
    summary's reference."""
    d, s = request.getfixturevalue(mode)
    figures, _ = _figures_of(d, tmp_path, monkeypatch)
    fig = figures["wall_force.png"]
    disp, pn, pv = forces(d)
    for ax, series in zip(fig.axes[:2], (pn, pv)):
        x, y = _sph_line(ax)
        np.testing.assert_allclose(x, disp, rtol=1e-5, atol=1e-9)
        np.testing.assert_allclose(y, series / 1e3, rtol=1e-5)
        lo, hi = ax.get_ylim()
        assert lo <= y.min() and y.max() <= hi
        lo, hi = ax.get_xlim()
        assert lo <= 0.0 and disp[-1] <= hi
    coulomb = [l for l in fig.axes[0].lines
               if l.get_label().lower().startswith("coulomb")]
    assert coulomb and np.allclose(coulomb[0].get_ydata(),
                                   s["references"]["coulomb_Pn"] / 1e3)


@pytest.mark.parametrize("mode", shared("active", "passive"))
def test_force_file_against_the_output_files(mode, request):
    """wall_force.csv against an independent reading of the output files:
    its time column is each file's time, its wall displacement the mobile
    wall's particles' own movement since the first file, and its P_n the
    horizontal stress of the soil column that started against the wall,
    integrated over its current height (``-sigma_xx`` between the
    particles, to the surface).  The file's P_n is the SPH momentum sum
    over the wall particles instead, and the column's centres lie half a
    spacing from the face: the two readings differ by 2-11 % (measured;
    the difference grows with the movement), so 12 % is allowed: a file
    holding P_v (40 % of P_n) or the other mode's force fails."""
    from pysph.solver.utils import load
    from geosph.analysis.retaining_wall import MOBILE, output_files
    d, s = request.getfixturevalue(mode)
    dx = s["parameters"]["dx"]
    rows = np.genfromtxt(os.path.join(d, "wall_force.csv"), delimiter=",",
                         names=True)
    files = output_files(d)
    assert len(files) == len(rows)
    x0 = None
    for f, r in zip(files, rows):
        data = load(f)
        wall, soil = data["arrays"]["wall"], data["arrays"]["soil"]
        mobile = wall.part == MOBILE
        face = wall.x[mobile].max() + 0.5 * dx
        x0 = face if x0 is None else x0
        assert float(data["solver_data"]["t"]) == pytest.approx(
            r["time_s"], rel=1e-5, abs=1e-9)
        assert abs(face - x0) == pytest.approx(r["wall_displacement_m"],
                                               rel=1e-4, abs=1e-7)
        col = soil.x0 < soil.x0.min() + 0.5 * dx
        order = np.argsort(soil.y[col])
        y, sxx = soil.y[col][order], -soil.s00[col][order]
        pn = np.trapezoid(np.r_[sxx[0], sxx, 0.0],
                          np.r_[0.0, y, y[-1] + 0.5 * dx])
        assert pn == pytest.approx(r["Pn_N_per_m"], rel=0.12), (f, pn)


#: Table 1's references (geosph.analysis.retaining_wall.limit_values; the summaries of
#: both CI-size runs hold the same)
def _table1(mode):
    from geosph.core.materials import DruckerPrager
    from geosph.analysis.retaining_wall import limit_values, reference_delta
    mat = DruckerPrager(E=26e6, nu=0.3, rho=2000, phi=23.1, psi=10.6, c=0)
    return limit_values(mat, 5.0, mode, reference_delta(mat, None))


def test_windows_exclude_the_neighbouring_references():
    """The assertions of the angle and force tests above, fed the
    neighbouring reference's value, fail: they tell the references apart."""
    act, pas = _table1("active"), _table1("passive")
    active_band_at_roscoe(act["roscoe_angle"], act)
    for wrong in (act["arthur_angle"], act["coulomb_angle"]):
        with pytest.raises(AssertionError):
            active_band_at_roscoe(wrong, act)
    active_force_near_coulomb(act["coulomb_Pn"], act)
    for wrong in (act["rankine_Pn"], act["at_rest_elastic_Pn"]):
        with pytest.raises(AssertionError):
            active_force_near_coulomb(wrong, act)
    passive_force_in_bracket(0.5 * (pas["lower_bound_Pn"] +
                                    pas["upper_bound_Pn"]), pas)
    for wrong in (pas["rankine_Pn"], pas["coulomb_Pn"]):
        with pytest.raises(AssertionError):
            passive_force_in_bracket(wrong, pas)
