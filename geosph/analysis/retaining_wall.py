"""Analysis of the retaining-wall scene (paper section 4): wall forces,
shear band, limit-equilibrium references and figures, all from output files.

Wall force
    The force the soil exerts on each wall particle is the reaction of the
    soil-wall pair terms of the momentum equation (symmetric SPH: each pair
    force is equal and opposite), evaluated with PySPH from the output
    state: ``F_w = m_w sum_f m_f [(sigma_w + sigma_f)/(rho_w rho_f) +
    Pi_wf] grad_w W_wf`` plus the contact force (the same
    :class:`MomentumEquation`, :class:`MonaghanArtificialViscosity` and
    :class:`WallContact` the run uses, with the wall as destination and no
    gravity; the contact acts only on soil nearer a wall particle than
    0.6 dx, which the retaining wall's soil never comes).  Summed over the mobile wall it gives, per
    metre of wall (plane strain), ``P_n`` (horizontal, positive when the
    soil pushes the wall away from the backfill) and ``P_v`` (vertical,
    positive downwards: the soil dragging the wall down).

Retained height
    Behind a wall moving away the backfill subsides at the wall (13 cm at
    0.16 m of movement at dx = 0.1), so ``P_n`` keeps falling at the limit
    state: ``wall_force.csv`` records the height of soil against the wall
    (:func:`retained_height`) and the summary the normal coefficient on it,
    ``Kn_retained_final = P_n / (gamma H_r^2 / 2)``, with the wall friction
    the force mobilises (``atan(P_v / P_n)``) and, for the active wall, the
    kinematic bound at that friction (``kinematic_Kn_mobilised_delta``).

Deformed backfill
    Pushed in, the wedge heaves (0.5-0.9 m by 0.8 m at dx = 0.1) and
    ``P_n`` rises past the limit-analysis values of the level backfill;
    pulled away, the backfill subsides at the wall.
    :func:`deformed_bound` prices the curved mechanism on the deformed
    state of an output: the kinematic bound
    (:func:`geosph.analysis.earth_pressure.passive_upper_bound_on`, ``..
    active_lower_bound_on``) with the top corner where the surface meets
    the wall, the surface of the particles' columns, and the blocks'
    weights summed from the particles (dilated soil is lighter than
    ``gamma`` times its area), at the wall friction the force mobilises.
    The summary lists it at quarters of the movement (``deformed_bound``).

Shear band (the scene's manual page, ``docs/retaining_wall.rst``)
    Band particles: ``eps_acc_p`` above half the 99th percentile of the
    field, away from the walls (3 dx).  In each horizontal slice (height dx)
    the band centre is the strain-weighted mean x of band particles within
    1.5 h of the slice's strain maximum.  The surface angle is the slope
    of a straight line x(y) fitted to the centres between 10 % and 50 % of
    H below the surface (x is the measured coordinate of each centre), in
    degrees from the horizontal; none is reported unless the field
    concentrates and the centres chain over half the slices
    (``FINAL_TRACED``; ``band_traced_fraction_final``).  Onset and tracing
    are read from the plastic strain gained between two outputs (where the
    soil is yielding now): localisation onset is the first output whose
    increment peaks above five times its mean; the band is fully traced at
    the first output whose increment has a chain of band centres, each
    within 2 h of the one below (:func:`band_chain`), in 90 % of the
    slices from 10 % to 90 % of H.
Contour trace
    A figure of the accumulated plastic strain shows the band later: the
    band deforms along its whole length from the first millimetres, but
    its strain builds up with the slip, fastest at the toe, so a contour
    at a fixed level grows from the toe towards the surface.
    :func:`strain_traced` traces the band on the particles above a level
    (the same chain, the same 90 %), and ``strain_traced_displacement``
    records, per level of ``STRAIN_LEVELS``, the first output at which it
    runs that far (to about 0.82-0.9 H).  Pulled away (Table 1, dx 0.1,
    0.01 m/s) the 0.05, 0.08 and 0.1 contours do so at 0.045, 0.075 and
    0.10 m (the paper's band is fully traced at 0.08 m); pushed in, at
    0.10, 0.15 and 0.20 m, and 0.5 at 0.525 m (the paper: 0.65 m): no
    one level gives both of the paper's displacements
    (``benchmarks/band_contour_trace.py``).
Deforming band
    At every output where the increment is traced so, as it was at the
    output before, the same surface fit on the chain's centres gives
    the angle of the band deforming now
    (``band_history``, ``band_angle.png``; the last in the metrics).
    The accumulated strain keeps the bands of earlier stages, so its angle
    mixes them: pushed in (Table 1, dx 0.1, 0.01 m/s), the deforming band
    turns from 37-38 deg at 0.05-0.1 m through Arthur's 36.6 (at about
    0.16 m) and Coulomb's 33.5 (0.28 m) to 28.6 deg at 0.8 m, where the
    accumulated field gives 31.8; pulled away (to 0.16 m) it stays at
    51.2-52.8 deg.  The expressions of Coulomb, Arthur and Roscoe give
    the band's angle from the principal stress axes, which tilt in a
    heaving wedge: :func:`principal_tilt` measures the axis nearest the
    horizontal in the band (``principal_tilt_deg``).  Measured from it the
    passive band stays at 39.0-40.7 deg while that axis tilts from -1.1 to
    -11.4 deg, the active one at 50.0-52.0 deg: Roscoe's 39.7 and 50.3
    (the medians at dx 0.15-0.25 passive and 0.05-0.2 active lie within
    1 deg of them; single outputs scatter more at the coarser
    settings).  Coaxial plastic flow puts a band along its
    zero-extension direction at that angle: a check of the flow rule.
"""
import csv
import json
import math
import os

