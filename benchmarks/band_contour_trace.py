"""When a contour of the accumulated plastic strain shows the retaining
wall's band running from the toe to near the surface.

geosph traces the band on the strain gained between two outputs, the band
deforming now (``fully_traced_displacement``): it runs from the toe to the
surface within 5-10 mm of wall movement.  The paper's figures show the
accumulated plastic strain (and the volumetric strain); it reports the band
fully traced at 0.08 m (active) and 0.65 m (passive).  A contour at a fixed
level shows the band growing from the toe, where its strain builds up fastest,
towards the surface as the slip goes on (pushed in: along the base, then up
from it), so the displacement at which it carries the band over 90 % of the
slices from 10 % to 90 % of H depends on the level
(``geosph.analysis.retaining_wall.strain_traced``).  This script analyses finished
retaining-wall runs again (none is run here; the analysis rewrites each run's
``wall_force.csv``) at the levels of ``STRAIN_LEVELS`` and writes
``benchmarks/results/band_contour_trace.json``: per run the increment trace,
the displacement at which each level's contour runs that far, and the highest
level that does so by the paper's displacement.

    python benchmarks/band_contour_trace.py RUN_DIR [RUN_DIR ...]
        [--result FILE] [--figure RUN_DIR PNG ...]

``--figure RUN_DIR PNG`` (repeatable) draws, for one of the runs, the
particles above the contour levels 0.05, 0.1 and 0.5 (those it reached)
at a third, two thirds and all of the movement at which each runs that
far (``docs/retaining_wall_{active,passive}_band_contours.png``).
"""
import argparse
import json
import os

import numpy as np

import results_file

HERE = os.path.dirname(os.path.abspath(__file__))
#: fully traced [m] in the paper (section 4) and in Borja and Lai's FEM
#: analysis it quotes (their active wall is smooth)
PAPER = {"active": 0.08, "passive": 0.65}
BORJA_LAI = {"active": 0.06, "passive": 0.2}


def measured(d):
    from geosph.analysis import retaining_wall as retaining
    s = retaining.analyse(d, figures=False)
    m, p = s["metrics"], s["parameters"]
    at = m["strain_traced_displacement"]
    mode = p["mode"]
    by_paper = [float(k) for k, v in at.items()
                if v is not None and v <= PAPER[mode] * (1 + 1e-3)]
    return dict(run=os.path.relpath(d, os.path.dirname(HERE)), mode=mode,
                dx=p["dx"], wall_velocity=p["wall_velocity"],
                start=p.get("start"), wall_friction=p.get("wall_friction"),
                final_wall_displacement=m["final_wall_displacement"],
                localisation_onset=m["localisation_onset_displacement"],
                deforming_band_traced=m["fully_traced_displacement"],
                contour_traced=at,
                paper_fully_traced=PAPER[mode],
                borja_lai_fully_traced=BORJA_LAI[mode],
                highest_level_by_paper_displacement=(max(by_paper)
                                                     if by_paper else None))


def figure(row, png, levels=("0.05", "0.1", "0.5")):
    """The band as contours of ``eps_acc_p`` show it, growing from the toe
    (see the module docstring): one row per level of ``levels`` that the
    run reached."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from pysph.solver.utils import load
    from geosph.analysis import retaining_wall as retaining
    d = os.path.join(os.path.dirname(HERE), row["run"])
    files = retaining.output_files(d)
    with open(os.path.join(d, "params.json")) as f:
        p = json.load(f)
    # the outputs' wall movement, as the analysis reads it (speed x time)
    moved = [p["wall_velocity"] * float(load(f)["solver_data"]["t"])
             for f in files]
    width = min(p["length"], 8.0 if p["mode"] == "active" else 12.0)
    levels = [k for k in levels if row["contour_traced"].get(k) is not None]
    if not levels:
        raise SystemExit("--figure: %s reaches none of the levels drawn"
                         % row["run"])
    fig, axes = plt.subplots(len(levels), 3, figsize=(12, 2.4 * len(levels)),
                             squeeze=False)
    for ax_row, key in zip(axes, levels):
        arrive = row["contour_traced"][key]
        for ax, share in zip(ax_row, (1 / 3, 2 / 3, 1.0)):
            k = int(np.argmin([abs(m - share * arrive) for m in moved]))
            soil = load(files[k])["arrays"]["soil"]
            on = soil.eps_acc_p >= float(key)
            ax.scatter(soil.x[~on], soil.y[~on], s=0.5, c="0.85",
                       rasterized=True)
            ax.scatter(soil.x[on], soil.y[on], s=1.5, c="k", rasterized=True)
            ax.set_xlim(0.0, width)
            ax.set_aspect("equal")
            ax.set_title("eps_acc_p >= %s at %.3f m" % (key, moved[k]),
                         fontsize=9)
    grows = ("from the toe" if p["mode"] == "active" else
             "along the base, then up from it")
    fig.suptitle("%s wall, dx %g m, %g m/s: a contour of the accumulated "
                 "plastic strain grows %s\n(the band deforms from the toe "
                 "to the surface from %.3f m)"
                 % (p["mode"], p["dx"], p["wall_velocity"], grows,
                    row["deforming_band_traced"]), fontsize=10)
    fig.tight_layout()
    fig.savefig(png, dpi=90)
    plt.close(fig)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("runs", nargs="+", help="finished retaining-wall runs")
    ap.add_argument("--figure", nargs=2, metavar=("RUN_DIR", "PNG"),
                    action="append", default=[],
                    help="draw the contours of this run (one of RUN_DIR)")
    ap.add_argument("--result", default=None, help="write the result here "
                    "instead (default: the current file and its history, "
                    "benchmarks/results/band_contour_trace*.json*)")
    args = ap.parse_args(argv)
    rows = [measured(d) for d in args.runs]
    print("%-48s %-7s %5s %5s %6s  %s" % ("run", "mode", "dx", "v", "incr",
                                         "contour level: displacement [m]"))
    for r in rows:
        print("%-48s %-7s %5g %5g %6.3f  %s" % (
            r["run"][-48:], r["mode"], r["dx"], r["wall_velocity"],
            r["deforming_band_traced"] or float("nan"),
            "  ".join("%s:%s" % (k, "%.3f" % v if v is not None else "-")
                      for k, v in r["contour_traced"].items())))
    from geosph.analysis.retaining_wall import STRAIN_LEVELS
    print("written:", results_file.save("band_contour_trace", dict(
        levels=STRAIN_LEVELS, paper=PAPER, borja_lai=BORJA_LAI, runs=rows),
        args.result))
    for run, png in args.figure:
        row = [r for r, d in zip(rows, args.runs)
               if os.path.realpath(d) == os.path.realpath(run)]
        if not row:
            raise SystemExit("--figure: %s is not among the runs" % run)
        figure(row[0], png)
        print("written:", png)


if __name__ == "__main__":
    main()
