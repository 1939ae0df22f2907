"""How far a softening layer's shear band has softened while it climbs
from the fault tip to the surface, and the band's angle against depth.

A softening layer (``[layer.softening]`` of a material file) loses
strength between the accumulated plastic strains ``strain_peak`` and
``strain_residual`` (the latter scaled by ``reference_spacing / dx``,
docs/theory.rst eq. S2).  Whether that lets the rupture reach the surface
sooner depends on how much of the band has softened by then.  The
functions here read that from the output files of a fault run, with the
band of :mod:`geosph.analysis.fault.band` (the increment band joined to
the tip):

* :func:`band_strength`: per slice of the layer's height, the band's
  particles, their median friction angle and the fractions past the
  peak strain and at the residual strain;
* :func:`linking_segment`: the particles that join the band to the
  surface at the critical slip, read one output earlier (how strained
  and how strong the part that completes the rupture was just before);
* :func:`band_angles_by_depth`: the band's inclination in a window near
  the tip and in one near the surface;
* :func:`diagnose`: all of these over a run's outputs.
"""
import math

import numpy as np

from geosph.analysis.fault.band import (_by_start, band_increment,
                                        band_mask, joined_to_tip,
                                        reaches_top, surface_band)
from geosph.analysis.fault.metrics import _window_start
from geosph.core.material_file import SOFTENING_KEYS, Softening

#: windows of depth below the surface, as fractions of H, for the band's
#: angle near the surface and near the tip (the surface one is the scene's
#: ``WINDOW``)
DEPTH_WINDOWS = dict(surface=(0.05, 0.35), tip=(0.6, 0.9))

#: slices of the layer's height for :func:`band_strength`
PARTS = 5


def residual_strain(softening, dx):
    """The accumulated plastic strain at which a run at spacing ``dx``
    reaches the residual strength, for ``softening`` as a dict of the
    ``[layer.softening]`` keys
    (:meth:`~geosph.core.material_file.Softening.residual_strain_at`)."""
    table = {k: softening.get(k) for k in SOFTENING_KEYS}
    return Softening(**table).residual_strain_at(dx)


def _friction(soil, params):
    """Each particle's current friction angle: the ``phi`` output of a
    softening run, the layer's constant one otherwise."""
    if "phi" in soil.properties:
        return np.asarray(soil.phi, dtype=float)
    return np.full(soil.get_number_of_particles(),
                   float(params["material"]["phi"]))


def _height(soil):
    """Each particle's starting height as a fraction of the top row's."""
    y0 = np.asarray(soil.y0, dtype=float)
    return y0 / y0.max()


def _slices(h, phi, eps, sel, strain_peak, strain_res, parts):
    """Rows of :func:`band_strength` from per-particle arrays."""
    rows = []
    for k in range(parts):
        lo, hi = k / parts, (k + 1) / parts
        s = sel & (h >= lo) & ((h < hi) if k < parts - 1 else (h <= hi))
        n = int(s.sum())
        rows.append(dict(
            lower=lo, upper=hi, n=n,
            phi_median=float(np.median(phi[s])) if n else None,
            eps_median=float(np.median(eps[s])) if n else None,
            past_peak=float(np.mean(eps[s] > strain_peak)) if n else None,
            at_residual=float(np.mean(eps[s] >= strain_res)) if n
            else None))
    return rows


def band_strength(soil, band, params, strain_peak, strain_res, parts=PARTS):
    """The band's state per slice of the layer's height (``parts`` equal
    slices of the starting height, from the base up): rows of
    ``dict(lower, upper, n, phi_median, eps_median, past_peak,
    at_residual)``, the last two the fractions of the slice's band
    particles whose accumulated plastic strain exceeds ``strain_peak``
    and reaches ``strain_res`` (``None`` where the slice holds none)."""
    return _slices(_height(soil), _friction(soil, params),
                   np.asarray(soil.eps_acc_p, dtype=float), band,
                   strain_peak, strain_res, parts)


def linking_segment(before, band_before, now, band_now, params,
                    strain_peak, strain_res, parts=PARTS):
    """The particles of ``band_now`` (the band joined to the tip at an
    output of soil ``now``) that were not in ``band_before`` (that at the
    previous output, soil ``before``), read at the previous output, per
    slice of the height as :func:`band_strength`.  At the critical slip
    they are the part of the band that completed the rupture, and the
    rows say how strained and how strong it was just before."""
    now_order, then_order = _by_start(now), _by_start(before)
    # the previous output's band and fields in the present one's order
    was = np.empty(len(band_now), dtype=bool)
    was[now_order] = band_before[then_order]
    eps = np.empty(len(band_now))
    eps[now_order] = np.asarray(before.eps_acc_p, dtype=float)[then_order]
    phi = np.empty(len(band_now))
    phi[now_order] = _friction(before, params)[then_order]
    return _slices(_height(now), phi, eps, band_now & ~was, strain_peak,
                   strain_res, parts)


