"""Limit-analysis bounds of the passive and active earth pressure
(geosph.analysis.earth_pressure): the limits they must reach, their order and the
mechanisms' power balance and admissibility."""
import math

import numpy as np
import pytest

from geosph.analysis import earth_pressure as ep
from geosph.analysis.references import rankine_ka, rankine_kp

TABLE1 = (23.1, 0.79 * 23.1)      # the paper's backfill and rough wall


def coulomb_n(phi, delta, active=False):
    return ep.coulomb_k(phi, delta, active=active) * math.cos(
        math.radians(delta))


@pytest.mark.parametrize("phi", [20.0, 23.1, 35.0])
def test_smooth_wall_bounds_are_rankine(phi):
    """Without wall friction the plane at 45 - phi/2 is exact: both bounds
    and Coulomb give Rankine's Kp."""
    kp = rankine_kp(phi)
    assert ep.passive_lower_bound(phi, 0.0) == pytest.approx(kp, rel=1e-12)
    assert ep.passive_upper_bound(phi, 0.0, n=4) == pytest.approx(kp,
                                                                  rel=1e-9)


@pytest.mark.parametrize("phi,delta", [TABLE1, (30.0, 15.0), (30.0, 30.0)])
def test_one_block_is_coulombs_wedge(phi, delta):
    """The one-block mechanism is Coulomb's wedge: the same minimum."""
    assert ep.passive_upper_bound(phi, delta, n=1) == pytest.approx(
        coulomb_n(phi, delta), rel=1e-9)


@pytest.mark.parametrize("active", [False, True], ids=["passive", "active"])
def test_split_wedge_has_coulombs_power(active):
    """Coulomb's wedge cut into four blocks moving together is the same
    mechanism: the power balance must give the same force (checks the
    block areas and that zero jumps are admitted)."""
    p, d = (math.radians(a) for a in TABLE1)
    rho = ep._coulomb_plane(p, d, active=active)
    pts = np.array([[0.0, 0.0], [1.0 / math.tan(rho), 1.0]])
    pts = ep._split(ep._split(pts))
    power = ep._wall_power(ep._parameters(pts[1:]), 4, p, d, None,
                           active=active)
    assert (-power if active else power) == pytest.approx(
        coulomb_n(*TABLE1, active=active), rel=1e-9)


def _unit(v):
    v = np.asarray(v, float)
    return v / np.hypot(*v)


@pytest.mark.parametrize("active", [False, True], ids=["passive", "active"])
def test_best_mechanism_is_kinematically_admissible(active):
    """The best 8-block mechanism for a rough wall: every velocity jump
    (base, interfaces, wall) is inclined at its friction angle and opens
    (dilates) rather than interpenetrates; the jumps are not all zero, so
    this checks the normality signs the limit relies on.  Passive blocks
    rise, active ones descend; the wall's normal force is the power of
    gravity on the blocks (wall speed 1)."""
    phi, delta = 30.0, 30.0
    tphi, td = math.tan(math.radians(phi)), math.tan(math.radians(delta))
    find = ep.active_mechanism if active else ep.passive_mechanism
    value, x = find(phi, delta, n=8)
    pts = ep._corners(x, 8, None)[0]
    vel = []
    objective = ep._wall_power(x, 8, math.radians(phi), math.radians(delta),
                               None, active=active, velocities=vel)
    assert objective == pytest.approx(-value if active else value)
    vel = np.array(vel)
    top = np.array([0.0, 1.0])
    # the power of gravity, from the triangles' areas
    def area(a, b):
        return 0.5 * abs(a[0] * b[1] - a[1] * b[0])
    areas = [area(pts[i] - top, pts[i + 1] - top) for i in range(8)]
    up = sum(a * v[1] for a, v in zip(areas, vel))
    assert 2.0 * (-up if active else up) == pytest.approx(value, rel=1e-12)
    # on the ground: along the base (up passive, down active), the normal
    # part tan(phi) of the tangential one, away from the ground
    for i, v in enumerate(vel):
        t = _unit(pts[i + 1] - pts[i])
        nrm = np.array([-t[1], t[0]])           # into the block
        assert (v @ t < 0) if active else (v @ t > 0)
        assert v @ nrm == pytest.approx(tphi * abs(v @ t), rel=1e-9)
    # between blocks: opening towards block i+1, at phi to the line
    jumps = 0
    for i in range(1, 8):
        jump = vel[i] - vel[i - 1]
        t = _unit(pts[i] - top)
        centroid = (top + pts[i] + pts[i + 1]) / 3.0
        nrm = np.array([-t[1], t[0]])
        if (centroid - top) @ nrm < 0:
            nrm = -nrm
        assert jump @ nrm == pytest.approx(tphi * abs(jump @ t), abs=1e-9)
        jumps += np.hypot(*jump) > 1e-3
    assert jumps >= 3
    # at the wall (moving at speed 1 into the soil, or away from it): the
    # soil rises (passive) or sinks (active) along it and leaves it at delta
    rel = vel[0] - np.array([-1.0 if active else 1.0, 0.0])
    assert (rel[1] < 0) if active else (rel[1] > 0)
    assert rel[0] == pytest.approx(td * abs(rel[1]), rel=1e-9)


