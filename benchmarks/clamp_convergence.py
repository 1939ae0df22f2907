"""The rough wall as a clamp: the oscillating plate's period against beam
theory as the spacing falls.

Runs ``applications/oscillating_plate.py`` (``--support wall``, the wall
bonded: a clamp) at each spacing of ``--dx`` for the plate of each
length of ``--lengths`` (the benchmark's 0.2 m and the half-length
0.1 m, whose run is a quarter as long), ``--periods`` beam-theory periods
each, and once at PySPH's large amplitude (``--vf 0.05``, at
``--large-dx``).  For every run: the measured period, Euler-Bernoulli's
(plane strain), the relative error, the root's largest slip along the
wall in units of dx and whether the run reached its end.

The ``odd_even`` set runs the half-length plate at ``--odd-even-dx``
(1 mm) to a quarter period (0.29 beam periods) with the hourglass
viscosity's ``xi`` of ``--xi`` (0: none; the scheme's default is
``geosph.core.scheme.HOURGLASS``) and the plate free at both ends for the
same time, and measures how much the columns' rotations alternate
(``geosph.analysis.plate.odd_even_index``), and the whole run at
``xi`` = 0 for its period.  Writes
``benchmarks/results/clamp_convergence.json`` (and a history line).

    python benchmarks/clamp_convergence.py [--dx 0.004,0.002,0.001]
        [--lengths 0.1,0.2] [--xi 0,0.2,0.5] [--out DIR] [--threads 1]

Runs are resumable: a case whose summary is written is not run again.
A full-length plate at dx = 1 mm is some 80 minutes serial; by default
the full length stops at 2 mm (``--full-min-dx``).
"""
import argparse
import json
import os
import subprocess
import sys

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(HERE)
sys.path.insert(0, HERE)
# this checkout's package, whichever is installed
sys.path.insert(0, ROOT)
import results_file  # noqa: E402


def floats(text):
    return [float(v) for v in text.split(",") if v.strip()]


def case_name(length, dx, vf, xi=None, support="wall", periods=None):
    name = "L%g_dx%g_vf%g" % (length, dx, vf)
    if xi is not None:
        name += "_xi%g" % xi
    if support != "wall":
        name += "_" + support
    if periods is not None:
        name += "_p%g" % periods
    return name


