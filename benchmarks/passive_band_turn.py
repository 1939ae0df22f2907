"""The passive wall's deforming band, output by output, at several
resolutions.

Pushed in, the band that is deforming turns flatter as the wedge heaves
(``geosph.analysis.retaining_wall``, "Deforming band"); the angle of the accumulated
plastic strain mixes its stages.  This script runs the passive wall of
Table 1 to 0.8 m at dx 0.25, 0.2 and 0.15 m and 0.05 m/s (1, 1.5 and 3
minutes on 2 threads; a folder that already holds a completed run is
analysed again, not rerun), adds any paper-setting run given with
``--paper-run DIR`` (dx 0.1, 0.01 m/s: 96 min) and any other finished
run of either wall given with ``--also DIR``, and writes
``benchmarks/results/passive_band_turn.json``: per run the deforming
band's angle at every traced output and the tilt of the principal stress
axis nearest the horizontal in the band, the angle's medians over the
first and last third of the outputs, its median and range measured from
that axis, and the accumulated field's final angle.

    python benchmarks/passive_band_turn.py [--out DIR] [--threads N]
        [--paper-run DIR] [--also DIR ...]
"""
import argparse
import os
import subprocess
import sys

import numpy as np

import results_file

HERE = os.path.dirname(os.path.abspath(__file__))
#: (dx [m], wall speed [m/s]) of the runs made here
RUNS = ((0.25, 0.05), (0.2, 0.05), (0.15, 0.05))
#: the backfill of a dx that does not divide the default 20 m x 5 m: the
#: largest whole number of particles that fits (geosph refuses a dx that
#: does not divide the layer)
BACKFILL = {0.15: ["--length", "19.95", "--height", "4.95"]}


def run(d, dx, speed, threads):
    if os.path.exists(os.path.join(d, "summary.json")):
        return
    cmd = [sys.executable, "-m", "geosph.cli", "run", "retaining_wall", "-q",
           "--mode", "passive", "--dx", str(dx), "--wall-velocity",
           str(speed), "-d", d, "--overwrite"] + BACKFILL.get(dx, [])
    if threads > 1:
        cmd.append("--openmp")
    env = dict(os.environ, OMP_NUM_THREADS=str(threads))
    subprocess.run(cmd, check=True, env=env)


def measured(d):
    """The deforming band's angles of the run in ``d``, analysed afresh
    from its output files."""
    from geosph.analysis import retaining_wall as retaining
    s = retaining.analyse(d, figures=False)
    rows = [(b["wall_displacement"], b["band_angle_deg"],
             b["principal_tilt_deg"])
            for b in s["band_history"] if b["band_angle_deg"] is not None]
    a = [r[1] for r in rows]
    rel = [r[1] - r[2] for r in rows if r[2] is not None]
    if not a or not rel:
        raise SystemExit("%s: no output with a traced deforming band" % d)
    k = max(len(a) // 3, 1)
    p = s["parameters"]
    return dict(run=os.path.relpath(d, os.path.dirname(HERE)), mode=p["mode"],
                dx=p["dx"], wall_velocity=p["wall_velocity"],
                deforming_band=[dict(wall_displacement=w, angle_deg=t,
                                     principal_tilt_deg=r)
                                for w, t, r in rows],
                median_first_third_deg=float(np.median(a[:k])),
                median_last_third_deg=float(np.median(a[-k:])),
                median_from_principal_axis_deg=float(np.median(rel)),
                range_from_principal_axis_deg=[float(min(rel)),
                                               float(max(rel))],
                accumulated_final_deg=s["metrics"]["band_angle_surface_deg"],
                references={k: s["references"][k] for k in (
                    "roscoe_angle", "arthur_angle", "coulomb_angle")})


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0],
                                allow_abbrev=False)
    p.add_argument("--out", default=os.path.join(HERE, "runs",
                                                 "passive_band_turn"),
                   help="folder of the runs")
    p.add_argument("--threads", type=int, default=2)
    p.add_argument("--paper-run", default=None, metavar="DIR",
                   help="a finished passive run at the paper's setting")
    p.add_argument("--also", action="append", default=[], metavar="DIR",
                   help="another finished run (either wall) to measure the "
                   "same way; repeatable")
    o = p.parse_args(argv)
    out = []
    for dx, speed in RUNS:
        d = os.path.join(o.out, "dx%g_v%g" % (dx, speed))
        run(d, dx, speed, o.threads)
        out.append(measured(d))
    for d in ([o.paper_run] if o.paper_run else []) + o.also:
        out.append(measured(d))
    for r in out:
        print("%s, dx %g, %g m/s: deforming band %.1f -> %.1f deg (medians of "
              "the first and last third), %.1f at %.3f m; accumulated "
              "field %.1f; from the principal axis %.1f (%.1f-%.1f)" % (
                  r["mode"], r["dx"], r["wall_velocity"],
                  r["median_first_third_deg"],
                  r["median_last_third_deg"],
                  r["deforming_band"][-1]["angle_deg"],
                  r["deforming_band"][-1]["wall_displacement"],
                  r["accumulated_final_deg"],
                  r["median_from_principal_axis_deg"],
                  *r["range_from_principal_axis_deg"]))
    print("wrote %s" % results_file.save("passive_band_turn",
                                         dict(runs=out)))


if __name__ == "__main__":
    main()