def test_inadmissible_mechanism_is_infinite():
    """A wedge so steep that its block would have to push into the wall
    (base at more than 90 - phi - delta) has no admissible velocity."""
    p, d = math.radians(30.0), math.radians(20.0)
    steep = ep._parameters(np.array([[0.05, 1.0]]))
    assert ep._wall_power(steep, 1, p, d, None) == math.inf
    # and a mechanism below a rigid base is refused where one is declared
    deep = ep._parameters(np.array([[1.0, -0.1], [4.0, 1.0]]))
    assert ep._wall_power(deep, 2, p, d, 0.0) == math.inf
    assert ep._wall_power(deep, 2, p, d, None) < math.inf


@pytest.mark.parametrize("phi,delta", [TABLE1, (30.0, 15.0), (30.0, 30.0)])
def test_bounds_bracket_and_order(phi, delta):
    """lower < upper (8 blocks) <= upper (4) <= upper (2) < Coulomb:
    refining the mechanism cannot raise the bound, and with wall friction
    the curved mechanism is strictly better than the plane."""
    lo = ep.passive_lower_bound(phi, delta)
    up = [ep.passive_upper_bound(phi, delta, n=n) for n in (2, 4, 8)]
    assert lo < up[2] <= up[1] + 1e-12 <= up[0] + 2e-12
    assert up[0] < coulomb_n(phi, delta) * (1 - 1e-3)


def test_table1_bracket_is_tight():
    """For the paper's backfill the two bounds lie within 8 % of each
    other (the exact associated value lies between them as far as
    Lancellotta's field is a lower bound), and four blocks are within
    0.2 % of sixteen (the scene's reference uses four)."""
    lo = ep.passive_lower_bound(*TABLE1)
    up4 = ep.passive_upper_bound(*TABLE1, n=4)
    up16 = ep.passive_upper_bound(*TABLE1, n=16)
    assert up16 / lo < 1.08
    assert up4 / up16 - 1.0 < 2e-3
    # Coulomb's plane is above both: 9 % above the upper bound
    assert coulomb_n(*TABLE1) / up16 > 1.08


def test_rigid_base_leaves_table1_mechanism_unchanged():
    """The scene's backfill stands on a rigid base: the best mechanism for
    Table 1 does not reach below the wall's foot, so the limit changes
    nothing."""
    assert ep.passive_upper_bound(*TABLE1, n=4, depth_limit=0.0) == \
        pytest.approx(ep.passive_upper_bound(*TABLE1, n=4), rel=1e-9)


@pytest.mark.parametrize("phi,delta,msg", [
    (23.1, 30.0, r"\[0, phi\] = \[0, 23.1\]"),
    (23.1, -1.0, r"delta must lie in"),
    (0.0, 0.0, r"phi must lie in \(0, 90\)"),
    (50.0, 45.0, r"phi \+ delta = 95 degrees: no passive wedge")])
def test_bad_angles_are_refused(phi, delta, msg):
    with pytest.raises(ValueError, match=msg):
        ep.passive_lower_bound(phi, delta)
    with pytest.raises(ValueError, match=msg):
        ep.passive_upper_bound(phi, delta)