import numpy as np
from pysph.solver.utils import get_files, load

from geosph.analysis.fields import principal_axis_tilt, reference_angle_lines
from geosph.analysis.earth_pressure import (Surface, active_lower_bound,
                                            active_lower_bound_on, coulomb_k,
                                            mechanism_corners,
                                            mechanism_force,
                                            passive_lower_bound,
                                            passive_upper_bound,
                                            passive_upper_bound_on)
from geosph.core.constants import GRAVITY
from geosph.core.materials import DruckerPrager
from geosph.core.scheme import ALPHA, BETA, CONTACT_DISTANCE, GeoScheme
from geosph.analysis.references import band_angles, rankine_ka, rankine_kp
from geosph.io.files import one_per_step, output_count

__all__ = ["MOBILE", "WallForce", "band_centres", "band_angle",
           "strain_traced", "STRAIN_LEVELS",
           "limit_values", "at_rest_force", "retained_height",
           "mobilised_delta", "backfill_surface", "deformed_bound",
           "analyse"]

#: ``part`` code of the mobile wall (the left wall of :func:`box_walls`)
MOBILE = 1
G = GRAVITY



def output_files(directory, fname="retaining_wall"):
    return one_per_step(get_files(directory, fname))


# -- forces ----------------------------------------------------------------
class WallForce:
    """The force the soil exerts on a wall part, from the arrays of output
    files, with the run's own artificial viscosity (``alpha``, ``beta``)
    and contact range (``contact_distance``, a fraction of ``dx``).  One
    PySPH evaluator is built and reused for every file of a run."""

    def __init__(self, material, dx, part=MOBILE, alpha=ALPHA, beta=BETA,
                 contact_distance=CONTACT_DISTANCE):
        self.material = material
        self.dx = dx
        self.part = part
        self.alpha, self.beta = alpha, beta
        self.contact_distance = contact_distance
        self.ev = None

    @classmethod
    def of_run(cls, params, material):
        """The force as the run of ``params.json`` computed it (a run
        recorded before its numerics were: the defaults it ran with)."""
        numerics = {k: params[k] for k in ("alpha", "beta",
                                           "contact_distance")
                    if params.get(k) is not None}
        return cls(material, params["dx"], **numerics)

    @staticmethod
    def _arrays(arrays):
        soil, wall = arrays["soil"], arrays["wall"]
        for p in ("bl00", "bl01", "bl10", "bl11", "au", "av", "aw"):
            if p not in wall.properties:
                wall.add_property(p)
        return soil, wall

    def __call__(self, arrays):
        """``(Fx, Fy)`` [N/m] on the wall particles of ``part``; ``arrays``
        as an output file's ``load(f)["arrays"]`` (the wall gets the
        evaluator's properties)."""
        soil, wall = self._arrays(arrays)
        if self.ev is None:
            from pysph.base.kernels import WendlandQuintic
            from pysph.sph.equation import Group
            from pysph.tools.sph_evaluator import SPHEvaluator
            from geosph.core.equations import (MomentumEquation,
                                               MonaghanArtificialViscosity,
                                               WallContact)
            scheme = GeoScheme(["soil"], ["wall"], self.material, self.dx,
                               contact_distance=self.contact_distance)
            eqs = [Group(equations=[
                MomentumEquation(dest="wall", sources=["soil"], gx=0.0,
                                 gy=0.0),
                MonaghanArtificialViscosity(
                    dest="wall", sources=["soil"],
                    c0=self.material.sound_speed, alpha=self.alpha,
                    beta=self.beta),
                WallContact(dest="wall", sources=["soil"],
                            r0=scheme.contact_range(),
                            D=scheme.contact_strength())])]
            # post-processing on the host also after an --opencl run
            self.ev = SPHEvaluator([soil, wall], eqs, dim=2,
                                   kernel=WendlandQuintic(dim=2),
                                   backend="cython")
        else:
            self.ev.update_particle_arrays([soil, wall])
        self.ev.evaluate(t=0.0, dt=0.0)
        sel = wall.part == self.part
        return (float(np.sum(wall.m[sel] * wall.au[sel])),
                float(np.sum(wall.m[sel] * wall.av[sel])))


def force_row(force, data, velocity):
    """The row ``(t, wall displacement, P_n, P_v, Fx, Fy)`` of one loaded
    output file (``data = load(f)``).  The soil is on the +x side of the
    mobile wall in both modes, so it pushes the wall towards -x:
    ``P_n = -Fx``; ``P_v = -Fy`` is positive when the soil drags the wall
    down."""
    t = float(data["solver_data"]["t"])
    fx, fy = force(data["arrays"])
    return (t, velocity * t, -fx, -fy, fx, fy)


def retained_height(soil, wall_x, dx):
    """Height of the soil against the mobile wall (face at ``wall_x``): the
    highest soil particle within 2 dx of the face, plus dx/2.  Behind a wall
    moving away the backfill subsides, behind one pushed in it heaves."""
    near = soil.x < wall_x + 2.0 * dx
    return float(soil.y[near].max() + 0.5 * dx) if near.any() else 0.0


def mobilised_delta(pn, pv):
    """Wall friction angle the force mobilises, ``atan(|P_v| / P_n)``, in
    degrees (None without a normal force)."""
    return math.degrees(math.atan2(abs(pv), pn)) if pn > 0.0 else None


