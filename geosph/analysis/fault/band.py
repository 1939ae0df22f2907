"""The fault scene's shear band from output files: the plastic strain
gained between outputs, the band joined to the fault tip, its climb,
where and at what angle it reaches the surface, the marker layers'
continuity.
"""
import math

import numpy as np
from scipy.spatial import cKDTree

from geosph.analysis.fields import principal_axis_tilt


#: band particles: increment above this fraction of its 99th percentile
BAND_FRACTION = 0.3


#: contour levels of the accumulated plastic strain for ``d_cr_contour``
CONTOUR_LEVELS = (0.001, 0.005, 0.01, 0.02, 0.05, 0.1, 0.2)


def _by_start(soil):
    """Indices that order a soil array by each particle's start position
    (``x0``, ``y0``): the same particle at the same place in every output
    of a run, whatever order a file holds them in (an MPI run's files
    hold each rank's particles in turn, and particles change rank)."""
    return np.lexsort((np.asarray(soil.y0), np.asarray(soil.x0)))


def band_increment(soil, previous):
    """Plastic strain gained since ``previous`` (an earlier soil array of
    the same run, or ``None``: since the start), per particle of ``soil``
    in its order; particles are matched by their start position."""
    e = np.asarray(soil.eps_acc_p, dtype=float)
    if previous is None:
        return e.copy()
    now, then = _by_start(soil), _by_start(previous)
    inc = np.empty_like(e)
    inc[now] = e[now] - np.asarray(previous.eps_acc_p, dtype=float)[then]
    return inc


def band_mask(soil, inc, params):
    """Band particles: increment above ``BAND_FRACTION`` of its 99th
    percentile, away from the side walls."""
    ref = np.percentile(inc, 99.0)
    if not ref > 0:
        return np.zeros(len(inc), dtype=bool)
    return (inc > BAND_FRACTION * ref) & _away_from_side_walls(soil, params)


def _away_from_side_walls(soil, params):
    """Particles that started farther than 3 dx from the side walls."""
    dx, L = params["dx"], params["length"]
    return (soil.x0 > 3 * dx) & (soil.x0 < L - 3 * dx)


def joined_to_tip(soil, mask, params, slip):
    """Band particles connected to the fault tip (neighbours closer than
    1.5 dx), as a boolean mask."""
    dx = params["dx"]
    idx = np.flatnonzero(mask)
    out = np.zeros(len(mask), dtype=bool)
    if len(idx) == 0:
        return out
    pts = np.column_stack([soil.x[idx], soil.y[idx]])
    tx, ty = tip_position(params, slip)
    seeds = np.flatnonzero(np.hypot(pts[:, 0] - tx, pts[:, 1] - ty)
                           < 3.0 * dx)
    if len(seeds) == 0:
        return out
    tree = cKDTree(pts)
    seen = np.zeros(len(idx), dtype=bool)
    seen[seeds] = True
    stack = list(seeds)
    while stack:
        i = stack.pop()
        for j in tree.query_ball_point(pts[i], 1.5 * dx):
            if not seen[j]:
                seen[j] = True
                stack.append(j)
    out[idx[seen]] = True
    return out


def top_row(soil, params):
    """The particles that started the loading at the surface: the highest
    of each lattice column (positions at the start of loading, so after
    the settling, which lowers a 40 m layer by about half a metre)."""
    dx = params["dx"]
    col = np.floor(soil.x0 / dx).astype(int)
    col -= col.min()
    top = np.full(col.max() + 1, -np.inf)
    np.maximum.at(top, col, soil.y0)
    return soil.y0 > top[col] - 0.5 * dx


def reaches_top(soil, joined, params):
    """Whether the particles of ``joined`` include one of the top row."""
    return bool(np.any(joined & top_row(soil, params)))


def contour_reaches_surface(soil, params, slip, level):
    """Whether the particles whose accumulated plastic strain is at least
    ``level`` (away from the side walls) join the fault tip to the top row:
    the band reaching the surface as a contour plot of ``eps_acc_p`` at
    that level shows it."""
    mask = ((np.asarray(soil.eps_acc_p) >= level)
            & _away_from_side_walls(soil, params))
    joined = joined_to_tip(soil, mask, params, slip)
    return reaches_top(soil, joined, params)


def band_climb(soil, joined, params):
    """How far the band joined to the tip has climbed, as a fraction of
    the layer: the starting height of its highest particle over that of
    the top row (Lagrangian, like the top row; 1 once it holds a particle
    of the top row, ``None`` without a band)."""
    if not np.any(joined):
        return None
    if reaches_top(soil, joined, params):
        return 1.0
    return float(np.max(soil.y0[joined]) / np.max(soil.y0))


