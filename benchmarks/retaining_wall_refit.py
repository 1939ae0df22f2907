"""Band angles of the retaining-wall study's key runs, re-measured with
the band-angle fit x(y).

The trade-off study's first table (``retaining_wall_tradeoff.py``, the
first line of its history) measured its angles with a line fitted as y(x)
to the band centres; each centre is
the band's x in a slice of fixed height, so that fit was flattened by
the centres' scatter (``geosph.analysis.retaining_wall.band_angle``).  Its output files
were not kept.  This script reruns the four runs that first table's
presets stood on -- the study's reference (dx 0.05, 0.01 m/s), the
paper setting (dx 0.1, 0.01 m/s) and that table's ``fast`` (dx 0.1,
0.1 m/s) and ``balanced`` (dx 0.05, 0.1 m/s, a K0 start with Jaky's K0)
-- with the study's own commands
(``retaining_wall_tradeoff.run_case``: resumable, a completed case is
not rerun; ``--paper-run DIR`` takes an existing paper-setting run, e.g.
the README's first command's ``output/retaining_wall``), measures each
with the current analysis, and writes
``benchmarks/results/retaining_wall_refit.json``: per run the study's row
(cost, onset; the wall time is this run's, on whatever else the machine
was doing) with the study's angle, the re-measured one and ``P_n``, and
each preset's errors against the re-measured reference and paper setting
(the study's own ``_against``), with whether it keeps the study's
tolerances (``fast``: 1 deg and 3 %, ``balanced``: half).  The
presets come from the study measured with the fit x(y)
(``retaining_wall_tradeoff.py --references-from`` this file's
reference and paper runs).

    python benchmarks/retaining_wall_refit.py [--out DIR] [--threads N]
        [--paper-run DIR]
"""
import argparse
import json
import os
import sys

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, HERE)
import retaining_wall_tradeoff as study  # noqa: E402
import results_file  # noqa: E402

#: (name, dx, wall speed, start): the runs the presets stand on
RUNS = (("reference", 0.05, 0.01, "settled"),
        ("paper", 0.1, 0.01, "settled"),
        ("fast", 0.1, 0.1, "settled"),
        ("balanced", 0.05, 0.1, "k0"))
#: the share of the study's tolerances each preset keeps (fidelity.py)
SHARE = {"fast": 1.0, "balanced": 0.5, "paper": None}


def measured(d):
    """Band angle and final ``P_n`` of the run in ``d``, analysed afresh
    from its output files (as ``geosph analyse`` does; its summary is
    left as it is)."""
    from geosph.analysis import retaining_wall as retaining
    m = retaining.analyse(d, figures=False)["metrics"]
    return m["band_angle_surface_deg"], m["Pn_final"]


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0],
                                allow_abbrev=False)
    p.add_argument("--out", default=os.path.join(HERE, "runs",
                                                 "retaining_wall_refit"))
    p.add_argument("--threads", type=int, default=2)
    p.add_argument("--paper-run", default=None, metavar="DIR",
                   help="an existing run at the paper setting to measure "
                   "instead of running it")
    p.add_argument("--json", default=None, help="write the result here "
                   "instead (default: the current file and its history, "
                   "benchmarks/results/retaining_wall_refit*.json*)")
    a = p.parse_args(argv)
    old = study.first_table()

    def old_angle(dx, v, start):
        for r in old["runs"]:
            if (r["dx"], r["wall_velocity"], r["start"]) == (dx, v, start):
                return r["band_angle"]
        return None

    rows = {}
    for name, dx, v, start in RUNS:
        if name == "paper" and a.paper_run:
            d = os.path.abspath(a.paper_run)
            with open(os.path.join(d, "summary.json")) as f:
                s = json.load(f)
        else:
            s = study.run_case(a.out, dx, v, start, a.threads)
            d = os.path.join(a.out, study.case_name(dx, v, start))
        angle, pn = measured(d)
        # the study's row of the run (cost, onset), with the angle and P_n
        # measured now
        rows[name] = dict(study.row(dx, v, start, s), folder=d,
                          band_angle_study=old_angle(dx, v, start),
                          band_angle=angle, Pn_final=pn)
        print("%-9s dx %-4g V %-4g %-7s angle %.2f (study %.2f) P_n %.2f "
              "kN/m" % (name, dx, v, start, angle,
                        rows[name]["band_angle_study"], pn / 1e3))
    # the errors as the study computes them (its own function), against
    # the re-measured reference and paper setting
    table = [rows[n] for n in ("reference", "paper", "fast", "balanced")]
    study._against(table, 0.05, 0.01, "")
    study._against(table, 0.1, 0.01, "_paper")
    tol = old["tolerance"]
    presets = {}
    for name in ("fast", "balanced", "paper"):
        r = rows[name]
        e = {k: r[k] for k in ("angle_error_deg", "Pn_error",
                               "angle_error_paper_deg", "Pn_error_paper")}
        if SHARE[name] is not None:
            e["inside_tolerance"] = bool(
                e["angle_error_deg"] <= SHARE[name] * tol["angle_deg"] and
                e["Pn_error"] <= SHARE[name] * tol["Pn"])
        presets[name] = e
        print("%-9s against the reference: %.2f deg, %.1f %%; against the "
              "paper setting: %.2f deg, %.1f %%%s"
              % (name, e["angle_error_deg"], 100 * e["Pn_error"],
                 e["angle_error_paper_deg"], 100 * e["Pn_error_paper"],
                 "" if "inside_tolerance" not in e else
                 "; inside %g of the tolerances: %s"
                 % (SHARE[name], e["inside_tolerance"])))
    out = dict(fit="x(y)", study_fit="y(x)", tolerance=tol, runs=rows,
               presets=presets)
    print("wrote %s" % results_file.save("retaining_wall_refit", out,
                                         a.json))
    return 0


if __name__ == "__main__":
    sys.exit(main())