def backfill_surface(soil, wall_x, dx, length):
    """The backfill's surface in front of the wall face at ``wall_x``, as a
    :class:`geosph.analysis.earth_pressure.Surface` in units of the retained height
    ``H_w`` (:func:`retained_height`), and ``H_w``: the top particle of
    each column dx wide, plus dx/2, from 2 dx off the face (nearer, the
    columns make ``H_w``) to the far wall, seen from the top corner
    (:meth:`~geosph.analysis.earth_pressure.Surface.seen_from_top`: where the
    surface drops from soil dragged up the wall, the shadow behind that
    soil is filled)."""
    hw = retained_height(soil, wall_x, dx)
    col = np.floor((soil.x - wall_x) / dx).astype(int)
    ok = (col >= 2) & (soil.x < length)
    top = np.full(col[ok].max() + 1 if ok.any() else 0, -np.inf)
    np.maximum.at(top, col[ok], soil.y[ok])
    k = np.nonzero(np.isfinite(top))[0]
    x = np.concatenate(([0.0], (k + 0.5) * dx)) / hw
    y = np.concatenate(([hw], top[k] + 0.5 * dx)) / hw
    return Surface(x, y).seen_from_top(), hw


def deformed_bound(soil, wall_x, dx, length, phi, delta, active=False, n=4,
                   start=None):
    """Kinematic bound of ``P_n`` (N/m) of the deformed backfill ``soil``
    (a particle array of an output; wall face at ``wall_x``): passive, an
    upper bound; ``active``, a lower bound.  The best mechanism under the
    measured surface (found with a uniform unit weight), priced with the
    particles' weights, which carry the dilation.  Returns a dict: ``Pn``
    (the bound), ``wall_height`` (of the soil against the wall),
    ``delta_deg`` and ``Kn`` (the mechanism's coefficient for a uniform
    soil, per ``gamma H_w^2 / 2``) and ``corners`` (the mechanism's, in
    units of ``H_w``).  The search starts from ``start`` (an earlier
    output's ``corners``) or
    refines from one block, and is the quick one (on a measured surface
    a longer one does not narrow the 0.1-0.4 % by which searches from other
    starts differ).  Angles in degrees; the mechanism stays above the
    wall's rigid base."""
    surface, hw = backfill_surface(soil, wall_x, dx, length)
    best = active_lower_bound_on if active else passive_upper_bound_on
    k, params = best(surface, phi, delta, n=n, start=start, quick=True)
    corners = mechanism_corners(params, n, surface)
    pn, _ = mechanism_force(params, n, phi, delta, surface,
                            (soil.x - wall_x) / hw, soil.y / hw, soil.m * G,
                            active=active)
    return dict(Pn=pn, wall_height=hw, delta_deg=delta, Kn=k,
                corners=corners)


# -- band ------------------------------------------------------------------
#: the paper's band angle at the surface (Table 1 backfill, dx = 0.1 m,
#: 0.01 m/s): (wall displacement [m], degrees)
PAPER_BAND = {"active": (0.16, 53.1), "passive": (0.8, 36.2)}


def _region(soil, wall_x, length, dx):
    return (soil.x > wall_x + 3 * dx) & (soil.x < length - 3 * dx)


def band_centres(soil, wall_x, length, height, dx, h, zmin=0.05, zmax=0.95,
                 values=None, threshold=None):
    """Band centre points ``(x, y)`` per horizontal slice between ``zmin H``
    and ``zmax H`` (see module docstring), and the threshold used.
    ``values`` replaces ``eps_acc_p`` (e.g. by its increment);
    ``threshold`` replaces the rule relative to the field (half its 99th
    percentile) by a fixed value, a contour level: then only particles
    above it place and weight the centres."""
    eps = soil.eps_acc_p if values is None else values
    reg = _region(soil, wall_x, length, dx) & (soil.y0 > 2 * dx)
    if not reg.any():
        return np.zeros((0, 2)), 0.0
    thr = (0.5 * np.percentile(eps[reg], 99) if threshold is None
           else threshold)
    pts = []
    for y0 in np.arange(zmin * height, zmax * height, dx):
        row = reg & (soil.y >= y0) & (soil.y < y0 + dx)
        if not row.any():
            continue
        er = eps[row]
        k = np.argmax(er)
        if er[k] <= thr or thr <= 0:
            continue
        xr = soil.x[row]
        near = (np.abs(xr - xr[k]) < 1.5 * h) & (er > thr)
        xc = np.sum(xr[near] * er[near]) / np.sum(er[near])
        pts.append((xc, y0 + 0.5 * dx))
    return np.array(pts).reshape(-1, 2), thr


def band_angle(pts, height, top=0.1, bottom=0.5):
    """Slope of the band centre line near the surface, degrees from the
    horizontal, with the fitted line ``(dxdy, x0)``: ``x = x0 + dxdy y``;
    ``None`` when fewer than 3 centres lie in the window.

    Each centre is the band's x in a slice of fixed height y, so x is the
    measured (scattered) quantity and the line is fitted as x(y), as the
    fault analysis does.  Fitted as y(x), the scatter of the centres
    flattened the angle (least squares shrinks the slope of a fit against
    a scattered variable): 0.3 deg at dx = 0.1 (51.57 instead of 51.89
    deg), 1.2-1.4 deg for a 53.1-degree band whose centres scatter
    0.1 m (tests/test_retaining_wall.py)."""
    if len(pts) == 0:
        return None, None
    y = pts[:, 1]
    sel = (y > (1 - bottom) * height) & (y < (1 - top) * height)
    if sel.sum() < 3:
        return None, None
    d, c = np.polyfit(pts[sel, 1], pts[sel, 0], 1)
    angle = 90.0 if d == 0 else math.degrees(math.atan(1.0 / abs(d)))
    return float(angle), (float(d), float(c))


