"""The geostatic column scene end to end, through the geosph runner, and
the same short run serial, with OpenMP and on 2 MPI ranks."""
import glob
import json
import os
import subprocess
import sys

import numpy as np
import pytest
from pysph.solver.utils import load

from geosph.core.materials import DruckerPrager
from support import mpirun

GEOSPH = [sys.executable, "-m", "geosph.cli"]


def run(args, env=None, mpi=0, timeout=900):
    cmd = GEOSPH + ["run", "geostatic_column"] + args
    if mpi:
        cmd = mpirun(mpi) + cmd
    e = dict(os.environ)
    e.setdefault("OMP_NUM_THREADS", "1")
    e.update(env or {})
    return subprocess.run(cmd, capture_output=True, text=True, env=e,
                          timeout=timeout)


def test_column_matches_oedometer(settled):
    out, s = settled
    e = s["checks"]["relative_errors"]
    assert s["settling"]["settled"] is True
    assert e["vertical_stress"] < 0.02          # 2 % of rho g depth
    assert e["lateral_ratio"] < 0.05            # 5 % of nu / (1 - nu)
    # plane strain keeps sigma_zz: it carries the same elastic ratio
    lat = s["checks"]["lateral_ratio"]
    assert lat["szz_over_syy"] == pytest.approx(0.3 / 0.7, rel=0.05)
    assert e["settlement"] < 0.05               # 5 % of rho g H^2 / (2 M)
    # the settlement is the right size and sign, not just a small number
    assert s["checks"]["settlement"]["measured"] == pytest.approx(
        2000 * 9.81 * 25 / (2 * DruckerPrager(26e6, 0.3, 2000, c=1e6).M),
        rel=0.05)
    assert s["particles"]["soil"] == 500
    assert s["particle_steps_per_s"] > 0 and s["steps"] > 100
    assert os.path.exists(out / "geostatic_column.png")


def test_settling_ends_on_kinetic_energy(settled):
    out, s = settled
    st = s["settling"]
    # it stopped well before the time limit: the criterion, not tf, ended it
    assert st["settled"] and s["t_end"] < 0.5
    assert s["t_end"] == pytest.approx(st["settled_time_s"])
    # the criterion's record is the run's: the kinetic energy measured last
    # is that of the final output file (a ratio that only restated the
    # settled flag could not fail)
    final = load(sorted(glob.glob(str(out / "geostatic_column_*.hdf5")))[-1])
    soil = final["arrays"]["soil"]
    ke = 0.5 * np.sum(soil.m * (soil.u ** 2 + soil.v ** 2))
    assert ke == pytest.approx(st["ke_final"], rel=1e-9)
    assert ke < st["ke_ratio"] * st["ke_peak"]


def test_density_follows_the_volumetric_strain(settled):
    """Continuity integrated over the settling: rho = rho0 exp(-eps_vol)
    at every particle (the step's rho_{n+1} = rho_n (1 - dt tr d) and the
    accumulated eps_vol differ by the sum of (dt tr d)^2, measured
    6e-9 of rho), with eps_vol the compaction of the column (about
    rho g H / M = 2.8e-3 at the base)."""
    out, s = settled
    final = load(sorted(glob.glob(str(out / "geostatic_column_*.hdf5")))[-1])
    soil = final["arrays"]["soil"]
    np.testing.assert_allclose(soil.rho, 2000.0 * np.exp(-soil.eps_vol),
                               rtol=1e-7)
    M = DruckerPrager(26e6, 0.3, 2000, c=1e6).M
    assert soil.eps_vol.min() == pytest.approx(-2000 * 9.81 * 5.0 / M,
                                               rel=0.1)


def test_saved_state_is_reset_and_keeps_stress(settled):
    out, s = settled
    state = load(str(out / "settled_state.hdf5"))["arrays"]["soil"]
    final = load(sorted(glob.glob(str(out / "geostatic_column_*.hdf5")))[-1])
    final = final["arrays"]["soil"]
    for p in ("eps_acc_p", "eps_vol", "ux", "uy"):
        assert np.all(state.get(p) == 0.0)
    assert np.abs(final.uy).max() > 1e-3          # it had settled before
    assert np.array_equal(state.s11, final.s11)  # the stress is kept
    assert np.array_equal(state.y0, state.y)     # new reference positions
    with open(out / "settled_state.json") as f:
        meta = json.load(f)
    assert meta["material"]["E"] == 26e6 and meta["height"] == 5.0