def run_case(out, length, dx, vf, periods, threads, xi=None,
             support="wall", tag_periods=False):
    """One plate run (resumable): its summary's figures, with the odd-even
    index of the columns' rotations at its end."""
    d = os.path.join(out, case_name(length, dx, vf, xi, support,
                                    periods if tag_periods else None))
    path = os.path.join(d, "summary.json")
    if not os.path.exists(path):
        os.makedirs(d, exist_ok=True)
        args = ["-q", "-d", d, "--length", str(length), "--dx", str(dx),
                "--vf", str(vf), "--periods", str(periods), "--support",
                support]
        if threads > 1:
            args.append("--openmp")
        if xi is not None:
            args += ["--hourglass", str(xi)]
        cmd = [sys.executable, "-m", "geosph.cli", "run",
               "oscillating_plate"] + args
        env = dict(os.environ, OMP_NUM_THREADS=str(threads))
        r = subprocess.run(cmd, cwd=ROOT, env=env)
        if not os.path.exists(path):
            raise SystemExit("the run in %s wrote no summary (exit %d)"
                             % (d, r.returncode))
    with open(path) as f:
        s = json.load(f)
    from pysph.solver.utils import get_files, load
    from geosph.analysis.plate import column_rotations, odd_even_index
    plate = load(get_files(d, "oscillating_plate")[-1])["arrays"]["plate"]
    # a run the guard stopped has its record and where it stopped, not
    # the scene's results; where the tip was then, and whether it held
    # together (its particles' nearest spacing)
    slip = s.get("root_slip_m")
    stop = s.get("unstable")
    if stop is not None:
        import numpy as np
        tip = plate.x0 > length - dx
        xy = np.c_[plate.x[tip], plate.y[tip]]
        gap = min(float(np.hypot(*(xy[k] - xy[k + 1]))) for k in
                  range(len(xy) - 1))
        stop = dict(stop, tip_x_range_m=[float(xy[:, 0].min()),
                                         float(xy[:, 0].max())],
                    tip_y_range_m=[float(xy[:, 1].min()),
                                   float(xy[:, 1].max())],
                    tip_spacing_min_dx=gap / dx)
    return dict(length=length, dx=dx, vf=vf, periods=periods,
                support=support, xi=xi,
                odd_even_index=odd_even_index(column_rotations(plate, dx)),
                status=s["status"], t_end=s.get("t_end"),
                unstable=stop,
                period_s=s.get("period_s"),
                theory_period_s=s.get("theory_period_s"),
                relative_error=s.get("relative_error"),
                root_slip_dx=None if slip is None else slip / dx,
                tip_amplitude_m=s.get("tip_amplitude_m"), folder=d)


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0],
                                allow_abbrev=False)
    p.add_argument("--dx", type=floats, default=[0.004, 0.002, 0.001])
    p.add_argument("--lengths", type=floats, default=[0.1, 0.2])
    p.add_argument("--full-min-dx", type=float, default=0.002,
                   help="the smallest spacing of the 0.2 m plate")
    p.add_argument("--periods", type=float, default=1.3)
    p.add_argument("--large-dx", type=float, default=0.002,
                   help="spacing of the large-amplitude run (0: none)")
    p.add_argument("--xi", type=floats, default=[0.0, 0.2, 0.5])
    p.add_argument("--odd-even-dx", type=float, default=0.001,
                   help="spacing of the odd-even set (0: none)")
    p.add_argument("--out", default=os.path.join(HERE, "runs",
                                                 "clamp_convergence"))
    p.add_argument("--threads", type=int, default=1)
    p.add_argument("--json", default=None, help="write the result here "
                   "instead (default: the current file and its history)")
    a = p.parse_args(sys.argv[1:] if argv is None else list(argv))
    odd_even = []
    if a.odd_even_dx > 0:
        dx, quarter = a.odd_even_dx, 0.29
        for xi in a.xi:
            odd_even.append(run_case(a.out, 0.1, dx, 0.01, quarter,
                                     a.threads, xi=xi, tag_periods=True))
        # the free plate for the same time (its beam period is 0.157 of
        # the clamped one's)
        from geosph.analysis.plate import BETA_L
        ratio = (BETA_L["free"] / BETA_L["wall"]) ** 2
        odd_even.append(run_case(a.out, 0.1, dx, 0.01, round(
            quarter * ratio, 3), a.threads, support="free",
            tag_periods=True))
        odd_even.append(run_case(a.out, 0.1, dx, 0.01, a.periods,
                                 a.threads, xi=0.0))
        for r in odd_even:
            print("odd-even: %s xi %s  t %.4f s  index %.4f  period %s"
                  % (r["support"], r["xi"], r["t_end"],
                     r["odd_even_index"], r["period_s"]))
    rows = []
    for length in a.lengths:
        for dx in a.dx:
            if length >= 0.2 and dx < a.full_min_dx:
                continue
            rows.append(run_case(a.out, length, dx, 0.01, a.periods,
                                 a.threads))
    if a.large_dx > 0:
        rows.append(run_case(a.out, 0.2, a.large_dx, 0.05, a.periods,
                             a.threads))
    for r in rows:
        err, slip = r["relative_error"], r["root_slip_dx"]
        print("L %.1f m  dx %g mm  vf %g  %-9s t %.4f s  period %s s  "
              "error %s  root slip %s dx"
              % (r["length"], 1e3 * r["dx"], r["vf"], r["status"],
                 r["t_end"], "%.4f" % r["period_s"] if r["period_s"]
                 else "-", "%+.1f %%" % (100 * err) if err is not None
                 else "-", "%.3f" % slip if slip is not None else "-"))
    figures = {case_name(r["length"], r["dx"], r["vf"]): dict(
        relative_error=r["relative_error"], root_slip_dx=r["root_slip_dx"],
        status=r["status"], t_end=r["t_end"]) for r in rows}
    figures["odd_even"] = [dict(support=r["support"], xi=r["xi"],
                                periods=r["periods"],
                                index=r["odd_even_index"],
                                relative_error=r["relative_error"])
                           for r in odd_even]
    out = dict(scene="oscillating_plate", support="wall",
               wall_contact="bonded", command="python "
               "benchmarks/clamp_convergence.py " + " ".join(
                   argv),
               rows=rows, odd_even=odd_even)
    print("wrote %s" % results_file.save("clamp_convergence", out, a.json,
                                          figures=figures))
    return 0


if __name__ == "__main__":
    sys.exit(main())