def band_angles_by_depth(soil, inc, band, params, windows=None):
    """The band's inclination (degrees from the horizontal on the foot
    wall side, as :func:`~geosph.analysis.fault.band.surface_band`) fitted
    in each window of depth (fractions of H below the surface) of
    ``windows`` (default :data:`DEPTH_WINDOWS`): ``{name: theta or
    None}``."""
    windows = windows or DEPTH_WINDOWS
    return {name: surface_band(soil, inc, band, params, window=w)["theta"]
            for name, w in windows.items()}


def band_at(series, k, params, window_slip):
    """``(increment, joined)`` at output ``k`` of ``series``: the plastic
    strain gained over the last ``window_slip`` of slip and the band
    joined to the tip, as the scene's analysis reads them."""
    slip, soil = series[k][0], series[k][1]
    inc = band_increment(soil, _window_start(series, k, window_slip))
    return inc, joined_to_tip(soil, band_mask(soil, inc, params), params,
                              slip)


def held_from(slips, reached):
    """The first of ``slips`` from which the band reaches the surface at
    every later output (``reached``, one flag per output; ``None`` if it
    does not at the last): ``d_cr`` read as the slip at which the band
    holds at the surface, not one that touches it and leaves again, as a
    diffuse burst of plastic flow across the layer can."""
    held = None
    for slip, r in zip(slips, reached):
        if not r:
            held = None
        elif held is None:
            held = slip
    return held


def diagnose(series, params, softening, window_slip, until=None):
    """The band's softening over a run's outputs ``series`` (``[(slip,
    soil, wall)]``, :func:`~geosph.analysis.fault.metrics.load_series`),
    read with the strains of ``softening`` (a ``[layer.softening]`` table
    as a dict; a run without softening is read with the same strains, for
    comparison).  ``window_slip``: the increment's slip window [m].

    Returns ``dict(strain_peak, strain_residual (scaled), d_cr,
    d_cr_held (:func:`held_from`), first_band_past_peak,
    first_band_at_residual, rows, at_d_cr, before_d_cr, linking,
    angles)``: per output up to ``until`` (default:
    0.5 m of slip past ``d_cr``) the band's size, climb and fractions past
    the peak and at the residual strain; the strength per slice at
    ``d_cr`` and one output before; the linking segment; and the band's
    angle near the tip and near the surface at ``d_cr`` and at the last
    output."""
    e0 = float(softening["strain_peak"])
    e1 = residual_strain(softening, params["dx"])
    out = dict(strain_peak=e0, strain_residual=e1, d_cr=None,
               d_cr_held=None, first_band_past_peak=None,
               first_band_at_residual=None,
               rows=[], at_d_cr=None, before_d_cr=None, linking=None,
               angles={})
    previous = None        # (soil, joined) of the previous output
    last = None
    slips, reached_at = [], []
    for k, (slip, soil, _wall) in enumerate(series):
        if slip <= 0:
            continue
        inc, joined = band_at(series, k, params, window_slip)
        reached = reaches_top(soil, joined, params)
        slips.append(slip)
        reached_at.append(reached)
        eps = np.asarray(soil.eps_acc_p, dtype=float)[joined]
        n = int(joined.sum())
        if n and out["first_band_past_peak"] is None and np.any(eps > e0):
            out["first_band_past_peak"] = slip
        if n and out["first_band_at_residual"] is None and \
                np.any(eps >= e1):
            out["first_band_at_residual"] = slip
        stop = until if until is not None else (
            out["d_cr"] + 0.5 if out["d_cr"] is not None else math.inf)
        if slip <= stop + 1e-9:
            h = _height(soil)[joined]
            out["rows"].append(dict(
                slip=slip, reached=reached, n=n,
                climb=float(h.max()) if n else None,
                past_peak=float(np.mean(eps > e0)) if n else None,
                at_residual=float(np.mean(eps >= e1)) if n else None))
        if reached and out["d_cr"] is None:
            out["d_cr"] = slip
            out["at_d_cr"] = band_strength(soil, joined, params, e0, e1)
            if previous is not None:
                out["before_d_cr"] = band_strength(previous[0], previous[1],
                                                   params, e0, e1)
                out["linking"] = linking_segment(previous[0], previous[1],
                                                 soil, joined, params, e0,
                                                 e1)
            out["angles"]["d_cr"] = band_angles_by_depth(soil, inc, joined,
                                                         params)
        previous = (soil, joined)
        last = (slip, soil, inc, joined)
    out["d_cr_held"] = held_from(slips, reached_at)
    if last is not None and reached_at[-1]:
        out["angles"]["final"] = dict(
            band_angles_by_depth(last[1], last[2], last[3], params),
            slip=last[0])
    return out
