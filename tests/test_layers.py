"""Several materials in one soil array: each particle carries its own
material's constants, the time step is the stiffest material's, two
identical materials give the one-material result (serially, with two
OpenMP threads and on two MPI ranks), and a two-layer elastic column
settles to each layer's own oedometric state.

The runs use the test application ``tests/layered_column.py`` (a column
in an oedometer, its layers from ``--material FILE``).
"""
import json
import os
import subprocess
import sys

import numpy as np
import pytest
from pysph.solver.utils import get_files, load

from geosph.core.geometry import (box_walls, rectangle, set_material,
                                  soil_array, wall_array)
from geosph.core.materials import DruckerPrager
from geosph.core.scheme import GeoScheme, MATERIAL_PROPS
from support import mpirun

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(HERE)
APP = os.path.join(HERE, "layered_column.py")

SOFT = DruckerPrager(E=26e6, nu=0.2, rho=2000.0, phi=30.0, psi=5.0, c=2e3)
STIFF = DruckerPrager(E=60e6, nu=0.25, rho=2100.0, phi=23.1, psi=10.6,
                      c=1e6)
FIELDS = ("x", "y", "u", "v", "rho", "s00", "s01", "s11", "s22",
          "eps_acc_p", "eps_vol")


# -- per-particle materials ---------------------------------------------------
def test_each_particle_carries_its_materials_constants():
    x, y = rectangle(0.0, 0.4, 0.0, 0.4, 0.1)
    index = (y < 0.2).astype(int)          # the lower half is stiff
    soil = soil_array("soil", x, y, (SOFT, STIFF), 0.1, index=index)
    assert list(soil.material) == list(index)
    for i, m in enumerate((SOFT, STIFF)):
        sel = index == i
        assert np.all(soil.rho[sel] == m.rho)
        assert np.all(soil.m[sel] == m.rho * 0.1 * 0.1)
        for p, attr in zip(MATERIAL_PROPS, ("K", "G", "alpha_phi", "k_c",
                                            "alpha_psi", "sound_speed")):
            assert np.all(soil.get(p)[sel] == getattr(m, attr)), p
    # the same from the layers and each particle's depth below the top
    from geosph.core.material_file import Layer, Layers
    layers = Layers([Layer("soft", SOFT, 0.2), Layer("stiff", STIFF)])
    again = soil_array("soil", x, y, layers, 0.1, depth=0.4 - y)
    for p in ("material", "m", "rho") + tuple(MATERIAL_PROPS):
        assert np.array_equal(again.get(p), soil.get(p)), p
    with pytest.raises(ValueError, match="material index 2 is invalid"):
        soil_array("soil", x, y, (SOFT, STIFF), 0.1, index=2)
    with pytest.raises(ValueError, match="2 materials and no index"):
        soil_array("soil", x, y, (SOFT, STIFF), 0.1)


def test_time_step_is_the_stiffest_materials():
    s = GeoScheme(["soil"], [], dx=0.1, materials=(SOFT, STIFF))
    assert s.timestep_material() == 1 and s.material is STIFF
    assert s.get_timestep() == STIFF.critical_dt(s.h, s.cfl)
    assert s.get_timestep() < SOFT.critical_dt(s.h, s.cfl)
    s.set_materials((STIFF, SOFT))
    assert s.timestep_material() == 0
    # one material: as before
    one = GeoScheme(["soil"], [], SOFT, dx=0.1)
    assert one.materials == (SOFT,) and one.timestep_material() == 0
    assert one.get_timestep() == SOFT.critical_dt(one.h, one.cfl)
    # cohesion in any layer assembles the artificial stress
    loose = DruckerPrager(E=26e6, nu=0.3, rho=2000.0, phi=30.0)
    assert not GeoScheme(["soil"], [], loose, dx=0.1) \
        .uses_artificial_stress()
    assert GeoScheme(["soil"], [], dx=0.1, materials=(loose, SOFT)) \
        .uses_artificial_stress()