def principal_tilt(soil, line, height, h, top=0.1, bottom=0.5):
    """Inclination [deg, counter-clockwise] of the principal stress axis
    nearest the horizontal, averaged over the soil within ``h`` of the
    fitted band line ``x = x0 + dxdy y`` in the fit's window (``top`` to
    ``bottom`` of ``height`` below the surface).  The major principal
    stress in a passive wedge, the minor in an active one: a band at the
    surface angle ``Theta`` lies at ``Theta - tilt`` from that axis, the
    angle the Coulomb, Arthur and Roscoe expressions give."""
    d, c = line
    y = soil.y
    near = ((y > (1 - bottom) * height) & (y < (1 - top) * height)
            & (np.abs(soil.x - (c + d * y)) < h))
    return principal_axis_tilt(soil, near)


#: share of the slices whose band centres must continue for a trace
TRACED = 0.9


def _theil_sen(y, x):
    """Slope dx/dy of ``x`` against ``y``: the median of the slopes of all
    pairs (a second band's centres drag it less than a least-squares
    line)."""
    dy = y[None, :] - y[:, None]
    dxs = x[None, :] - x[:, None]
    pair = np.triu(np.abs(dy) > 0, 1)
    return float(np.median(dxs[pair] / dy[pair])) if pair.any() else 0.0


def _longest_chain(r, y, step, gap):
    """Indices of the longest subsequence of ``r`` (at heights ``y``, in
    increasing order) whose consecutive members differ by less than
    ``step`` and lie at most ``gap`` apart in height."""
    longest = np.ones(len(r), dtype=int)
    before = np.full(len(r), -1)
    for i in range(len(r)):
        for j in range(i):
            if (y[i] - y[j] <= gap and abs(r[i] - r[j]) < step
                    and longest[j] + 1 > longest[i]):
                longest[i], before[i] = longest[j] + 1, j
    chain = [int(np.argmax(longest))]
    while before[chain[-1]] >= 0:
        chain.append(int(before[chain[-1]]))
    return chain[::-1]


def band_chain(pts, height, dx, h, lo=0.1, hi=0.9):
    """Indices (into ``pts``, the centres of :func:`band_centres`, one per
    slice of height ``dx``, bottom up) of the longest chain of centres
    between ``lo H`` and ``hi H``, each within 2 h of the one below it --
    in x, or once the band's inclination (a robust slope of all centres)
    is taken out: a band at 30 deg advances 1.7 dx from one slice to the
    next, and its centres scatter by about h -- and at most one slice
    passed over between them (a stray centre, the pushed wall's toe; a
    longer gap would let the chain hop between two bands)."""
    inside = np.flatnonzero((pts[:, 1] >= lo * height)
                            & (pts[:, 1] < hi * height)) if len(pts) else \
        np.zeros(0, dtype=int)
    if len(inside) < 2:
        return inside
    x, y = pts[inside, 0], pts[inside, 1]
    best = []
    for slope in (0.0, _theil_sen(y, x)):
        chain = _longest_chain(x - slope * y, y, 2.0 * h, 2.0 * dx + 1e-9)
        if len(chain) > len(best):
            best = chain
    return inside[best]


def _chain_share(chain, height, dx, lo=0.1, hi=0.9, zmin=0.05):
    """Share of the centres :func:`band_centres` (slices from ``zmin H``)
    can place between ``lo H`` and ``hi H`` that lie on ``chain``."""
    y = np.arange(zmin * height, height, dx) + 0.5 * dx   # as band_centres
    n = int(np.count_nonzero((y >= lo * height) & (y < hi * height)))
    return min(1.0, len(chain) / n) if n else 0.0


def traced_fraction(pts, height, dx, h, lo=0.1, hi=0.9):
    """Share of the centres between ``lo H`` and ``hi H`` that lie on the
    band's chain (:func:`band_chain`)."""
    return _chain_share(band_chain(pts, height, dx, h, lo, hi), height, dx,
                        lo, hi)


#: contour levels of the accumulated plastic strain at which the band's
#: trace is recorded (``strain_traced_displacement``)
STRAIN_LEVELS = (0.01, 0.02, 0.05, 0.08, 0.1, 0.2, 0.3, 0.5)


def strain_traced(soil, wall_x, length, height, dx, h, levels=STRAIN_LEVELS):
    """For each contour level of ``eps_acc_p``, whether the band is above
    it from the toe to near the surface: a chain of centres
    (:func:`band_chain`; each the strain-weighted mean x of the particles
    above the level near the slice's peak) in a share ``TRACED`` of the
    slices from 10 % to 90 % of H, so the contour may end at about 0.82 H
    -- the band a contour plot of the accumulated plastic strain at that
    level shows running from the toe to the surface.  A field that does not
    concentrate (:func:`localised`) has no band at any level."""
    if not localised(soil.eps_acc_p, soil, wall_x, length, dx):
        return [False] * len(levels)
    out = []
    for level in levels:
        pts, _ = band_centres(soil, wall_x, length, height, dx, h,
                              threshold=level)
        share = _chain_share(band_chain(pts, height, dx, h), height, dx)
        out.append(bool(share >= TRACED))
    return out


#: the final angle needs a chain of band centres over at least this share
#: of the slices: the accumulated field of a band (the pushed wall's, at
#: 0.8 m, mixes its stages: 0.75) and not a few scattered centres of a
#: backfill that has barely yielded (0.12 after a 0.02 m push at dx 0.25)
FINAL_TRACED = 0.5


def surface_angle(soil, wall_x, length, height, dx, h):
    """The band of the accumulated plastic strain and its surface angle:
    ``(angle, line, centres, threshold, traced_share)``.  An angle only
    for a band: the field concentrates (:func:`localised`) and the
    centres chain over ``FINAL_TRACED`` of the slices (a few scattered
    centres of a backfill that has barely yielded fit a line too);
    otherwise ``angle`` and ``line`` are ``None``."""
    pts, thr = band_centres(soil, wall_x, length, height, dx, h)
    share = _chain_share(band_chain(pts, height, dx, h), height, dx)
    angle = line = None
    if localised(np.asarray(soil.eps_acc_p), soil, wall_x, length, dx) \
            and share >= FINAL_TRACED:
        angle, line = band_angle(pts, height)
    return angle, line, pts, thr, share


