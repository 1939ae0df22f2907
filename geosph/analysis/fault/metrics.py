"""``analyse``: a fault run's series of outputs read once, the critical
slip, surface angles, profiles and the summary (with its figures).
"""
import csv
import json
import math
import os

import numpy as np
from pysph.solver.utils import get_files, load

from geosph.analysis.references import band_angles, surface_material
from geosph.analysis.fault.band import (BAND_FRACTION, CONTOUR_LEVELS,
                                        WINDOW, accumulated_band, band_climb,
                                        band_increment, band_mask,
                                        band_origin, contour_reaches_surface,
                                        joined_to_tip, marker_continuity,
                                        reaches_top, surface_band, top_row)
from geosph.analysis.fault.plots import all_figures
from geosph.io.files import one_per_step


#: slip window of the plastic strain increment, as a fraction of H
WINDOW_SLIP = 0.0125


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


def surface_profile(soil, params):
    """``(x, dy)`` of the top row, ordered by ``x``."""
    top = top_row(soil, params)
    order = np.argsort(soil.x[top])
    return (np.asarray(soil.x[top][order]),
            np.asarray(soil.y[top][order] - soil.y0[top][order]))


def references(params):
    active = params["regime"] == "extension"
    m = surface_material(params)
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
        summary["figures"] = all_figures(directory, params,
                                                     series, prof, rows)
    return summary


#: why the Cole & Lade (1984) log-spiral overlay is absent
COLE_LADE_NOTE = ("not drawn: the log-spiral equations of Cole and Lade "
                  "(1984) are not reproduced in the paper and could not be "
                  "found in the sources available to geosph")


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
