"""The stress-point algorithm on its own (no SPH): the helpers that the
transpiled DruckerPragerStress equation calls, run as plain Python."""
import math

import numpy as np
import pytest

from geosph.core.equations import drucker_prager_return, jaumann_elastic_trial
from geosph.core.materials import DruckerPrager
from geosph.analysis.references import rankine_ka


def update(mat, sig, l, dt):
    sig = np.array(sig, dtype=float)
    trd = jaumann_elastic_trial(sig, np.asarray(l, float), dt, mat.K, mat.G)
    deps = drucker_prager_return(sig, mat.K, mat.G, mat.alpha_phi, mat.k_c,
                                 mat.alpha_psi)
    return sig, deps, trd


def F(mat, sig):
    return mat.yield_function(sig[0], sig[1], sig[2], sig[3])


def flow_rate(a, target):
    """``b`` of the plane-strain rate ``diag(a, b, 0)`` (b of the other
    sign) with the dilatancy ``tr d / ||dev d|| = target``, by bisection."""
    def ratio(b):
        tr = a + b
        m = tr / 3
        return tr / math.sqrt((a - m) ** 2 + (b - m) ** 2 + m ** 2) - target
    lo, hi = (-3.0 * a, 0.0) if a > 0 else (0.0, -3.0 * a)
    below = ratio(lo) < 0
    for _ in range(200):
        mid = 0.5 * (lo + hi)
        if (ratio(mid) < 0) == below:
            lo = mid
        else:
            hi = mid
    return 0.5 * (lo + hi)


def test_elastic_trial_is_hooke_plane_strain():
    mat = DruckerPrager(E=1e7, nu=0.25, rho=2000, phi=30, psi=0, c=1e9)
    e = 1e-4
    sig, deps, trd = update(mat, [0, 0, 0, 0], [e, 0, 0, 0], 1.0)
    lam = mat.lame
    assert sig[0] == pytest.approx((lam + 2 * mat.G) * e)
    assert sig[1] == pytest.approx(lam * e)
    assert sig[2] == pytest.approx(lam * e)       # plane strain keeps s_zz
    assert deps == 0.0 and trd == pytest.approx(e)
    sig, _, _ = update(mat, [0, 0, 0, 0], [0, e, e, 0], 1.0)  # pure shear
    assert sig[3] == pytest.approx(2 * mat.G * e) and abs(sig[0]) < 1e-9


@pytest.mark.parametrize("phi", [15.0, 23.1, 30.0, 40.0])
def test_plane_strain_active_limit_is_rankine(phi):
    """Associated flow, c = 0: drive lateral extension at the plane-strain
    plastic flow direction until the stress stops changing; the principal
    stress ratio must be Rankine's Ka."""
    mat = DruckerPrager(E=26e6, nu=0.3, rho=2000, phi=phi, psi=phi, c=0)
    # total strain rate with d_zz = 0 that is a pure plastic flow:
    # tr(d) / ||dev d|| = 3 alpha (associated flow, n : 1 = 0)
    a = 1.0
    b = flow_rate(a, 3 * mat.alpha_phi)
    sv = -100e3
    k0 = mat.k0_elastic
    sig = np.array([k0 * sv, sv, k0 * sv, 0.0])
    rate = 1e-5
    for _ in range(20000):
        sig, _, _ = update(mat, sig, [a * rate, 0, 0, b * rate], 1.0)
    s3, s1 = sig[0], sig[1]
    # the state reached is a stationary plastic state
    before = sig.copy()
    sig, _, _ = update(mat, sig, [a * rate, 0, 0, b * rate], 1.0)
    assert np.allclose(sig, before, rtol=1e-9, atol=1e-6)
    assert s3 / s1 == pytest.approx(rankine_ka(phi), rel=1e-6)
    assert abs(F(mat, sig)) < 1e-8 * abs(sv)


@pytest.mark.parametrize("phi,psi", [(23.1, 10.6), (23.1, 0.0),
                                     (30.0, 0.0), (40.0, 20.0)])