def _final_soil(out):
    f = sorted(glob.glob(os.path.join(out, "geostatic_column_*.hdf5")))[-1]
    soil = load(f)["arrays"]["soil"]
    order = np.lexsort((soil.x0, soil.y0))     # particles reorder under MPI
    return {p: soil.get(p)[order] for p in
            ("x", "y", "u", "v", "s00", "s11", "s22", "s01", "rho")}


def test_serial_openmp_mpi_agree(tmp_path):
    """200 steps of the column: serial, 2 OpenMP threads, 2 MPI ranks.
    Only the order of floating-point sums differs, so the states agree to
    round-off: stresses to 1e-9 of the largest stress, positions to
    1e-12 m (the accumulated difference after 200 steps of cancellation,
    measured at ~1e-12 of the stress scale)."""
    args = ["--max-steps", "200", "-q", "--pfreq", "100"]
    outs = {}
    for name, extra, env, mpi in (
            ("serial", [], {}, 0),
            ("openmp", ["--openmp"], {"OMP_NUM_THREADS": "2"}, 0),
            ("mpi", [], {}, 2)):
        d = str(tmp_path / name)
        r = run(["-d", d] + args + extra, env=env, mpi=mpi)
        assert r.returncode == 0, (name, r.stderr[-3000:])
        outs[name] = _final_soil(d)
        # each run ran as asked (a flag ignored, or ranks that fell back to
        # serial, would match the serial run trivially)
        summary = json.load(open(os.path.join(d, "summary.json")))
        assert (summary["ranks"], summary["openmp"], summary["omp_threads"]) \
            == {"serial": (1, False, 1), "openmp": (1, True, 2),
                "mpi": (2, False, 1)}[name]
    ref = outs["serial"]
    scale = np.abs(ref["s11"]).max()
    assert scale > 1e4                  # the column is loaded by then
    for name in ("openmp", "mpi"):
        o = outs[name]
        assert len(o["x"]) == len(ref["x"]) == 500
        for p in ("s00", "s11", "s22", "s01"):
            assert np.abs(o[p] - ref[p]).max() < 1e-9 * scale, (name, p)
        for p in ("x", "y"):
            assert np.abs(o[p] - ref[p]).max() < 1e-12, (name, p)
        assert np.abs(o["v"] - ref["v"]).max() < 1e-10, name


def test_output_opens_in_paraview_xdmf(settled):
    """``pysph dump_xdmf`` writes an XDMF index that names the stress,
    strain and displacement fields of the output."""
    out, s = settled
    last = sorted(glob.glob(str(out / "geostatic_column_*.hdf5")))[-1]
    r = subprocess.run(["pysph", "dump_xdmf", os.path.basename(last)],
                       cwd=str(out), capture_output=True, text=True,
                       timeout=300)
    assert r.returncode == 0, r.stderr[-2000:]
    xdmf = open(last.replace(".hdf5", "_soil.xdmf")).read()
    for name in ("s00", "s01", "s11", "s22", "eps_acc_p", "eps_vol", "ux",
                 "uy"):
        assert 'Name="%s"' % name in xdmf


def test_saved_state_starts_a_loading_stage_at_rest(settled):
    """A loading stage built on the saved state (no damping) starts in
    equilibrium: the stress divergence balances gravity to within 1 % of g
    below the surface layer."""
    from pysph.tools.sph_evaluator import SPHEvaluator
    from geosph.core.scheme import GeoScheme
    from geosph.run.settle import load_state
    out, s = settled
    arrays, meta = load_state(str(out / "settled_state.hdf5"))
    mat = DruckerPrager(**meta["material"])
    scheme = GeoScheme(["soil"], ["wall"], mat, dx=meta["dx"])
    assert "VelocityDamping" not in [type(e).__name__ for g in
                                     scheme.get_equations()
                                     for e in g.equations]
    pas = [arrays["soil"], arrays["wall"]]
    scheme.setup_properties(pas)
    ev = SPHEvaluator(pas, scheme.get_equations(), dim=2,
                      kernel=scheme.kernel())
    ev.evaluate(t=0.0, dt=scheme.get_timestep())
    soil = arrays["soil"]
    below = soil.y < meta["height"] - 3 * meta["dx"]
    a = np.hypot(soil.au[below], soil.av[below])
    assert a.max() < 0.01 * 9.81


