"""Figures of the fault-propagation scene (the layout of the paper's
Figures 6, 7, 11, 12, 16 and 17), drawn from the output files."""
import math
import os

import numpy as np

from geosph.io.fields import mean_stress, von_mises_q
from geosph.analysis.fields import reference_angle_lines
from geosph.analysis.references import (band_angles, run_layers,
                                        surface_material)

__all__ = ["all_figures", "fields_figure", "stress_figure",
           "profiles_figure", "band_angle_figure", "band_growth_figure"]


def _plt():
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    return plt


def _nearest(series, slip):
    return min(series, key=lambda s: abs(s[0] - slip))


#: marker-layer colours, alternating so neighbouring layers differ
LAYER_COLOURS = ["#1f77b4", "#ff7f0e", "#2ca02c", "#d62728", "#9467bd",
                 "#8c564b", "#e377c2", "#bcbd22", "#17becf", "#7f7f7f"]


def _field(ax, soil, wall, values, dx, cmap, title, vmin=None, vmax=None,
           xlim=None, discrete=False):
    """A particle field drawn on the Delaunay triangles of the particles
    (triangles with an edge longer than 1.8 dx -- across the free surface
    or a gap -- are left out); walls as grey dots."""
    from matplotlib.tri import Triangulation
    tri = Triangulation(soil.x, soil.y)
    t = tri.triangles
    px, py = soil.x[t], soil.y[t]
    edge = np.max(np.hypot(px - np.roll(px, 1, axis=1),
                           py - np.roll(py, 1, axis=1)), axis=1)
    tri.set_mask(edge > 1.8 * dx)
    ax.scatter(wall.x, wall.y, s=1.0, c="0.55", marker="s", lw=0)
    values = np.asarray(values, dtype=float)
    if discrete:
        sc = ax.tripcolor(tri, facecolors=values[t].max(axis=1), cmap=cmap,
                          vmin=vmin, vmax=vmax)
    else:
        sc = ax.tripcolor(tri, values, shading="gouraud", cmap=cmap,
                          vmin=vmin, vmax=vmax)
    ax.set_aspect("equal")
    if xlim:
        ax.set_xlim(*xlim)
    ax.set_title(title, fontsize=9)
    ax.tick_params(labelsize=7)
    return sc


def _interfaces(ax, soil, params):
    """The interfaces of a layered soil where the particles now are: the
    top row of each layer below the first (by the particles' depth at
    the start, ``height - y0``)."""
    layers = run_layers(params)
    if len(layers) < 2:
        return
    depth = params["height"] - soil.y0
    dx = params["dx"]
    z = 0.0
    for l in layers[:-1]:
        z += l["thickness"]
        row = (depth > z) & (depth < z + dx)
        order = np.argsort(soil.x[row])
        ax.plot(soil.x[row][order], soil.y[row][order], "k-", lw=0.8)