def accumulated_band(soil, params, slip):
    """:func:`surface_band` of the band as a figure of the accumulated
    plastic strain shows it (the paper's figures): band particles by the
    rule of :func:`band_mask` applied to ``eps_acc_p`` itself, joined to
    the tip; ``{}`` if they do not reach the top row."""
    acc = band_increment(soil, None)
    joined = joined_to_tip(soil, band_mask(soil, acc, params), params, slip)
    if not reaches_top(soil, joined, params):
        return {}
    return surface_band(soil, acc, joined, params)


def surface_height(soil, params):
    """``f(x)``: the current surface, from the particles of the top row."""
    top = top_row(soil, params)
    order = np.argsort(soil.x[top])
    xs, ys = soil.x[top][order], soil.y[top][order] + 0.5 * params["dx"]
    return lambda x: np.interp(x, xs, ys)


def surface_band(soil, inc, band, params, window=None):
    """Centre line of the synthetic band near the surface (between the
    depths of ``window``, fractions of H below the surface; default
    :data:`WINDOW`).

    Returns ``dict(theta, x_surface, centres, tilt)`` (``theta`` in degrees
    from the horizontal on the foot-wall side, ``None`` if fewer than 3
    slices hold band particles; ``tilt`` the counter-clockwise inclination
    of the principal stress axis nearest the horizontal in the band, from
    which the band lies at ``theta + tilt`` on the foot-wall side)."""
    dx, H = params["dx"], params["height"]
    surf = surface_height(soil, params)
    depth = surf(soil.x) - soil.y
    window = WINDOW if window is None else window
    lo, hi = window[0] * H, window[1] * H
    centres = []
    for z in np.arange(lo, hi, dx):
        sel = np.flatnonzero(band & (depth >= z) & (depth < z + dx))
        if len(sel) == 0:
            continue
        sel = sel[np.argsort(soil.x[sel])]
        x = soil.x[sel]
        cut = np.flatnonzero(np.diff(x) > 2.0 * dx)
        run = sel[: cut[0] + 1] if len(cut) else sel
        w = inc[run]
        centres.append((float(np.sum(w * soil.x[run]) / np.sum(w)),
                        float(np.mean(soil.y[run]))))
    res = dict(theta=None, x_surface=None, centres=centres, tilt=None)
    if len(centres) < 3:
        return res
    c = np.array(centres)
    b, a = np.polyfit(c[:, 1], c[:, 0], 1)       # x = a + b y
    res["theta"] = math.degrees(math.atan2(1.0, -b))
    # the principal stress axis nearest the horizontal, over the soil
    # within h of the centre line in the window
    h = params.get("hdx", 1.5) * dx
    near = (depth >= lo) & (depth < hi) & (np.abs(soil.x - (a + b * soil.y))
                                          < h)
    res["tilt"] = principal_axis_tilt(soil, near)
    xs = c[np.argmax(c[:, 1]), 0]
    for _ in range(3):
        xs = a + b * float(surf(xs))
    res["x_surface"] = float(xs)
    return res


def marker_continuity(soil, params, band=None):
    """Largest jump [m] of a marker-layer interface between neighbouring
    columns (width 2 dx), over columns holding no band particle: small
    (about dx) when the layers stay continuous away from the band."""
    dx = params["dx"]
    width = 2.0 * dx
    col = np.floor(soil.x / width).astype(int)
    skip = set(col[band]) if band is not None else set()
    skip |= {c - 1 for c in skip} | {c + 1 for c in skip}
    inside = _away_from_side_walls(soil, params)
    worst = 0.0
    for k in range(1, int(params["markers"])):
        prev = None
        for c in range(col.min(), col.max() + 1):
            sel = (col == c) & inside
            if c in skip or not np.any(sel):
                prev = None
                continue
            below = sel & (soil.layer < k)
            above = sel & (soil.layer >= k)
            if not (np.any(below) and np.any(above)):
                prev = None
                continue
            level = 0.5 * (soil.y[below].max() + soil.y[above].min())
            if prev is not None:
                worst = max(worst, abs(level - prev))
            prev = level
    return worst


def band_origin(soil, params, slip):
    """Where the band started: the largest accumulated plastic strain in
    the lower half of the layer (away from the side walls), at ``slip``
    (the critical slip).  Strain piles up longest where the band began."""
    lower = (soil.y < 0.5 * params["height"]) & \
        _away_from_side_walls(soil, params)
    i = int(np.argmax(np.where(lower, soil.eps_acc_p, -1.0)))
    tx, ty = tip_position(params, slip)
    return dict(slip=slip, x=float(soil.x[i]), y=float(soil.y[i]),
                distance_to_tip=float(math.hypot(soil.x[i] - tx,
                                                 soil.y[i] - ty)))


#: near-surface window for the band angle, fractions of H below the surface
WINDOW = (0.05, 0.35)


def tip_position(params, slip):
    """Corner of the basement block that protrudes into the layer."""
    if params["regime"] == "extension":
        return params["x_tip"], 0.0
    a = math.radians(params["dip"])
    return params["x_tip"] - slip * math.cos(a), slip * math.sin(a)
