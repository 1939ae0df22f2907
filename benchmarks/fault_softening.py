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

Every case loads at 0.5 m/s of slip (the fault presets' fast rate: its
``d_cr`` equalled the paper rate's at dx 2 m, ``benchmarks/results/
fault_study_settings.json``) to ``--slip`` (default 6 m).  Writes
``benchmarks/results/fault_softening.json`` (and a history line) and
``benchmarks/results/fault_softening.png``.

    python benchmarks/fault_softening.py [--sets table,ladder]
        [--ladder 2,1,0.5] [--dx 1] [--out DIR] [--threads 2]

Runs are resumable: a case whose summary is complete is not run again.
"""
import argparse
import json
import os
import subprocess
import sys

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(HERE)
sys.path.insert(0, HERE)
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


def material_file(path, kind):
    """Write the layer of ``kind`` (softening, unscaled, peak, residual)
    as a material file."""
    values = RESIDUAL if kind == "residual" else PEAK
    lines = ["[[layer]]", 'name = "dense sand"']
    lines += ["%s = %r" % kv for kv in values.items()]
    if kind in ("softening", "unscaled"):
        lines.append("[layer.softening]")
        lines += ["%s = %r" % kv for kv in SOFTENING.items()]
        if kind == "softening":
            lines.append("reference_spacing = %r" % REFERENCE_SPACING)
    with open(path, "w") as f:
        f.write("\n".join(lines) + "\n")
    return path


def run_case(out, kind, regime, dip, dx, slip, threads):
    """One fault run (resumable); its summary's metrics."""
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


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0],
                                allow_abbrev=False)
    p.add_argument("--sets", default="table,ladder")
    p.add_argument("--dx", type=float, default=1.0)
    p.add_argument("--ladder", default="2,1,0.5")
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
    if "table" in sets:
        for regime, dip in FAULTS.items():
            for kind in ("softening", "peak", "residual"):
                d = os.path.join(a.out, "cases", "%s_%g_%s_dx%g" % (
                    regime, dip, kind, a.dx))
                m = run_case(d, kind, regime, dip, a.dx, a.slip, a.threads)
                out["table"].append(row(m, regime=regime, dip=dip,
                                        kind=kind, dx=a.dx))
                print(out["table"][-1], flush=True)
    if "ladder" in sets:
        for dx in [float(v) for v in a.ladder.split(",")]:
            for kind in ("softening", "unscaled"):
                # the table's reverse fault is the ladder's at its dx
                d = os.path.join(a.out, "cases", "contraction_30_%s_dx%g"
                                 % (kind, dx))
                m = run_case(d, kind, "contraction", 30.0, dx, a.slip,
                             a.threads)
                out["ladder"].append(row(m, kind=kind, dx=dx))
                print(out["ladder"][-1], flush=True)
    if a.json:
        with open(a.json, "w") as f:
            json.dump(out, f, indent=1)
        return out
    png = os.path.join(HERE, "results", "fault_softening.png")
    if out["ladder"]:
        figure(out, png)
    results_file.record("fault_softening", out,
                        current=set(sets) == {"table", "ladder"})
    return out


if __name__ == "__main__":
    main()
