"""The retaining wall's figures: fields, wall force, band, band angle.
"""

import numpy as np
from pysph.solver.utils import load

from geosph.analysis.fields import reference_angle_lines
from geosph.analysis.retaining_wall.band import PAPER_BAND
from geosph.analysis.retaining_wall.forces import deformed_bound_name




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
            ax.set_xlabel("x [m]", fontsize=7)
            ax.set_ylabel("y [m]", fontsize=7)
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
    # (a layered backfill has no Coulomb wedge of one soil)
    if "coulomb_Pn" in ref:
        ax[0].axhline(ref["coulomb_Pn"] / 1e3, color="k", ls="--",
                      label=r"Coulomb, $\delta$=%.1f$^\circ$"
                      % ref["delta_deg"])
    ax[0].axhline(ref["rankine_Pn"] / 1e3, color="gray", ls=":",
                  label="Rankine" + (", layered" if "band_angles_of_layer"
                                     in ref else ""))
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
    if "coulomb_Pv" in ref:
        ax[1].axhline(ref["coulomb_Pv"] / 1e3 *
                      (1 if mode == "active" else -1),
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
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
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
