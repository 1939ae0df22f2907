"""Analysis of the fault-propagation scene (paper section 5), from the
output files of a run.

Geometry (``applications/fault_propagation.py``): the layer spans
``[0, L] x [0, H]``; the blind fault's tip is at ``(x_tip, 0)`` and the
fault dips at ``theta`` towards ``+x`` (hanging wall on the right).  The
straight upward projection of the fault reaches the surface a distance
``p = H / tan(theta)`` to the left of the fault axis ``x = x_tip``.

Band (the scene's manual page, ``docs/fault_propagation.rst``)
    The band is read from the plastic strain gained over the last
    ``WINDOW_SLIP`` x H of slip (the zone deforming plastically now; the
    accumulated strain keeps bands that have stopped, and the shallow
    zone that yields diffusely at low confinement early in the loading):
    particles whose increment exceeds ``BAND_FRACTION`` of the 99th
    percentile of the increment field, farther than 3 dx from the side
    walls.  Only band particles joined to
    the fault tip (through neighbours closer than 1.5 dx) count.  The tip
    is the corner of the block that protrudes into the layer: the foot
    wall corner ``(x_tip, 0)`` in extension, the hanging wall corner
    ``(x_tip - d cos(theta), d sin(theta))`` in contraction.
Band origin
    At the critical slip, the particle of largest accumulated plastic
    strain in the lower half of the layer; its distance to the tip is
    reported (small when the band grew from the tip).
``d_cr``
    The first output slip at which the band joined to the tip contains a
    particle of the top row (the row that started at the surface).
    Its resolution is the output spacing, recorded in the summary.
    Before it, ``band_climb_over_H`` (per output) says how far that band
    has climbed: the starting height of its highest particle over the top
    row's (1 at the surface).
    ``d_cr_contour`` gives, per level of ``CONTOUR_LEVELS``, the first
    output slip at which the particles whose accumulated plastic strain
    is at least that level join the tip to the top row: the band reaching
    the surface in a contour plot of ``eps_acc_p``.  The 30-degree reverse
    fault at dx 1 m reaches d_cr at 1.9-2.0 m, its 0.001 contour at
    1.6-1.7 m, 0.01 at 2.1 m, 0.05 at 3.0-3.5 m: no level gives the
    paper's 1.0 m, so that is not a matter of reading such a figure.
Surface angle ``Theta`` and rupture position ``s``
    In each horizontal slice (height dx) between 5 % and 35 % of H below
    the surface, the centre of the synthetic band is the increment-weighted
    mean x of the leftmost run of band particles (runs are split by gaps
    wider than 2 dx; the antithetic band of extension lies to the right).
    A straight line through these centres gives ``Theta`` (degrees from
    the horizontal, measured on the foot-wall side; 90 is vertical) and,
    extended to the surface, the rupture point ``x_s``; ``s = x_tip - x_s``
    and ``s / p``.  The ``*_final`` metrics are those of the latest output
    that has a band at the surface (``band_final_slip``).  The expressions
    of Coulomb, Arthur and Roscoe give the angle from the principal stress
    axes, which tilt over a fold and near the fault's tip: each output
    also records
    the inclination of the axis nearest the horizontal in the band
    (``principal_tilt_deg``) and the band's angle from it
    (``theta_to_principal_deg``).  ``theta_accumulated_deg`` and
    ``x_surface_accumulated`` are the same angle and outcrop of the band
    read from the accumulated plastic strain instead of its increment (as
    a figure of ``eps_acc_p`` shows it; one contour, at a level that
    rises with the strain): in contraction the two readings differ by
    several degrees (docs/validation.rst).
Surface profile
    The top row of particles is followed (Lagrangian): ``dy / H`` against
    ``x / H`` at every output slip.
"""
import csv
import json
import math
import os

import numpy as np
from pysph.solver.utils import get_files, load
from scipy.spatial import cKDTree

from geosph.analysis.fields import principal_axis_tilt
from geosph.analysis.references import band_angles
from geosph.io.files import one_per_step

__all__ = ["load_series", "tip_position",
           "band_increment", "joined_to_tip", "surface_band",
           "surface_profile", "marker_continuity", "analyse",
           "BAND_FRACTION"]

