"""The fault's surface band measured from the horizontal and from the
principal stress axes.

The Coulomb, Arthur and Roscoe expressions give a band's angle from the
principal stress axes; over a fault the surface folds (a monocline) and
the axes tilt with it.  This script settles one layer and loads a
60-degree fault in extension and in contraction to 12 m of slip (dx 2 m,
0.5 m/s: the fault study's setting, about a minute each on 2 threads; a
folder that already holds a completed run is analysed again, not rerun),
and writes ``benchmarks/results/fault_band_axes.json``: per regime and
range of ``U = d sin(dip)`` the medians of the surface band angle from
the horizontal (``theta_deg``) and from the principal axis nearest the
horizontal in the band (``theta_to_principal_deg``) and of the band read
from the accumulated plastic strain (``theta_accumulated_deg``, as a
figure of ``eps_acc_p`` shows it), with every output's values.

    python benchmarks/fault_band_axes.py [--out DIR] [--threads N]
"""
import argparse
import json
import os
import subprocess
import sys

import numpy as np

import results_file

HERE = os.path.dirname(os.path.abspath(__file__))
DX, VELOCITY, SLIP, DIP = 2.0, 0.5, 12.0, 60
#: ranges of U [% H]
RANGES = ((0.0, 10.0), (10.0, 15.0), (15.0, 100.0))


def geosph(threads, *args):
    cmd = [sys.executable, "-m", "geosph.cli", "run", "fault_propagation",
           "-q", "--dx", str(DX)] + list(args)
    if threads > 1:
        cmd.append("--openmp")
    subprocess.run(cmd, check=True,
                   env=dict(os.environ, OMP_NUM_THREADS=str(threads)))


def _same_settings(d, regime):
    """Refuse to reuse a finished run in ``d`` made with other settings."""
    with open(os.path.join(d, "params.json")) as f:
        p = json.load(f)
    want = dict(dx=DX, slip=SLIP, slip_velocity=VELOCITY, dip=DIP,
                regime=regime)
    have = {k: p.get(k) for k in want}
    if have != want:
        raise SystemExit("%s holds a run with %s, not %s: give another "
                         "--out" % (d, have, want))


def measured(d):
    from geosph.analysis import fault
    s = fault.analyse(d, figures=False)
    rows = [r for r in s["per_output"]
            if r["theta_to_principal_deg"] is not None]
    out = dict(run=os.path.relpath(d, os.path.dirname(HERE)),
               references=s["references"], ranges=[],
               outputs=[{k: r[k] for k in ("slip", "U_over_H_pct",
                                           "theta_deg", "principal_tilt_deg",
                                           "theta_to_principal_deg",
                                           "theta_accumulated_deg",
                                           "x_surface",
                                           "x_surface_accumulated")}
                        for r in rows])
    u = np.array([r["U_over_H_pct"] for r in rows])
    for lo, hi in RANGES:
        m = (u >= lo) & (u < hi)
        if not m.any():
            continue
        pick = [r for r, k in zip(rows, m) if k]
        out["ranges"].append(dict(
            U_pct=[lo, hi], outputs=int(m.sum()),
            theta_median_deg=float(np.median([r["theta_deg"] for r in pick])),
            theta_to_principal_median_deg=float(np.median(
                [r["theta_to_principal_deg"] for r in pick])),
            theta_accumulated_median_deg=_median(
                [r["theta_accumulated_deg"] for r in pick]),
            accumulated_vs_deforming_median_abs_deg=_apart(pick)))
    out["accumulated_vs_deforming_median_abs_deg"] = _apart(rows)
    return out


def _apart(rows):
    """Median over the outputs with both readings of ``|theta_accumulated
    - theta|``: how far the band of the accumulated strain lies from the
    deforming band (``None`` if no output has both)."""
    return _median([abs(r["theta_accumulated_deg"] - r["theta_deg"])
                    for r in rows if r["theta_accumulated_deg"] is not None])


def _median(values):
    """Median of the values that are not ``None`` (``None`` if none)."""
    v = [x for x in values if x is not None]
    return float(np.median(v)) if v else None


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0],
                                allow_abbrev=False)
    p.add_argument("--out", default=os.path.join(HERE, "runs",
                                                 "fault_band_axes"),
                   help="folder of the runs")
    p.add_argument("--threads", type=int, default=2,
                   help="OpenMP threads per run")
    p.add_argument("--result", default=None, help="write the measurements "
                   "here instead (default: the current file and its "
                   "history, benchmarks/results/fault_band_axes*.json*)")
    o = p.parse_args(argv)
    state = os.path.join(o.out, "state")
    if not os.path.exists(os.path.join(state, "geostatic",
                                       "settled_state.hdf5")):
        geosph(o.threads, "--slip", "0.1", "--slip-velocity", "1", "-d",
               state, "--overwrite")
    result = {}
    for regime in ("extension", "contraction"):
        d = os.path.join(o.out, regime)
        if os.path.exists(os.path.join(d, "summary.json")):
            _same_settings(d, regime)
        else:
            geosph(o.threads, "--regime", regime, "--dip", str(DIP),
                   "--slip", str(SLIP), "--slip-velocity", str(VELOCITY),
                   "--init-from", os.path.join(state, "geostatic"), "-d", d,
                   "--overwrite")
        result[regime] = measured(d)
        for r in result[regime]["ranges"]:
            acc = r["theta_accumulated_median_deg"]
            print("%s, U %g-%g %% H (%d outputs): %.1f deg from the "
                  "horizontal, %.1f from the principal axis, %s in the "
                  "accumulated strain" % (
                      regime, r["U_pct"][0], r["U_pct"][1], r["outputs"],
                      r["theta_median_deg"],
                      r["theta_to_principal_median_deg"],
                      "%.1f" % acc if acc is not None else "-"))
        print("%s: the band of the accumulated strain lies a median %.1f deg "
              "from the deforming band" % (
                  regime,
                  result[regime]["accumulated_vs_deforming_median_abs_deg"]))
    print("wrote %s" % results_file.save("fault_band_axes", dict(
        dx=DX, slip_velocity=VELOCITY, slip=SLIP, dip=DIP, runs=result),
        o.result))


if __name__ == "__main__":
    main()
