"""Speed against accuracy for the active retaining wall.

Runs the active case at ``dx`` in {0.2, 0.1, 0.05} m and wall speed in
{0.01, 0.03, 0.1} m/s (each from its own settled state, plus K0 starts
with Jaky's K0 instead of settling at dx = 0.1 and, for the fastest
loading, at dx = 0.05), and reports for each: wall time, particle-steps, band angle at the
surface, localisation onset, ``P_n`` at 0.16 m, and the errors against the
reference run (finest, slowest: dx = 0.05, 0.01 m/s) and against the
paper's setting.  Resumable: a case whose ``summary.json`` exists is not
rerun.  Writes ``benchmarks/results/retaining_wall_tradeoff.json``, a
table on stdout and ``retaining_wall_tradeoff.png`` (cost in
particle-steps against error), and names the cheapest setting (fewest
particle-steps, settling included: the wall times come from runs with
different thread counts and machine loads) that keeps the band angle
within 1 degree and ``P_n`` within 3 % of the reference.  K0 starts are
Jaky's (start ``k0``, as in the first table) and, at three settings, the
material's own (``k0_material``).  ``--only ... --references-from
results/retaining_wall_refit.json`` re-measures part of the study and
takes the reference and paper setting from that file (their loading
only: the settling's particle-steps at their dx, a settled run less its
K0 start here, are added); the presets come from such a re-measurement,
the current file (``geosph/fidelity.py``); the first table, the whole
grid with the band fit y(x), is the oldest line of
``results/retaining_wall_tradeoff_history.jsonl`` (``first_table``).

    python benchmarks/retaining_wall_tradeoff.py [--out DIR]
        [--only dx,V[,start] ...]
        [--reference dx,V] [--threads N] [--share-settling]
        [--references-from JSON] [--json PATH]
"""
import argparse
import json
import os
import subprocess
import sys
import time

import results_file

HERE = os.path.dirname(os.path.abspath(__file__))
RESULTS = os.path.join(HERE, "results")
DXS = (0.2, 0.1, 0.05)
SPEEDS = (0.01, 0.03, 0.1)
ANGLE_TOL = 1.0      # degrees
PN_TOL = 0.03        # relative


def case_name(dx, v, start):
    return "dx%g_v%g_%s" % (dx, v, start)


def shared_state(out, dx, name):
    """Folder of a settled state at ``dx`` saved by another case, or None."""
    for v in SPEEDS:
        other = case_name(dx, v, "settled")
        g = os.path.join(out, other, "geostatic")
        if other != name and os.path.exists(
                os.path.join(g, "settled_state.json")):
            return g
    return None


def run_case(out, dx, v, start, threads, share=False):
    """Run one case (or read its summary).  With ``share`` a case starts
    from a settled state another case at the same ``dx`` already saved, and
    that settling's steps and wall time are charged to it, so its cost is
    still the cost from scratch."""
    name = case_name(dx, v, start)
    d = os.path.join(out, name)
    summary = os.path.join(d, "summary.json")
    if os.path.exists(summary):
        done = json.load(open(summary))
        # an interrupted or unstable run writes a summary too: run it again
        if done.get("status") == "completed":
            return done
    cmd = [sys.executable, "-m", "geosph.cli", "run", "retaining_wall",
           "--mode", "active", "--dx", str(dx), "--wall-velocity", str(v),
           "-q", "-d", d, "--overwrite"]     # a case not done: start over
    if start == "k0":
        # the study's K0 starts were Jaky's (the default K0 then)
        cmd += ["--k0-start", "--k0", "jaky"]
    elif start.startswith("k0_"):       # k0_material: --k0 material
        cmd += ["--k0-start", "--k0", start[3:]]
    settle = os.path.join(d, "geostatic", "settled_state.json")
    state = shared_state(out, dx, name) if share and start == "settled" \
        else None
    if state:
        cmd += ["--init-from", state]
        settle = os.path.join(state, "settled_state.json")
    if threads > 1:
        cmd.append("--openmp")
    env = dict(os.environ, OMP_NUM_THREADS=str(threads))
    t0 = time.time()
    r = subprocess.run(cmd, env=env, capture_output=True, text=True)
    if r.returncode != 0:
        raise RuntimeError("%s failed:\n%s" % (d, r.stderr[-3000:]))
    s = json.load(open(summary))
    s["command_wall_time_s"] = time.time() - t0
    if os.path.exists(settle):
        s["settling"] = json.load(open(settle)).get("settling")
    if state:
        s["settling_shared_from"] = state
        s["command_wall_time_s"] += s["settling"]["wall_time_s"]
    with open(summary, "w") as f:
        json.dump(s, f, indent=2)
    return s


