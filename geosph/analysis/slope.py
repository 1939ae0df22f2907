"""The slope scene's results from its output files: the crest's
displacement history (``crest.csv``), the runout, the infinite-slope
factor of safety of the cohesionless case, and ``slope.png``."""
import csv
import json
import math
import os

import numpy as np
from pysph.solver.utils import get_files, load

from geosph.io.files import one_per_step
from geosph.analysis.references import surface_material

__all__ = ["analyse", "headline", "slope_surface", "is_crest",
           "crest_history", "CREST_WIDTH"]



#: crest particles: the top row within this many metres of the crest edge
CREST_WIDTH = 0.5


def slope_surface(x, height, crest, angle):
    """Height of the ground surface above ``x`` (crest, face, then 0)."""
    t = math.tan(math.radians(angle))
    return np.clip(height - (np.asarray(x) - crest) * t, 0.0, height)


def is_crest(soil, height, crest, dx):
    """The crest particles: the top row (by reference position), within
    ``CREST_WIDTH`` of the crest edge."""
    return (soil.y0 > height - dx) & (soil.x0 > crest - CREST_WIDTH) & \
        (soil.x0 < crest)


def crest_history(files, params):
    """``[(t, mean crest displacement)]`` from output files."""
    out = []
    for f in files:
        data = load(f)
        soil = data["arrays"]["soil"]
        sel = is_crest(soil, params["height"], params["crest"], params["dx"])
        out.append((float(data["solver_data"]["t"]),
                    float(np.hypot(soil.ux[sel], soil.uy[sel]).mean())))
    return out


def analyse(directory):
    """``geosph analyse slope_self_weight DIR``: ``crest.csv``,
    ``slope.png`` and the summary's metrics from the output files."""
    files = one_per_step(get_files(directory, "slope_self_weight"))
    if not files:
        raise ValueError("no slope_self_weight output files in %s"
                         % directory)
    with open(os.path.join(directory, "params.json")) as f:
        params = json.load(f)
    hist = crest_history(files, params)
    with open(os.path.join(directory, "crest.csv"), "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["time", "crest_displacement"])
        w.writerows(hist)
    last = load(files[-1])["arrays"]["soil"]
    mat = surface_material(params)   # the top layer's, where layered
    toe = params["crest"] + params["height"] / math.tan(
        math.radians(params["angle"]))
    summary = dict(
        scene="slope_self_weight", parameters=params,
        t_final=hist[-1][0], crest_displacement_final=hist[-1][1],
        crest_history=hist,
        max_displacement=float(np.hypot(last.ux, last.uy).max()),
        runout=float(last.x.max() + 0.5 * params["dx"] - toe),
        infinite_slope_fs_c0=math.tan(math.radians(mat["phi"])) /
        math.tan(math.radians(params["angle"])))
    _plot(last, params, os.path.join(directory, "slope.png"), hist)
    return summary


def headline(summary):
    """The run's result in one line: the crest's final displacement and
    the infinite-slope factor of safety of a cohesionless slope."""
    return ("crest displacement %.4g m at t = %.3g s (factor of safety, "
            "infinite slope, c = 0: %.3g)"
            % (summary["crest_displacement_final"], summary["t_final"],
               summary["infinite_slope_fs_c0"]))


def _plot(soil, params, path, hist):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig, (ax, bx) = plt.subplots(1, 2, figsize=(10, 3.6),
                                 gridspec_kw=dict(width_ratios=[2, 1]))
    d = np.hypot(soil.ux, soil.uy)
    sc = ax.scatter(soil.x, soil.y, c=d, s=6, cmap="viridis")
    xs = np.linspace(0, soil.x.max() + 1, 200)
    ax.plot(xs, slope_surface(xs, params["height"], params["crest"],
                              params["angle"]), "k--", lw=0.8,
            label="initial surface")
    ax.set_aspect("equal")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.legend(loc="upper right", fontsize=8)
    fig.colorbar(sc, ax=ax, label="displacement [m]", shrink=0.8)
    m = surface_material(params)
    ax.set_title("slope %g deg, phi %g deg, c %g kPa, t = %.2f s"
                 % (params["angle"], m["phi"], m["c"] / 1e3, hist[-1][0]),
                 fontsize=9)
    t, u = zip(*hist)
    bx.plot(t, u, "o-", ms=3)
    bx.set_xlabel("t [s]")
    bx.set_ylabel("crest displacement [m]")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