def test_blocks_must_be_a_power_of_two():
    with pytest.raises(ValueError, match="power of two"):
        ep.passive_upper_bound(30.0, 10.0, n=3)


def test_scene_references_skip_bounds_without_a_passive_wedge():
    """A rough wall behind phi = 55 (delta = 0.79 phi, phi + delta >= 90)
    has no passive wedge: the scene's references leave the bounds out
    instead of failing, and keep them for Table 1."""
    from geosph.core.materials import DruckerPrager
    from geosph.analysis.retaining_wall import limit_values
    steep = DruckerPrager(rho=2000, E=26e6, nu=0.3, phi=55, psi=10, c=0)
    assert "upper_bound_Pn" not in limit_values(steep, 5.0, "passive",
                                                0.79 * 55)
    table1 = DruckerPrager(rho=2000, E=26e6, nu=0.3, phi=23.1, psi=10.6, c=0)
    ref = limit_values(table1, 5.0, "passive", TABLE1[1])
    half = 0.5 * 2000 * 9.81 * 25.0
    assert ref["upper_bound_Pn"] == pytest.approx(
        ep.passive_upper_bound(*TABLE1, n=4, depth_limit=0.0) * half)


# -- active ------------------------------------------------------------------
@pytest.mark.parametrize("phi", [20.0, 23.1, 35.0])
def test_smooth_wall_active_bound_is_rankine(phi):
    """Without wall friction Rankine's field is exact: the kinematic bound
    with any number of blocks gives Ka."""
    for n in (1, 4):
        assert ep.active_lower_bound(phi, 0.0, n=n) == pytest.approx(
            rankine_ka(phi), rel=1e-9)


@pytest.mark.parametrize("phi,delta", [TABLE1, (30.0, 15.0), (30.0, 30.0)])
def test_active_one_block_is_coulombs_wedge(phi, delta):
    assert ep.active_lower_bound(phi, delta, n=1) == pytest.approx(
        coulomb_n(phi, delta, active=True), rel=1e-9)


@pytest.mark.parametrize("phi,delta", [TABLE1, (30.0, 30.0)])
def test_active_bounds_order(phi, delta):
    """Coulomb < lower (2 blocks) <= lower (4) <= lower (8) < Rankine:
    wall friction makes the curved mechanism strictly better than the
    plane, and Rankine's stress field -- admissible at a rough wall, which
    may carry no shear -- is a static bound above it.  (That refining
    cannot lower the bound is built in: each refinement starts from the
    last mechanism split.)"""
    lo = [ep.active_lower_bound(phi, delta, n=n) for n in (2, 4, 8)]
    assert coulomb_n(phi, delta, active=True) * (1 + 1e-3) < lo[0]
    assert lo[0] <= lo[1] + 1e-12 <= lo[2] + 2e-12
    assert lo[2] < rankine_ka(phi)


def test_table1_active_bound_near_coulomb():
    """For the paper's backfill the curved mechanism lies 1.1 % above
    Coulomb's plane, and four blocks are within 0.05 % of sixteen."""
    lo4 = ep.active_lower_bound(*TABLE1, n=4)
    lo16 = ep.active_lower_bound(*TABLE1, n=16)
    c = coulomb_n(*TABLE1, active=True)
    assert 1.009 < lo16 / c < 1.012          # 1.0108 measured
    assert 0.0 <= lo16 / lo4 - 1.0 < 5e-4


def test_active_angles():
    """The active wedge exists for phi + delta >= 90 too; delta outside
    [0, phi] is refused as for the passive one."""
    assert ep.active_lower_bound(50.0, 45.0, n=1) == pytest.approx(
        coulomb_n(50.0, 45.0, active=True), rel=1e-9)
    with pytest.raises(ValueError, match=r"\[0, phi\] = \[0, 23.1\]"):
        ep.active_lower_bound(23.1, 30.0)


