"""Strain softening: friction, dilation and cohesion fall linearly from
peak to residual with the accumulated plastic strain, the cone follows
them, the residual strain is regularised by the spacing, and a scene
with a softening layer softens in its shear band.
"""
import json
import math
import os
import subprocess
import sys

import numpy as np
import pytest
from pysph.base.kernels import WendlandQuintic
from pysph.solver.utils import get_files, load
from pysph.tools.sph_evaluator import SPHEvaluator

from geosph.core.equations import plane_strain_cone, softening_weight
from geosph.core.geometry import rectangle, soil_array
from geosph.core.material_file import Softening
from geosph.core.materials import DruckerPrager, plane_strain_alpha
from geosph.core.scheme import GeoScheme

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(HERE)

DENSE = DruckerPrager(E=50e6, nu=0.3, rho=2000.0, phi=40.0, psi=12.0, c=0.0)
SOFT = Softening(phi_residual=30.0, psi_residual=0.0, cohesion_residual=0.0,
                 strain_peak=0.002, strain_residual=0.02)


def test_the_law_is_linear_between_peak_and_residual():
    assert softening_weight(0.001, 0.002, 0.02) == 0.0
    assert softening_weight(0.011, 0.002, 0.02) == pytest.approx(0.5)
    assert softening_weight(0.5, 0.002, 0.02) == 1.0
    for a in (0.0, 12.0, 30.0, 40.0):
        assert plane_strain_cone(a) == pytest.approx(plane_strain_alpha(a),
                                                     rel=1e-14)


def test_residual_strain_is_regularised_by_the_spacing():
    """With a reference spacing the residual strain holds there and grows
    as the spacing shrinks (the band's strain does): at half the
    reference spacing the softening range is twice as long."""
    sp = Softening(30.0, 0.0, 0.0, 0.002, 0.02, reference_spacing=0.2)
    for dx, e1 in ((0.2, 0.02), (0.1, 0.038), (0.4, 0.011)):
        s = GeoScheme(["soil"], [], dx=dx)
        s.set_materials([DENSE], [sp])
        cols = s.softening_columns(np.array([0]), np.array([0.0]))
        assert cols["sp_e0"][0] == 0.002
        assert cols["sp_e1"][0] == pytest.approx(e1)
    # without one, the strains are the file's at every spacing
    s = GeoScheme(["soil"], [], dx=0.05)
    s.set_materials([DENSE], [SOFT])
    assert s.softening_columns(np.array([0]), np.array([0.0]))[
        "sp_e1"][0] == 0.02


def test_a_sheared_material_point_softens_to_the_residual_cone():
    """A block sheared at a uniform velocity gradient (the correction
    makes it exact at every particle), pass after pass: once plastic, each pass's stress lies on the cone of the
    strength its plastic strain has left, phi falls linearly with that
    strain from 40 to 30 degrees, and in the end the stress ratio
    ``||s|| / |I1|`` is the residual cone's alpha (0.2208), not the
    peak's (0.2682).  A second material in the block that does not soften
    keeps its constants to the last bit."""
    x, y = rectangle(0.0, 1.0, 0.0, 1.0, 0.1)
    index = (x > 0.5).astype(int)            # right half: no softening
    soil = soil_array("soil", x, y, (DENSE, DENSE), 0.1, index=index)
    soil.s00[:] = soil.s11[:] = soil.s22[:] = -100e3
    g = 0.5                                  # simple shear, 1/s
    soil.u[:] = g * soil.y
    s = GeoScheme(["soil"], [], dx=0.1, gravity=(0.0, 0.0))
    s.set_materials([DENSE, DENSE], [SOFT, None])
    s.setup_properties([soil])
    ev = SPHEvaluator([soil], s.get_equations(), dim=2,
                      kernel=WendlandQuintic(dim=2))
    hard = index == 1
    before = {p: soil.get(p)[hard].copy() for p in ("alpha_phi", "k_c",
                                                     "alpha_psi")}
    dt = 3e-4
    seen = []
    for _ in range(500):
        eps = soil.eps_acc_p.copy()
        ev.evaluate(t=0.0, dt=dt)
        soft = ~hard
        # the strength of this pass: that of the strain at its start
        phi = 40.0 - 10.0 * np.clip((eps[soft] - 0.002) / 0.018, 0.0, 1.0)
        np.testing.assert_allclose(soil.phi[soft], phi, rtol=1e-12)
        np.testing.assert_allclose(soil.alpha_phi[soft],
                                   [plane_strain_alpha(a) for a in phi],
                                   rtol=1e-12)
        sig = np.c_[soil.s00, soil.s11, soil.s22, soil.s01][soft]
        i1 = sig[:, :3].sum(axis=1)
        dev = sig[:, :3] - i1[:, None] / 3.0
        norm = np.sqrt((dev ** 2).sum(axis=1) + 2.0 * sig[:, 3] ** 2)
        f = norm + soil.alpha_phi[soft] * i1 - soil.k_c[soft]
        assert np.all(f <= 1e-9 * np.abs(i1))
        seen.append((eps[soft].mean(), (norm / np.abs(i1)).mean(),
                     (f / np.abs(i1)).max()))
    eps_end, ratio_end, _ = seen[-1]
    assert eps_end > 0.03                      # past the residual strain
    assert ratio_end == pytest.approx(plane_strain_alpha(30.0), rel=1e-6)
    assert abs(ratio_end - plane_strain_alpha(40.0)) > 0.04
    # on the cone (F = 0) through the softening, not inside it
    plastic = [r for r in seen if 0.003 < r[0] < 0.019]
    assert plastic and all(abs(r[2]) < 1e-9 for r in plastic)
    for p, v in before.items():
        assert np.array_equal(soil.get(p)[hard], v), p


