"""The clamped plate at PySPH's amplitude: tension and the odd-even mode.

At ``--vf 0.05`` the oscillating plate (``applications/oscillating_plate.py``,
dx = 2 mm, bonded wall) bends far enough that its fibres carry some
300 kPa of tension.  The ``onset`` set runs the first fifth of a beam
period with the artificial stress's epsilon of ``--eps`` (0: none; 0.2:
the paper's; 0.5: the plate's default) and reads, at every output, how
much the columns' rotations alternate
(``geosph.analysis.plate.odd_even_index``) and the largest fibre tension
``sigma_xx``: the tensile instability shows as that index growing.  The ``whole`` set runs the plate's default run
(1.5 periods) at the plate's default epsilon, at ``--vf 0.05`` (does it
hold together to the end?) and at the default ``--vf 0.01`` (its period
against beam theory).  Writes ``benchmarks/results/plate_tension.json``
and a history line.

    python benchmarks/plate_tension.py [--eps 0,0.2,0.5] [--out DIR]

Runs are resumable: a case whose summary is written is not run again.
Serial, about ten minutes.
"""
import argparse
import json
import os
import subprocess
import sys

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(HERE)
sys.path.insert(0, HERE)
sys.path.insert(0, ROOT)        # this checkout's package
import results_file  # noqa: E402

DX = 0.002
#: where the odd-even index counts as grown (a smooth bending line is
#: near 0.001)
GROWN = 0.01


def run(out, name, args):
    """One plate run (resumable); its folder."""
    d = os.path.join(out, name)
    if not os.path.exists(os.path.join(d, "summary.json")):
        os.makedirs(d, exist_ok=True)
        cmd = [sys.executable, "-m", "geosph.cli", "run", "oscillating_plate",
               "-q", "-d", d, "--overwrite", "--dx", str(DX)] + args
        subprocess.run(cmd, cwd=ROOT, env=dict(os.environ,
                                               OMP_NUM_THREADS="1"))
    with open(os.path.join(d, "summary.json")) as f:
        return d, json.load(f)


def odd_even_series(d):
    """``[(t, odd-even index, largest sigma_xx [Pa])]`` of every output
    after the first."""
    from pysph.solver.utils import get_files, load
    from geosph.analysis.plate import column_rotations, odd_even_index
    series = []
    for f in get_files(d, "oscillating_plate")[1:]:
        data = load(f)
        plate = data["arrays"]["plate"]
        series.append((float(data["solver_data"]["t"]),
                       float(odd_even_index(column_rotations(plate, DX))),
                       float(plate.s00.max())))
    return series


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--eps", default="0,0.2,0.5",
                   help="artificial stress epsilons of the onset set")
    p.add_argument("--out", default=os.path.join(HERE, "runs",
                                                 "plate_tension"))
    p.add_argument("--json", default=None, help="write the result here "
                   "instead (default: the current file and its history)")
    a = p.parse_args(argv)
    onset = []
    for eps in [float(v) for v in a.eps.split(",")]:
        d, s = run(a.out, "onset_eps%g" % eps, [
            "--vf", "0.05", "--periods", "0.2", "--pfreq", "400",
            "--artificial-stress", str(eps)])
        series = odd_even_series(d)
        grown = [t for t, i, _ in series if i > GROWN]
        row = dict(eps=eps, status=s.get("status"),
                   grown_at_s=grown[0] if grown else None,
                   max_index=max(i for _, i, _ in series),
                   max_tension_pa=max(sxx for _, _, sxx in series),
                   series=series)
        onset.append(row)
        print("eps %g: odd-even index above %g %s, largest %.3f; largest "
              "sigma_xx %.0f kPa" % (eps, GROWN, "from t = %.4f s" % grown[0]
                                     if grown else "at no output",
                                     row["max_index"],
                                     row["max_tension_pa"] / 1e3))
    whole = []
    for vf in (0.05, 0.01):
        d, s = run(a.out, "whole_vf%g" % vf, ["--vf", str(vf)])
        row = dict(vf=vf, status=s.get("status"), unstable=s.get("unstable"),
                   steps=s.get("steps"), period_s=s.get("period_s"),
                   theory_period_s=s.get("theory_period_s"),
                   relative_error=s.get("relative_error"),
                   tip_amplitude_m=s.get("tip_amplitude_m"))
        whole.append(row)
        print("vf %g: %s, period %s s (beam theory %.4f s)"
              % (vf, row["status"], row["period_s"],
                 row["theory_period_s"]))
    out = dict(scene="oscillating_plate", dx=DX, grown_index=GROWN,
               command="python benchmarks/plate_tension.py --eps " + a.eps,
               onset=onset, whole=whole)
    figures = dict(onset=[{k: r[k] for k in r if k != "series"}
                          for r in onset], whole=whole)
    print("wrote %s" % results_file.save("plate_tension", out, a.json,
                                          figures=figures))


if __name__ == "__main__":
    main()
