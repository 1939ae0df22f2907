"""The SPH equations on small particle sets, evaluated with PySPH's
SPHEvaluator through the scheme's own groups (so what is tested is what a
run assembles: two groups, DWIJ recomputed in each)."""
import numpy as np
import pytest
from pysph.tools.sph_evaluator import SPHEvaluator

from geosph.core.geometry import (box_walls, rectangle, soil_array,
                                  wall_array, wall_layers_needed)
from geosph.core.materials import DruckerPrager
from geosph.core.scheme import GeoScheme

G = 9.81
MAT = DruckerPrager(E=26e6, nu=0.3, rho=2000, phi=23.1, psi=10.6, c=0)


def evaluate(scheme, arrays, dt=0.0):
    scheme.setup_properties(arrays)
    ev = SPHEvaluator(arrays, scheme.get_equations(), dim=2,
                      kernel=scheme.kernel())
    ev.evaluate(t=0.0, dt=dt)
    return arrays


def free_block(dx=0.1, n=10, material=MAT):
    x, y = rectangle(0, n * dx, 0, n * dx, dx)
    return soil_array("soil", x, y, material, dx)


@pytest.mark.parametrize("correction", [True, False])
def test_kernel_correction_makes_linear_gradient_exact(correction):
    """A linear velocity field on a block with free surfaces on all sides:
    with the Bonet-Lok correction every particle, surface included, gets
    the exact gradient; without it the surface particles do not."""
    A = np.array([[0.3, -0.2], [0.5, 0.1]])
    soil = free_block()
    soil.u[:] = A[0, 0] * soil.x + A[0, 1] * soil.y
    soil.v[:] = A[1, 0] * soil.x + A[1, 1] * soil.y
    s = GeoScheme(["soil"], [], MAT, dx=0.1, kernel_correction=correction)
    evaluate(s, [soil])
    l = np.c_[soil.v00, soil.v01, soil.v10, soil.v11]
    err = np.abs(l - A.ravel()).max(axis=1)
    edge = ((soil.x < 0.3) | (soil.x > 0.7) | (soil.y < 0.3) |
            (soil.y > 0.7))
    if correction:
        assert err.max() < 1e-10
        # continuity in the same pass uses it: -rho tr(l)
        assert np.allclose(soil.arho, -soil.rho * np.trace(A), rtol=1e-10)
    else:
        assert err[edge].max() > 0.1          # truncated support at the surface
        assert err[~edge].max() < 1e-2        # full support in the interior


def zigzag_row(eps, dx=0.1, n=9):
    """One row of particles, every other one lifted by ``eps dx``, with a
    random vertical velocity of 1 mm/s; returns ``max |l| dx / 1 mm/s`` and
    the correction matrices."""
    i = np.arange(float(n))
    soil = soil_array("soil", i * dx, eps * dx * (-1.0) ** i, MAT, dx)
    soil.v[:] = 1e-3 * np.random.default_rng(1).standard_normal(n)
    evaluate(GeoScheme(["soil"], [], MAT, dx=dx), [soil])
    l = np.c_[soil.v00, soil.v01, soil.v10, soil.v11]
    L = np.c_[soil.bl00, soil.bl01, soil.bl10, soil.bl11].reshape(-1, 2, 2)
    return np.abs(l).max() * dx / 1e-3, L


@pytest.mark.parametrize("eps", [0.005, 0.02, 0.05])
def test_correction_is_not_applied_where_neighbours_lie_on_a_line(eps):
    """A row lifted by 0.5-5 % of dx has det M well above 1e-6 but a
    condition number of 150-15,000: inverted, M multiplied the velocity
    noise across the row into rates of 19-190 (mm/s)/dx (measured with
    the absolute cut-off alone); left uncorrected they stay those of the
    plain sum, about 0.3."""
    rate, L = zigzag_row(eps)
    assert rate < 1.0, rate
    assert np.allclose(L, np.eye(2))


def test_correction_still_acts_on_a_moderately_anisotropic_row():
    """Lifted by 15 % of dx the row's M has condition numbers 14-53: it is
    still inverted (the correction acts, L far from the identity)."""
    rate, L = zigzag_row(0.15)
    assert np.all(L[:, 1, 1] > 10.0), L[:, 1, 1]


def column(width=1.0, height=2.0, dx=0.1, k0=0.6):
    """A resting column with a lithostatic stress field, in a box (K0 = 0.6
    lies inside the Table 1 cone, so the stress update leaves it alone)."""
    x, y = rectangle(0, width, 0, height, dx)
    sv = -MAT.rho * G * (height - y)
    soil = soil_array("soil", x, y, MAT, dx, stress=(k0 * sv, sv, k0 * sv, 0.0))
    parts = box_walls(width, height, dx, wall_layers_needed(1.5))
    wall = wall_array("wall", parts, MAT.rho, dx)
    return soil, wall


def test_wall_stress_continues_lithostatic_gradient():
    height = 2.0
    soil, wall = column(height=height)
    s = GeoScheme(["soil"], ["wall"], MAT, dx=0.1)
    evaluate(s, [soil, wall])
    reached = wall.wsum > 1e-12   # soil within the kernel support
    assert reached.sum() > 0.7 * len(wall.x)   # all but the far corners
    expect = -MAT.rho * G * (height - wall.y[reached])
    err = np.abs(wall.s11[reached] - expect).max() / (MAT.rho * G * height)
    assert err < 1e-10
    # walls out of reach of any soil carry no stress
    assert np.all(wall.s11[~reached] == 0.0)
    # the hydrostatic term enters every normal component: sigma_xx and
    # sigma_zz of a wall are its sigma_yy plus the kernel average of the
    # soil's (K0 - 1) sigma_v (without the term on them they would be
    # K0 times that average, off by up to rho g 2h)
    k, h = s.kernel(), s.h
    avg = np.empty(reached.sum())
    for n, i in enumerate(np.flatnonzero(reached)):
        dxw, dyw = wall.x[i] - soil.x, wall.y[i] - soil.y
        w = np.array([k.kernel([a, b, 0.0], np.hypot(a, b), h)
                      for a, b in zip(dxw, dyw)])
        avg[n] = (soil.s00 - soil.s11) @ w / w.sum()
    for comp in (wall.s00, wall.s22):
        assert np.abs(comp[reached] - wall.s11[reached] - avg).max() < \
            1e-9 * MAT.rho * G * height