@pytest.mark.parametrize("side", [1.0, -1.0], ids=["active", "passive"])
def test_plane_strain_flow_mobilises_the_plane_strain_friction(phi, psi,
                                                               side):
    """Non-associated flow, c = 0: strain at the plastic potential's
    dilatancy (tr d / ||dev d|| = 3 alpha_psi, d_zz = 0) until the stress
    is stationary; the in-plane principal stresses then mobilise
    ``plane_strain_friction`` (below phi: 22.93 deg for Table 1), in
    extension and in compression alike.  The closed form and the stress
    point algorithm are independent: a wrong sigma_zz in either fails."""
    mat = DruckerPrager(E=26e6, nu=0.3, rho=2000, phi=phi, psi=psi, c=0)
    a = side
    b = flow_rate(a, 3 * mat.alpha_psi)
    sv = -100e3
    sig = np.array([mat.k0_elastic * sv, sv, mat.k0_elastic * sv, 0.0])
    for _ in range(40000):
        sig, _, _ = update(mat, sig, [a * 1e-5, 0, 0, b * 1e-5], 1.0)
    s1, s3 = min(sig[0], sig[1]), max(sig[0], sig[1])
    mobilised = math.degrees(math.asin((s3 - s1) / -(s1 + s3)))
    assert mobilised == pytest.approx(mat.plane_strain_friction, abs=1e-4)
    if psi < phi:
        assert mat.plane_strain_friction < phi - 0.1
    assert abs(F(mat, sig)) < 1e-8 * abs(sv)


def test_associated_plane_strain_friction_is_phi():
    for phi in (10.0, 23.1, 45.0):
        mat = DruckerPrager(E=26e6, nu=0.3, rho=2000, phi=phi, psi=phi, c=0)
        assert mat.plane_strain_friction == pytest.approx(phi, abs=1e-12)


def test_any_update_ends_inside_yield_surface():
    rng = np.random.default_rng(1)
    mats = [DruckerPrager(E=26e6, nu=0.3, rho=2000, phi=23.1, psi=10.6, c=0),
            DruckerPrager(E=1e9, nu=0.45, rho=2500, phi=40, psi=5, c=1e5),
            DruckerPrager(E=1e6, nu=0.0, rho=1500, phi=0.0, psi=0, c=2e4)]
    for mat in mats:
        for _ in range(3000):
            sig = rng.normal(0, 1e5, 4)
            l = rng.normal(0, 1e-2, 4)
            out, deps, _ = update(mat, sig, l, 1e-3)
            kref = max(mat.k_c, np.abs(out).max(), 1.0)
            assert F(mat, out) <= 1e-10 * kref
            assert deps >= 0.0


def test_apex_return_beyond_tension_cutoff():
    mat = DruckerPrager(E=26e6, nu=0.3, rho=2000, phi=30, psi=10, c=10e3)
    I1_apex = mat.k_c / mat.alpha_phi
    # hydrostatic tension well beyond the apex, with a little deviator
    sig = np.array([3e5, 2.9e5, 3e5, 1e3])
    out, deps, _ = update(mat, sig, [0, 0, 0, 0], 0.0)
    assert out.sum() == pytest.approx(I1_apex, rel=1e-12)
    assert np.allclose(out[:3], I1_apex / 3) and out[3] == 0.0
    assert deps > 0
    # cohesionless: the apex is the stress-free state
    mat0 = DruckerPrager(E=26e6, nu=0.3, rho=2000, phi=30, psi=10, c=0)
    out, _, _ = update(mat0, [1e3, 2e3, 1e3, 5e2], [0, 0, 0, 0], 0.0)
    assert np.allclose(out, 0.0, atol=1e-9)