#: band particles: increment above this fraction of its 99th percentile
BAND_FRACTION = 0.3
#: slip window of the plastic strain increment, as a fraction of H
WINDOW_SLIP = 0.0125
#: near-surface window for the band angle, fractions of H below the surface
WINDOW = (0.05, 0.35)
#: contour levels of the accumulated plastic strain for ``d_cr_contour``
CONTOUR_LEVELS = (0.001, 0.005, 0.01, 0.02, 0.05, 0.1, 0.2)


def read_params(directory):
    path = os.path.join(directory, "params.json")
    if not os.path.exists(path):
        raise ValueError("%s has no params.json: not a fault_propagation "
                         "output folder" % directory)
    with open(path) as f:
        return json.load(f)


def load_series(directory, params):
    """``[(slip, soil, wall)]`` for every output file of the loading."""
    files = one_per_step(get_files(directory, "fault_propagation"))
    if not files:
        raise ValueError("no fault_propagation output files in %s"
                         % directory)
    out = []
    for f in files:
        data = load(f)
        slip = float(data["solver_data"]["t"]) * params["slip_velocity"]
        out.append((slip, data["arrays"]["soil"], data["arrays"]["wall"]))
    return out


def tip_position(params, slip):
    """Corner of the basement block that protrudes into the layer."""
    if params["regime"] == "extension":
        return params["x_tip"], 0.0
    a = math.radians(params["dip"])
    return params["x_tip"] - slip * math.cos(a), slip * math.sin(a)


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


def surface_band(soil, inc, band, params):
    """Centre line of the synthetic band near the surface.

    Returns ``dict(theta, x_surface, centres, tilt)`` (``theta`` in degrees
    from the horizontal on the foot-wall side, ``None`` if fewer than 3
    slices hold band particles; ``tilt`` the counter-clockwise inclination
    of the principal stress axis nearest the horizontal in the band, from
    which the band lies at ``theta + tilt`` on the foot-wall side)."""
    dx, H = params["dx"], params["height"]
    surf = surface_height(soil, params)
    depth = surf(soil.x) - soil.y
    lo, hi = WINDOW[0] * H, WINDOW[1] * H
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


def surface_profile(soil, params):
    """``(x, dy)`` of the top row, ordered by ``x``."""
    top = top_row(soil, params)
    order = np.argsort(soil.x[top])
    return (np.asarray(soil.x[top][order]),
            np.asarray(soil.y[top][order] - soil.y0[top][order]))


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


def references(params):
    active = params["regime"] == "extension"
    m = params["material"]
    return dict(band_angles(m["phi"], m["psi"], active),
                p=params["height"] / math.tan(math.radians(params["dip"])))


def far_field(soil, params, dy):
    """Mean surface displacement over the outer quarter of each block
    (``dy`` of the top row ordered by ``x``, as :func:`surface_profile`)."""
    L, dx = params["length"], params["dx"]
    top = top_row(soil, params)
    order = np.argsort(soil.x[top])
    x0 = soil.x0[top][order]
    foot = (x0 > 3 * dx) & (x0 < 0.25 * L)
    hang = (x0 > 0.75 * L) & (x0 < L - 3 * dx)
    return float(np.mean(dy[foot])), float(np.mean(dy[hang]))


