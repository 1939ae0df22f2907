"""The regression suite's tolerances, from the spread of the results
between serial, OpenMP and MPI runs.

``tests/regression.json`` holds every headline number of the CI-size
cases with the tolerance it is checked to and why.  This script writes it
from a folder of ``benchmarks/regression_scatter.py -d DIR`` runs (the
serial run of each case gives the value) and the scatter table that
benchmark wrote (``benchmarks/results/regression_scatter.json``): each
tolerance is a floor for its kind of quantity (below) or three times the
largest difference measured between the ways of running, whichever is
larger.  ``python tests/regression.py --update`` keeps the tolerances
and replaces only the values.

    python benchmarks/regression_scatter.py -d DIR
    python benchmarks/regression_tolerances.py -d DIR
"""
import argparse
import json
import os
import sys

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(HERE)
sys.path.insert(0, os.path.join(ROOT, "tests"))
from regression import CASES, headline  # noqa: E402

def policy(case, q, v):
    """(floor, relative, why)"""
    if q.endswith("_deg"):
        single = q in ("theta_first_deg", "band_angle_surface_deg")
        return (1.0 if single else 0.5, False,
                "angle [deg]: %s; floor %s deg" % ("one output's reading" if single else "a median over outputs",
                                                   "1" if single else "0.5"))
    if q in ("d_cr",) or q.startswith("d_cr_contour") or q.startswith("strain_traced") or q in (
            "localisation_onset_displacement", "fully_traced_displacement"):
        return (None, False, "first output at which it holds [m]: any change of output fails (half an output spacing)")
    if q.startswith("Pn") or q.startswith("Pv") or q == "Kn_retained_final":
        return (0.005, True, "force: relative, floor 0.5 %")
    if q == "Pn_over_deformed_bound_final":
        return (0.005, True, "ratio of forces: relative, floor 0.5 %")
    if q.endswith("_error"):
        return (0.002, False, "relative error against the analytic value: absolute, floor 0.2 percentage points")
    if q == "settlement_m":
        return (0.005, True, "settlement: relative, floor 0.5 %")
    if q == "steps":
        return (0, False, "step count of the settling: exact up to the scatter")
    if q.startswith("dy_"):
        return (0.002, False, "surface movement over H: absolute, floor 0.002 (0.08 m at H = 40 m)")
    if q == "marker_jump_final":
        return (0.05, True, "marker layer jump [m]: relative, floor 5 %")
    if q.startswith("band_climb_spearman"):
        return (0.02, False, "rank correlation: absolute, floor 0.02")
    if q.startswith("band_climb"):
        return (0.02, False, "height over H: absolute, floor 0.02")
    if q == "retained_height_final":
        return (0.01, False, "height [m]: absolute, floor 0.01 m (dx/25)")
    if q == "runout":
        return (0.0125, False, "run-out past the toe [m]: absolute, floor dx/10")
    if q in ("crest_displacement_final", "max_displacement"):
        return (0.02, True, "displacement [m]: relative, floor 2 %")
    raise KeyError((case, q))

def spacing(case):
    # output spacing of the quantised displacements
    return {"wall_active": 0.005, "wall_passive": 0.02, "fault_extension": 0.1, "fault_contraction": 0.1}.get(case)

def main():
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("-d", "--directory", required=True,
                   help="the folder of a regression_scatter.py run")
    p.add_argument("--scatter", default=os.path.join(
        HERE, "results", "regression_scatter.json"))
    p.add_argument("--out", default=os.path.join(ROOT, "tests",
                                                 "regression.json"))
    a = p.parse_args()
    serial_dirs = {c: os.path.join(a.directory, "serial", c) for c in CASES
                   if c != "fault_state"}
    with open(a.scatter) as f:
        table = json.load(f)
    scatter, MODES = table["quantities"], table["modes"]
    ref = {}
    for case, d in serial_dirs.items():
        s = json.load(open(os.path.join(d, "summary.json")))
        h = headline(case, s)
        qs = {}
        for q, v in h.items():
            floor, rel, why = policy(case, q, v)
            sc = scatter.get(case, {}).get(q, {}).get("max_abs_diff")
            if floor is None:
                tol = 0.5 * spacing(case)
                why += " (%g m)" % spacing(case)
                if sc:
                    tol = max(tol, 3 * sc)
            else:
                if rel:
                    scr = (sc / abs(v)) if (sc is not None and v) else 0.0
                    tol = max(floor, 3 * scr)
                else:
                    tol = max(floor, 3 * (sc or 0.0))
            names = {"serial": "serial", "openmp2": "2 threads", "mpi2": "2 ranks"}
            why += "; largest difference between %s: %s" % (
                ", ".join(names[m] for m in ["serial", "openmp2", "mpi2"] if m in MODES.get(case, [])),
                "%.3g" % sc if sc is not None else "n/a")
            e = {"value": v, "tol": tol, "why": why}
            if rel: e["relative"] = True
            qs[q] = e
        ref[case] = {"scene": CASES[case][0], "options": CASES[case][1], "quantities": qs}
    with open(a.out, "w") as f:
        json.dump(ref, f, indent=1, sort_keys=True)
        f.write("\n")
    print("written:", a.out)


if __name__ == "__main__":
    sys.exit(main())
