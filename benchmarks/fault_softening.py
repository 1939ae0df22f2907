"""Strain softening in the fault scene: brittle against ductile sand, and
the regularisation of the softening strain by the spacing.

The 40 m layer is a dense sand (peak phi 40, psi 12 deg; residual 30 and
0 deg; the values of ``materials/dense_sand_softening.toml``, whose
comments say where they come from), softening between the accumulated
plastic strains 0.005 and 0.05, the residual one holding at a spacing of
1 m (``reference_spacing``).  Two sets of runs, each case settling its
own layer first:

* ``table``: the 30-degree reverse fault and the 60-degree normal fault,
  each with the softening sand and with the same sand perfectly plastic
  at its peak and at its residual strength, at ``--dx`` (default 1 m):
  the critical slip ``d_cr`` (the band reaching the surface), the
  outcrop's distance ``s`` from the tip's projection and the band's
  surface angle, as the scene's analysis measures them.  Centrifuge
  tests and Class-A predictions of fault rupture through sand
  (Anastasopoulos et al. 2007) find that a brittle (softening) sand lets
  the rupture reach the surface at a smaller base offset than a ductile
  one.
* ``ladder``: the reverse fault with the softening sand at dx 2, 1 and
  0.5 m, with the residual strain scaled by ``reference_spacing / dx``
  (the scene's regularisation) and without (the file's strain at every
  spacing): ``d_cr`` and ``s`` against dx.
* ``diagnose``: why the softening sand does not reach the surface
  sooner, read from the run folders at ``--dx`` with
  :func:`geosph.analysis.fault.softening.diagnose`: per output, how much
  of the band joined to the tip has passed the peak strain and reached
  the (scaled) residual strain; its friction angle per fifth of the
  height at ``d_cr`` and one output before; the particles that complete
  the rupture at ``d_cr``, read one output before; the band's angle near
  the tip and near the surface.  It reruns the normal fault's three
  cases with outputs every 0.02 m of slip up to 1 m (the table's 0.1 m
  cannot tell their ``d_cr`` apart; 2 m of slip), and runs a diagnostic
  sand, not a calibration: the same sand softening from its first yield
  (``strain_peak`` 0, ``strain_residual`` 0.005 at the reference
  spacing), for both faults.
* ``paper_dx``: the table's reverse fault at the paper's spacing,
  ``--paper-dx`` (default 1 m), the three sands and the diagnostic one,
  each with its diagnosis.

Every case loads at 0.5 m/s of slip (the fault presets' fast rate: its
``d_cr`` equalled the paper rate's at dx 2 m, ``benchmarks/results/
fault_study_settings.json``) to ``--slip`` (default 6 m).  Writes
``benchmarks/results/fault_softening.json`` (and a history line) and
``benchmarks/results/fault_softening.png``.

    python benchmarks/fault_softening.py [--sets table,ladder,diagnose,
        paper_dx] [--ladder 2,1,0.5] [--dx 1] [--paper-dx 1] [--out DIR]
        [--threads 2]

Runs are resumable: a case whose summary is complete is not run again.
The current results file is written by a run of at least the sets
``table`` and ``ladder``; any other run adds a history line only.
"""
import argparse
import json
import os
import subprocess
import sys

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(HERE)
sys.path.insert(0, HERE)
# the diagnosis reads the runs with this checkout's package, as they ran
sys.path.insert(1, ROOT)
import results_file  # noqa: E402

PEAK = dict(E=50e6, nu=0.3, rho=2000.0, phi=40.0, psi=12.0, cohesion=0.0)
RESIDUAL = dict(PEAK, phi=30.0, psi=0.0)
SOFTENING = dict(phi_residual=30.0, psi_residual=0.0, cohesion_residual=0.0,
                 strain_peak=0.005, strain_residual=0.05)
#: the spacing at which the residual strain holds [m]
REFERENCE_SPACING = 1.0
VELOCITY = 0.5
#: regime -> dip of the table's fault
FAULTS = {"contraction": 30.0, "extension": 60.0}
#: the diagnostic sand: softening from its first yield, over a short range
FIRST_YIELD = dict(SOFTENING, strain_peak=0.0, strain_residual=0.005)
#: the normal fault's rerun: outputs every 0.02 m up to 1 m, 2 m of slip
FINE = dict(slip=2.0, output_every=0.1, fine_until=1.0)