def localised(values, soil, wall_x, length, dx):
    """The field concentrates: its maximum exceeds 5 times its mean."""
    reg = _region(soil, wall_x, length, dx)
    e = values[reg]
    return bool(len(e) and e.max() > 1e-6 and e.max() > 5 * e.mean())


def _ordered(soil):
    """Particles in a fixed order (by reference position): MPI output files
    need not keep the order from one file to the next."""
    return np.lexsort((soil.y0, soil.x0))


# -- references --------------------------------------------------------------
def at_rest_force(material, height, n=400):
    """``P_n`` per metre of wall of the material's own at-rest state
    (``k0_oedometric`` at each depth, the default K0 start): the integral
    of ``K(z) rho g z`` over the height (``K rho g H^2 / 2`` where ``K``
    does not vary, as without cohesion); midpoint rule, ``n`` slices."""
    import numpy as np
    z = (np.arange(n) + 0.5) * height / n
    sv = material.rho * G * z
    return float(np.sum(material.k0_oedometric(-sv) * sv) * height / n)


def curved_active_kn(phi, delta):
    """The curved active mechanism's ``K_n`` (geosph.analysis.earth_pressure), as
    the scene's references use it: four blocks on the wall's rigid base
    (16 raise it by 0.02 % for Table 1)."""
    return active_lower_bound(phi, delta, n=4, depth_limit=0.0)


def limit_values(material, height, mode, delta):
    """Limit-equilibrium forces per metre of wall and the band angles."""
    active = mode == "active"
    gam = material.rho * G
    half = 0.5 * gam * height ** 2
    phi, psi = material.phi, material.psi
    k_r = rankine_ka(phi) if active else rankine_kp(phi)
    k_c = coulomb_k(phi, delta, active)
    out = dict(
        delta_deg=delta, half_gamma_H2=half,
        rankine_K=k_r, rankine_Pn=k_r * half,
        coulomb_K=k_c, coulomb_Pn=k_c * half * math.cos(math.radians(delta)),
        coulomb_Pv=k_c * half * math.sin(math.radians(delta)),
        at_rest_jaky_Pn=material.k0_jaky * half,
        at_rest_elastic_Pn=material.k0_elastic * half,
        at_rest_material_Pn=at_rest_force(material, height),
        **band_angles(phi, psi, active))
    tan_d = math.tan(math.radians(delta))
    if active and material.c == 0.0 and 0.0 <= delta <= phi:
        # the curved active mechanism (geosph.analysis.earth_pressure): a kinematic
        # lower bound of the associated soil's active force, at or above
        # Coulomb's plane; Rankine's field, admissible at a rough wall, is
        # a static upper bound
        k = curved_active_kn(phi, delta)
        out.update(kinematic_Kn=k, kinematic_Pn=k * half,
                   kinematic_Pv=k * half * tan_d)
    if (not active and material.c == 0.0 and 0.0 <= delta <= phi
            and phi + delta < 90.0):
        # the passive force of the curved failure surface, bracketed by
        # limit analysis (geosph.analysis.earth_pressure); the wall stands on a
        # rigid base, so the mechanism stays above it.  Four blocks: 16
        # lower the upper bound by 0.13 % for Table 1 and take about 20
        # times as long
        for name, k in (("lower", passive_lower_bound(phi, delta)),
                        ("upper", passive_upper_bound(phi, delta, n=4,
                                                      depth_limit=0.0))):
            out["%s_bound_Kn" % name] = k
            out["%s_bound_Pn" % name] = k * half
            out["%s_bound_Pv" % name] = k * half * tan_d
    return out


def reference_delta(material, wall_friction):
    """Wall friction angle for the limit-equilibrium lines: the paper
    compares its rough wall with ``delta = 0.79 phi``."""
    if wall_friction in ("rough", None):
        return 0.79 * material.phi
    if wall_friction in ("free", "free-slip", "smooth"):
        return 0.0
    return float(wall_friction)