def test_lithostatic_column_is_in_equilibrium():
    """Stress divergence balances gravity (gravity counted once): the
    resting column has no acceleration below the surface layer."""
    height = 2.0
    soil, wall = column(height=height)
    s = GeoScheme(["soil"], ["wall"], MAT, dx=0.1)
    evaluate(s, [soil, wall])
    deep = soil.y < height - 0.3
    # The plain symmetric sum misses the gradient of a linear field on a
    # lattice by ~0.3 % (sum V x dW = -0.997 for this kernel at h = 1.5 dx),
    # hence 0.5 % of g.  Adami's hydrostatic correction is isotropic, so
    # next to a corner the extrapolated sigma_xx of the base is off by
    # (1 - K0) rho g dy: a few percent of g there.
    corner = (soil.y < 0.3) & ((soil.x < 0.3) | (soil.x > 0.7))
    assert np.abs(soil.av[deep]).max() < 5e-3 * G
    assert np.abs(soil.au[deep & ~corner]).max() < 5e-3 * G
    assert np.abs(soil.au[corner]).max() < 0.05 * G
    # without stress, soil out of the walls' reach falls at exactly g
    soil2, wall2 = column(height=height, k0=0.0)
    soil2.s00[:] = soil2.s11[:] = soil2.s22[:] = 0.0
    evaluate(GeoScheme(["soil"], ["wall"], MAT, dx=0.1), [soil2, wall2])
    free = (soil2.y > 0.3) & (soil2.x > 0.3) & (soil2.x < 0.7)
    assert np.allclose(soil2.av[free], -G, rtol=1e-12)
    assert np.allclose(soil2.au[free], 0.0, atol=1e-12)


def test_wall_contact_leaves_the_lattice_at_rest_alone():
    """The resting column in its box: every soil particle is a lattice
    spacing or more from every wall particle, beyond the contact's range
    (CONTACT_DISTANCE dx), so the step is bitwise that without the term."""
    from geosph.core.scheme import CONTACT_DISTANCE
    out = []
    for r in (CONTACT_DISTANCE, 0.0):
        soil, wall = column()
        evaluate(GeoScheme(["soil"], ["wall"], MAT, dx=0.1,
                           contact_distance=r), [soil, wall])
        out.append((soil.au.copy(), soil.av.copy()))
    assert np.array_equal(out[0][0], out[1][0])
    assert np.array_equal(out[0][1], out[1][1])


@pytest.mark.parametrize("depth", [0.3, 0.5, 0.7, 0.9])
def test_wall_contact_pushes_soil_out_of_the_wall(depth):
    """A soil particle ``depth`` dx from a wall particle (directly above
    it, in a floor of one row) is pushed up by Monaghan's force
    ``D [(r0/r)^12 - (r0/r)^4] / r``, ``D`` giving the stiffness
    ``c^2 / dx^2`` at ``r0 = CONTACT_DISTANCE dx`` (0.6); the pair force
    is equal and
    opposite (the wall, as destination, feels its reaction)."""
    from pysph.sph.equation import Group
    from geosph.core.equations import WallContact
    dx = 0.1
    s = GeoScheme(["soil"], ["wall"], MAT, dx=dx)
    soil = soil_array("soil", [0.0], [depth * dx], MAT, dx)
    wall = wall_array("wall", {"base": (np.arange(-3, 4) * dx,
                                        np.zeros(7))}, MAT.rho, dx)
    for pa in (soil, wall):
        for p in ("au", "av", "aw"):
            if p not in pa.properties:
                pa.add_property(p)
    r0, D = s.contact_range(), s.contact_strength()
    from geosph.core.scheme import CONTACT_DISTANCE
    assert r0 == pytest.approx(CONTACT_DISTANCE * dx)
    assert 8.0 * D / r0 ** 2 == pytest.approx(MAT.sound_speed ** 2 / dx ** 2)
    eqs = [Group(equations=[
        WallContact(dest="soil", sources=["wall"], r0=r0, D=D),
        WallContact(dest="wall", sources=["soil"], r0=r0, D=D)],
        name="contact")]
    ev = SPHEvaluator([soil, wall], eqs, dim=2, kernel=s.kernel())
    ev.evaluate(t=0.0, dt=0.0)
    r = depth * dx
    # only the wall particle below is in range (the next is at >= dx)
    q = r0 / r
    expect = D * (q ** 12 - q ** 4) / r if r < r0 else 0.0
    assert soil.av[0] == pytest.approx(expect, rel=1e-12)
    assert soil.au[0] == pytest.approx(0.0, abs=1e-12 * (1 + abs(expect)))
    if r < r0:
        assert soil.av[0] > 0.0
    fw = np.array([np.sum(wall.m * wall.au), np.sum(wall.m * wall.av)])
    fs = np.array([soil.m[0] * soil.au[0], soil.m[0] * soil.av[0]])
    assert np.allclose(fw, -fs, rtol=1e-12, atol=1e-12)


