"""Time to result: the active retaining wall to 0.16 m of wall movement.

Runs ``geosph run retaining_wall --mode active`` at the settings of the
fidelity presets (``geosph/fidelity.py``: ``paper`` = dx 0.1 m, wall speed
0.01 m/s, damped settling; ``fast`` = the fastest setting of the trade-off
study inside its tolerances; ``balanced``), each as a subprocess, and
records for each the wall time of the whole command (settling included),
of its settling stage, the steps and particle-steps, the band angle at the
surface and ``P_n`` at 0.16 m, with their errors against the reference
run of the trade-off study (its finest, slowest run, as re-measured with
the band fit x(y) in ``benchmarks/results/retaining_wall_refit.json``)
and whether they are inside its tolerances.

    python benchmarks/time_to_result.py [--cases fast,balanced,paper]
        [--starts preset,k0,reuse] [--threads N] [--out DIR] [--json PATH]

``--starts``: ``preset`` the preset's own start; ``k0`` a K0 stress state
(the default K0, the material's own) instead of settling; ``reuse`` the
loading from the settled state of an earlier case of the same dx in this
run (``--init-from``), i.e. the cost of one more loading once a backfill
is settled.  Each row records the K0 its run used (``k0``) and the
start it was asked for (``asked``) and the one it ran (``start``).  Every
call adds its rows to ``benchmarks/results/time_to_result_history.jsonl``;
one that times every preset at its own start also replaces the current
file ``benchmarks/results/time_to_result.json`` (the README and
``--fidelity`` quote it), and so does one with ``--merge``, which keeps
the current file's rows this call does not redo.  ``--json PATH`` writes
the result there instead, and nothing else.
"""
import argparse
import json
import os
import shutil
import subprocess
import sys
import time

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(HERE)
sys.path.insert(0, ROOT)

from geosph.run import fidelity  # noqa: E402
import results_file  # noqa: E402

#: the study's reference re-measured with the band fit x(y) (the study's
#: own angles came from the fit y(x), flattened by the centres' scatter)
REFIT = os.path.join(HERE, "results", "retaining_wall_refit.json")
#: the values of --starts
STARTS = ("preset", "k0", "reuse")