# -- the whole analysis ---------------------------------------------------------
def analyse(directory, params=None, figures=True, levels=STRAIN_LEVELS):
    """Recompute ``wall_force.csv``, the metrics and the figures of a run
    from its output files; returns the summary dict (also written by the
    scene).  ``levels``: the contour levels of ``eps_acc_p`` for
    ``strain_traced_displacement``."""
    if params is None:
        with open(os.path.join(directory, "params.json")) as f:
            params = json.load(f)
    mat = DruckerPrager(**params["material"])
    mode, V = params["mode"], params["wall_velocity"]
    H, L, dx = params["height"], params["length"], params["dx"]
    h = params["hdx"] * dx
    files = output_files(directory)
    if not files:
        raise ValueError("no retaining_wall output files in %s" % directory)
    # one pass over the files, each read once (reading is most of the
    # analysis): the wall force, then the band's progress
    force = WallForce.of_run(params, mat)
    sign = -1.0 if mode == "active" else 1.0
    rows = []
    onset = full = None
    history = []
    prev = None
    heights = []
    # the bound of the deformed backfill at quarters of the movement, each
    # search starting from the mechanism of the one before
    bound_at = (list(np.arange(1, 5) / 4.0 * params["wall_displacement"])
                if mat.c == 0.0 else [])
    deformed = []
    mechanism = None
    # the band's progress skips a file written a few steps before the next
    # (the last scheduled output lands just short of the end, where the
    # final state is written): an increment over a few steps says little
    close = _just_before_next(files)
    was_traced = False
    # the first displacement at which a contour of the accumulated strain
    # at each level shows the band from the toe to near the surface
    level_at = {"%g" % lev: None for lev in levels}
    for f, skip in zip(files, close):
        data = load(f)
        r = force_row(force, data, V)
        rows.append(r)
        soil = data["arrays"]["soil"]
        heights.append(retained_height(soil, sign * r[1], dx))
        pending = [lev for lev in levels if level_at["%g" % lev] is None]
        if pending:
            for lev, ok in zip(pending, strain_traced(
                    soil, sign * r[1], L, H, dx, h, pending)):
                if ok:
                    level_at["%g" % lev] = r[1]
        # (outputs land on their displacement to about 1e-4 of it)
        due = False
        while bound_at and r[1] >= bound_at[0] * (1.0 - 1e-3):
            bound_at.pop(0)
            due = True
        if due:
            row = _deformed_row(soil, r, sign * r[1], dx, L, mat.phi, mode,
                                mechanism)
            if row is not None:
                mechanism = row.pop("corners")
                deformed.append(row)
        if skip:
            continue
        order = _ordered(soil)
        eps = soil.eps_acc_p[order]
        if prev is None:
            prev = eps
            continue
        inc = np.empty_like(eps)
        inc[order] = eps - prev       # back to this file's order
        prev = eps
        wall_x = sign * r[1]
        pts, _ = band_centres(soil, wall_x, L, H, dx, h, values=inc)
        chain = band_chain(pts, H, dx, h)
        frac = _chain_share(chain, H, dx)
        loc = localised(inc, soil, wall_x, L, dx)
        if onset is None and loc:
            onset = r[1]
        traced = loc and frac >= TRACED
        if full is None and traced:
            full = r[1]
        # the angle where the band was traced over the whole increment (the
        # first traced increment still holds the yielding that formed it)
        row = dict(wall_displacement=r[1], localised=loc,
                   traced_fraction=frac, band_angle_deg=None,
                   principal_tilt_deg=None)
        if traced and was_traced:
            a, line = band_angle(pts[chain], H)
            if a is not None:
                row["band_angle_deg"] = a
                row["principal_tilt_deg"] = principal_tilt(soil, line, H, h)
        history.append(row)
        was_traced = traced
    with open(os.path.join(directory, "wall_force.csv"), "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["time_s", "wall_displacement_m", "Pn_N_per_m",
                    "Pv_N_per_m", "Fx_N_per_m", "Fy_N_per_m",
                    "retained_height_m"])
        for r, hr in zip(rows, heights):
            w.writerow(["%.6g" % v for v in r + (hr,)])
    # the last file's soil is the final state
    wall_x = sign * rows[-1][1]
    angle, line, pts, thr, final_traced = surface_angle(soil, wall_x, L, H,
                                                        dx, h)
    delta = reference_delta(mat, params.get("wall_friction"))
    ref = limit_values(mat, H, mode, delta)
    # the force on the soil against the wall now: the active backfill
    # subsides, so P_n falls with the retained height even at the limit
    # state (the paper: the wedge's height decreases); its coefficient on
    # that height, against the kinematic bound at the inclination of the
    # wall's resultant (the bound needs only that; the no-slip wall
    # mobilises more than the references' delta)
    kn_retained = (rows[-1][2] / (ref["half_gamma_H2"]
                                  * (heights[-1] / H) ** 2)
                   if heights[-1] > 0.0 else None)
    d_mob = mobilised_delta(rows[-1][2], rows[-1][3])
    if "kinematic_Kn" in ref and d_mob is not None:
        # at most phi (the mechanism's range), to 0.01 deg
        ref["kinematic_delta_deg"] = round(min(d_mob, mat.phi), 2)
        ref["kinematic_Kn_mobilised_delta"] = curved_active_kn(
            mat.phi, ref["kinematic_delta_deg"])
        # the same at the friction the cone mobilises in plane-strain flow
        # (below phi for psi < phi), where the mobilised delta allows it
        phi_ps = round(mat.plane_strain_friction, 2)
        if ref["kinematic_delta_deg"] <= phi_ps:
            ref["plane_strain_friction_deg"] = phi_ps
            ref["kinematic_Kn_flow_friction"] = curved_active_kn(
                phi_ps, ref["kinematic_delta_deg"])
    summary = dict(
        scene="retaining_wall", parameters=params,
        metrics=dict(
            localisation_onset_displacement=onset,
            fully_traced_displacement=full,
            strain_traced_displacement=level_at,
            band_angle_surface_deg=angle,
            band_threshold_eps=thr,
            band_traced_fraction_final=final_traced,
            final_wall_displacement=rows[-1][1],
            Pn_initial=rows[0][2], Pv_initial=rows[0][3],
            Pn_final=rows[-1][2], Pv_final=rows[-1][3],
            retained_height_final=heights[-1],
            Kn_retained_final=kn_retained,
            delta_mobilised_final_deg=d_mob),
        references=ref, band_history=history)
    turning = [b for b in history if b["band_angle_deg"] is not None]
    if turning:
        # the last output with a deforming band's angle (it can be some
        # outputs before the end, where the band is not traced)
        last = turning[-1]
        summary["metrics"].update(
            deforming_band_final_displacement=last["wall_displacement"],
            deforming_band_angle_final_deg=last["band_angle_deg"],
            deforming_band_to_principal_final_deg=(
                last["band_angle_deg"] - last["principal_tilt_deg"]
                if last["principal_tilt_deg"] is not None else None))
    if deformed:
        summary["deformed_bound"] = deformed
        summary["metrics"]["Pn_over_deformed_bound_final"] = (
            deformed[-1]["Pn"] / deformed[-1]["bound_Pn"])
    if figures:
        plot_fields(files, rows, H, L, os.path.join(directory, "fields.png"))
        plot_forces(rows, ref, mode, os.path.join(directory, "wall_force.png"),
                    heights=heights, height=H, deformed=deformed)
        plot_band(soil, pts, line, angle, ref, H, L,
                  os.path.join(directory, "band.png"))
        plot_band_angle(history, angle, rows[-1][1], ref, mode,
                        os.path.join(directory, "band_angle.png"))
    return summary