def analyse(directory, params=None, figures=True):
    """Metrics, ``surface_profile.csv`` and figures of a run; returns the
    summary dict (``metrics``, ``per_output``, ``references``, ...)."""
    params = params or read_params(directory)
    series = load_series(directory, params)
    H = params["height"]
    theta_f = params["dip"]
    refs = references(params)
    rows, prof = [], []
    d_cr = None
    start = None
    contour = {"%g" % lev: None for lev in CONTOUR_LEVELS}
    for k, (slip, soil, wall) in enumerate(series):
        if slip <= 0:
            continue
        for lev in CONTOUR_LEVELS:
            if (contour["%g" % lev] is None
                    and contour_reaches_surface(soil, params, slip, lev)):
                contour["%g" % lev] = slip
        prev = _window_start(series, k, WINDOW_SLIP * H)
        inc = band_increment(soil, prev)
        band = band_mask(soil, inc, params)
        joined = joined_to_tip(soil, band, params, slip)
        reached = reaches_top(soil, joined, params)
        climbed = band_climb(soil, joined, params)
        if reached and d_cr is None:
            d_cr = slip
            start = band_origin(soil, params, slip)
        sb = surface_band(soil, inc, joined, params) if reached else {}
        sa = accumulated_band(soil, params, slip)
        x, dy = surface_profile(soil, params)
        foot, hang = far_field(soil, params, dy)
        xs = sb.get("x_surface")
        s = params["x_tip"] - xs if xs is not None else None
        rows.append(dict(
            slip=slip, U_over_H_pct=100 * slip *
            math.sin(math.radians(theta_f)) / H,
            reached_surface=reached, band_climb_over_H=climbed,
            theta_deg=sb.get("theta"),
            theta_accumulated_deg=sa.get("theta"),
            x_surface_accumulated=sa.get("x_surface"),
            principal_tilt_deg=sb.get("tilt"),
            theta_to_principal_deg=sb["theta"] + sb["tilt"]
            if sb.get("tilt") is not None else None,
            x_surface=xs, s=s, s_over_p=s / refs["p"] if s is not None
            else None, dy_foot_far_over_H=foot / H,
            dy_hanging_far_over_H=hang / H,
            dy_min_over_H=float(dy.min() / H),
            dy_max_over_H=float(dy.max() / H),
            marker_jump=marker_continuity(soil, params, band)))
        prof.append((slip, x, dy))
    if start is None and rows:
        start = band_origin(series[-1][1], params, series[-1][0])
    write_profiles(os.path.join(directory, "surface_profile.csv"), prof,
                   params)
    last = rows[-1] if rows else {}
    measured = [r for r in rows if r["theta_deg"] is not None]
    # the latest output with a band at the surface (a cohesive layer can
    # open a tension crack there that carries no plastic strain)
    band_last = measured[-1] if measured else {}
    thetas = [r["theta_deg"] for r in measured]
    metrics = dict(
        d_cr=d_cr, d_cr_over_H=d_cr / H if d_cr is not None else None,
        d_cr_resolution=_resolution(rows, d_cr),
        d_cr_contour=contour,
        band_start=start, theta_final_deg=band_last.get("theta_deg"),
        theta_first_deg=thetas[0] if thetas else None,
        theta_to_principal_final_deg=band_last.get("theta_to_principal_deg"),
        s_final=band_last.get("s"),
        s_over_p_final=band_last.get("s_over_p"),
        band_final_slip=band_last.get("slip"),
        dy_hanging_far_over_H=last.get("dy_hanging_far_over_H"),
        dy_foot_far_over_H=last.get("dy_foot_far_over_H"),
        dy_min_over_H=last.get("dy_min_over_H"),
        dy_max_over_H=last.get("dy_max_over_H"),
        marker_jump_final=last.get("marker_jump"))
    summary = dict(scene="fault_propagation", params=params,
                   references=refs, metrics=metrics, per_output=rows,
                   rules=dict(band_fraction=BAND_FRACTION,
                              window_fraction_of_H=list(WINDOW),
                              cole_lade=COLE_LADE_NOTE))
    if figures:
        from geosph.analysis import fault_plots
        summary["figures"] = fault_plots.all_figures(directory, params,
                                                     series, prof, rows)
    return summary


#: why the Cole & Lade (1984) log-spiral overlay is absent
COLE_LADE_NOTE = ("not drawn: the log-spiral equations of Cole and Lade "
                  "(1984) are not reproduced in the paper and could not be "
                  "found in the sources available to geosph")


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


def _window_start(series, k, window):
    """The soil of the latest output at least ``window`` of slip before
    output ``k`` (``None``: the start of the loading)."""
    slip = series[k][0]
    for j in range(k - 1, -1, -1):
        if series[j][0] <= slip - window + 1e-9:
            return series[j][1]
    return None


def _resolution(rows, d_cr):
    if d_cr is None:
        return None
    slips = [r["slip"] for r in rows]
    i = slips.index(d_cr)
    return d_cr - (slips[i - 1] if i > 0 else 0.0)


def write_profiles(path, prof, params):
    H, xt = params["height"], params["x_tip"]
    with open(path, "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["slip_m", "x_m", "x_over_H", "x_from_axis_over_H",
                    "dy_over_H"])
        for slip, x, dy in prof:
            for xi, di in zip(x, dy):
                w.writerow(["%.6g" % slip, "%.6g" % xi, "%.6g" % (xi / H),
                            "%.6g" % ((xi - xt) / H), "%.6g" % (di / H)])