def test_a_softening_backfill_softens_in_its_band(tmp_path):
    """The retaining wall with the shipped dense sand that softens: the
    output files carry each particle's friction and dilation angles,
    which stay at their peak away from the band and fall to the residual
    in it; softened, the backfill pushes harder on the wall than the same
    sand at its peak strength does at the same wall movement (measured
    at 0.1 m: 67.9 against 44.9 kN/m), and less than Rankine's active
    force of the residual friction angle (81.7 kN/m), which only a band
    softened throughout would reach."""
    path = os.path.join(ROOT, "materials", "dense_sand_softening.toml")
    with open(path, "rb") as f:
        import tomllib
        layer = tomllib.load(f)["layer"][0]
    run = ["--dx", "0.25", "--k0-start", "--wall-displacement", "0.1",
           "--wall-velocity", "0.05", "--outputs", "2"]
    plain = tmp_path / "plain.toml"
    plain.write_text("".join(
        "%s = %r\n" % (k, v) if k != "name" else "[[layer]]\nname = %r\n" % v
        for k, v in layer.items() if k != "softening"))
    env = dict(os.environ, OMP_NUM_THREADS="1")
    summaries = {}
    for name, material in (("soft", path), ("peak", str(plain))):
        out = tmp_path / name
        r = subprocess.run([sys.executable, "-m", "geosph.cli", "run",
                            "retaining_wall", "-q", "-d", str(out),
                            "--material", material] + run,
                           capture_output=True, text=True, env=env,
                           timeout=900, cwd=ROOT)
        assert r.returncode == 0, r.stdout[-2000:] + r.stderr[-3000:]
        with open(out / "summary.json") as f:
            summaries[name] = json.load(f)
    soil = load(get_files(str(tmp_path / "soft"),
                          "retaining_wall")[-1])["arrays"]["soil"]
    sp = layer["softening"]
    assert soil.phi.max() == pytest.approx(layer["phi"])
    assert soil.phi.min() == pytest.approx(sp["phi_residual"])
    # most of the backfill is outside the band: at its peak
    assert np.median(soil.phi) == pytest.approx(layer["phi"])
    assert np.all(soil.psi[soil.phi == layer["phi"]] == layer["psi"])
    soft = summaries["soft"]["metrics"]["Pn_final"]
    peak = summaries["peak"]["metrics"]["Pn_final"]
    s = math.sin(math.radians(sp["phi_residual"]))
    residual_rankine = (1 - s) / (1 + s) * 0.5 * layer["rho"] * 9.81 * 25.0
    assert 1.2 * peak < soft < residual_rankine


def _layer(n_x=40, n_y=20, dx=1.0):
    """A synthetic fault layer (no run): a lattice ``n_x`` by ``n_y`` at
    spacing ``dx``, at rest (start positions = positions), at peak
    strength and unstrained."""
    from pysph.base.utils import get_particle_array
    xs, ys = np.meshgrid((np.arange(n_x) + 0.5) * dx,
                         (np.arange(n_y) + 0.5) * dx)
    x, y = xs.ravel(), ys.ravel()
    zeros = np.zeros_like(x)
    soil = get_particle_array(name="soil", x=x, y=y, x0=x.copy(),
                              y0=y.copy(), eps_acc_p=zeros.copy(),
                              phi=zeros + 40.0, s00=zeros - 1e5,
                              s11=zeros - 2e5, s01=zeros.copy())
    params = dict(dx=dx, height=n_y * dx, length=n_x * dx, hdx=1.5,
                  regime="extension", dip=60.0, x_tip=0.75 * n_x * dx,
                  material=dict(phi=40.0))
    return soil, params