def softening_of(kind):
    """The ``[layer.softening]`` table of ``kind`` (softening, unscaled,
    first_yield; ``None`` for peak and residual)."""
    if kind in ("peak", "residual"):
        return None
    table = dict(FIRST_YIELD if kind == "first_yield" else SOFTENING)
    if kind != "unscaled":
        table["reference_spacing"] = REFERENCE_SPACING
    return table


def material_file(path, kind):
    """Write the layer of ``kind`` (softening, unscaled, first_yield,
    peak, residual) as a material file."""
    values = RESIDUAL if kind == "residual" else PEAK
    lines = ["[[layer]]", 'name = "dense sand"']
    lines += ["%s = %r" % kv for kv in values.items()]
    table = softening_of(kind)
    if table is not None:
        lines.append("[layer.softening]")
        lines += ["%s = %r" % kv for kv in table.items()]
    with open(path, "w") as f:
        f.write("\n".join(lines) + "\n")
    return path


def run_case(out, kind, regime, dip, dx, slip, threads, outputs=None):
    """One fault run (resumable); its summary's metrics.  ``outputs``:
    ``(output_every, fine_until)`` [m] where not the scene's defaults."""
    summary = os.path.join(out, "summary.json")
    if os.path.exists(summary):
        with open(summary) as f:
            s = json.load(f)
        if s.get("status") == "completed":
            return s["metrics"]
    os.makedirs(out, exist_ok=True)
    mat = material_file(os.path.join(out, "material.toml"), kind)
    cmd = [sys.executable, "-m", "geosph.cli", "run", "fault_propagation",
           "-d", out, "--overwrite", "--material", mat, "--regime", regime,
           "--dip", str(dip), "--dx", str(dx), "--slip", str(slip),
           "--slip-velocity", str(VELOCITY)]
    if outputs is not None:
        cmd += ["--output-every", str(outputs[0]), "--fine-until",
                str(outputs[1])]
    if threads > 1:
        cmd.append("--openmp")
    env = dict(os.environ, OMP_NUM_THREADS=str(threads))
    r = subprocess.run(cmd, cwd=ROOT, env=env, capture_output=True,
                       text=True)
    if r.returncode != 0:
        raise RuntimeError("%s\n%s" % (" ".join(cmd), r.stderr[-3000:]))
    with open(summary) as f:
        return json.load(f)["metrics"]


def row(metrics, **case):
    keep = ("d_cr", "d_cr_over_H", "s_final", "s_over_p_final",
            "theta_first_deg", "theta_final_deg")
    return dict(case, **{k: metrics.get(k) for k in keep})


def figure(out, path):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig, ax = plt.subplots(1, 2, figsize=(10, 4))
    for kind, style in (("softening", "o-"), ("unscaled", "s--")):
        rows = sorted((r for r in out["ladder"] if r["kind"] == kind),
                      key=lambda r: r["dx"])
        label = ("residual strain scaled by %g m / dx" % REFERENCE_SPACING
                 if kind == "softening" else "residual strain unscaled")
        for a, key, what in ((ax[0], "d_cr", "critical slip d_cr [m]"),
                             (ax[1], "s_final", "outcrop s [m]")):
            pts = [(r["dx"], r[key]) for r in rows if r[key] is not None]
            if pts:
                a.plot(*zip(*pts), style, label=label)
            a.set_xlabel("dx [m]")
            a.set_ylabel(what)
    for r in out["table"]:
        if r["regime"] == "contraction" and r["kind"] in ("peak",
                                                          "residual"):
            for a, key in ((ax[0], "d_cr"), (ax[1], "s_final")):
                if r[key] is not None:
                    a.axhline(r[key], color="gray", ls=":" if r["kind"] ==
                              "peak" else "-.", lw=1)
                    a.annotate("%s, dx %g" % (r["kind"], r["dx"]),
                               (max(x["dx"] for x in out["ladder"]),
                                r[key]), fontsize=7, ha="right",
                               va="bottom")
    for a in ax:
        a.set_xscale("log", base=2)
        a.legend(fontsize=8)
    fig.suptitle("30-degree reverse fault, dense sand softening from phi "
                 "40 to 30 deg", fontsize=10)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


#: the diagnose set's cases: (regime, dip, kind, fine outputs)
DIAGNOSED = [(regime, dip, kind, regime == "extension")
             for regime, dip in FAULTS.items()
             for kind in ("softening", "peak", "residual", "first_yield")]


