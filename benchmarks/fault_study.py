"""The fault-propagation study of the paper (section 5, Table 2): 18 runs,
{extension, contraction} x {30, 45, 60 deg} x {cohesionless, cohesive,
dilational}, and the speed/accuracy measurement that picks the setting it
runs at.

    python benchmarks/fault_study.py tradeoff [--jobs N]
    python benchmarks/fault_study.py study [--dx DX --velocity V] [--jobs N]
    python benchmarks/fault_study.py figures
    python benchmarks/fault_study.py sensitivity [--jobs N]

``tradeoff`` runs one case (contraction, 30 deg, cohesionless: the case
with the paper's d_cr = 1.0 m) at several resolutions and slip velocities
against the finest, slowest run that fits here, and writes
the section ``tradeoff`` of ``results/fault_study_settings.json``: the
error of ``d_cr``, of the surface angle and of the surface profile of
every setting, its cost, and the fastest setting within the tolerance
(``TOLERANCE``).  ``study`` runs the 18 cases at that setting (or the one
given), writes ``results/fault_study.json`` and draws the study figures
(Figures 8-10 of the paper: ``results/fault_study_{dcr,theta,s_over_p}
.png``; ``figures`` redraws them).  ``sensitivity`` reruns the trade-off
case at the study's setting with one option changed at a time (the
start, the kernel correction, the layer's length; ``SENSITIVITY``) and
writes the section ``sensitivity`` of ``results/fault_study_settings
.json``.  Each of the three adds its figures to
``results/fault_study_history.jsonl`` under its own name (``study``,
``tradeoff``, ``sensitivity``).  The study is one kind of result (the
paper's cases at one setting), the settings file another (how one case
depends on the numerical setting), hence two current files.

Both are resumable: a case whose ``summary.json`` says "completed" is not
run again.  Settled states are made once per material group and
resolution and reused by every case (``--init-from``).  ``--jobs N`` runs N
cases at once, each with ``2 // N`` OpenMP threads (keep threads x jobs
<= cores when timing).
"""
import argparse
import json
import os
import subprocess
import sys
import time
from concurrent.futures import ThreadPoolExecutor

import numpy as np

import results_file

HERE = os.path.dirname(os.path.abspath(__file__))
RUNS = os.path.join(HERE, "runs", "fault")
RESULTS = os.path.join(HERE, "results")

GROUPS = {"cohesionless": dict(cohesion=0.0, dilation=0.0),
          "cohesive": dict(cohesion=100.0, dilation=0.0),
          "dilational": dict(cohesion=0.0, dilation=11.0)}
REGIMES = ("extension", "contraction")
DIPS = (30, 45, 60)
#: final slip of the study runs (paper: 12 m, 24 m for some contraction runs)
SLIP = {"extension": 12.0, "contraction": 12.0}

#: trade-off case, settings and reference
TRADE_CASE = dict(regime="contraction", dip=30, group="cohesionless",
                  slip=4.0)
#: the reference is the paper's setting (dx 1 m, 0.01 m/s: 282,000 steps of
#: 6,500 particles per 4 m of slip), the finest and slowest run
TRADE_REFERENCE = (1.0, 0.01)
TRADE_SETTINGS = [(1.0, 0.01), (1.0, 0.1), (1.0, 0.2), (2.0, 0.1),
                  (2.0, 0.2), (2.0, 0.5)]
#: a setting is acceptable when d_cr is within max(0.25 m, 25 %) of the
#: reference, the mean surface angle over the slips after rupture within
#: 5 degrees, and the final surface profile within 1 % of H (RMS)
TOLERANCE = dict(d_cr_abs=0.25, d_cr_rel=0.25, theta_deg=5.0,
                 profile_rms_over_H=0.01)


def case_name(regime, dip, group, dx, velocity, slip):
    return "%s_%02d_%s_dx%g_v%g_d%g" % (regime, dip, group, dx, velocity,
                                        slip)