def test_scene_references_carry_the_active_bound():
    """The active wall's references carry the curved mechanism (four
    blocks on the rigid base), between Coulomb's plane and Rankine's
    field; a cohesive backfill gets none (c = 0 mechanisms only)."""
    from geosph.core.materials import DruckerPrager
    from geosph.analysis.retaining_wall import limit_values
    table1 = DruckerPrager(rho=2000, E=26e6, nu=0.3, phi=23.1, psi=10.6, c=0)
    ref = limit_values(table1, 5.0, "active", TABLE1[1])
    half = 0.5 * 2000 * 9.81 * 25.0
    assert ref["kinematic_Pn"] == pytest.approx(
        ep.active_lower_bound(*TABLE1, n=4, depth_limit=0.0) * half)
    assert ref["coulomb_Pn"] < ref["kinematic_Pn"] < ref["rankine_Pn"]
    assert ref["kinematic_Pv"] == pytest.approx(
        ref["kinematic_Pn"] * math.tan(math.radians(TABLE1[1])))
    cohesive = DruckerPrager(rho=2000, E=26e6, nu=0.3, phi=23.1, psi=10.6,
                             c=10e3)
    assert "kinematic_Pn" not in limit_values(cohesive, 5.0, "active",
                                              TABLE1[1])


# -- bounds under a surface that is not level ----------------------------------
def coulomb_sloped_n(phi, delta, beta, active=False):
    """Coulomb's K_n, vertical wall, backfill rising at ``beta`` (degrees;
    negative: falling away from the wall)."""
    p, d, b = (math.radians(a) for a in (phi, delta, beta))
    s = -1.0 if active else 1.0
    r = math.sqrt(math.sin(p + d) * math.sin(p + s * b)
                  / (math.cos(d) * math.cos(b)))
    return math.cos(p) ** 2 / (1.0 - s * r) ** 2


BOUND_ON = {False: ep.passive_upper_bound_on, True: ep.active_lower_bound_on}
MODES = dict(argnames="active", argvalues=[False, True],
             ids=["passive", "active"])


@pytest.mark.parametrize(**MODES)
def test_level_surface_is_the_level_bound(active):
    """A level Surface reproduces the level mechanism to the digit."""
    level = ep.Surface([0.0, 10.0], [1.0, 1.0])
    k, _ = BOUND_ON[active](level, *TABLE1, n=4)
    flat = ep.active_lower_bound if active else ep.passive_upper_bound
    assert k == pytest.approx(flat(*TABLE1, n=4, depth_limit=0.0), rel=1e-12)


@pytest.mark.parametrize(**MODES)
@pytest.mark.parametrize("beta", [-10.0, -5.0, 5.0, 10.0])
def test_one_block_on_a_slope_is_coulombs_wedge(beta, active):
    """On a plane backfill inclined at beta the one-block mechanism is
    Coulomb's sloped wedge (the cap between the block's top line and the
    surface counted, positive and negative)."""
    s = ep.Surface([0.0, 5.0], [1.0, 1.0 + 5.0 * math.tan(math.radians(beta))])
    k1, _ = BOUND_ON[active](s, *TABLE1, n=1)
    assert k1 == pytest.approx(coulomb_sloped_n(*TABLE1, beta, active),
                               rel=1e-9)


@pytest.mark.parametrize(**MODES)
def test_point_weights_price_the_mechanism(active):
    """The force of a mechanism priced with point weights -- a fine grid
    of cells of unit weight filling the soil under a curved surface -- is
    the force from the blocks' areas (K_n gamma H^2 / 2 with gamma = 1, H
    = 1); the grid's cells cut by the blocks' edges leave 1e-5 of it
    (passive) and 3e-5 (active, smaller blocks), against 1e-2 for the cap
    over the last block.  Behind the active wall the surface rises, more
    steeply at the wall (a subsided backfill)."""
    if active:
        s = ep.Surface([0.0, 0.3, 0.8, 10.0], [1.0, 1.02, 1.04, 1.06])
    else:
        s = ep.Surface([0.0, 2.0, 4.0, 10.0], [1.0, 0.97, 0.95, 0.9])
    k, x = BOUND_ON[active](s, *TABLE1, n=4)
    # the active blocks are smaller (0.4 of the unit area against 3):
    # finer cells, over the 2 H their wedge reaches
    g, reach = (0.002, 2.0) if active else (0.005, 10.0)
    X, Y = np.meshgrid(np.arange(g / 2, reach, g),
                       np.arange(g / 2, 1.1, g))
    X, Y = X.ravel(), Y.ravel()
    soil = Y < np.interp(X, s.x, s.y)
    f, w = ep.mechanism_force(x, 4, *TABLE1, s, X[soil], Y[soil],
                              np.full(soil.sum(), g * g), active=active)
    assert f == pytest.approx(0.5 * k, rel=1e-4 if active else 3e-5)
    assert len(w) == 4 and (w > 0).all()
    # a mechanism that does not fit is refused
    with pytest.raises(ValueError, match="not admissible"):
        ep.mechanism_force(x, 4, *TABLE1,
                           ep.Surface([0.0, 0.2, 10.0], [1.0, 0.05, 0.05]),
                           X, Y, np.ones_like(X), active=active)