def test_rough_wall_shows_prescribed_velocity_free_slip_the_soil_tangent():
    soil, wall = column()
    soil.v[:] = -0.3        # soil sliding down
    soil.u[:] = 0.2         # and pushing to the right
    parts = box_walls(1.0, 2.0, 0.1, 3)
    wall = wall_array("wall", parts, MAT.rho, 0.1,
                      contact={"left": "free", "right": "free"},
                      velocity={"base": (0.05, 0.0)})
    evaluate(GeoScheme(["soil"], ["wall"], MAT, dx=0.1), [soil, wall])
    side = (wall.mu == 0) & (wall.wsumv > 1e-12)
    base = wall.mu < 0
    assert side.sum() >= 20 and base.sum() >= 20   # the checks see walls
    # free slip: tangential (v) from the soil, normal (u) from the wall (0)
    assert np.allclose(wall.v[side], -0.3) and np.allclose(wall.u[side], 0.0)
    # rough: the prescribed velocity
    assert np.allclose(wall.u[base], 0.05) and np.allclose(wall.v[base], 0.0)


def test_momentum_artificial_viscosity_only_on_approach():
    dx = 0.1
    x = np.array([0.0, dx])
    y = np.zeros(2)
    soil = soil_array("soil", x, y, MAT, dx)
    soil.u[:] = [0.1, -0.1]   # approaching
    s = GeoScheme(["soil"], [], MAT, dx=dx, kernel_correction=False)
    evaluate(s, [soil])
    a_app = soil.au.copy()
    assert a_app[0] < 0 < a_app[1]          # viscosity pushes them apart
    assert a_app[0] == pytest.approx(-a_app[1])   # momentum conserved
    soil.u[:] = [-0.1, 0.1]   # separating: no viscous force
    evaluate(s, [soil])
    assert np.allclose(soil.au, 0.0)


@pytest.mark.parametrize("speed", [0.1, 10.0])
def test_artificial_viscosity_has_the_size_of_eqs_36_37(speed):
    """The viscous acceleration of an approaching pair is m Pi dW/dx with
    Pi = (alpha c phi - beta phi^2)/rho_bar, phi = h v.x/(r^2 + eta^2),
    alpha = 0.2, beta = 0.4, eta = 0.01 h, c the material sound speed
    (theory page, eq. 36).  At 0.1 m/s the alpha term is 99.5 % of it, at 10 m/s
    the beta term is 37 %: a wrong constant in either shows."""
    dx = 0.1
    soil = soil_array("soil", np.array([0.0, dx]), np.zeros(2), MAT, dx)
    soil.u[:] = [speed, -speed]
    s = GeoScheme(["soil"], [], MAT, dx=dx, kernel_correction=False,
                  gravity=(0.0, 0.0))
    evaluate(s, [soil])
    h, c = s.h, MAT.sound_speed
    vx = (2 * speed) * (-dx)                 # v_ij . x_ij for particle 0
    phi = h * vx / (dx ** 2 + (0.01 * h) ** 2)
    pi = (0.2 * c * phi - 0.4 * phi ** 2) / MAT.rho
    dw = np.zeros(3)
    s.kernel().gradient(np.array([-dx, 0.0, 0.0]), dx, h, dw)
    m = MAT.rho * dx * dx
    assert soil.au[0] == pytest.approx(m * pi * dw[0], rel=1e-10)
    assert soil.au[1] == pytest.approx(-soil.au[0], rel=1e-12)
    share = 0.4 * phi ** 2 / abs(0.2 * c * phi - 0.4 * phi ** 2)
    assert (share < 0.01) if speed < 1 else (share > 0.3)


def names(scheme):
    return [type(e).__name__ for g in scheme.get_equations()
            for e in g.equations]


def test_scheme_assembles_only_what_is_needed():
    cohesive = DruckerPrager(E=26e6, nu=0.3, rho=2000, phi=30, psi=0, c=1e5)
    base = names(GeoScheme(["soil"], ["wall"], MAT, dx=0.1))
    assert "PengArtificialStress" not in base          # c = 0: no tension
    assert "VelocityDamping" not in base               # loading stage
    def correcting(scheme):
        return [e.correct for g in scheme.get_equations()
                for e in g.equations if type(e).__name__ == "VelocityGradient"]
    assert correcting(GeoScheme(["soil"], ["wall"], MAT, dx=0.1)) == [True]
    assert "PengArtificialStress" in names(
        GeoScheme(["soil"], ["wall"], cohesive, dx=0.1))
    assert "VelocityDamping" in names(
        GeoScheme(["soil"], ["wall"], MAT, dx=0.1, damping=0.1))
    off = GeoScheme(["soil"], ["wall"], MAT, dx=0.1, kernel_correction=False)
    assert correcting(off) == [False]
    # the wall contact with walls only, after the stress terms
    assert "MaterialWallContact" in base
    assert "MaterialWallContact" not in names(
        GeoScheme(["soil"], [], MAT, dx=0.1))
    # one process: kinematics, walls only, momentum (MPI: test_parallel)
    groups = GeoScheme(["soil"], ["wall"], MAT, dx=0.1).get_equations()
    assert [g.real for g in groups] == [False, False, True]
    assert {e.dest for e in groups[1].equations} == {"wall"}