def _just_before_next(files, share=0.01):
    """For each output file, whether the next one was written less than
    ``share`` of the median spacing of steps later (by the step counts in
    the names)."""
    counts = [output_count(f) for f in files]
    if len(files) < 3 or None in counts:
        return [False] * len(files)
    gaps = np.diff(counts)
    return [bool(g < share * np.median(gaps)) for g in gaps] + [False]


def deformed_bound_name(mode):
    """What :func:`deformed_bound` is for the wall ``mode``, in words."""
    return ("lower bound of the subsided backfill" if mode == "active"
            else "upper bound of the heaved backfill")


def _deformed_row(soil, row, wall_x, dx, length, phi, mode, start=None):
    """:func:`deformed_bound` of one output at the wall friction its force
    mobilises (None where that friction leaves no wedge, or no mechanism
    fits under the surface)."""
    pn, pv = row[2], row[3]
    d_mob = mobilised_delta(pn, pv)
    active = mode == "active"
    if d_mob is None or d_mob > phi or (not active and phi + d_mob >= 90.0):
        return None
    try:
        b = deformed_bound(soil, wall_x, dx, length, phi, round(d_mob, 2),
                           active=active, start=start)
    except ValueError:
        return None
    return dict(wall_displacement=row[1], Pn=pn, delta_deg=b["delta_deg"],
                wall_height=b["wall_height"], bound_Pn=b["Pn"],
                corners=b["corners"])


# -- figures -------------------------------------------------------------------
def _plt():
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    return plt


def plot_fields(files, rows, H, L, png, fractions=(0.0625, 0.25, 0.5, 1.0)):
    """``eps_acc_p`` and ``eps_vol`` at four wall displacements (Figure 2's
    layout: one row per displacement)."""
    plt = _plt()
    d = np.array([r[1] for r in rows])
    picks = sorted(set(int(np.argmin(np.abs(d - f * d[-1])))
                       for f in fractions))
    fig, axes = plt.subplots(len(picks), 2, figsize=(11, 2.2 * len(picks)),
                             squeeze=False)
    for row, k in zip(axes, picks):
        soil = load(files[k])["arrays"]["soil"]
        for ax, prop, cmap in ((row[0], "eps_acc_p", "viridis"),
                               (row[1], "eps_vol", "RdBu_r")):
            val = soil.get(prop)
            if prop == "eps_vol":
                lim = max(np.percentile(np.abs(val), 99), 1e-12)
                sc = ax.scatter(soil.x, soil.y, c=val, s=2, cmap=cmap,
                                vmin=-lim, vmax=lim)
            else:
                sc = ax.scatter(soil.x, soil.y, c=val, s=2, cmap=cmap,
                                vmin=0, vmax=max(np.percentile(val, 99.5),
                                                 1e-12))
            ax.set_aspect("equal")
            ax.set_title("%s at wall displacement %.3f m" % (prop, d[k]),
                         fontsize=8)
            ax.tick_params(labelsize=7)
            fig.colorbar(sc, ax=ax, shrink=0.8)
    fig.tight_layout()
    fig.savefig(png, dpi=110)
    plt.close(fig)