def row(dx, v, start, s):
    m = s["metrics"]
    steps = s["steps"] + (s.get("settling") or {}).get("steps", 0)
    parts = s["particles_total"]
    return dict(dx=dx, wall_velocity=v, start=start,
                wall_time_s=s.get("command_wall_time_s", s["wall_time_s"]),
                particle_steps=parts * steps,
                band_angle=m["band_angle_surface_deg"],
                onset=m["localisation_onset_displacement"],
                Pn_final=m["Pn_final"])


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0],
                                allow_abbrev=False)
    p.add_argument("--out", default=os.path.join(HERE, "runs",
                                                 "retaining_wall_tradeoff"))
    p.add_argument("--only", nargs="*", default=None,
                   help="cases as dx,V (every start run there) or dx,V,start "
                   "(default: all nine and the K0 starts)")
    p.add_argument("--reference", default="0.05,0.01")
    p.add_argument("--threads", type=int, default=2)
    p.add_argument("--share-settling", action="store_true",
                   help="start a case from a settled state another case at "
                   "the same dx saved (its settling cost is still counted)")
    p.add_argument("--json", default=None,
                   help="write the study here, its figure beside it "
                   "(default: the current file results/retaining_wall_"
                   "tradeoff.json with its figure and a line of its history"
                   "; a run of part of the study, --only without "
                   "--references-from, adds to the history only)")
    p.add_argument("--references-from", default=None, metavar="JSON",
                   help="with --only: take the reference and the paper "
                   "setting, not rerun, from the runs 'reference' and "
                   "'paper' of this file (e.g. results/retaining_wall_refit"
                   ".json, the band fit x(y)) for the errors")
    a = p.parse_args(argv)
    cases = [(dx, v, "settled") for dx in DXS for v in SPEEDS]
    cases += [(0.1, v, "k0") for v in SPEEDS] + [(0.05, 0.1, "k0")]
    # the material's own K0 (--k0 material, the default), where it was run
    cases += [(0.1, v, "k0_material") for v in SPEEDS[1:]] + [
        (0.05, 0.1, "k0_material")]
    rdx, rv = _pair(p, "--reference", a.reference)
    if a.only:
        want = [_only(p, c) for c in a.only]
        unknown = [w for w in want if not any(_matches(c, w) for c in cases)]
        if unknown:
            p.error("--only %s: not a case of the study (dx in %s, V in %s, "
                    "start in settled, k0, k0_material where run)"
                    % (" ".join(",".join("%g" % x if isinstance(x, float)
                                         else x for x in u if x is not None)
                                for u in unknown),
                       ",".join("%g" % d for d in DXS),
                       ",".join("%g" % v for v in SPEEDS)))
        cases = [c for c in cases if any(_matches(c, w) for w in want)]
    rows = []
    for dx, v, start in cases:
        print("case dx=%g V=%g %s ..." % (dx, v, start), flush=True)
        rows.append(row(dx, v, start, run_case(a.out, dx, v, start,
                                               a.threads, a.share_settling)))
    if a.references_from:
        with open(a.references_from) as f:
            given = json.load(f)["runs"]
        have = {(r["dx"], r["wall_velocity"], r["start"]) for r in rows}
        for name in ("reference", "paper"):
            r = dict(given[name], measured_in=a.references_from)
            if (r["dx"], r["wall_velocity"], r["start"]) in have:
                continue
            # those rows count the loading only: add the settling's
            # particle-steps at their dx, measured here as a settled run
            # less the K0 start of the same loading
            settle = [s["particle_steps"] - k["particle_steps"]
                      for s in rows for k in rows
                      if s["start"] == "settled" and k["start"] == "k0"
                      and s["dx"] == k["dx"] == r["dx"]
                      and s["wall_velocity"] == k["wall_velocity"]]
            if not settle:
                p.error("--references-from: no settled and K0 pair at dx "
                        "%g among the cases run, to add the settling's "
                        "cost to its %s run (run one with --only)"
                        % (r["dx"], name))
            r["particle_steps_loading"] = r["particle_steps"]
            r["particle_steps"] += settle[0]
            r["wall_time_covers"] = "the loading only"
            rows.append(r)
    ref, best = _against(rows, rdx, rv, "")
    # the paper's own setting as a second reference: the --fidelity
    # presets (chosen against the first) state their errors against both
    paper_ref, paper_best = _against(rows, 0.1, 0.01, "_paper")
    print("%-6s %-6s %-8s %9s %12s %8s %8s %10s %8s %7s" % (
        "dx", "V", "start", "wall s", "p-steps", "angle", "onset", "Pn",
        "dangle", "dPn"))
    for r in rows:
        print("%-6g %-6g %-8s %9.1f %12.3g %8s %8s %10.4g %8s %7s" % (
            r["dx"], r["wall_velocity"], r["start"], r["wall_time_s"],
            r["particle_steps"], _f(r["band_angle"], "%.2f"),
            _f(r["onset"], "%.3f"), r["Pn_final"],
            _f(r["angle_error_deg"], "%.2f"), _f(r["Pn_error"], "%.3f")))
    if best:
        print("cheapest within %.1f deg and %.0f %% of the reference: dx=%g "
              "V=%g %s (%.3g particle-steps, %.0f s)" % (
                  ANGLE_TOL, 100 * PN_TOL, best["dx"], best["wall_velocity"],
                  best["start"], best["particle_steps"],
                  best["wall_time_s"]))
    # a part measured against the reference and paper setting of
    # --references-from is a table of its own (the presets stand on one)
    whole = not a.only or a.references_from is not None
    path = results_file.save(
        "retaining_wall_tradeoff", dict(
            fit="x(y)", k0_starts={"k0": "jaky", "k0_material": "material"},
            references_from=a.references_from, reference=ref,
            tolerance=dict(angle_deg=ANGLE_TOL, Pn=PN_TOL),
            recommended=best, paper_setting=paper_ref,
            recommended_against_paper_setting=paper_best, runs=rows),
        a.json, current=whole)
    if path:
        plot(rows, ref, os.path.splitext(path)[0] + ".png")
        print("wrote %s and its figure" % path)
    else:
        print("part of the study: added to %s"
              % results_file.history_path("retaining_wall_tradeoff"))