def test_artificial_stress_and_hourglass_options_reach_the_equations():
    """``--artificial-stress EPS`` sets the term's epsilon (0 leaves it
    out of a cohesive soil's scheme); ``--hourglass XI`` sets the
    viscosity's xi (0 leaves it out of a scheme with bonded walls)."""
    import argparse
    cohesive = DruckerPrager(E=26e6, nu=0.3, rho=2000, phi=30, psi=0, c=1e5)

    def scheme(argv, **kw):
        s = GeoScheme(["soil"], ["wall"], cohesive, dx=0.1, **kw)
        p = argparse.ArgumentParser()
        s.add_user_options(p)
        s.consume_user_options(p.parse_args(argv))
        return s

    def eps(s):
        return [e.eps for g in s.get_equations() for e in g.equations
                if type(e).__name__ == "PengArtificialStress"]

    assert eps(scheme([])) == [0.2]
    assert eps(scheme(["--artificial-stress", "0.5"])) == [0.5]
    assert eps(scheme(["--artificial-stress", "0"])) == []
    bonded = dict(rough_walls=["wall"], bonded_walls=["wall"])
    assert "HourglassViscosity" in names(scheme([], **bonded))
    assert "HourglassViscosity" not in names(scheme(["--hourglass", "0"],
                                                    **bonded))
    assert scheme(["--hourglass", "0.2"], **bonded).hourglass_xi() == 0.2


def test_generated_code_does_not_depend_on_earlier_groups():
    """The scheme names its groups, so the code PySPH generates for it is
    the same whatever the process built before (PySPH numbers an unnamed
    group from a counter of the process, and the number is in the code):
    one compiled module serves every order in which the tests run."""
    from pysph.sph.acceleration_eval import AccelerationEval
    from pysph.sph.acceleration_eval_cython_helper import \
        AccelerationEvalCythonHelper
    from pysph.sph.equation import Group

    def code():
        soil = free_block()
        wall = wall_array("wall", {"base": rectangle(0, 1.0, -0.3, 0.0,
                                                     0.1)}, MAT.rho, 0.1)
        s = GeoScheme(["soil"], ["wall"], MAT, dx=0.1)
        s.setup_properties([soil, wall])
        groups = s.get_equations()
        ae = AccelerationEval([soil, wall], groups, s.kernel())
        return [g.name for g in groups], \
            AccelerationEvalCythonHelper(ae).get_code()

    names, first = code()
    assert names == ["kinematics", "wall_stress", "momentum"]
    Group(equations=[])                 # what an unnamed group would use up
    assert code()[1] == first


def test_damping_term():
    soil = free_block()
    soil.u[:] = 0.2
    s = GeoScheme(["soil"], [], MAT, dx=0.1, damping=0.1,
                  gravity=(0.0, 0.0))
    evaluate(s, [soil])
    zeta = 0.1 * MAT.sound_speed / s.h
    assert np.allclose(soil.au, -zeta * 0.2)


def test_artificial_stress_repels_under_tension():
    cohesive = DruckerPrager(E=26e6, nu=0.3, rho=2000, phi=30, psi=0, c=1e6)
    dx = 0.1
    soil = soil_array("soil", np.array([0.0, dx]), np.zeros(2), cohesive, dx,
                      stress=(1e4, 1e4, 1e4, 0.0))   # isotropic tension
    s = GeoScheme(["soil"], [], cohesive, dx=dx, kernel_correction=False,
                  gravity=(0, 0))
    evaluate(s, [soil])
    with_as = soil.au.copy()
    s2 = GeoScheme(["soil"], [], cohesive, dx=dx, kernel_correction=False,
                   gravity=(0, 0), artificial_stress=False)
    evaluate(s2, [soil])
    without = soil.au.copy()
    # tension pulls the pair together; artificial stress pushes back
    # by exactly m f^n (R_i + R_j) |dW|, f = W(dx)/W(dx) = 1
    assert without[0] > 0
    k = s.kernel()
    dw = np.zeros(3)
    k.gradient(np.array([-dx, 0, 0.0]), dx, s.h, dw)
    R = 2 * 0.2 * 1e4 / cohesive.rho ** 2
    m = cohesive.rho * dx * dx
    assert with_as[0] - without[0] == pytest.approx(-m * R * dw[0], rel=1e-10)


@pytest.mark.parametrize("pj,share", [(1e4, 2.0), (-1e4, 1.0), (-3e4, 0.0)])
def test_artificial_stress_counts_tension_only_with_exponent_n(pj, share):
    """Closer than dx, f = W(r)/W(dx) > 1 and the repulsion grows as f^4
    (eq. 41, n = 4): at r = 0.8 dx, f^4 = 2.83.  Only a tensile mean
    stress contributes (R = eps p/rho^2 for p > 0, else 0, eq. 40): a pair
    with one particle in compression gets half the push of two in
    tension, two in compression none."""
    cohesive = DruckerPrager(E=26e6, nu=0.3, rho=2000, phi=30, psi=0, c=1e6)
    dx, r = 0.1, 0.08
    acc = []
    for stress in (True, False):
        soil = soil_array("soil", np.array([0.0, r]), np.zeros(2), cohesive,
                          dx)
        p = np.array([1e4 if share > 0 else -1e4, pj])
        soil.s00[:], soil.s11[:], soil.s22[:] = p, p, p
        s = GeoScheme(["soil"], [], cohesive, dx=dx, kernel_correction=False,
                      gravity=(0, 0), artificial_stress=stress)
        evaluate(s, [soil])
        acc.append(soil.au.copy())
    k, h = s.kernel(), s.h
    dw = np.zeros(3)
    k.gradient(np.array([-r, 0, 0.0]), r, h, dw)
    f = k.kernel([r, 0, 0], r, h) / k.kernel([dx, 0, 0], dx, h)
    assert f ** 4 == pytest.approx(2.828, abs=1e-3)
    R1 = 0.2 * 1e4 / cohesive.rho ** 2           # one particle at +1e4 Pa
    m = cohesive.rho * dx * dx
    assert acc[0][0] - acc[1][0] == pytest.approx(
        -m * f ** 4 * share * R1 * dw[0], rel=1e-10, abs=1e-300)