def test_cone_return_non_associated():
    """Cone return: the deviator shrinks radially, I1 moves by
    9 K alpha_psi dlam, F = 0 afterwards, and the plastic strain norm is
    dlam sqrt(1 + 3 alpha_psi^2)."""
    mat = DruckerPrager(E=26e6, nu=0.3, rho=2000, phi=30, psi=10, c=0)
    sig = np.array([-20e3, -100e3, -40e3, 30e3])
    f0 = F(mat, sig)
    assert f0 > 0
    out = sig.copy()
    deps = drucker_prager_return(out, mat.K, mat.G, mat.alpha_phi, mat.k_c,
                                 mat.alpha_psi)
    dlam = f0 / (2 * mat.G + 9 * mat.K * mat.alpha_phi * mat.alpha_psi)
    assert out[:3].sum() == pytest.approx(sig[:3].sum()
                                          - 9 * mat.K * mat.alpha_psi * dlam)
    assert abs(F(mat, out)) < 1e-9 * 1e5
    assert deps == pytest.approx(dlam * math.sqrt(1 + 3 * mat.alpha_psi ** 2))
    p0, p1 = sig[:3].mean(), out[:3].mean()
    dev0 = np.r_[sig[:3] - p0, sig[3]]
    dev1 = np.r_[out[:3] - p1, out[3]]
    assert np.allclose(dev1 / np.linalg.norm(dev1), dev0 / np.linalg.norm(dev0))


def test_jaumann_rotation_keeps_invariants():
    """A stressed particle in rigid rotation: the stress turns with it and
    its invariants stay put.  The explicit update (eq. 17) turns the
    in-plane stress by the angle 2 W dt per step through a first-order
    rotation, which lengthens it by sqrt(1 + (2 W dt)^2) ~ 1 + 2 (W dt)^2:
    the drift bound below."""
    mat = DruckerPrager(E=26e6, nu=0.3, rho=2000, phi=30, psi=0, c=1e9)
    W = 2.0                   # rad/s, v = W x (-y, x)
    l = [0.0, -W, W, 0.0]     # l01 = dvx/dy = -W, l10 = dvy/dx = W
    sig = np.array([-50e3, -100e3, -40e3, 20e3])
    dt = 1e-4
    n = int(round((math.pi / 2) / (W * dt)))   # a quarter turn
    out = sig.copy()
    for _ in range(n):
        out, deps, trd = update(mat, out, l, dt)
        assert deps == 0.0 and trd == 0.0

    def inv(s):
        I1 = s[:3].sum()
        p = I1 / 3
        return I1, math.sqrt(((s[:3] - p) ** 2).sum() + 2 * s[3] ** 2)
    (I1a, na), (I1b, nb) = inv(sig), inv(out)
    assert I1b == pytest.approx(I1a, rel=1e-12)
    # drift bound: 2 n (W dt)^2 = 6.3e-4 relative growth of ||s||
    assert nb >= na
    assert nb == pytest.approx(na, rel=2 * n * (W * dt) ** 2)
    # after a quarter turn sigma_xx and sigma_yy have swapped
    # (body rotates counter-clockwise: x-axis goes to y-axis)
    assert out[0] == pytest.approx(sig[1], rel=2e-3)
    assert out[1] == pytest.approx(sig[0], rel=2e-3)
    assert out[3] == pytest.approx(-sig[3], rel=2e-3)
    assert out[2] == sig[2]


def test_jaumann_spin_turns_the_stress_with_the_body():
    """An eighth of a turn tells the direction of the rotation (a quarter
    turn cannot: a symmetric tensor turned by +90 or -90 degrees is the
    same).  Counter-clockwise by pi/4, R s R^T has
    s_xx' = (s_xx + s_yy)/2 - s_xy and s_xy' = (s_xx - s_yy)/2: here
    -95 and +25 kPa; the opposite spin would give -55 and -25 kPa."""
    mat = DruckerPrager(E=26e6, nu=0.3, rho=2000, phi=30, psi=0, c=1e9)
    W = 2.0
    l = [0.0, -W, W, 0.0]     # counter-clockwise rigid rotation
    sig = np.array([-50e3, -100e3, -40e3, 20e3])
    dt = 1e-4
    n = int(round((math.pi / 4) / (W * dt)))
    out = sig.copy()
    for _ in range(n):
        out, _, _ = update(mat, out, l, dt)
    c = math.cos(math.pi / 4)
    R = np.array([[c, -c], [c, c]])
    S = np.array([[sig[0], sig[3]], [sig[3], sig[1]]])
    exact = R @ S @ R.T
    # first-order rotation: |s| grows by n (W dt)^2 = 3e-4 at most
    tol = 2 * n * (W * dt) ** 2 * np.abs(S).max()
    assert out[0] == pytest.approx(exact[0, 0], abs=tol)     # -95 kPa
    assert out[1] == pytest.approx(exact[1, 1], abs=tol)     # -55 kPa
    assert out[3] == pytest.approx(exact[0, 1], abs=tol)     # +25 kPa
    assert abs(out[3] - 25e3) < 1e3 and abs(out[0] + 95e3) < 1e3


