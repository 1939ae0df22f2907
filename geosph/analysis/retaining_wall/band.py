"""The shear band behind the wall: band centres slice by slice, the
surface angle, the chain that says a band is traced, and the strain
levels a contour reaches.
"""
import math

import numpy as np

from geosph.analysis.fields import principal_axis_tilt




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