def test_scheme_fills_and_checks_the_constants():
    """An array read back from an output file has only the index: the
    scheme writes its constants; particles made with other materials than
    the scheme's are refused; so is an index beyond the scheme's."""
    x, y = rectangle(0.0, 0.4, 0.0, 0.4, 0.1)
    index = (y < 0.2).astype(int)
    made = soil_array("soil", x, y, (SOFT, STIFF), 0.1, index=index)
    bare = soil_array("soil", x, y, (SOFT, STIFF), 0.1, index=index)
    for p in MATERIAL_PROPS:
        bare.get(p)[:] = 0.0
    s = GeoScheme(["soil"], [], dx=0.1, materials=(SOFT, STIFF))
    s.setup_properties([bare])
    for p in MATERIAL_PROPS:
        assert np.array_equal(bare.get(p), made.get(p)), p
    other = GeoScheme(["soil"], [], dx=0.1, materials=(SOFT, SOFT))
    with pytest.raises(ValueError, match="particle array 'soil': a particle "
                       "of material 1 has K = "):
        other.setup_properties([made])
    with pytest.raises(ValueError, match="particle array 'soil' has "
                       "particles of material 1; the scheme has 1 "
                       "material"):
        GeoScheme(["soil"], [], SOFT, dx=0.1).setup_properties(
            [soil_array("soil", x, y, (SOFT, STIFF), 0.1, index=index)])


def test_bonded_walls_get_a_material_and_no_refresh_of_it(monkeypatch):
    """A bonded wall's particles take the one material unless the scene
    gave them one (with several it must); under MPI the constants travel
    with the halo, so the
    start-of-step refresh of the ghost walls does not carry them."""
    import geosph.core.scheme
    x, y = rectangle(0.0, 0.4, 0.0, 0.4, 0.1)
    soil = soil_array("soil", x, y, SOFT, 0.1)
    wall = wall_array("wall", box_walls(0.4, 0.4, 0.1, 2), SOFT.rho, 0.1)
    s = GeoScheme(["soil"], ["wall"], SOFT, dx=0.1, rough_walls=["wall"],
                  bonded_walls=["wall"])
    s.setup_properties([soil, wall])
    assert np.all(wall.material == 0) and np.all(wall.K == SOFT.K)
    assert np.all(wall.cs == SOFT.sound_speed)
    # several materials: the scene says which is the wall's
    wall2 = wall_array("wall", box_walls(0.4, 0.4, 0.1, 2), SOFT.rho, 0.1)
    two = GeoScheme(["soil"], ["wall"], dx=0.1, rough_walls=["wall"],
                    bonded_walls=["wall"], materials=(SOFT, STIFF))
    with pytest.raises(ValueError, match="bonded wall 'wall' has no "
                       "material and the scheme has 2"):
        two.setup_properties([soil, wall2])
    set_material(wall2, (SOFT, STIFF), 1)
    two.setup_properties([soil, wall2])
    assert np.all(wall2.K == STIFF.K) and np.all(wall2.material == 1)
    monkeypatch.setattr(geosph.core.scheme, "_mpi_size", lambda: 2)
    s.get_equations()
    for props in s.ghost_step_props.values():
        assert not set(props) & set(MATERIAL_PROPS), props


# -- runs of the test application -------------------------------------------
def layer_text(name, m, thickness=None):
    lines = ["[[layer]]", "name = %r" % name]
    if thickness is not None:
        lines.append("thickness = %r" % thickness)
    lines += ["%s = %r" % (k, v) for k, v in (
        ("E", m.E), ("nu", m.nu), ("rho", m.rho), ("phi", m.phi),
        ("psi", m.psi), ("cohesion", m.c))]
    return "\n".join(lines) + "\n"


def run_app(out, extra, mpi=0, threads=1):
    cmd = [sys.executable, APP, "-d", str(out), "-q"] + list(extra)
    if mpi:
        cmd = mpirun(mpi) + cmd
    env = dict(os.environ, OMP_NUM_THREADS=str(threads))
    env["PYTHONPATH"] = os.pathsep.join([ROOT, HERE] + [
        p for p in env.get("PYTHONPATH", "").split(os.pathsep) if p])
    r = subprocess.run(cmd, capture_output=True, text=True, env=env,
                       timeout=900, cwd=ROOT)
    assert r.returncode == 0, r.stdout[-2000:] + r.stderr[-3000:]
    with open(os.path.join(str(out), "summary.json")) as f:
        return json.load(f)


def final_soil(out):
    pa = load(get_files(str(out), "layered_column")[-1])["arrays"]["soil"]
    order = np.lexsort((pa.y0, pa.x0))
    return {p: pa.get(p)[order] for p in FIELDS + ("material",)}


#: a cohesive-frictional soil that yields in the column's lower part (the
#: Drucker-Prager return, the artificial stress and the damping all act)
STEPS = ["--width", "0.5", "--height", "2", "--dx", "0.1",
         "--max-steps", "400"]