@pytest.mark.parametrize("psi", [10.6, 0.0, 23.1])
def test_oedometric_tangent_on_the_cone_is_the_algorithm_s(psi):
    """The closed-form oedometric tangent of the cone
    (``DruckerPrager.oedometric_tangent``, used for the yielding column's
    settlement) equals the stress-point algorithm's response to a small
    vertical strain from a state on the cone (sigma_h = K sigma_v); the
    ratio stays on the cone; elastic soil (``c`` large) keeps M."""
    mat = DruckerPrager(E=26e6, nu=0.3, rho=2000, phi=23.1, psi=psi, c=0)
    sv = -4e4
    k = float(mat.k0_oedometric(sv))
    sig = np.array([k * sv, sv, k * sv, 0.0])
    assert abs(F(mat, sig)) < 1e-9 * abs(sv)
    de, dt = 1e-7, 1e-3
    out, deps, _ = update(mat, sig, [0.0, 0.0, 0.0, -de / dt], dt)
    assert deps > 0
    assert (out[1] - sig[1]) / -de == pytest.approx(mat.oedometric_tangent,
                                                   rel=1e-6)
    assert out[0] / out[1] == pytest.approx(k, rel=1e-9)
    assert mat.oedometric_tangent < mat.M
    strong = DruckerPrager(E=26e6, nu=0.3, rho=2000, phi=23.1, psi=psi,
                           c=1e6)
    assert strong.oedometric_settlement(5.0, 0.0) == pytest.approx(
        2000 * 9.81 * 25 / (2 * strong.M), rel=1e-12)


@pytest.mark.parametrize("phi,c", [(23.1, 0.0), (30.0, 100e3), (10.0, 0.0)])
def test_lateral_ratio_range_is_where_the_state_meets_the_cone(phi, c):
    """The admissible K0 range of a K0 start: at each end the state
    ``(K sv, sv, K sv, 0)`` lies on the cone (F = 0, evaluated by the
    yield function, not by the closed form), 1 % inside it is elastic (F
    < 0) and 1 % outside it is not (F > 0); for c = 0 the lower end is the
    cone ratio k0_oedometric gives (0.5403 for Table 1)."""
    mat = DruckerPrager(E=26e6, nu=0.3, rho=2000.0, phi=phi, psi=0.0, c=c)
    sv = -2000.0 * 9.81 * 20.0
    low, high = mat.lateral_ratio_range(sv)
    scale = abs(sv)
    for k, inward in ((low, 1.01), (high, 0.99)):
        assert abs(mat.yield_function(k * sv, sv, k * sv, 0.0)) < 1e-9 * scale
        kin, kout = k * inward, k / inward
        assert mat.yield_function(kin * sv, sv, kin * sv, 0.0) < 0
        assert mat.yield_function(kout * sv, sv, kout * sv, 0.0) > 0
    if c == 0.0:
        assert float(mat.k0_oedometric(sv)) == pytest.approx(low, rel=1e-12)
        if phi == 23.1:
            assert low == pytest.approx(0.5403, abs=1e-4)
    else:
        # cohesion widens the range nearer the surface
        lo2, hi2 = mat.lateral_ratio_range(0.5 * sv)
        assert lo2 < low and hi2 > high