def fields_figure(path, params, series, slips, notes=None):
    """Marker layers, ``eps_acc_p``, ``eps_vol`` and vertical velocity at
    the outputs nearest ``slips`` (one row each); ``notes`` maps an
    output's slip to a few words added to its ``eps_acc_p`` title."""
    plt = _plt()
    dx = params["dx"]
    rows = [_nearest(series, s) for s in slips]
    fig, axes = plt.subplots(len(rows), 4, figsize=(18, 2.6 * len(rows)),
                             squeeze=False)
    for r, (slip, soil, wall) in enumerate(rows):
        lab = "d = %.1f m" % slip
        note = (notes or {}).get(slip)
        from matplotlib.colors import ListedColormap
        layers = ListedColormap(LAYER_COLOURS[:int(params["markers"])])
        cols = [(soil.layer, layers, "(a) marker layers, " + lab, None),
                (soil.eps_acc_p, "viridis", "(b) eps_acc_p, " + lab
                 + (", " + note if note else ""), "eps"),
                (soil.eps_vol, "coolwarm", "(c) eps_vol, " + lab, "vol"),
                (soil.v, "coolwarm", "(d) vertical velocity [m/s], " + lab,
                 "v")]
        for c, (vals, cmap, title, kind) in enumerate(cols):
            ax = axes[r, c]
            vmin = vmax = None
            if kind == "eps":
                vmin, vmax = 0.0, max(np.percentile(vals, 99), 1e-6)
            elif kind in ("vol", "v"):
                m = max(np.percentile(np.abs(vals), 99), 1e-12)
                vmin, vmax = -m, m
            if kind is None:
                vmin, vmax = -0.5, params["markers"] - 0.5
            sc = _field(ax, soil, wall, vals, dx, cmap, title, vmin, vmax,
                        discrete=kind is None)
            _interfaces(ax, soil, params)
            if kind is not None:
                fig.colorbar(sc, ax=ax, shrink=0.8).ax.tick_params(
                    labelsize=7)
    layers = run_layers(params)
    if len(layers) > 1:
        soil_text = "layers %s (black: their interfaces)" % " over ".join(
            "%s %s" % (l["name"], "%g m" % l["thickness"] if l["thickness"]
                       else "to the base") for l in layers)
    else:
        soil_text = "c = %g kPa, psi = %g deg" % (layers[0]["c"] / 1e3,
                                                  layers[0]["psi"])
    fig.suptitle("%s, dip %g deg, %s, dx = %g m, V = %g m/s" % (
        params["regime"], params["dip"], soil_text, dx,
        params["slip_velocity"]), fontsize=10)
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    plt.close(fig)
    return path


def principal_direction(soil):
    """Angle [rad] of the major (most compressive) principal stress."""
    return 0.5 * np.arctan2(2.0 * soil.s01, soil.s00 - soil.s11) + \
        0.5 * math.pi


def stress_figure(path, params, series, slip):
    """``p``, ``q`` and the direction of the major principal stress over
    ``eps_acc_p`` around the band (Figure 7)."""
    plt = _plt()
    dx, H = params["dx"], params["height"]
    slip, soil, wall = _nearest(series, slip)
    fig, axes = plt.subplots(1, 3, figsize=(18, 3.4))
    p = -mean_stress(soil) / 1e3
    q = von_mises_q(soil) / 1e3
    _field(axes[0], soil, wall, p, dx, "viridis",
           "(a) p = -tr(sigma)/3 [kPa]")
    _field(axes[1], soil, wall, q, dx, "magma", "(b) q [kPa]")
    for ax in axes[:2]:
        fig.colorbar(ax.collections[-1], ax=ax, shrink=0.8)
    xt = params["x_tip"]
    lim = (xt - 1.4 * H, xt + 0.4 * H)
    near = (soil.x > lim[0]) & (soil.x < lim[1])
    ax = axes[2]
    _field(ax, soil, wall, soil.eps_acc_p, dx, "viridis",
           "(c) major principal stress direction over eps_acc_p",
           0.0, max(np.percentile(soil.eps_acc_p, 99), 1e-6), xlim=lim)
    step = max(1, int(round(2.0 / dx))) if dx < 2.0 else 1
    pick = np.flatnonzero(near)[::step]
    a = principal_direction(soil)[pick]
    ax.quiver(soil.x[pick], soil.y[pick], np.cos(a), np.sin(a),
              headwidth=0, headlength=0, headaxislength=0, pivot="mid",
              scale=60, width=0.0015, color="w")
    fig.suptitle("d = %.1f m" % slip, fontsize=10)
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    plt.close(fig)
    return path