@pytest.mark.mpi
def test_two_identical_materials_give_the_one_material_result(tmp_path):
    """The column in two layers of the same material against one layer
    of it: serially the same to the last bit; with two OpenMP threads
    and on two MPI ranks (sums in other orders: round-off, as in
    tests/test_parallel.py) within 1e-10 of each field's largest value
    (measured: OpenMP the same to the last bit, two ranks 6e-13).  The
    soil has yielded and moved, so a wrong constant anywhere (a layer's
    K, its sound speed in the viscosity, damping or contact) shows far
    above that."""
    m = SOFT
    path = tmp_path / "two.toml"
    path.write_text(layer_text("upper", m, 1.0) + layer_text("lower", m))
    one = ["--E", repr(m.E), "--nu", repr(m.nu), "--rho", repr(m.rho),
           "--phi", repr(m.phi), "--psi", repr(m.psi), "--cohesion",
           repr(m.c)]
    run_app(tmp_path / "one", STEPS + one)
    ref = final_soil(tmp_path / "one")
    assert np.all(ref["material"] == 0)
    assert ref["eps_acc_p"].max() > 1e-4            # it yielded
    assert np.abs(ref["v"]).max() > 1e-3            # and moves
    for name, kw in (("serial", {}), ("openmp", dict(threads=2)),
                     ("mpi", dict(mpi=2))):
        extra = STEPS + ["--material", str(path)]
        if name == "openmp":
            extra.append("--openmp")
        summary = run_app(tmp_path / name, extra, **kw)
        got = final_soil(tmp_path / name)
        assert set(got["material"]) == {0, 1}, name
        assert summary["timestep_material"] == 0
        assert summary["ranks"] == (2 if name == "mpi" else 1)
        worst = max(np.abs(got[p] - ref[p]).max() / np.abs(ref[p]).max()
                    for p in FIELDS)
        print("%s: largest difference %.3g of a field's largest value"
              % (name, worst))
        for p in FIELDS:
            if name == "serial":
                assert np.array_equal(got[p], ref[p]), (name, p)
            else:
                scale = np.abs(ref[p]).max()
                assert np.abs(got[p] - ref[p]).max() <= 1e-10 * scale, \
                    (name, p)


def test_two_layer_elastic_column(tmp_path):
    """materials/two_layers.toml (a soft layer over a stiff one, both
    elastic) settles to the layered oedometer: vertical stress within 2 %
    of g sum(rho_i h_i), each layer's lateral ratio within 5 % of its own
    nu/(1 - nu) away from the interface (k0 0.429 above, 0.333 below:
    the two differ by 22 %, so a column of one material fails), the
    surface settlement within 5 % of the sum of the layers' oedometric
    settlements; the stiffer, lower layer sets the time step.

    dx = 0.05 m (50 rows a layer; measured: vertical stress 1.7 % off
    at the worst particle, lateral ratios 0.03 % and 0.001 %, settlement
    1.2 %).  The interface leaves a stress alternating from row to row
    (the collocated gradient's odd-even mode, which the momentum sum does
    not see), about 1 % of the local stress in the upper layer; at
    dx = 0.1 m it makes the worst particle 2.8 % off, 3.5 dx below the
    surface, where the stress is small (the one-material column at that
    dx: 1.0 %)."""
    s = run_app(tmp_path, ["--material", os.path.join(
        ROOT, "materials", "two_layers.toml"), "--width", "0.25",
        "--height", "5", "--dx", "0.05"])
    assert s["settling"]["settled"], s["settling"]
    assert s["timestep_material"] == 1
    c = s["checks"]
    upper, lower = c["layers"]
    assert upper["interior"] >= 200 and lower["interior"] >= 200
    for layer in (upper, lower):
        assert layer["vertical_stress"] < 0.02, layer
        assert layer["lateral_ratio_error"] < 0.05, layer
    assert abs(upper["lateral_ratio_ref"] - lower["lateral_ratio_ref"]) > \
        0.2 * lower["lateral_ratio_ref"]
    assert c["settlement_error"] < 0.05, c
    # the output says which layer each particle is, and the ParaView
    # export carries it
    from geosph.io.export import point_data
    soil = load(get_files(str(tmp_path), "layered_column")[-1])[
        "arrays"]["soil"]
    depth = 5.0 - soil.y0
    assert np.array_equal(soil.material, np.where(depth < 2.5, 0, 1))
    _, scalars, _, _ = point_data(soil)
    assert np.array_equal(scalars["material"], soil.material)


