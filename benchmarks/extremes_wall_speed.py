"""The largest soil speed and continuity error of the extremes matrix's
moving-wall cases (``tests/test_extremes.py``, the tiny retaining wall
from a K0 state, about 1,500 steps each), written to
``benchmarks/results/extremes_wall_speed.json``; the test's bounds
(``SPEED_BOUND``, ``CONTINUITY_REL``) are set from it::

    python benchmarks/extremes_wall_speed.py -d wall_speed   # ~2 min
"""
import argparse
import glob
import os
import subprocess
import sys

import numpy as np
from pysph.solver.utils import load

import results_file

HERE = os.path.dirname(os.path.abspath(__file__))
WALL = ["--dx", "0.25", "--length", "2.5", "--height", "1.25",
        "--k0-start", "-q", "--outputs", "10"]
STEPS = 1500
DT = 0.1 * 1.5 * 0.25 / np.sqrt(26e6 / 2000.0)
CASES = [("active", 0.001), ("passive", 0.001), ("active", 0.1),
         ("active", 10.0), ("passive", 10.0)]


def measure(out, mode, speed):
    disp = min(0.5, speed * STEPS * DT)
    subprocess.run([sys.executable, "-m", "geosph.cli", "run",
                    "retaining_wall", "-d", out, "--overwrite", "--mode",
                    mode, "--wall-velocity", str(speed),
                    "--wall-displacement", "%.6g" % disp] + WALL,
                   env=dict(os.environ, OMP_NUM_THREADS="1"), check=True,
                   capture_output=True)
    vmax, cont, rho0 = 0.0, 0.0, None
    for f in sorted(glob.glob(os.path.join(out, "retaining_wall_*.hdf5"))):
        s = load(f)["arrays"]["soil"]
        o = np.lexsort((s.y0, s.x0))
        vmax = max(vmax, float(np.sqrt(s.u ** 2 + s.v ** 2).max()))
        rho0 = s.rho[o] if rho0 is None else rho0
        err = np.abs(s.rho[o] / (rho0 * np.exp(-s.eps_vol[o])) - 1.0).max()
        cont = max(cont, float(err / (np.abs(s.eps_vol).max() + 1e-300)))
    return dict(mode=mode, wall_velocity=speed, vmax=vmax,
                vmax_over_wall_velocity=vmax / speed,
                continuity_over_eps_vol=cont)


def main():
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("-d", "--directory", required=True)
    a = p.parse_args()
    rows = [measure(os.path.join(a.directory, "%s_%g" % c), *c)
            for c in CASES]
    results_file.record("extremes_wall_speed", dict(rows=rows))
    for r in rows:
        print("%(mode)-8s %(wall_velocity)6g m/s  vmax %(vmax).4g m/s "
              "(%(vmax_over_wall_velocity).3f v_wall), continuity "
              "%(continuity_over_eps_vol).2e of eps_vol" % r)


if __name__ == "__main__":
    main()