def profiles_figure(path, params, prof, n=6):
    """Normalised surface displacement ``dy/H`` against ``x/H`` at about
    ``n`` slips (Figures 16-17)."""
    plt = _plt()
    H = params["height"]
    slips = np.array([p[0] for p in prof])
    targets = np.linspace(0, slips.max(), n + 1)[1:]
    pick = sorted({int(np.argmin(np.abs(slips - t))) for t in targets})
    fig, ax = plt.subplots(figsize=(7, 4))
    for i in pick:
        slip, x, dy = prof[i]
        ax.plot(x / H, dy / H, label="d = %.1f m (U = %.1f %% H)" % (
            slip, 100 * slip * math.sin(math.radians(params["dip"])) / H))
    ax.axvline(params["x_tip"] / H, color="0.5", ls=":", lw=1)
    ax.set_xlabel("x / H")
    ax.set_ylabel("dy / H")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7)
    ax.set_title("surface displacement, %s, dip %g deg" % (
        params["regime"], params["dip"]), fontsize=10)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def band_angle_figure(path, params, rows):
    """The surface band angle at each output against ``U = d sin(dip)``
    as % H (the paper's Figure 9), from the horizontal and from the
    principal stress axis in the band, and of the band as the accumulated
    plastic strain shows it, with the Coulomb, Arthur and Roscoe
    angles."""
    plt = _plt()
    top = surface_material(params)
    ref = band_angles(top["phi"], top["psi"], params["regime"] == "extension")
    fig, ax = plt.subplots(figsize=(7, 4.5))
    for key, style, label in (
            ("theta_deg", "o-", "from the horizontal"),
            ("theta_to_principal_deg", "s-",
             "from the principal stress axis nearest the horizontal"),
            ("theta_accumulated_deg", "^:",
             "from the horizontal, band of the accumulated strain")):
        pts = [(r["U_over_H_pct"], r[key]) for r in rows
               if r.get(key) is not None]
        if pts:
            u, a = zip(*pts)
            ax.plot(u, a, style, ms=3, label=label)
    reference_angle_lines(ax, ref, digits=1)
    ax.set_xlabel("U = d sin(dip) [% H]")
    ax.set_ylabel(r"band angle at the surface [$^\circ$]")
    ax.set_title("surface band angle, %s, dip %g deg" % (
        params["regime"], params["dip"]), fontsize=10)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def all_figures(directory, params, series, prof, rows):
    """Draw every figure of a run into ``directory``; ``{name: file}``."""
    d = params["slip"]
    out = {}
    out["fields"] = fields_figure(os.path.join(directory, "fields.png"),
                                  params, series, [0.5 * d, d])
    out["stress"] = stress_figure(os.path.join(directory, "stress.png"),
                                  params, series, min(7.0, d))
    out["profiles"] = profiles_figure(
        os.path.join(directory, "profiles.png"), params, prof)
    out["band_angle"] = band_angle_figure(
        os.path.join(directory, "band_angle.png"), params, rows)
    out["band_growth"] = band_growth_figure(
        os.path.join(directory, "band_growth.png"), params, series, rows)
    return {k: os.path.basename(v) for k, v in out.items()}


#: slips of the band-growth figure, as fractions of the critical slip
GROWTH_FRACTIONS = (0.25, 0.5, 0.75, 0.95, 1.0, 1.5)


def band_growth_figure(path, params, series, rows):
    """The band growing from the tip to the surface (the paper's Figure
    6): :func:`fields_figure` at the outputs nearest ``GROWTH_FRACTIONS``
    of the critical slip (of the final slip if the band never reached the
    surface), each ``eps_acc_p`` panel titled with how far the deforming
    band joined to the tip has climbed (``band_climb_over_H``)."""
    d_cr = next((r["slip"] for r in rows if r["reached_surface"]), None)
    scale = d_cr if d_cr is not None else params["slip"]
    slips = []
    for f in GROWTH_FRACTIONS:
        s = _nearest(series, f * scale)[0]
        if s > 0 and s not in slips:
            slips.append(s)
    notes = {}
    for r in rows:
        c = r.get("band_climb_over_H")
        notes[r["slip"]] = ("band at the surface" if r["reached_surface"]
                            else "no band at the tip" if c is None
                            else "band %.0f %% up" % (100 * c))
    return fields_figure(path, params, series, slips or [params["slip"]],
                         notes)