def test_stress_update_in_pass_uses_dt():
    """Uniform extension of a block: the stress rises by dt (C:d)."""
    soil = free_block()
    e = 1e-3
    soil.u[:] = e * soil.x
    s = GeoScheme(["soil"], [], MAT, dx=0.1, gravity=(0, 0))
    evaluate(s, [soil], dt=1e-3)
    # tension cannot be carried (c = 0): the apex, the stress-free state
    assert np.allclose(soil.s00, 0.0)
    assert np.allclose(soil.eps_vol, 1e-3 * e)
    strong = DruckerPrager(E=26e6, nu=0.3, rho=2000, phi=23.1, psi=0, c=1e7)
    soil = free_block(material=strong)   # its particles carry its constants
    soil.u[:] = -e * soil.x        # compression, elastic (c large)
    evaluate(GeoScheme(["soil"], [], strong, dx=0.1, gravity=(0, 0),
                       artificial_stress=False), [soil], dt=1e-3)
    assert np.allclose(soil.s00, -(strong.lame + 2 * strong.G) * e * 1e-3)
    assert np.allclose(soil.s22, -strong.lame * e * 1e-3)


def test_accelerating_wall_extrapolation_uses_g_minus_a():
    """Adami: the wall continues the soil stress with rho (g - a_w).  A
    base accelerating upwards pushes harder: the extra stress is
    ``-a_w rho (ybar_f - y_w)``, linear in ``a_w``, compressive, and at
    least ``a_w rho |y_w|`` since the soil it averages lies above y = 0."""
    height = 2.0
    extra = {}
    for aw in (0.0, 0.5 * G, G):
        soil, wall = column(height=height)
        wall.av[:] = aw                     # prescribed, upwards
        evaluate(GeoScheme(["soil"], ["wall"], MAT, dx=0.1), [soil, wall])
        below = (wall.y < 0) & (wall.x > 0.3) & (wall.x < 0.7)
        extra[aw] = wall.s11[below].copy()
        yw = wall.y[below]
    full = extra[G] - extra[0.0]
    half = extra[0.5 * G] - extra[0.0]
    assert np.allclose(half, 0.5 * full, rtol=1e-9)
    assert np.all(full < 0)
    assert np.all(-full >= MAT.rho * G * np.abs(yw) * (1 - 1e-12))


@pytest.mark.parametrize("tau,slides", [(2e3, False), (2e4, True)])
def test_frictional_wall_sticks_or_slides_with_capped_shear(tau, slides):
    """Left wall with delta = 20 deg: it sticks while |s_nt| <= tan(delta)
    |s_nn| and otherwise slides with its shear stress cut to the limit."""
    soil, _ = column(height=2.0, k0=0.6)
    soil.s01[:] = tau
    parts = box_walls(1.0, 2.0, 0.1, 2)
    wall = wall_array("wall", parts, MAT.rho, 0.1, contact={"left": 20.0})
    evaluate(GeoScheme(["soil"], ["wall"], MAT, dx=0.1), [soil, wall])
    left = (wall.part == 1) & (wall.wsum > 1e-12) & (wall.y > 0.3) & \
        (wall.y < 1.0)
    assert left.sum() >= 10          # the wall's stress was extrapolated
    limit = np.tan(np.radians(20.0)) * np.abs(wall.s00[left])
    if slides:
        assert np.all(wall.slid[left] == 1)
        assert np.allclose(wall.s01[left], limit, rtol=1e-9)
    else:
        assert np.all(wall.slid[left] == 0)
        assert np.allclose(wall.s01[left], tau, rtol=1e-9)


@pytest.mark.parametrize("contact", [8.0, "free"])
def test_friction_cap_on_an_inclined_wall_keeps_normal_stress(contact):
    """A wall whose normal is inclined 30 degrees, n = (cos 30, sin 30) (a
    vertical wall hides the sigma_xx/sigma_yy part of the cap, 2 dsn nx
    ny, and at 45 degrees sigma_xy would not enter s_nt): after
    the cap (delta = 8 deg: the soil's own strength bounds the shear the
    wall sees) the wall's normal stress s_nn, its s_tt and the trace are
    those of the uncapped (rough) wall; the shear s_nt is tan(delta)
    |s_nn| with the sign of the uncapped one, zero on a free-slip wall."""
    def left_wall(kind):
        soil, _ = column(height=2.0, k0=0.6)
        soil.s01[:] = -4e4                     # beyond the friction limit
        wall = wall_array("wall", box_walls(1.0, 2.0, 0.1, 2), MAT.rho, 0.1,
                          contact={"left": kind})
        left = wall.part == 1
        wall.nx[left], wall.ny[left] = np.cos(np.pi / 6), np.sin(np.pi / 6)
        evaluate(GeoScheme(["soil"], ["wall"], MAT, dx=0.1), [soil, wall])
        sel = left & (wall.wsum > 1e-12) & (wall.y > 0.3) & (wall.y < 1.0)
        n = np.array([np.cos(np.pi / 6), np.sin(np.pi / 6)])
        t = np.array([-n[1], n[0]])
        sig = np.stack([[wall.s00[sel], wall.s01[sel]],
                        [wall.s01[sel], wall.s11[sel]]])
        proj = lambda a, b: np.einsum("i,ijk,j->k", a, sig, b)
        return (proj(n, n), proj(n, t), proj(t, t), wall.s22[sel],
                wall.slid[sel], sel.sum())
    nn0, nt0, tt0, zz0, _, count = left_wall("rough")
    nn, nt, tt, zz, slid, _ = left_wall(contact)
    mu = 0.0 if contact == "free" else np.tan(np.radians(contact))
    # the uncapped wall is in compression and beyond the limit: the cap acts
    assert count >= 10 and np.all(nn0 < 0)
    assert np.all(np.abs(nt0) > 1.2 * np.tan(np.radians(8.0)) * -nn0)
    scale = np.abs(nn0).max()
    for a, b in ((nn, nn0), (tt, tt0), (zz, zz0)):
        np.testing.assert_allclose(a, b, rtol=0, atol=1e-9 * scale)
    assert np.all(slid == 1)
    np.testing.assert_allclose(nt, mu * np.abs(nn0) * np.sign(nt0),
                               rtol=0, atol=1e-9 * scale)