def case_dir(root, regime, dip, kind, dx, fine=False):
    return os.path.join(root, "cases", "%s_%g_%s_dx%g%s" % (
        regime, dip, kind, dx, "_fine" if fine else ""))


def diagnose_case(d, kind, params):
    """The softening diagnosis of one run folder (read with the
    softening sand's strains where the run's sand has none) and the band
    at its ``d_cr`` for the figure."""
    from geosph.analysis.fault.metrics import WINDOW_SLIP, load_series
    from geosph.analysis.fault.softening import band_at, diagnose
    table = softening_of(kind) or dict(SOFTENING,
                                       reference_spacing=REFERENCE_SPACING)
    series = load_series(d, params)
    window = WINDOW_SLIP * params["height"]
    res = diagnose(series, params, table, window)
    band = None
    if res["d_cr"] is not None:
        k = [s for s, _, _ in series].index(res["d_cr"])
        band = (series[k][1],) + band_at(series, k, params, window) + (
            params,)
    return res, band


def diagnosed_row(d, m, res, **case):
    """A diagnosed case's row: its metrics, the critical slip's
    resolution and contour readings, the outcrop's distance ``s`` at
    ``d_cr`` (from the summary's outputs) and the diagnosis ``res``."""
    with open(os.path.join(d, "summary.json")) as f:
        outputs = json.load(f)["per_output"]
    at = [o for o in outputs if o["slip"] == m.get("d_cr")]
    r = row(m, **case)
    r.update(d_cr_resolution=m.get("d_cr_resolution"),
             d_cr_contour=m.get("d_cr_contour"),
             s_at_d_cr=at[0]["s"] if at else None, diagnosis=res)
    return r


def diagnose_set(a):
    """The ``diagnose`` set: its runs (resumable) and their diagnosis."""
    from geosph.analysis.fault.metrics import read_params
    rows, bands = [], {}
    for regime, dip, kind, fine in DIAGNOSED:
        d = case_dir(a.out, regime, dip, kind, a.dx, fine)
        slip = FINE["slip"] if fine else a.slip
        m = run_case(d, kind, regime, dip, a.dx, slip, a.threads,
                     (FINE["output_every"], FINE["fine_until"]) if fine
                     else None)
        params = read_params(d)
        res, bands[(regime, kind)] = diagnose_case(d, kind, params)
        r = diagnosed_row(d, m, res, regime=regime, dip=dip, kind=kind,
                          dx=a.dx, slip=slip)
        rows.append(r)
        print({k: r[k] for k in ("regime", "kind", "d_cr",
                                 "d_cr_resolution")},
              "first band past peak", res["first_band_past_peak"],
              flush=True)
    return rows, bands