def test_cohesionless_column_rests_on_the_yield_cone(tmp_path):
    """Table 1's soil without cohesion cannot carry the elastic at-rest
    state (nu/(1-nu) = 0.429 lies outside its cone): the column yields
    under its own weight and rests with sigma_xx = sigma_zz on the cone,
    K = (sqrt(2/3) - alpha_phi)/(sqrt(2/3) + 2 alpha_phi) = 0.540 (the
    oedometric return, plane strain keeping sigma_zz); measured 0.5401.
    The check's references are that ratio and the settlement on the cone,
    not the elastic ones (which made a correct run report errors of 26 %
    and 9.4 %)."""
    out = tmp_path / "c0"
    r = run(["-d", str(out), "-q", "--cohesion", "0"])
    assert r.returncode == 0, r.stderr[-3000:]
    lat = json.load(open(out / "summary.json"))["checks"]["lateral_ratio"]
    mat = DruckerPrager(26e6, 0.3, 2000, phi=23.1, psi=10.6, c=0)
    a, q = mat.alpha_phi, np.sqrt(2.0 / 3.0)
    k = (q - a) / (q + 2 * a)
    assert k == pytest.approx(0.5403, abs=1e-4)
    assert lat["reference"] == pytest.approx(k, rel=1e-12)
    assert lat["reference_kind"] == "yield cone"
    assert lat["measured"] == pytest.approx(k, rel=0.01)
    assert lat["szz_over_syy"] == pytest.approx(k, rel=0.01)
    # the yielded column is softer: its settlement follows the cone's
    # oedometric tangent (7.46 mm; measured 7.67, 2.7 %), not the elastic
    # 7.01 mm
    st = json.load(open(out / "summary.json"))["checks"]["settlement"]
    assert st["reference"] == pytest.approx(
        mat.oedometric_settlement(5.0, st["row_depth"]), rel=1e-12)
    assert st["reference"] > 1.06 * 2000 * 9.81 * 25 / (2 * mat.M)
    assert st["measured"] == pytest.approx(st["reference"], rel=0.05)


def test_two_layer_column_from_a_material_file(tmp_path):
    """``--material materials/two_layers.toml`` (two elastic layers, 2.5 m
    each): vertical stress within 2 % of g sum(rho_i h_i), each layer's
    lateral ratio within 5 % of its own nu/(1-nu) away from the
    interface, surface settlement within 5 % of the layers' summed
    oedometric settlements; the run names the layer that sets the step."""
    here = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
    d = str(tmp_path / "layers")
    r = run(["-d", d, "--material", os.path.join(here, "materials",
                                                 "two_layers.toml"),
             "--dx", "0.05", "--width", "0.5"])
    assert r.returncode == 0, r.stderr[-2000:]
    assert "time step set by layer lower (the stiffest)" in r.stdout
    with open(os.path.join(d, "summary.json")) as f:
        s = json.load(f)
    layers = s["checks"]["layers"]
    assert [x["name"] for x in layers] == ["upper", "lower"]
    for x in layers:
        assert x["interior"] > 0
        assert x["vertical_stress"] < 0.02, x
        assert x["lateral_ratio_error"] < 0.05, x
    # the two layers' own ratios differ (nu 0.3 and 0.25): each is met
    assert abs(layers[0]["lateral_ratio_ref"] -
               layers[1]["lateral_ratio_ref"]) > 0.09
    assert s["checks"]["settlement_error"] < 0.05
    assert s["parameters"]["layers"]