def test_at_rest_force_of_the_material_s_own_k0():
    """The wall force of the default K0 start: K rho g H^2 / 2 with the
    cone's K = 0.5403 for Table 1 (132.5 kN/m for H = 5 m); the elastic
    nu/(1-nu) with a cohesion that keeps the whole height inside the cone;
    between the two where the cone is met part-way down (the integral of
    K(z) rho g z, checked against a fine sum of the closed-form K)."""
    from geosph.analysis.retaining_wall import at_rest_force
    w, H = 2000.0 * 9.81, 5.0
    dp = dict(E=26e6, nu=0.3, rho=2000.0, phi=23.1, psi=10.6)
    sand = DruckerPrager(c=0.0, **dp)
    assert at_rest_force(sand, H) == pytest.approx(0.5403 * w * H * H / 2,
                                                   rel=1e-4)
    stiff = DruckerPrager(c=1e6, **dp)
    assert at_rest_force(stiff, H) == pytest.approx(
        0.3 / 0.7 * w * H * H / 2, rel=1e-12)
    # c = 5 kPa: elastic down to the depth where the elastic state meets
    # the cone, the cone's ratio (r S - a S - k_c) / ((r + 2 a) S) below
    mid = DruckerPrager(c=5e3, **dp)
    r, a, kc = math.sqrt(2.0 / 3.0), mid.alpha_phi, mid.k_c
    zy = kc / (r * (1 - 0.3 / 0.7) - a * (1 + 2 * 0.3 / 0.7)) / w
    assert 0 < zy < H
    z = np.linspace(1e-9, H, 20001)
    S = w * z
    k = np.where(z < zy, 0.3 / 0.7, (r * S - a * S - kc) / ((r + 2 * a) * S))
    trapezoid = getattr(np, "trapezoid", None) or np.trapz   # numpy < 2
    ref = trapezoid(k * S, z)
    got = at_rest_force(mid, H)
    assert got == pytest.approx(ref, rel=1e-4)
    assert at_rest_force(stiff, H) < got < at_rest_force(sand, H)


def test_at_rest_stress_follows_the_material_s_ratio_with_depth():
    """``at_rest_stress(material, depth)``, the default K0 start: with
    5 kPa of cohesion the elastic nu/(1-nu) down to the depth where that
    state meets the cone, the cone's (r S - a S - k_c) / ((r + 2 a) S)
    below it, particle by particle (a ratio taken at one depth, or from
    the wrong sign of sigma_v, shows); sigma_v = -rho g depth; Jaky's and a
    number as asked."""
    from geosph.core.geometry import at_rest_stress
    mat = DruckerPrager(E=26e6, nu=0.3, rho=2000.0, phi=23.1, psi=10.6,
                        c=5e3)
    w = 2000.0 * 9.81
    depth = np.linspace(0.05, 5.0, 100)
    s00, s11, s22, s01 = at_rest_stress(mat, depth)
    S = w * depth
    np.testing.assert_allclose(s11, -S, rtol=1e-12)
    r, a, kc = math.sqrt(2.0 / 3.0), mat.alpha_phi, mat.k_c
    zy = kc / (r * (1 - 0.3 / 0.7) - a * (1 + 2 * 0.3 / 0.7)) / w
    k = np.where(depth < zy, 0.3 / 0.7, (r * S - a * S - kc) /
                 ((r + 2 * a) * S))
    assert (depth < zy).sum() > 5 and (depth > zy).sum() > 5
    np.testing.assert_allclose(s00, -k * S, rtol=1e-12)
    np.testing.assert_allclose(s22, s00, rtol=0)
    assert s01 == 0.0
    np.testing.assert_allclose(at_rest_stress(mat, depth, "jaky")[0],
                               -mat.k0_jaky * S, rtol=1e-12)
    np.testing.assert_allclose(at_rest_stress(mat, depth, 0.7)[0], -0.7 * S,
                               rtol=1e-12)