def band_figure(rows, bands, path):
    """Each diagnosed case at its ``d_cr``: the soil in grey, the band
    joined to the tip coloured by its friction angle, and the band's
    centres and lines in the windows near the tip and near the surface."""
    import numpy as np
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from geosph.analysis.fault.band import surface_band
    from geosph.analysis.fault.softening import DEPTH_WINDOWS, _friction
    kinds = ("softening", "peak", "residual", "first_yield")
    fig, axes = plt.subplots(len(FAULTS), len(kinds), figsize=(14, 4.4),
                             layout="constrained")
    sc = None
    for i, (regime, dip) in enumerate(FAULTS.items()):
        for j, kind in enumerate(kinds):
            ax = axes[i][j]
            r = next((x for x in rows if x["regime"] == regime
                      and x["kind"] == kind), None)
            if r is None:
                ax.axis("off")
                continue
            ax.set_title("%s %g, %s: d_cr %s m" % (
                "reverse" if regime == "contraction" else "normal", dip,
                kind.replace("_", " "), "%.2f" % r["d_cr"]
                if r["d_cr"] is not None else "none"), fontsize=8)
            ax.set_aspect("equal")
            ax.set_xlim(10.0, 100.0)
            ax.tick_params(labelsize=6)
            band = bands.get((regime, kind))
            if band is None:
                continue
            soil, inc, joined, params = band
            ax.scatter(soil.x, soil.y, s=1, c="0.85", lw=0)
            sc = ax.scatter(soil.x[joined], soil.y[joined], s=4,
                            c=_friction(soil, params)[joined], cmap="viridis",
                            vmin=30, vmax=40, lw=0)
            for name, w in DEPTH_WINDOWS.items():
                sb = surface_band(soil, inc, joined, params, window=w)
                c = np.array(sb["centres"])
                if len(c) < 3:
                    continue
                b, a0 = np.polyfit(c[:, 1], c[:, 0], 1)
                y = np.array([c[:, 1].min(), c[:, 1].max()])
                ax.plot(a0 + b * y, y, "r-", lw=1.2)
                ax.plot(c[:, 0], c[:, 1], "r.", ms=3)
                ax.annotate("%.0f deg" % sb["theta"], (a0 + b * y[1],
                            y[1]), fontsize=7, color="r", ha="right",
                            xytext=(-4, 0), textcoords="offset points")
    if sc is not None:
        fig.colorbar(sc, ax=axes, shrink=0.8, label="band friction [deg]")
    fig.suptitle("The band joined to the tip at d_cr (dx %g m), its angle "
                 "near the tip (depth 0.6-0.9 H) and near the surface "
                 "(0.05-0.35 H)" % rows[0]["dx"], fontsize=9)
    fig.savefig(path, dpi=110)
    plt.close(fig)


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0],
                                allow_abbrev=False)
    p.add_argument("--sets", default="table,ladder")
    p.add_argument("--dx", type=float, default=1.0)
    p.add_argument("--ladder", default="2,1,0.5")
    p.add_argument("--paper-dx", type=float, default=1.0, dest="paper_dx")
    p.add_argument("--slip", type=float, default=6.0)
    p.add_argument("--threads", type=int, default=2)
    p.add_argument("--out", default=os.path.join(HERE, "runs",
                                                 "fault_softening"))
    p.add_argument("--json", default=None)
    a = p.parse_args(argv)
    sets = a.sets.split(",")
    out = dict(benchmark="fault softening", material=dict(
        peak=PEAK, residual=RESIDUAL, softening=SOFTENING,
        reference_spacing=REFERENCE_SPACING), slip_velocity=VELOCITY,
        slip=a.slip, table=[], ladder=[])
    unknown = set(sets) - {"table", "ladder", "diagnose", "paper_dx"}
    if unknown:
        p.error("--sets: unknown %s; use table, ladder, diagnose and/or "
                "paper_dx" % ", ".join(sorted(unknown)))
    if "table" in sets:
        for regime, dip in FAULTS.items():
            for kind in ("softening", "peak", "residual"):
                d = case_dir(a.out, regime, dip, kind, a.dx)
                m = run_case(d, kind, regime, dip, a.dx, a.slip, a.threads)
                out["table"].append(row(m, regime=regime, dip=dip,
                                        kind=kind, dx=a.dx))
                print(out["table"][-1], flush=True)
    if "ladder" in sets:
        for dx in [float(v) for v in a.ladder.split(",")]:
            for kind in ("softening", "unscaled"):
                # the table's reverse fault is the ladder's at its dx
                d = case_dir(a.out, "contraction", 30.0, kind, dx)
                m = run_case(d, kind, "contraction", 30.0, dx, a.slip,
                             a.threads)
                out["ladder"].append(row(m, kind=kind, dx=dx))
                print(out["ladder"][-1], flush=True)
    if "paper_dx" in sets:
        from geosph.analysis.fault.metrics import read_params
        out["paper_dx"] = []
        for kind in ("softening", "peak", "residual", "first_yield"):
            d = case_dir(a.out, "contraction", 30.0, kind, a.paper_dx)
            m = run_case(d, kind, "contraction", 30.0, a.paper_dx, a.slip,
                         a.threads)
            res = diagnose_case(d, kind, read_params(d))[0]
            out["paper_dx"].append(diagnosed_row(
                d, m, res, regime="contraction", dip=30.0, kind=kind,
                dx=a.paper_dx))
            print({k: out["paper_dx"][-1][k] for k in ("kind", "d_cr")},
                  "held from", res["d_cr_held"], flush=True)
    if "diagnose" in sets:
        rows, bands = diagnose_set(a)
        out["diagnose"] = dict(
            first_yield=FIRST_YIELD, fine_outputs=FINE, cases=rows)
        png = os.path.join(HERE, "results", "fault_softening_band.png")
        if not a.json:
            band_figure(rows, bands, png)
    if a.json:
        with open(a.json, "w") as f:
            json.dump(out, f, indent=1)
        return out
    png = os.path.join(HERE, "results", "fault_softening.png")
    if out["ladder"]:
        figure(out, png)
    results_file.record("fault_softening", out,
                        current={"table", "ladder"} <= set(sets))
    return out


if __name__ == "__main__":
    main()