def _kinked_band(soil, params, lower_deg, upper_deg, kink):
    """A band one particle wide from the tip, at ``lower_deg`` from the
    horizontal below the height ``kink`` and at ``upper_deg`` above it
    (leaning back over the foot wall, as a normal fault's does)."""
    dx = params["dx"]
    y = soil.y
    xk = params["x_tip"] - kink / math.tan(math.radians(lower_deg))
    centre = np.where(y < kink,
                      params["x_tip"] - y / math.tan(math.radians(
                          lower_deg)),
                      xk - (y - kink) / math.tan(math.radians(upper_deg)))
    return np.abs(soil.x - centre) < 0.5 * dx + 1e-9


def test_softening_diagnosis_reads_strength_and_link_along_the_band():
    """On a synthetic band whose lower half has softened to the residual
    and whose upper half has not reached the peak strain, the strength
    per slice says so; the particles that joined the band since the
    previous output (its upper half) are read at that output, whatever
    order the files hold them in."""
    from geosph.analysis.fault.softening import (band_strength,
                                                 linking_segment,
                                                 residual_strain)
    assert residual_strain(dict(strain_peak=0.005, strain_residual=0.05,
                                reference_spacing=1.0), 2.5) == \
        pytest.approx(0.023)
    assert residual_strain(dict(strain_peak=0.005, strain_residual=0.05),
                           2.5) == 0.05
    soil, params = _layer()
    band = _kinked_band(soil, params, 60.0, 60.0, kink=10.0)
    low = band & (soil.y0 < 10.0)
    soil.eps_acc_p[low] = 0.03
    soil.phi[low] = 30.0
    soil.eps_acc_p[band & ~low] = 0.002
    rows = band_strength(soil, band, params, 0.005, 0.023, parts=2)
    assert [r["n"] for r in rows] == [low.sum(), (band & ~low).sum()]
    assert rows[0]["phi_median"] == 30.0 and rows[1]["phi_median"] == 40.0
    assert rows[0]["at_residual"] == 1.0 and rows[0]["past_peak"] == 1.0
    assert rows[1]["past_peak"] == 0.0
    # the next output: the band reaches the top, its upper half strained
    # on; the file holds the particles in reverse order
    later = soil.extract_particles(np.arange(len(soil.x))[::-1])
    band_later = band[::-1]
    later.eps_acc_p[band_later] += 0.01
    link = linking_segment(soil, low, later, band_later, params, 0.005,
                           0.023, parts=2)
    assert link[0]["n"] == 0
    assert link[1]["n"] == (band & ~low).sum()
    # read one output earlier: below the peak strain, at peak strength
    assert link[1]["eps_median"] == pytest.approx(0.002)
    assert link[1]["past_peak"] == 0.0 and link[1]["phi_median"] == 40.0


def test_band_angle_by_depth_sees_a_band_steepen_upwards():
    """A synthetic band at 50 deg near the tip and 75 deg near the
    surface: the two windows' angles are those, within a few degrees,
    and not the other way round."""
    from geosph.analysis.fault.softening import band_angles_by_depth
    soil, params = _layer(n_x=80, n_y=40)
    band = _kinked_band(soil, params, 50.0, 75.0, kink=20.0)
    inc = np.where(band, 1.0, 0.0)
    theta = band_angles_by_depth(soil, inc, band, params)
    assert theta["tip"] == pytest.approx(50.0, abs=3.0)
    assert theta["surface"] == pytest.approx(75.0, abs=3.0)


def test_held_slip_skips_a_band_that_touches_the_surface_and_leaves():
    """A band that reaches the top at 1.4 m, leaves at 1.6 m and holds
    from 1.7 m on is held from 1.7 m; one that leaves at the last output
    is not held at all."""
    from geosph.analysis.fault.softening import held_from
    slips = [1.2, 1.3, 1.4, 1.5, 1.6, 1.7, 1.8]
    assert held_from(slips, [0, 0, 1, 1, 0, 1, 1]) == 1.7
    assert held_from(slips, [0, 1, 1, 1, 1, 1, 1]) == 1.3
    assert held_from(slips, [0, 1, 1, 1, 1, 1, 0]) is None