def _done(directory):
    path = os.path.join(directory, "summary.json")
    if not os.path.exists(path):
        return None
    with open(path) as f:
        s = json.load(f)
    return s if s.get("status") == "completed" else None


def _run(args, directory, threads):
    env = dict(os.environ, OMP_NUM_THREADS=str(threads))
    cmd = [sys.executable, "-m", "geosph.cli", "run", "fault_propagation"]
    # only cases not done run: what an earlier attempt left is cleared
    cmd += args + ["-d", directory, "--overwrite"]
    if threads > 1:
        cmd.append("--openmp")
    os.makedirs(directory, exist_ok=True)
    t0 = time.time()
    with open(os.path.join(directory, "run.log"), "w") as log:
        r = subprocess.run(cmd, stdout=log, stderr=subprocess.STDOUT,
                           env=env)
    return r.returncode, time.time() - t0


def state_dir(group, dx):
    return os.path.join(RUNS, "state_%s_dx%g" % (group, dx))


def ensure_state(group, dx, threads):
    """A settled layer for ``group`` at ``dx`` (made once)."""
    d = state_dir(group, dx)
    st = os.path.join(d, "geostatic", "settled_state.hdf5")
    if not os.path.exists(st):
        g = GROUPS[group]
        rc, wall = _run(["--dx", str(dx),
                         "--cohesion", str(1e3 * g["cohesion"]),
                         "--psi", str(g["dilation"]), "--slip", "0.1",
                         "--slip-velocity", "1", "--output-every", "0.5"],
                        d, threads)
        if rc != 0 or not os.path.exists(st):
            raise RuntimeError("settling %s at dx %g failed; see %s/run.log"
                               % (group, dx, d))
    return os.path.join(d, "geostatic")


def run_case(regime, dip, group, dx, velocity, slip, threads):
    name = case_name(regime, dip, group, dx, velocity, slip)
    d = os.path.join(RUNS, name)
    s = _done(d)
    if s is not None:
        return name, s, "cached"
    g = GROUPS[group]
    state = ensure_state(group, dx, threads)
    rc, wall = _run(["--regime", regime, "--dip", str(dip), "--dx", str(dx),
                     "--cohesion", str(1e3 * g["cohesion"]), "--psi",
                     str(g["dilation"]), "--slip", str(slip),
                     "--slip-velocity", str(velocity), "--init-from", state],
                    d, threads)
    s = _done(d)
    if s is None:
        print("case %s failed (exit %d); see %s/run.log" % (name, rc, d))
        return name, None, "failed"
    return name, s, "run"