def plot_forces(rows, ref, mode, png, heights=None, height=None,
                deformed=None):
    """``P_n`` and ``P_v`` against wall displacement with the limit lines
    (Figures 3-4); with the retained ``heights`` and the backfill's
    ``height`` (active wall) also ``P_n`` scaled to the full height; with
    ``deformed`` (rows of the summary's ``deformed_bound``) the bound of
    the deformed backfill."""
    plt = _plt()
    d = np.array([r[1] for r in rows])
    pn = np.array([r[2] for r in rows]) / 1e3
    pv = np.array([r[3] for r in rows]) / 1e3
    fig, ax = plt.subplots(1, 2, figsize=(10, 5.6))
    ax[0].plot(d, pn, "o-", ms=3, label="SPH")
    if heights is not None and mode == "active" and min(heights) > 0.0:
        ax[0].plot(d, pn * (height / np.asarray(heights)) ** 2, "s-", ms=2,
                   color="tab:green", label=r"SPH on retained height, "
                   r"$P_n (H/H_r)^2$")
    if "kinematic_Kn_mobilised_delta" in ref:
        ax[0].axhline(ref["kinematic_Kn_mobilised_delta"] * ref["half_gamma_H2"]
                      / 1e3, color="orange", ls=":",
                      label=r"curved mechanism, mobilised $\delta$=%.1f$^\circ$"
                      % ref["kinematic_delta_deg"])
    ax[0].axhline(ref["coulomb_Pn"] / 1e3, color="k", ls="--",
                  label=r"Coulomb, $\delta$=%.1f$^\circ$" % ref["delta_deg"])
    ax[0].axhline(ref["rankine_Pn"] / 1e3, color="gray", ls=":",
                  label="Rankine")
    bounds = "lower_bound_Pn" in ref
    if bounds:
        ax[0].axhspan(ref["lower_bound_Pn"] / 1e3, ref["upper_bound_Pn"] / 1e3,
                      color="orange", alpha=0.3,
                      label="limit analysis, level backfill, lower to "
                      "upper bound")
    if deformed:
        ax[0].plot([b["wall_displacement"] for b in deformed],
                   [b["bound_Pn"] / 1e3 for b in deformed],
                   "^-" if mode == "active" else "v-", color="tab:red", ms=5,
                   label=deformed_bound_name(mode)
                   + r", mobilised $\delta$")
    if "kinematic_Pn" in ref:
        ax[0].axhline(ref["kinematic_Pn"] / 1e3, color="orange", ls="-",
                      label=r"curved mechanism, $\delta$=%.1f$^\circ$ "
                      "(kinematic lower bound)" % ref["delta_deg"])
    ax[0].axhline(ref["at_rest_jaky_Pn"] / 1e3, color="c", ls="-.",
                  label="at rest (Jaky)")
    if "at_rest_material_Pn" in ref:
        ax[0].axhline(ref["at_rest_material_Pn"] / 1e3, color="m", ls="-.",
                      label="at rest (material)")
    ax[0].set_ylabel(r"$P_n$ [kN/m]")
    ax[1].plot(d, pv, "o-", ms=3, label="SPH")
    ax[1].axhline(ref["coulomb_Pv"] / 1e3 * (1 if mode == "active" else -1),
                  color="k", ls="--", label="Coulomb")
    if "kinematic_Pv" in ref:
        ax[1].axhline(ref["kinematic_Pv"] / 1e3, color="orange", ls="-",
                      label=r"curved mechanism, $\delta$=%.1f$^\circ$"
                      % ref["delta_deg"])
    if bounds:
        ax[1].axhspan(-ref["lower_bound_Pv"] / 1e3, -ref["upper_bound_Pv"] / 1e3,
                      color="orange", alpha=0.3,
                      label=r"limit analysis, full $\delta$")
    ax[1].set_ylabel(r"$P_v$ [kN/m] (positive: soil drags the wall down)")
    for a in ax:
        a.set_xlabel("wall displacement [m]")
        # below the panel: inside it the list hid the reference lines
        a.legend(fontsize=7, loc="upper center", ncol=2,
                 bbox_to_anchor=(0.5, -0.16))
        a.grid(alpha=0.3)
    fig.suptitle("%s wall force" % mode, fontsize=10)
    fig.tight_layout()
    fig.savefig(png, dpi=110)
    plt.close(fig)


def plot_band(soil, pts, line, angle, ref, H, L, png):
    """The detected band and its fitted surface line over ``eps_acc_p``."""
    plt = _plt()
    fig, ax = plt.subplots(figsize=(10, 4.5))
    e = soil.eps_acc_p
    sc = ax.scatter(soil.x, soil.y, c=e, s=3, cmap="viridis", vmin=0,
                    vmax=max(np.percentile(e, 99.5), 1e-12))
    fig.colorbar(sc, ax=ax, label=r"$\varepsilon^p_{acc}$")
    if len(pts):
        ax.plot(pts[:, 0], pts[:, 1], "r.", ms=5, label="band centres")
    if line is not None:
        d, c = line
        ys = np.array([0.5 * H, 0.9 * H])
        ax.plot(c + d * ys, ys, "r-", lw=2,
                label=r"fit: $\Theta$ = %.1f$^\circ$" % angle)
    ax.set_title(r"band at the surface: %s; Arthur %.2f$^\circ$, Coulomb "
                 r"%.2f$^\circ$, Roscoe %.2f$^\circ$"
                 % ("%.1f deg" % angle if angle is not None else "not found",
                    ref["arthur_angle"], ref["coulomb_angle"],
                    ref["roscoe_angle"]), fontsize=9)
    ax.set_aspect("equal")
    if len(pts) or line is not None:      # nothing to name before a band
        ax.legend(fontsize=8, loc="lower right")
    fig.tight_layout()
    fig.savefig(png, dpi=110)
    plt.close(fig)


def plot_band_angle(history, final_angle, final_displacement, ref, mode, png):
    """The deforming band's surface angle at each traced output against
    wall displacement, from the horizontal and from the principal stress
    axis in the band, with the accumulated field's final angle and the
    Coulomb, Arthur and Roscoe angles (and the paper's Table 1 value)."""
    plt = _plt()
    fig, ax = plt.subplots(figsize=(7.5, 5.5))
    pts = [(b["wall_displacement"], b["band_angle_deg"]) for b in history
           if b["band_angle_deg"] is not None]
    if pts:
        d, a = zip(*pts)
        ax.plot(d, a, "o-", ms=3, label="band deforming since the previous "
                "output, from the horizontal")
    rel = [(b["wall_displacement"],
            b["band_angle_deg"] - b["principal_tilt_deg"]) for b in history
           if b.get("principal_tilt_deg") is not None]
    if rel:
        d, a = zip(*rel)
        ax.plot(d, a, "s-", ms=3, color="tab:green", label="the same band, "
                "from the principal stress axis nearest the horizontal")
    if final_angle is not None:
        ax.plot([final_displacement], [final_angle], "ks", ms=6,
                label=r"accumulated $\varepsilon^p_{acc}$, final")
    reference_angle_lines(ax, ref)
    paper = PAPER_BAND.get(mode)
    if paper:
        ax.plot([paper[0]], [paper[1]], "r*", ms=10,
                label=r"paper (Table 1), %.1f$^\circ$ at %g m"
                % (paper[1], paper[0]))
    ax.set_xlabel("wall displacement [m]")
    ax.set_ylabel(r"band angle at the surface [$^\circ$]")
    ax.set_title("%s wall: band angle at the surface" % mode, fontsize=10)
    ax.legend(fontsize=7, loc="upper center", bbox_to_anchor=(0.5, -0.13),
              ncol=2)
    ax.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(png, dpi=110)
    plt.close(fig)