def first_table():
    """The study as first measured (band fit y(x), every case of the
    grid): the oldest entry of its history."""
    first = [h["figures"] for h in results_file.read_history(
        "retaining_wall_tradeoff") if h["figures"].get("fit") != "x(y)"]
    if not first:
        raise SystemExit("no first table (band fit y(x)) in %s"
                         % results_file.history_path(
                             "retaining_wall_tradeoff"))
    return first[0]


def _only(parser, text):
    """``"dx,V"`` (every start) or ``"dx,V,start"`` of ``--only``."""
    parts = text.split(",")
    start = parts.pop() if len(parts) == 3 else None
    return _pair(parser, "--only", ",".join(parts)) + (start,)


def _matches(case, want):
    return (case[0], case[1]) == want[:2] and want[2] in (None, case[2])


def _pair(parser, name, text):
    """``"dx,V"`` as two floats; a clear error otherwise."""
    try:
        dx, v = (float(x) for x in text.split(","))
    except ValueError:
        parser.error("%s %s: give a case as dx,V (e.g. 0.1,0.01)"
                     % (name, text))
    return dx, v


def _against(rows, rdx, rv, suffix):
    """Errors of every row against the settled run at (rdx, rv), stored as
    ``angle_error<suffix>_deg`` and ``Pn_error<suffix>``; returns that
    reference row and the cheapest row (fewest particle-steps) inside the
    tolerances."""
    ka, kp = "angle_error%s_deg" % suffix, "Pn_error%s" % suffix
    ref = [r for r in rows if r["dx"] == rdx and r["wall_velocity"] == rv
           and r["start"] == "settled"]
    ref = ref[0] if ref else None
    for r in rows:
        if ref and r["band_angle"] is not None and ref["band_angle"]:
            r[ka] = abs(r["band_angle"] - ref["band_angle"])
            r[kp] = abs(r["Pn_final"] - ref["Pn_final"]) / ref["Pn_final"]
        else:
            r[ka] = r[kp] = None
    ok = [r for r in rows if r[ka] is not None and r[ka] <= ANGLE_TOL
          and r[kp] <= PN_TOL]
    # cheapest in particle-steps: the wall times come from runs made with
    # different thread counts and machine loads
    best = min(ok, key=lambda r: r["particle_steps"]) if ok else None
    # the rows themselves: a later call adds its errors to them too
    return ref, best


def _f(x, spec):
    return "-" if x is None else spec % x


def plot(rows, ref, png):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig, ax = plt.subplots(1, 2, figsize=(10, 4))
    for r in rows:
        if r["angle_error_deg"] is None:
            continue
        lab = "dx=%g V=%g%s" % (r["dx"], r["wall_velocity"],
                                {"k0": " K0", "k0_material": " K0 mat."}.get(r["start"], ""))
        c = r["particle_steps"]
        ax[0].plot(c, r["angle_error_deg"], "o")
        ax[0].annotate(lab, (c, r["angle_error_deg"]), fontsize=7)
        ax[1].plot(c, 100 * r["Pn_error"], "o")
        ax[1].annotate(lab, (c, 100 * r["Pn_error"]), fontsize=7)
    ax[0].axhline(ANGLE_TOL, color="k", ls="--")
    ax[1].axhline(100 * PN_TOL, color="k", ls="--")
    ax[0].set_ylabel("band angle error [deg]")
    ax[1].set_ylabel(r"$P_n$ error at 0.16 m [%]")
    for a in ax:
        a.set_xscale("log")
        a.set_xlabel("cost [particle-steps, settling included]")
        a.grid(alpha=0.3)
    fig.suptitle("active retaining wall: cost against error (reference dx=%s,"
                 " V=%s)" % ((ref or {}).get("dx"),
                             (ref or {}).get("wall_velocity")), fontsize=9)
    fig.tight_layout()
    fig.savefig(png, dpi=110)
    plt.close(fig)


if __name__ == "__main__":
    main()