def test_corrected_momentum_uses_this_pass_correction_matrix():
    """With ``correct_momentum`` (the momentum gradient corrected too) the stress
    divergence takes the corrected gradient L_i grad W_ij, with the L_i of
    the same step (PySPH recomputes DWIJ in each group: a correction
    applied in the kinematics group alone would not reach momentum).  A
    linear stress field on a free block: the accelerations are the sum
    sum_j m_j/(rho_i rho_j) (sigma_i + sigma_j) . L_i grad W_ij, evaluated
    here with numpy from the stored L (rel 1e-10); and at the surface,
    where L is far from the identity, they differ from the uncorrected
    ones by more than the exact divergence itself."""
    # compressive and far inside the cone (c = 10 MPa): the stress update
    # of the same pass leaves it as it is
    strong = DruckerPrager(E=26e6, nu=0.3, rho=2000, phi=23.1, psi=0, c=1e7)
    A = 1e4
    out = {}
    for correct in (False, True):
        x, y = rectangle(0, 1.0, 0, 1.0, 0.1)
        soil = soil_array("soil", x, y, strong, 0.1)
        soil.s00[:] = -A * (1.0 + soil.x)
        soil.s01[:] = -0.3 * A * soil.y
        s = GeoScheme(["soil"], [], strong, dx=0.1, gravity=(0.0, 0.0),
                      correct_momentum=correct, artificial_stress=False)
        evaluate(s, [soil])
        assert np.allclose(soil.s00, -A * (1.0 + soil.x), rtol=1e-12)
        out[correct] = np.c_[soil.au, soil.av]
    k, h = s.kernel(), s.h
    L = np.c_[soil.bl00, soil.bl01, soil.bl10, soil.bl11].reshape(-1, 2, 2)
    sig = np.zeros((len(soil.x), 2, 2))
    sig[:, 0, 0], sig[:, 1, 1] = soil.s00, soil.s11
    sig[:, 0, 1] = sig[:, 1, 0] = soil.s01
    ref = np.zeros((len(soil.x), 2))
    dw = np.zeros(3)
    for i in range(len(soil.x)):
        for j in range(len(soil.x)):
            xij = np.array([soil.x[i] - soil.x[j], soil.y[i] - soil.y[j], 0])
            r = np.hypot(xij[0], xij[1])
            if i == j or r >= 2.0 * h:
                continue
            k.gradient(xij, r, h, dw)
            g = L[i] @ dw[:2]
            ref[i] += soil.m[j] / (soil.rho[i] * soil.rho[j]) * (
                (sig[i] + sig[j]) @ g)
    scale = np.abs(ref).max()
    assert np.abs(out[True] - ref).max() < 1e-10 * scale
    edge = (soil.x < 0.15) | (soil.x > 0.85)
    assert np.abs(out[True][edge] - out[False][edge]).max() > A / strong.rho
    assert not np.allclose(L[edge], np.eye(2), atol=0.1)


def sheared_column():
    """The column in its box with a shear flow past the walls and the
    base moving: ``(soil, wall)``."""
    soil, wall = column()
    soil.u[:] = 0.1 * soil.y
    soil.v[:] = -0.05 * soil.x
    wall.uw[wall.part == 0] = 0.02
    wall.u[:], wall.v[:] = wall.uw, wall.vw
    return soil, wall


def test_rough_walls_declared_skip_their_loops_with_the_same_result():
    """Walls declared rough (``rough_walls``) show their prescribed velocity
    without a neighbour loop and skip the friction check; for walls that
    are all rough the step is bitwise the same as with the general
    equations, and a declaration the particles contradict is refused."""
    def one(rough):
        soil, wall = sheared_column()
        s = GeoScheme(["soil"], ["wall"], MAT, dx=0.1,
                      rough_walls=["wall"] if rough else [])
        evaluate(s, [soil, wall], dt=1e-4)
        return s, soil, wall
    s0, soil0, wall0 = one(False)
    s1, soil1, wall1 = one(True)
    for a, b in ((soil0, soil1), (wall0, wall1)):
        for p in ("u", "v", "au", "av", "s00", "s11", "s01", "s22",
                  "arho", "v00", "v01", "v10", "v11"):
            if p in a.properties:
                assert np.array_equal(a.get(p), b.get(p)), p
    # the comparison is not empty: the walls' velocity reached the soil
    assert np.abs(soil1.s01).max() > 0 and np.abs(wall1.u).max() == 0.02
    names = [[type(e).__name__ for e in g.equations]
             for g in s1.get_equations()]
    assert "WallVelocity" not in sum(names, []) and \
        "WallFriction" not in sum(names, [])
    assert "RoughWallVelocity" in names[0]
    assert "WallVelocity" in sum([[type(e).__name__ for e in g.equations]
                                  for g in s0.get_equations()], [])
    # a free-slip part in an array declared rough
    soil, _ = column()
    wall = wall_array("wall", box_walls(1.0, 2.0, 0.1, 2), MAT.rho, 0.1,
                      contact={"left": "free"})
    s = GeoScheme(["soil"], ["wall"], MAT, dx=0.1, rough_walls=["wall"])
    with pytest.raises(ValueError, match="declared rough"):
        s.setup_properties([soil, wall])
    with pytest.raises(ValueError, match="not wall arrays"):
        GeoScheme(["soil"], ["wall"], MAT, dx=0.1,
                  rough_walls=["walls"]).get_equations()


