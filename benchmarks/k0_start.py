"""Which K0 for a K0 start: Jaky's or the material's own?

A K0 start (``--k0-start``) replaces the damped settling by the stress
state ``sigma_h = K0 sigma_v``.  Jaky's ``K0 = 1 - sin(phi)`` (0.608 for
Table 1; ``--k0 jaky``) is the geotechnical rule for normally consolidated sand; the state the settling
itself produces is the material's own at-rest ratio: for Table 1's
cohesionless soil, whose elastic ``nu/(1-nu)`` = 0.43 lies outside the
cone, the ratio on the cone, 0.540 (``--k0 material``, the default,
chosen from these runs).  This script runs the active retaining wall with
the study's commands (``retaining_wall_tradeoff.run_case``: resumable;
its start ``k0`` is Jaky's K0, ``k0_material`` the material's)
at the fast loading (0.1 m/s), at dx 0.1 m and 0.05 m: settled, Jaky
and material,
reads for each run the lateral ratio its loading starts from (the first
output, interior particles), the band angle, ``P_n`` and the onset, and
compares them with the settled run at the same dx and with the study's
reference (dx 0.05 m, 0.01 m/s, settled, measured with the band fit
x(y) in ``results/retaining_wall_refit.json``).  Writes
``benchmarks/results/k0_start.json``, with the errors of the dx 0.05 m
run from the material's K0 (a candidate for the ``balanced`` preset;
the preset now comes from ``retaining_wall_tradeoff.json``) in the form of
``retaining_wall_refit.json``.

    python benchmarks/k0_start.py [--out DIR] [--threads N]
"""
import argparse
import json
import os
import sys

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, HERE)
import retaining_wall_tradeoff as study  # noqa: E402
import results_file  # noqa: E402

V = 0.1
#: (dx, start) of each run
RUNS = ((0.1, "settled"), (0.1, "k0"), (0.1, "k0_material"),
        (0.05, "settled"), (0.05, "k0"), (0.05, "k0_material"))


def start_ratio(d):
    """Median sigma_xx/sigma_yy and sigma_zz/sigma_yy of the interior of
    the first loading output (more than 1 m from the walls and the base,
    0.5 m below the surface)."""
    from pysph.solver.utils import get_files, load
    soil = load(get_files(d, "retaining_wall")[0])["arrays"]["soil"]
    x, y = soil.x, soil.y
    sel = (x > 1.0) & (x < 9.0) & (y > 1.0) & (y < 4.5)
    return (float(np.median(soil.s00[sel] / soil.s11[sel])),
            float(np.median(soil.s22[sel] / soil.s11[sel])))


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0],
                                allow_abbrev=False)
    p.add_argument("--out", default=os.path.join(HERE, "runs", "k0_start"))
    p.add_argument("--threads", type=int, default=2)
    p.add_argument("--json", default=None, help="write the result here "
                   "instead (default: the current file and its history, "
                   "benchmarks/results/k0_start*.json*)")
    a = p.parse_args(argv)
    from geosph.analysis import retaining_wall as retaining
    with open(os.path.join(study.RESULTS, "retaining_wall_refit.json")) as f:
        refit = json.load(f)
    ref, paper = refit["runs"]["reference"], refit["runs"]["paper"]
    rows = []
    for dx, start in RUNS:
        s = study.run_case(a.out, dx, V, start, a.threads)
        d = os.path.join(a.out, study.case_name(dx, V, start))
        m = retaining.analyse(d, figures=False)["metrics"]
        kx, kz = start_ratio(d)
        r = dict(study.row(dx, V, start, s), folder=d, K_start=kx,
                 Kzz_start=kz, band_angle=m["band_angle_surface_deg"],
                 Pn_final=m["Pn_final"])
        # the errors as the study computes them, against the re-measured
        # reference and paper setting
        study._against([r, ref], 0.05, 0.01, "")
        study._against([r, paper], 0.1, 0.01, "_paper")
        rows.append(r)
    by = {(r["dx"], r["start"]): r for r in rows}
    for r in rows:
        # against the settled run at the same dx, where there is one
        s = by.get((r["dx"], "settled"))
        if s is not None and s is not r:
            r["angle_vs_settled_deg"] = r["band_angle"] - s["band_angle"]
            r["Pn_vs_settled"] = (r["Pn_final"] - s["Pn_final"]) / \
                s["Pn_final"]
        print("dx %-4g %-12s K %.4f (zz %.4f)  angle %.2f deg  P_n %.2f "
              "kN/m  onset %.4f m  | vs reference %.2f deg %.1f %%  | %.3g "
              "particle-steps, %.0f s"
              % (r["dx"], r["start"], r["K_start"], r["Kzz_start"],
                 r["band_angle"], r["Pn_final"] / 1e3, r["onset"],
                 r["angle_error_deg"], 100 * r["Pn_error"],
                 r["particle_steps"], r["wall_time_s"]))
    # the dx 0.05 m run from the material's K0 (a candidate for the
    # balanced preset) in the form of retaining_wall_refit.json
    b = by[(0.05, "k0_material")]
    tol = refit["tolerance"]
    e = {k: b[k] for k in ("angle_error_deg", "Pn_error",
                           "angle_error_paper_deg", "Pn_error_paper")}
    e["inside_tolerance"] = bool(e["angle_error_deg"] <= 0.5 *
                                 tol["angle_deg"] and
                                 e["Pn_error"] <= 0.5 * tol["Pn"])
    print("balanced (K0 material) against the reference: %.2f deg, %.1f %%; "
          "against the paper setting: %.2f deg, %.1f %%; inside half the "
          "tolerances: %s" % (e["angle_error_deg"], 100 * e["Pn_error"],
                              e["angle_error_paper_deg"],
                              100 * e["Pn_error_paper"],
                              e["inside_tolerance"]))
    out = dict(fit="x(y)", wall_velocity=V, tolerance=tol, reference=dict(
        source="benchmarks/results/retaining_wall_refit.json",
        dx=0.05, wall_velocity=0.01, band_angle=ref["band_angle"],
        Pn_final=ref["Pn_final"], paper_band_angle=paper["band_angle"],
        paper_Pn_final=paper["Pn_final"]), threads=a.threads, rows=rows,
        runs={"balanced": b}, presets={"balanced": e})
    print("wrote %s" % results_file.save("k0_start", out, a.json))
    return 0


if __name__ == "__main__":
    sys.exit(main())