@pytest.mark.opencl
def test_two_materials_on_opencl_give_the_cython_result(tmp_path):
    """The column of two different materials (a yielding cohesive-
    frictional soil over a stiff elastic one), 200 steps, on PySPH's
    OpenCL backend (double precision) against Cython: the per-particle
    constants reach the device (geosph.core.gpu pushes what the scheme
    set) and the kernels read them; only the order of the sums differs
    (tolerances of tests/test_opencl.py)."""
    from geosph.core.errors import UserError
    from geosph.run.validate import gpu_backend
    try:
        gpu_backend(opencl=True)
    except UserError as e:
        pytest.skip(str(e))
    path = tmp_path / "two.toml"
    path.write_text(layer_text("upper", SOFT, 1.0) +
                    layer_text("lower", STIFF))
    extra = ["--width", "0.5", "--height", "2", "--dx", "0.1",
             "--max-steps", "200", "--material", str(path)]
    run_app(tmp_path / "cython", extra)
    run_app(tmp_path / "opencl", extra + ["--opencl"])
    ref, got = final_soil(tmp_path / "cython"), final_soil(tmp_path /
                                                           "opencl")
    assert np.array_equal(got["material"], ref["material"])
    assert set(ref["material"]) == {0, 1}
    assert ref["eps_acc_p"].max() > 1e-5              # the upper one yields
    scale = np.abs(ref["s11"]).max()
    for p in ("s00", "s11", "s22", "s01"):
        assert np.abs(got[p] - ref[p]).max() < 1e-9 * scale, p
    for p in ("x", "y"):
        assert np.abs(got[p] - ref[p]).max() < 1e-12, p
    for p in ("u", "v"):
        assert np.abs(got[p] - ref[p]).max() < 1e-10, p


# -- the staged scenes: retaining wall and fault ---------------------------
def _scene(name, out, extra):
    cmd = [sys.executable, "-m", "geosph.cli", "run", name, "-d",
           str(out)] + list(extra)
    env = dict(os.environ, OMP_NUM_THREADS="1")
    r = subprocess.run(cmd, capture_output=True, text=True, env=env,
                       timeout=900, cwd=ROOT)
    assert r.returncode == 0, r.stdout[-2000:] + r.stderr[-3000:]
    with open(os.path.join(str(out), "summary.json")) as f:
        return json.load(f), r.stdout


#: a short active wall from a K0 start (0.8 s of loading, 800 particles)
WALL = ["--dx", "0.25", "--k0-start", "--wall-displacement", "0.04",
        "--wall-velocity", "0.05", "--outputs", "2"]
TABLE1 = DruckerPrager(E=26e6, nu=0.3, rho=2000.0, phi=23.1, psi=10.6,
                       c=0.0)


def test_a_wall_of_two_identical_layers_is_the_one_material_wall(tmp_path):
    """The retaining wall with its backfill given as two layers of Table
    1's material (--material) gives the one-material run's wall force
    and band to the last bit: the layers reach every equation and the
    analysis (the time step, the K0 start, the wall's viscosity and
    contact) without changing a result."""
    path = tmp_path / "two.toml"
    path.write_text(layer_text("upper", TABLE1, 2.0) +
                    layer_text("lower", TABLE1))
    one, _ = _scene("retaining_wall", tmp_path / "one", WALL)
    two, said = _scene("retaining_wall", tmp_path / "two",
                       WALL + ["--material", str(path)])
    assert "material" in one["parameters"] and \
        "layers" not in one["parameters"]
    assert [l["name"] for l in two["parameters"]["layers"]] == [
        "upper", "lower"]
    assert two["references"]["band_angles_of_layer"] == "upper"
    for k in ("Pn_initial", "Pn_final", "Pv_final",
              "band_angle_surface_deg"):
        assert two["metrics"][k] == one["metrics"][k], k
    # layered Rankine and at-rest forces of two equal layers are those of
    # the one material
    for k in ("rankine_Pn", "at_rest_jaky_Pn", "at_rest_elastic_Pn",
              "at_rest_material_Pn", "arthur_angle"):
        assert two["references"][k] == pytest.approx(
            one["references"][k], rel=1e-4), k
    assert one["metrics"]["Pn_final"] > 0.5 * one["references"][
        "rankine_Pn"]