def run_many(cases, jobs, threads=None):
    threads = threads or max(1, 2 // jobs)
    # settle first, one at a time (cases of a group share the state)
    for c in cases:
        ensure_state(c[2], c[3], threads)
    out = {}
    with ThreadPoolExecutor(max_workers=jobs) as ex:
        futs = [ex.submit(run_case, *c, threads) for c in cases]
        for f in futs:
            name, s, how = f.result()
            print("%-55s %s" % (name, how), flush=True)
            out[name] = s
    return out


# -- trade-off -------------------------------------------------------------
def _profile(summary_dir, slip):
    import csv
    xs, ys = [], []
    with open(os.path.join(summary_dir, "surface_profile.csv")) as f:
        for row in csv.DictReader(f):
            if abs(float(row["slip_m"]) - slip) < 1e-6:
                xs.append(float(row["x_over_H"]))
                ys.append(float(row["dy_over_H"]))
    o = np.argsort(xs)
    return np.array(xs)[o], np.array(ys)[o]


def _mean_theta(s):
    th = [r["theta_deg"] for r in s["per_output"]
          if r["theta_deg"] is not None]
    return float(np.mean(th)) if th else None


def compare(ref, ref_dir, s, d):
    """Errors of run ``s`` against the reference run."""
    slip = TRADE_CASE["slip"]
    xr, yr = _profile(ref_dir, slip)
    xs, ys = _profile(d, slip)
    rms = float(np.sqrt(np.mean((np.interp(xr, xs, ys) - yr) ** 2)))
    m, mr = s["metrics"], ref["metrics"]
    e_d = (None if m["d_cr"] is None or mr["d_cr"] is None
           else m["d_cr"] - mr["d_cr"])
    tr, ts = _mean_theta(ref), _mean_theta(s)
    e_t = None if tr is None or ts is None else ts - tr
    ok = (e_d is not None and abs(e_d) <= max(TOLERANCE["d_cr_abs"],
                                              TOLERANCE["d_cr_rel"] *
                                              mr["d_cr"])
          and e_t is not None and abs(e_t) <= TOLERANCE["theta_deg"]
          and rms <= TOLERANCE["profile_rms_over_H"])
    return dict(d_cr=m["d_cr"], d_cr_error=e_d, theta_mean=ts,
                theta_error=e_t, profile_rms_over_H=rms, within=ok)


def tradeoff(jobs, threads=None):
    c = TRADE_CASE
    cases = [(c["regime"], c["dip"], c["group"], dx, v, c["slip"])
             for dx, v in TRADE_SETTINGS]
    done = run_many(cases, jobs, threads)
    ref_name = case_name(c["regime"], c["dip"], c["group"],
                         *TRADE_REFERENCE, c["slip"])
    ref = done.get(ref_name)
    rows = []
    for (dx, v), case in zip(TRADE_SETTINGS, cases):
        name = case_name(*case)
        s = done.get(name)
        if s is None or ref is None:
            rows.append(dict(dx=dx, velocity=v, status="missing"))
            continue
        row = dict(dx=dx, velocity=v, wall_time_s=s["wall_time_s"],
                   steps=s["steps"], particles=s["particles_total"],
                   particle_steps_per_s=s["particle_steps_per_s"])
        row.update(compare(ref, os.path.join(RUNS, ref_name), s,
                           os.path.join(RUNS, name)))
        rows.append(row)
    ok = [r for r in rows if r.get("within")]
    best = min(ok, key=lambda r: r["wall_time_s"]) if ok else None
    out = dict(case=c, reference=dict(dx=TRADE_REFERENCE[0],
                                      velocity=TRADE_REFERENCE[1]),
               tolerance=TOLERANCE, settings=rows, fastest_within=best,
               note="the reference is the paper's setting (dx 1 m, "
                    "0.01 m/s)")
    _record_settings("tradeoff", out)
    for r in rows:
        print(r)
    print("fastest within tolerance:", best)
    return out


# -- sensitivity -------------------------------------------------------------
#: what the trade-off case's d_cr (geosph 2.0 m, the paper 1.0 m) does and
#: does not depend on, at the study's setting: one option changed at a time
SENSITIVITY_SETTING = dict(dx=2.0, velocity=0.5)
SENSITIVITY = (
    ("settled", "the settled layer (the study's start)", []),
    ("k0_jaky", "K0 start, Jaky's 1 - sin(phi) = 0.5",
     ["--k0-start", "--k0", "jaky"]),
    ("k0_1", "K0 start, K0 = 1", ["--k0-start", "--k0", "1"]),
    ("k0_2", "K0 start, K0 = 2 (towards the passive state)",
     ["--k0-start", "--k0", "2"]),
    ("no_kernel_correction", "settled, no kernel correction",
     ["--no-kernel-correction"]),
    ("length_300", "a 300 m layer (settles its own)", ["--length", "300"]),
)


def sensitivity(jobs, threads=None):
    c, st = TRADE_CASE, SENSITIVITY_SETTING
    threads = threads or max(1, 2 // jobs)
    state = ensure_state(c["group"], st["dx"], threads)
    base = ["--regime", c["regime"], "--dip", str(c["dip"]), "--dx",
            str(st["dx"]), "--slip", str(c["slip"]), "--slip-velocity",
            str(st["velocity"])]

    def one(item):
        name, what, extra = item
        d = os.path.join(RUNS, "sensitivity_" + name)
        s = _done(d)
        if s is None:
            # a run that settles its own layer or starts from K0 takes no
            # saved state
            own = "--k0-start" in extra or "--length" in extra
            _run(base + extra + ([] if own else ["--init-from", state]), d,
                 threads)
            s = _done(d)
        if s is None:
            return dict(name=name, what=what, options=extra, status="failed")
        m = s["metrics"]
        return dict(name=name, what=what, options=extra, d_cr=m["d_cr"],
                    d_cr_contour=m["d_cr_contour"],
                    wall_time_s=s["wall_time_s"])

    with ThreadPoolExecutor(max_workers=jobs) as ex:
        rows = list(ex.map(one, SENSITIVITY))
    out = dict(case=c, setting=st, paper_d_cr=1.0, runs=rows)
    _record_settings("sensitivity", out)

    def m(v):
        return "-" if v is None else "%.1f" % v

    for r in rows:
        lev = r.get("d_cr_contour", {})
        print("%-48s d_cr %-4s m; contours 0.001 / 0.01 / 0.05: %s / %s / %s"
              % (r["what"], m(r.get("d_cr")), m(lev.get("0.001")),
                 m(lev.get("0.01")), m(lev.get("0.05"))))
    return out


# -- study -------------------------------------------------------------------
def study(dx, velocity, jobs, threads=None):
    cases = [(reg, dip, grp, dx, velocity, SLIP[reg])
             for grp in GROUPS for reg in REGIMES for dip in DIPS]
    done = run_many(cases, jobs, threads)
    table = []
    for case in cases:
        s = done.get(case_name(*case))
        row = dict(regime=case[0], dip=case[1], group=case[2])
        if s is not None:
            m = s["metrics"]
            row.update(d_cr=m["d_cr"], d_cr_over_H=m["d_cr_over_H"],
                       theta_final=m["theta_final_deg"],
                       s_over_p_final=m["s_over_p_final"],
                       dy_min_over_H=m["dy_min_over_H"],
                       dy_max_over_H=m["dy_max_over_H"],
                       wall_time_s=s["wall_time_s"],
                       per_output=[dict(U=r["U_over_H_pct"],
                                        theta=r["theta_deg"],
                                        s_over_p=r["s_over_p"])
                                   for r in s["per_output"]],
                       references=s["references"])
        table.append(row)
    out = dict(dx=dx, velocity=velocity, slip=SLIP, cases=table)
    results_file.record("fault_study", out, figures=dict(study=out))
    figures(out)
    return out


def settings():
    """``results/fault_study_settings.json``: the sections ``tradeoff``
    and ``sensitivity`` (empty where not measured yet)."""
    path = results_file.current_path("fault_study", "settings")
    if not os.path.exists(path):
        return {}
    with open(path) as f:
        d = json.load(f)
    d.pop("recorded", None)
    return d


def _record_settings(section, out):
    """Replace one section of the settings file; the history line keeps
    that section alone."""
    d = settings()
    d[section] = out
    results_file.record("fault_study", d, figures={section: out},
                        part="settings")


def _label(ax, title, xlabel, ylabel, fontsize=7, **legend):
    ax.set_title(title, fontsize=8)
    ax.set_xlabel(xlabel)
    ax.set_ylabel(ylabel)
    ax.legend(fontsize=fontsize, **legend)
    ax.grid(alpha=0.3)


def _save(plt, fig, name):
    fig.tight_layout()
    fig.savefig(os.path.join(RESULTS, name), dpi=110)
    plt.close(fig)


def figures(out=None):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    if out is None:
        with open(results_file.current_path("fault_study")) as f:
            out = json.load(f)
    cases = [c for c in out["cases"] if "d_cr" in c]
    marks = {"cohesionless": "o", "cohesive": "s", "dilational": "^"}
    # Figure 8: d_cr / H against dip
    fig, ax = plt.subplots(figsize=(8.5, 4))
    for reg, col in (("extension", "C0"), ("contraction", "C3")):
        for grp, mk in marks.items():
            sel = [c for c in cases if c["regime"] == reg and
                   c["group"] == grp and c["d_cr"] is not None]
            ax.plot([c["dip"] for c in sel], [c["d_cr_over_H"] for c in sel],
                    mk + "-", color=col, label="%s, %s" % (reg, grp))
    ax.plot([30], [1.0 / 40.0], "k*", ms=12, label="paper: contraction 30, "
            "cohesionless")
    _label(ax, "critical slip (dx %g m, V %g m/s)" % (out["dx"],
                                                       out["velocity"]),
           "fault dip [deg]", "d_cr / H", fontsize=6, loc="upper left",
           bbox_to_anchor=(1.02, 1.0))
    _save(plt, fig, "fault_study_dcr.png")
    # Figure 9: Theta against U/H with the three angle predictions
    fig, axes = plt.subplots(1, 2, figsize=(11, 4), sharex=True)
    for ax, reg in zip(axes, REGIMES):
        for dip, col in zip(DIPS, ("C0", "C1", "C2")):
            for c in cases:
                if c["regime"] != reg or c["dip"] != dip or \
                        c["group"] != "cohesionless":
                    continue
                pts = [(r["U"], r["theta"]) for r in c["per_output"]
                       if r["theta"] is not None]
                if pts:
                    u, t = zip(*pts)
                    ax.plot(u, t, ".-", color=col, label="dip %d" % dip)
                ref = c["references"]
                for k, ls in (("coulomb_angle", "--"), ("arthur_angle", "-"),
                              ("roscoe_angle", ":")):
                    ax.axhline(ref[k], color="k", ls=ls, lw=0.8)
        _label(ax, "%s, cohesionless: lines Coulomb (--), Arthur (-), "
               "Roscoe (:)" % reg, "U = d sin(dip) [% H]",
               "surface band angle Theta [deg]")
    _save(plt, fig, "fault_study_theta.png")
    # Figure 10: s/p by group
    fig, axes = plt.subplots(1, 2, figsize=(11, 4), sharey=True)
    for ax, reg in zip(axes, REGIMES):
        for grp, mk in marks.items():
            sel = [c for c in cases if c["regime"] == reg and
                   c["group"] == grp and c["s_over_p_final"] is not None]
            ax.plot([c["dip"] for c in sel],
                    [c["s_over_p_final"] for c in sel], mk + "-", label=grp)
        ax.axhline(1.0, color="k", lw=0.8)
        _label(ax, "%s, final slip" % reg, "fault dip [deg]", "s / p")
    _save(plt, fig, "fault_study_s_over_p.png")


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0],
                                allow_abbrev=False)
    p.add_argument("what", choices=("tradeoff", "study", "figures",
                                    "sensitivity"))
    p.add_argument("--jobs", type=int, default=1)
    p.add_argument("--threads", type=int, default=None,
                   help="OpenMP threads per case (default 2 // jobs; use 1 "
                   "on a busy machine: OpenMP barriers stall when the "
                   "cores are oversubscribed)")
    p.add_argument("--dx", type=float, default=None)
    p.add_argument("--velocity", type=float, default=None)
    a = p.parse_args(argv)
    if a.jobs < 1 or (a.threads is not None and a.threads < 1):
        p.error("--jobs and --threads must be at least 1")
    if a.what != "study" and (a.dx is not None or a.velocity is not None):
        p.error("--dx / --velocity apply to 'study' only ('tradeoff' runs "
                "its own settings)")
    if a.what == "tradeoff":
        tradeoff(a.jobs, a.threads)
    elif a.what == "sensitivity":
        sensitivity(a.jobs, a.threads)
    elif a.what == "figures":
        figures()
    else:
        dx, v = a.dx, a.velocity
        if dx is None or v is None:
            if "tradeoff" not in settings():
                sys.exit("run 'tradeoff' first or give --dx and --velocity")
            best = settings()["tradeoff"]["fastest_within"]
            if best is None:
                sys.exit("no setting within tolerance; give --dx/--velocity")
            dx, v = dx or best["dx"], v or best["velocity"]
        study(dx, v, a.jobs, a.threads)


if __name__ == "__main__":
    main()