def test_surface_admissibility():
    """Corners above the surface and lines from the top corner through the
    air are refused; a surface must start at the top corner and rise above
    the base."""
    drop = ep.Surface([0.0, 0.05, 5.0], [1.0, 0.9, 0.88])
    # corners: foot, one inner corner, the corner on the surface
    shallow = np.array([[0.0, 0.0], [3.0, 0.8], [4.0, 0.885]])
    assert not drop.holds(shallow)          # the line (0, 1)-(3, 0.8) leaves
    deep = np.array([[0.0, 0.0], [0.2, 0.3], [4.0, 0.885]])
    assert drop.holds(deep)
    above = np.array([[0.0, 0.0], [3.0, 0.95], [4.0, 0.885]])
    assert not drop.holds(above)            # an inner corner in the air
    beyond = np.array([[0.0, 0.0], [4.5, 0.5], [4.0, 0.885]])
    assert not drop.holds(beyond)           # past the surface corner
    far = np.array([[0.0, 0.0], [0.2, 0.3], [5.5, 0.88]])
    assert not drop.holds(far)              # past the measured surface
    # a fan opened above the level: a base running back towards the wall
    # over a dip in the surface
    hump = ep.Surface([0.0, 0.1, 0.3, 1.0, 3.0], [1.0, 1.5, 1.2, 1.6, 1.6])
    back = np.array([[0.0, 0.0], [0.5, 0.5], [0.95, 1.56], [0.12, 1.15],
                     [2.0, 1.6]])
    assert not hump.holds(back)
    # the last block turned the other way (its corner on the surface seen
    # below the corner before it): not a block of the fan
    rising = ep.Surface([0.0, 0.3, 0.8, 10.0], [1.0, 1.02, 1.04, 1.06])
    flipped = np.array([[0.0, 0.0], [1.503, 1.038], [3.458, 1.046]])
    assert not rising.holds(flipped)
    with pytest.raises(ValueError, match=r"\(x, y\) = \(0, 1\)"):
        ep.Surface([0.0, 1.0], [0.9, 0.9])
    with pytest.raises(ValueError, match="x must increase"):
        ep.Surface([0.0, 1.0, 0.5], [1.0, 0.9, 0.9])


def test_surface_seen_from_top():
    """Filling the shadows: the surface is raised where the top corner
    cannot see it and nowhere lowered; the directions from the top then
    fall steadily with distance, and the mechanism the drop at the wall
    shuts out fits under the filled surface.  A surface the top corner
    sees whole (level, rising, or a bulge falling ever faster) is left as
    it is."""
    drop = ep.Surface([0.0, 0.05, 2.0, 5.0], [1.0, 0.9, 0.89, 0.88])
    seen = drop.seen_from_top()
    assert (seen.y >= drop.y).all() and seen.y[1] > drop.y[1] + 0.05
    angles = np.arctan2(seen.x[1:], 1.0 - seen.y[1:])
    assert (np.diff(angles) <= 1e-12).all()
    shallow = np.array([[0.0, 0.0], [3.0, 0.8], [4.0, seen.height(4.0)]])
    assert seen.holds(shallow)
    for x, y in (([0.0, 10.0], [1.0, 1.0]), ([0.0, 5.0], [1.0, 1.3]),
                 ([0.0, 2.0, 4.0], [1.0, 0.98, 0.9])):
        s = ep.Surface(x, y)
        assert np.allclose(s.seen_from_top().y, s.y, rtol=0, atol=1e-12)
    # above the top corner (directions past 90 deg): a line from the top
    # into the soil under the far rise would pass through the air over the
    # dip before it; the dip is filled to the line from the top to the rise
    # (direction 180 - atan 2 deg, as steep as to the first point)
    dip = ep.Surface([0.0, 0.1, 0.3, 1.0], [1.0, 1.05, 1.02, 1.5])
    seen = dip.seen_from_top()
    assert seen.y[1] == pytest.approx(1.05) and seen.y[3] == 1.5
    assert seen.y[2] == pytest.approx(1.0 + 0.3 * 0.5)
    assert seen.fan == pytest.approx(math.pi - math.atan(2.0))