def test_layered_backfill_takes_each_layers_material(tmp_path):
    """The shipped two-layer backfill (loose sand over Table 1): every
    particle holds the material of its depth, the run says which layer
    sets the time step, the band is compared with the top layer's
    angles, and Rankine's force is the layered sum (2 m of sand, K_a =
    1/3, over 3 m of backfill, K_a = 0.4408), which differs from either
    soil's alone by more than 9 %."""
    path = os.path.join(ROOT, "materials", "layered_backfill.toml")
    s, said = _scene("retaining_wall", tmp_path / "run",
                     WALL + ["--material", path, "--openmp"])
    assert "time step set by layer backfill (the stiffest)" in said
    files = get_files(str(tmp_path / "run"), "retaining_wall")
    soil = load(files[0])["arrays"]["soil"]
    depth = 5.0 - soil.y0
    assert np.array_equal(soil.material, (depth > 2.0).astype(int))
    assert np.all(soil.rho[soil.material == 0] == 1800.0)
    ref = s["references"]
    assert ref["band_angles_of_layer"] == "loose sand"
    assert ref["arthur_angle"] == pytest.approx(45 + (30 + 2) / 4)
    g, h1, h2 = 9.81, 2.0, 3.0
    ka1 = (1 - np.sin(np.radians(30.0))) / (1 + np.sin(np.radians(30.0)))
    ka2 = (1 - np.sin(np.radians(23.1))) / (1 + np.sin(np.radians(23.1)))
    by_hand = (ka1 * 1800 * g * h1 ** 2 / 2 +
               ka2 * (1800 * g * h1 * h2 + 2000 * g * h2 ** 2 / 2))
    assert ref["rankine_Pn"] == pytest.approx(by_hand, rel=1e-3)
    for alone in (ka1 * 1800 * g * 25 / 2, ka2 * 2000 * g * 25 / 2):
        assert abs(alone / by_hand - 1) > 0.09
    assert "coulomb_Pn" not in ref      # a wedge of one soil
    assert s["metrics"]["Pn_final"] > 0.0


def test_fault_layer_of_sand_over_clay(tmp_path):
    """The fault scene's shipped sand over clay settles and slips: each
    particle holds its layer's material, the stiffer clay sets the time
    step, and the surface band is compared with the sand's angles."""
    path = os.path.join(ROOT, "materials", "sand_over_clay.toml")
    s, said = _scene("fault_propagation", tmp_path / "run",
                     ["--dx", "5", "--slip", "1", "--slip-velocity", "0.5",
                      "--material", path])
    assert "time step set by layer clay (the stiffest)" in said
    assert [l["name"] for l in s["params"]["layers"]] == ["sand",
                                                              "clay"]
    files = get_files(str(tmp_path / "run"), "fault_propagation")
    soil = load(files[-1])["arrays"]["soil"]
    depth = s["params"]["height"] - soil.y0
    assert np.array_equal(soil.material, (depth > 20.0).astype(int))
    sign = 1.0 if s["params"]["regime"] == "extension" else -1.0
    assert s["references"]["arthur_angle"] == pytest.approx(
        45 + sign * 0.25 * (30.0 + 0.0))
    # the figures draw the interface where its particles now are: the
    # clay's top row, 20 m below the surface (half a spacing under it)
    from geosph.analysis.fault.plots import _interfaces

    class Axes:
        lines = []

        def plot(self, x, y, *a, **k):
            self.lines.append((np.asarray(x), np.asarray(y)))
    ax = Axes()
    _interfaces(ax, soil, s["params"])
    (x, y), = ax.lines
    assert len(x) == int(round(s["params"]["length"] / 5.0))
    assert np.all(np.diff(x) > 0)
    assert np.all(np.abs(y - (40.0 - 20.0 - 2.5)) < 1.0)


def test_a_slope_of_two_identical_layers_is_the_one_material_slope(
        tmp_path):
    """The slope with its soil as two horizontal layers of its default
    material (depths from the crest) is the one-material slope, 300
    steps into its collapse, to round-off: the K0 start under the sloped
    surface weighs only the soil above each particle, the layered weight
    summed layer by layer (measured: 1e-16 of the start's stress, 7e-15
    of a field's largest value at the end; a particle under the wrong
    overburden would be off by its share of the weight, over 1e-2)."""
    m = DruckerPrager(E=26e6, nu=0.3, rho=2000.0, phi=20.0, psi=0.0, c=0.0)
    path = tmp_path / "two.toml"
    path.write_text(layer_text("upper", m, 1.0) + layer_text("lower", m))
    steps = ["--dx", "0.25", "--max-steps", "300"]
    _scene("slope_self_weight", tmp_path / "one", steps)
    _scene("slope_self_weight", tmp_path / "two",
           steps + ["--material", str(path)])
    one, two = (load(get_files(str(tmp_path / d), "slope_self_weight")[-1])[
        "arrays"]["soil"] for d in ("one", "two"))
    assert set(two.material) == {0, 1} and set(one.material) == {0}
    assert np.abs(one.ux).max() > 1e-5            # it moved
    for p in FIELDS:
        scale = np.abs(one.get(p)).max()
        assert np.abs(one.get(p) - two.get(p)).max() <= 1e-12 * scale, p