def test_bonded_walls_keep_the_kinematics_and_strain_their_own_stress():
    """Rough walls declared bonded (``bonded_walls``): the kinematics of a
    step (the velocity the walls show, the soil's velocity gradient,
    stress and density rate) is bitwise that of the general equations;
    their stress is their own: the soil's extrapolated to them at the start
    (as :class:`WallStressExtrapolation` gives it), then advanced with the
    soil's constitutive law from their own velocity gradient.  A bonded
    wall that is not declared rough is refused."""
    from geosph.core import equations as eq
    from geosph.core.scheme import extrapolated_wall_stress
    dt = 1e-4

    def one(rough):
        soil, wall = sheared_column()
        s = GeoScheme(["soil"], ["wall"], MAT, dx=0.1,
                      rough_walls=["wall"] if rough else [],
                      bonded_walls=["wall"] if rough else [])
        start = extrapolated_wall_stress(wall, [soil], s.h, s.gravity)
        evaluate(s, [soil, wall], dt=dt)
        return s, soil, wall, start
    s0, soil0, wall0, _ = one(False)
    s1, soil1, wall1, start = one(True)
    for p in ("u", "v", "s00", "s11", "s01", "s22", "arho", "v00", "v01",
              "v10", "v11"):
        assert np.array_equal(soil0.get(p), soil1.get(p)), p
    for p in ("u", "v"):
        assert np.array_equal(wall0.get(p), wall1.get(p)), p
    # the comparison is not empty: the walls' velocity reached the soil
    assert np.abs(soil1.s01).max() > 0 and np.abs(wall1.u).max() == 0.02
    # the bonded wall's stress: the extrapolated start advanced by its own
    # velocity gradient, which sees the soil shear past it
    lw = np.c_[wall1.v00, wall1.v01, wall1.v10, wall1.v11]
    assert np.abs(lw[:, 1]).max() > 0.01
    for i in range(len(wall1.x)):
        sig = [start[0][i], start[2][i], start[3][i], start[1][i]]
        eq.jaumann_elastic_trial(sig, list(lw[i]), dt, MAT.K, MAT.G)
        eq.drucker_prager_return(sig, MAT.K, MAT.G, MAT.alpha_phi,
                                 MAT.k_c, MAT.alpha_psi)
        got = [wall1.s00[i], wall1.s11[i], wall1.s22[i], wall1.s01[i]]
        assert np.allclose(got, sig, rtol=1e-9, atol=1e-6), i
    # the start is the extrapolation the equations make (dt = 0: before
    # any stress update)
    soil, wall = column()
    evaluate(GeoScheme(["soil"], ["wall"], MAT, dx=0.1), [soil, wall])
    ref = extrapolated_wall_stress(wall, [soil], 0.15)
    scale = MAT.rho * G * 2.0
    for p, v in zip(("s00", "s01", "s11", "s22"), ref):
        assert np.abs(wall.get(p) - v).max() < 1e-9 * scale, p
    names = [[type(e).__name__ for e in g.equations]
             for g in s1.get_equations()]
    flat = sum(names, [])
    assert "WallVelocity" not in flat and "WallFriction" not in flat and \
        "WallStressExtrapolation" not in flat
    assert "RoughWallVelocity" in names[0]
    assert {e.dest for e in s1.get_equations()[1].equations} == {"wall"}
    assert "WallVelocity" in sum([[type(e).__name__ for e in g.equations]
                                  for g in s0.get_equations()], [])
    with pytest.raises(ValueError, match="not declared rough"):
        GeoScheme(["soil"], ["wall"], MAT, dx=0.1,
                  bonded_walls=["wall"]).get_equations()


def test_correction_off_ignores_a_stored_matrix():
    """With the correction off the velocity gradient is the plain sum even
    if the arrays carry a correction matrix (a state file from a corrected
    run); momentum correction without the kernel correction is refused."""
    A = np.array([[0.3, -0.2], [0.5, 0.1]])
    out = []
    for stale in (False, True):
        soil = free_block()
        soil.u[:] = A[0, 0] * soil.x + A[0, 1] * soil.y
        soil.v[:] = A[1, 0] * soil.x + A[1, 1] * soil.y
        s = GeoScheme(["soil"], [], MAT, dx=0.1, kernel_correction=False)
        s.setup_properties([soil])
        if stale:
            soil.bl00[:], soil.bl01[:] = 1.3, 0.4
            soil.bl10[:], soil.bl11[:] = -0.2, 0.8
        ev = SPHEvaluator([soil], s.get_equations(), dim=2,
                          kernel=s.kernel())
        ev.evaluate(t=0.0, dt=0.0)
        out.append(np.c_[soil.v00, soil.v01, soil.v10, soil.v11].copy())
    assert np.array_equal(out[0], out[1])
    with pytest.raises(ValueError, match="correct_momentum needs"):
        GeoScheme(["soil"], [], MAT, dx=0.1, kernel_correction=False,
                  correct_momentum=True).get_equations()


def test_free_fall_is_symplectic_euler_with_gravity_once():
    """A lone, unstressed particle falls under gravity through the real
    integrator (theory page, eq. T1: v += dt a, then x += dt v with the new v):
    after n steps v = -g n dt and y = y0 - g dt^2 n (n + 1)/2 exactly (to
    round-off).  Positions advanced with the old velocity would give
    n (n - 1)/2, gravity entering twice 2 g."""
    from pysph.base.nnps import LinkedListNNPS
    soil = soil_array("soil", np.array([0.0]), np.array([10.0]), MAT, 0.1)
    s = GeoScheme(["soil"], [], MAT, dx=0.1)
    s.setup_properties([soil])
    dt, n = 1e-3, 100
    s.configure_solver(dt=dt, tf=n * dt)
    solver = s.get_solver()
    solver.pm = None            # no parallel manager (an Application's)
    solver.setup(particles=[soil], equations=s.get_equations(),
                 nnps=LinkedListNNPS(dim=2, particles=[soil],
                                     radius_scale=2.0, cache=True),
                 kernel=s.kernel())
    solver.set_disable_output(True)
    solver.solve(show_progress=False)
    assert solver.count == n
    assert soil.v[0] == pytest.approx(-G * n * dt, rel=1e-12)
    assert soil.y[0] == pytest.approx(10.0 - G * dt ** 2 * n * (n + 1) / 2,
                                      rel=1e-12)
    assert soil.x[0] == 0.0 and soil.u[0] == 0.0