@pytest.mark.parametrize(**MODES)
def test_air_under_the_filled_surface_weighs_nothing(active):
    """Under a surface filled over a drop at the wall the blocks' areas
    count the filling; the soil's own weights do not: a grid filling the
    filled surface prices the mechanism at its area bound, the same grid
    under the real surface lower (passive: less to lift; active: less to
    hold), by the weight of the filling the blocks hold, at most."""
    raw = ep.Surface([0.0, 0.05, 2.0, 5.0], [1.0, 0.9, 0.89, 0.88])
    seen = raw.seen_from_top()
    k, x = BOUND_ON[active](seen, *TABLE1, n=4)
    g = 0.004
    X, Y = np.meshgrid(np.arange(g / 2, 5, g), np.arange(g / 2, 1.0, g))
    X, Y = X.ravel(), Y.ravel()
    w = np.full(X.shape, g * g)
    full = Y < np.interp(X, seen.x, seen.y)
    real = Y < np.interp(X, raw.x, raw.y)
    f_full, _ = ep.mechanism_force(x, 4, *TABLE1, seen, X[full], Y[full],
                                   w[full], active=active)
    f_real, _ = ep.mechanism_force(x, 4, *TABLE1, seen, X[real], Y[real],
                                   w[real], active=active)
    assert f_full == pytest.approx(0.5 * k, rel=1e-4)
    filling = (full & ~real).sum() * g * g
    assert 0.0 < f_full - f_real
    assert f_full - f_real < filling * max(
        abs(v[1]) for v in _velocities(x, seen, active))


def _velocities(x, surface, active):
    vel = []
    ep._wall_power(x, 4, math.radians(TABLE1[0]), math.radians(TABLE1[1]),
                   None, active, velocities=vel, surface=surface)
    return vel


def test_level_mechanisms_are_kept_between_runs(tmp_path, monkeypatch):
    """The level backfill's best mechanism is kept on disk: a second run
    asking for it reads it back (the search is not repeated); a damaged
    store is searched again and rewritten; an empty GEOSPH_CACHE_DIR keeps
    nothing."""
    monkeypatch.setenv("GEOSPH_CACHE_DIR", str(tmp_path))
    k, x = ep.active_mechanism(23.1, 20.0, n=2, depth_limit=0.0)
    files = list(tmp_path.glob("mechanisms-*.json"))
    assert len(files) == 1
    real = ep._best_mechanism

    def no_search(*args, **kwargs):
        raise AssertionError("searched again")
    monkeypatch.setattr(ep, "_best_mechanism", no_search)
    k2, x2 = ep.active_mechanism(23.1, 20.0, n=2, depth_limit=0.0)
    assert k2 == k and np.array_equal(x2, x)
    # another question is searched
    with pytest.raises(AssertionError, match="searched again"):
        ep.active_mechanism(23.1, 20.0, n=2, depth_limit=None)
    monkeypatch.setattr(ep, "_best_mechanism", real)
    files[0].write_text("{not json")
    assert ep.active_mechanism(23.1, 20.0, n=2, depth_limit=0.0)[0] == k
    assert str(k) in files[0].read_text()
    monkeypatch.setenv("GEOSPH_CACHE_DIR", "")
    assert ep._store_path() is None
    assert ep.active_mechanism(23.1, 21.0, n=2, depth_limit=0.0)[0] > 0
    assert "21.0" not in files[0].read_text()