def test_layered_at_rest_stress_under_a_sloped_surface():
    """Under a surface ``s`` below the top of the layers, a particle bears
    only the layers between ``s`` and itself: by hand for a particle 1 m
    into the lower layer under a surface 1.5 m into the upper one."""
    from geosph.core.material_file import Layer, Layers
    layers = Layers([Layer("upper", SOFT, 2.0), Layer("lower", STIFF)])
    s00, s11, s22, s01 = layers.at_rest_stress(np.array([3.0]), k0="jaky",
                                               surface=np.array([1.5]))
    sv = -9.81 * (SOFT.rho * 0.5 + STIFF.rho * 1.0)
    assert s11[0] == pytest.approx(sv)
    assert s00[0] == pytest.approx(STIFF.k0_jaky * sv)
    # one layer: the local overburden alone
    one = Layers.single(SOFT).at_rest_stress(np.array([3.0]), k0="jaky",
                                             surface=np.array([1.5]))
    assert one[1][0] == pytest.approx(-9.81 * SOFT.rho * 1.5)


def test_layered_beam_period():
    """The composite beam: one layer, or two of one material, is the
    plate's own period; a plate of a stiff top half on a soft bottom half
    (E 4:1, same density) takes E'I about the transformed section's
    neutral axis (by hand: 1.825 times the soft plate's), and its period
    lies between the two plates' own."""
    from geosph.analysis.plate import beam_period, layered_beam_period
    L, t = 0.2, 0.02
    one = beam_period(L, t, 2e6, 0.3, 1000.0)
    assert layered_beam_period(L, [(t, 2e6, 0.3, 1000.0)]) == \
        pytest.approx(one, rel=1e-12)
    assert layered_beam_period(L, [(0.5 * t, 2e6, 0.3, 1000.0)] * 2) == \
        pytest.approx(one, rel=1e-12)
    # stiff top (E = 8 MPa) on a soft bottom (2 MPa): the neutral axis at
    # (4 t/4 + 1 3t/4) / 5 = 0.35 t from the top; E'I = E'_soft t^3 (4/96
    # + 4 0.1^2/2 + 1/96 + 0.4^2/2) = 0.1521 E'_soft t^3
    ep = 2e6 / (1 - 0.09)
    ei = ep * t ** 3 * (4.0 / 96 + 4 * 0.5 * 0.1 ** 2 + 1.0 / 96 +
                        0.5 * 0.4 ** 2)
    assert ei / (ep * t ** 3 / 12) == pytest.approx(1.825)
    by_hand = 1.0 / (1.875 ** 2 / (2 * np.pi * L ** 2) *
                     np.sqrt(ei / (1000.0 * t)))
    two = layered_beam_period(L, [(0.5 * t, 8e6, 0.3, 1000.0),
                                  (0.5 * t, 2e6, 0.3, 1000.0)])
    assert two == pytest.approx(by_hand, rel=1e-12)
    assert beam_period(L, t, 8e6, 0.3, 1000.0) < two < one


def test_a_plate_of_two_identical_layers_is_the_one_material_plate(
        tmp_path):
    """The clamped plate as two layers of its material across the
    thickness: the same tip history and period as the one-material plate
    (round-off: the layered weight is not involved, so to the last bit)."""
    m = DruckerPrager(E=2e6, nu=0.3975, rho=1000.0, phi=0.0, psi=0.0,
                      c=1e9)
    path = tmp_path / "two.toml"
    path.write_text(layer_text("top", m, 0.01) + layer_text("bottom", m))
    run = ["--length", "0.1", "--dx", "0.004", "--periods", "0.3"]
    one, _ = _scene("oscillating_plate", tmp_path / "one", run)
    two, _ = _scene("oscillating_plate", tmp_path / "two",
                    run + ["--material", str(path)])
    assert one["theory_period_s"] == two["theory_period_s"]
    assert (tmp_path / "one" / "tip.csv").read_text() == \
        (tmp_path / "two" / "tip.csv").read_text()
    assert abs(one["tip_amplitude_m"]) > 0.0