def test_plastic_strain_of_a_pass_is_the_stress_point_return():
    """A uniform stress near the yield surface and a uniform velocity
    gradient that pushes it through (the correction makes the gradient
    exact at every particle): one SPH pass gives every particle the
    stress and the plastic strain increment of the stress-point algorithm
    run by hand -- eps_acc_p += dlam sqrt(1 + 3 alpha_psi^2), once (the
    size of eps_acc_p is what no band-angle test sees) -- and eps_vol
    += dt tr(d)."""
    from geosph.core.equations import (drucker_prager_return,
                                       jaumann_elastic_trial)
    sig0 = np.array([-60e3, -80e3, -60e3, 5e3])       # s00, s11, s22, s01
    assert MAT.yield_function(*sig0) < 0
    A = np.array([[1.0, 0.3], [-0.3, -1.1]])          # l = dv_a/dx_b, 1/s
    dt = 1e-3
    soil = free_block()
    soil.s00[:], soil.s11[:], soil.s22[:], soil.s01[:] = sig0
    soil.u[:] = A[0, 0] * soil.x + A[0, 1] * soil.y
    soil.v[:] = A[1, 0] * soil.x + A[1, 1] * soil.y
    evaluate(GeoScheme(["soil"], [], MAT, dx=0.1, gravity=(0, 0)), [soil],
             dt=dt)
    sig = sig0.copy()
    jaumann_elastic_trial(sig, A.ravel().copy(), dt, MAT.K, MAT.G)
    assert MAT.yield_function(*sig) > 0               # the trial is outside
    deps = drucker_prager_return(sig, MAT.K, MAT.G, MAT.alpha_phi, MAT.k_c,
                                 MAT.alpha_psi)
    assert deps > 1e-6
    np.testing.assert_allclose(soil.eps_acc_p, deps, rtol=1e-8)
    np.testing.assert_allclose(soil.eps_vol, dt * np.trace(A), rtol=1e-8)
    for k, p in enumerate(("s00", "s11", "s22", "s01")):
        np.testing.assert_allclose(soil.get(p), sig[k], rtol=1e-8,
                                   atol=1e-8 * abs(sig).max())


def hourglass_acceleration(u, v, xi=0.5):
    """The hourglass viscosity's share of the acceleration of a free block
    (elastic, cohesionless: no artificial stress) moving with velocity
    ``(u, v)`` (functions of ``x, y``): the step with the term minus the
    step without."""
    out = []
    for x_i in (xi, 0.0):
        soil = free_block()
        soil.u[:], soil.v[:] = u(soil.x, soil.y), v(soil.x, soil.y)
        evaluate(GeoScheme(["soil"], [], MAT, dx=0.1, gravity=(0.0, 0.0),
                           alpha=0.0, beta=0.0, hourglass=x_i), [soil])
        out.append(np.c_[soil.au, soil.av])
    return soil, out[0] - out[1]


def test_hourglass_viscosity_leaves_linear_motion_and_damps_odd_even():
    """The hourglass viscosity (eq. H1) is zero for a linear velocity field
    (the corrected gradient is exact for it, at the block's edges too),
    opposes the odd-even mode (every second column moving against the
    others, which the particles' own velocity gradients do not see) at a
    rate of the order of ``xi c / h``, and its pair terms cancel (no net
    force).  It is assembled where a scheme has bonded walls unless told
    otherwise."""
    c = MAT.sound_speed
    soil, a = hourglass_acceleration(lambda x, y: 0.1 + 0.3 * x - 0.2 * y,
                                     lambda x, y: -0.05 + 0.1 * x + 0.4 * y)
    assert np.abs(a).max() < 1e-9 * c / 0.15
    V = 0.01
    soil, a = hourglass_acceleration(
        lambda x, y: 0.0 * x,
        lambda x, y: V * np.where(np.round(x / 0.1 - 0.5) % 2, 1.0, -1.0))
    inner = (soil.x > 0.3) & (soil.x < 0.7) & (soil.y > 0.3) & \
        (soil.y < 0.7)
    rate = -a[inner, 1] / soil.v[inner]
    assert np.all(rate > 0.2 * 0.5 * c / 0.15)
    assert np.all(rate < 4.0 * 0.5 * c / 0.15)
    assert np.abs(a[:, 0]).max() < 1e-9 * rate.max() * V
    assert abs(np.sum(soil.m * a[:, 1])) < 1e-9 * np.sum(
        soil.m * np.abs(a[:, 1]))
    assert "HourglassViscosity" not in names(
        GeoScheme(["soil"], ["wall"], MAT, dx=0.1, rough_walls=["wall"]))
    assert "HourglassViscosity" in names(
        GeoScheme(["soil"], ["wall"], MAT, dx=0.1, rough_walls=["wall"],
                  bonded_walls=["wall"]))
    assert "HourglassViscosity" not in names(
        GeoScheme(["soil"], ["wall"], MAT, dx=0.1, rough_walls=["wall"],
                  bonded_walls=["wall"], hourglass=0.0))