def run_case(level, start, out, threads, states, timeout):
    e = fidelity.preset("retaining_wall", level)
    dx = e["options"]["--dx"]
    v = e["options"]["--wall-velocity"]
    d = os.path.join(out, "%s_%s" % (level, start))
    # a fresh folder, so that every case pays for its own settling
    shutil.rmtree(d, ignore_errors=True)
    cmd = [sys.executable, "-m", "geosph.cli", "run", "retaining_wall",
           "--mode", "active", "--dx", repr(dx), "--wall-velocity", repr(v),
           "-q", "-d", d]
    how = start
    if start == "preset":
        how = e["start"]
    if how == "k0":
        cmd.append("--k0-start")
        if start == "preset" and "--k0" in e["options"]:
            cmd += ["--k0", e["options"]["--k0"]]    # the preset's K0
    elif how == "reuse":
        if dx not in states:
            return None
        cmd += ["--init-from", states[dx]]
    if threads > 1:
        cmd.append("--openmp")
    env = dict(os.environ, OMP_NUM_THREADS=str(threads))
    env["PYTHONPATH"] = ROOT + os.pathsep + env.get("PYTHONPATH", "")
    print("%-9s %-7s dx=%g V=%g ..." % (level, how, dx, v), end="",
          flush=True)
    t0 = time.time()
    try:
        r = subprocess.run(cmd, env=env, capture_output=True, text=True,
                           cwd=ROOT, timeout=timeout)
    except subprocess.TimeoutExpired:
        print(" TIMED OUT after %g s" % timeout)
        return dict(level=level, start=how, asked=start, command=" ".join(cmd),
                    timed_out_s=timeout)
    wall = time.time() - t0
    if r.returncode != 0:
        print(" FAILED")
        return dict(level=level, start=how, asked=start, command=" ".join(cmd),
                    returncode=r.returncode, stderr_tail=r.stderr[-2000:])
    with open(os.path.join(d, "summary.json")) as f:
        s = json.load(f)
    settle = None
    state = os.path.join(d, "geostatic", "settled_state.json")
    if os.path.exists(state):
        with open(state) as f:
            settle = json.load(f).get("settling")
        states.setdefault(dx, os.path.join(d, "geostatic"))
    m = s["metrics"]
    steps = s["steps"] + ((settle or {}).get("steps") or 0)
    row = dict(level=level, start=how, asked=start, dx=dx, wall_velocity=v,
               k0=s.get("parameters", {}).get("k0"),
               threads=threads, command=" ".join(cmd), wall_time_s=wall,
               settling_wall_time_s=(settle or {}).get("wall_time_s"),
               loading_wall_time_s=s.get("wall_time_s"),
               steps=steps, particles=s["particles_total"],
               particle_steps=s["particles_total"] * steps,
               band_angle_deg=m["band_angle_surface_deg"],
               Pn_final=m["Pn_final"],
               onset=m["localisation_onset_displacement"])
    print(" %.1f s, band %.2f deg, P_n %.4g N/m" % (
        wall, row["band_angle_deg"] or float("nan"), row["Pn_final"]))
    return row


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0],
                                allow_abbrev=False)
    p.add_argument("--cases", default=",".join(fidelity.LEVELS),
                   help="fidelity levels to run (default %s)"
                   % ",".join(fidelity.LEVELS))
    p.add_argument("--starts", default="preset",
                   help="comma list of %s (default preset: the level's own "
                   "start; reuse: a state settled earlier in this call)"
                   % ", ".join(STARTS))
    p.add_argument("--threads", type=int, default=2,
                   help="OpenMP threads (1 = serial build; default 2)")
    p.add_argument("--out", default=os.path.join(HERE, "runs",
                                                 "time_to_result"))
    p.add_argument("--json", default=None,
                   help="write the result here instead (default: the "
                   "current file where every preset was timed at its own "
                   "start or with --merge, and always a line of the "
                   "history)")
    p.add_argument("--timeout", type=float, default=7200.0)
    p.add_argument("--merge", action="store_true",
                   help="keep the runs already in --json that this call "
                   "does not redo")
    p.add_argument("--note", default="",
                   help="free text stored with the results (e.g. machine "
                   "load)")
    a = p.parse_args(argv)
    cases, starts = a.cases.split(","), a.starts.split(",")
    for name, given, valid in (("--cases", cases, fidelity.LEVELS),
                               ("--starts", starts, STARTS)):
        bad = [g for g in given if g not in valid]
        if bad:
            p.error("%s: %s not valid; valid: %s"
                    % (name, ",".join(bad), ",".join(valid)))
    if starts == ["reuse"]:
        p.error("--starts reuse needs a start that settles first in the "
                "same call (e.g. --starts preset,reuse)")
    full = set(fidelity.LEVELS) <= set(cases) and "preset" in starts
    a.out = os.path.abspath(a.out)
    with open(REFIT) as f:
        refit = json.load(f)
    ref, tol = refit["runs"]["reference"], refit["tolerance"]
    rows, states = [], {}
    for start in starts:
        for level in cases:
            row = run_case(level, start, a.out, a.threads, states, a.timeout)
            if row is not None:
                rows.append(row)
    measured = list(rows)
    merge_from = a.json or results_file.current_path("time_to_result")
    if a.merge and os.path.exists(merge_from):
        with open(merge_from) as f:
            old = json.load(f)
        redo = {(r["level"], r["start"], r.get("asked", "preset"))
                for r in rows}
        kept = [r for r in old.get("runs", []) if "band_angle_deg" in r and
                (r["level"], r["start"], r.get("asked", "preset"))
                not in redo]
        for r in kept:
            r.setdefault("note", old.get("note", ""))
        rows = kept + rows
    for row in rows:
        # against the study's reference as it is now (kept rows too)
        if row.get("band_angle_deg") is not None:
            row["angle_error_deg"] = abs(row["band_angle_deg"] -
                                         ref["band_angle"])
            row["Pn_error"] = abs(row["Pn_final"] - ref["Pn_final"]) / \
                ref["Pn_final"]
            row["inside_tolerance"] = (
                row["angle_error_deg"] <= tol["angle_deg"] and
                row["Pn_error"] <= tol["Pn"])
    out = dict(
        benchmark="time to result, active retaining wall to 0.16 m",
        date=results_file.now(), machine=results_file.machine(),
        note=a.note,
        reference=dict(source=os.path.relpath(REFIT, ROOT),
                       band_angle_deg=ref["band_angle"],
                       Pn_final=ref["Pn_final"],
                       wall_time_s=ref["wall_time_s"], tolerance=tol),
        runs=rows)
    # the history keeps what this call measured (merged rows are older
    # lines of it)
    figures = dict(note=a.note, reference=out["reference"], runs=measured)
    path = results_file.save("time_to_result", out, a.json, figures=figures,
                             current=full or a.merge)
    print("\n%-9s %-7s %5s %5s %9s %9s %8s %10s %7s %6s" % (
        "level", "start", "dx", "V", "wall s", "settle s", "band", "P_n",
        "dangle", "dPn %"))
    for r in rows:
        if "band_angle_deg" not in r:
            print("%-9s %-7s FAILED" % (r["level"], r["start"]))
            continue
        print("%-9s %-7s %5g %5g %9.1f %9s %8.2f %10.4g %7.2f %6.2f" % (
            r["level"], r["start"], r["dx"], r["wall_velocity"],
            r["wall_time_s"], "-" if r["settling_wall_time_s"] is None
            else "%.1f" % r["settling_wall_time_s"], r["band_angle_deg"],
            r["Pn_final"], r["angle_error_deg"], 100 * r["Pn_error"]))
    print("wrote %s" % (path or "the history only: not every preset at "
                        "its own start (--merge keeps the other rows)"))
    return out


if __name__ == "__main__":
    main()
