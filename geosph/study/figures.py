"""The study's figures, drawn from its table into ``DIR/figures/``.

* sweep: one figure per collected quantity, the quantity against the
  axis ``plot.x`` (default: the first varied axis with numbers), one panel
  per value of ``plot.panels`` (if given), one line per combination of
  the other varied axes;
* convergence: ``convergence.png``, each quantity against ``dx`` with the
  reference value and the Richardson estimate, and ``cost_error.png``,
  the cost of each case against its error with the Pareto front marked,
  the tolerance drawn and the cheapest case inside it starred.
"""
import math
import os
import re

__all__ = ["draw"]


def _number(v):
    return isinstance(v, (int, float)) and not isinstance(v, bool) and \
        math.isfinite(v)


def _file(q):
    return re.sub(r"[^A-Za-z0-9._-]", "_", q) + ".png"


def draw(study, rows, section, folder):
    """Draw the figures; returns the paths written."""
    import matplotlib
    matplotlib.use("Agg")
    os.makedirs(folder, exist_ok=True)
    if study.kind == "convergence":
        return [_convergence(study, rows, section, folder),
                _cost_error(study, rows, section, folder)]
    return [p for p in (_sweep(study, rows, q, folder) for q in study.collect)
            if p]


def _grid(n):
    cols = min(n, 3)
    return (n + cols - 1) // cols, cols


def _sweep(study, rows, q, folder):
    import matplotlib.pyplot as plt
    if not study.varied:
        return None
    x = study.plot.get("x")
    if x is None:
        numeric = [a for a in study.varied
                   if all(_number(r.get(a)) for r in rows)]
        x = numeric[0] if numeric else study.varied[0]
    panels = study.plot.get("panels")
    others = [a for a in study.varied if a not in (x, panels)]
    panel_values = _unique(r.get(panels) for r in rows) if panels else [None]
    nr, nc = _grid(len(panel_values))
    fig, axes = plt.subplots(nr, nc, figsize=(4.2 * nc, 3.4 * nr),
                             squeeze=False, sharey=True)
    drawn = False
    for i, pv in enumerate(panel_values):
        ax = axes[i // nc][i % nc]
        mine = [r for r in rows if panels is None or r.get(panels) == pv]
        for series in _unique(tuple(r.get(a) for a in others) for r in mine):
            pts = [(r.get(x), r.get(q)) for r in mine
                   if tuple(r.get(a) for a in others) == series
                   and r.get(q) is not None and _number(r.get(q))]
            if not pts:
                continue
            xs = [p[0] for p in pts]
            order = sorted(range(len(xs)), key=lambda k: _sort_key(xs[k]))
            label = ", ".join("%s %s" % (a, v) for a, v in
                              zip(others, series)) or None
            ax.plot([xs[k] for k in order], [pts[k][1] for k in order],
                    "o-", label=label)
            drawn = True
        ax.set_xlabel(x)
        if panels:
            ax.set_title("%s %s" % (panels, pv))
        if i % nc == 0:
            ax.set_ylabel(q)
        if others and ax.get_legend_handles_labels()[0]:
            ax.legend(fontsize=7)
        ax.grid(alpha=0.3)
    for j in range(len(panel_values), nr * nc):
        axes[j // nc][j % nc].set_visible(False)
    fig.suptitle("%s: %s" % (study.scene_name, q), fontsize=10)
    fig.tight_layout()
    path = os.path.join(folder, _file(q))
    if drawn:
        fig.savefig(path, dpi=120)
    plt.close(fig)
    return path if drawn else None


def _log_if_wide(ax, values, which):
    """A log axis where the values span more than a factor of 5 (a
    narrower log axis gets unreadable tick labels)."""
    values = [v for v in values if v > 0]
    if values and max(values) > 5 * min(values):
        (ax.set_xscale if which == "x" else ax.set_yscale)("log")


def _unique(values):
    out = []
    for v in values:
        if v not in out:
            out.append(v)
    return out


def _sort_key(v):
    return (0, v, "") if _number(v) else (1, 0, str(v))


def _convergence(study, rows, section, folder):
    import matplotlib.pyplot as plt
    qs = study.collect
    nr, nc = _grid(max(len(qs), 1))
    fig, axes = plt.subplots(nr, nc, figsize=(4.2 * nc, 3.4 * nr),
                             squeeze=False)
    ref = next(r for r in rows if r["case"] == section["reference"])
    dx = {c.name: c.options["dx"] for c in study.cases}
    for i, q in enumerate(qs):
        ax = axes[i // nc][i % nc]
        for est in section["richardson"]:
            if est["quantity"] != q:
                continue
            names = [c.name for c in study.cases
                     if all(c.labels.get(a) == v
                            for a, v in est["ladder"].items())]
            pts = sorted((dx[n], r[q]) for n in names for r in rows
                         if r["case"] == n and _number(r.get(q)))
            if not pts:
                continue
            label = ", ".join("%s %s" % kv for kv in est["ladder"].items())
            line, = ax.plot([p[0] for p in pts], [p[1] for p in pts], "o-",
                            label=label or None)
            if "estimate" in est:
                ax.axhline(est["estimate"], color=line.get_color(), ls="--",
                           lw=1, label="Richardson, p = %.2f" % est["order"])
        if _number(ref.get(q)):
            ax.axhline(ref[q], color="k", ls=":", lw=1,
                       label="reference %s" % ref["case"])
        _log_if_wide(ax, list(dx.values()), "x")
        ax.set_xlabel("dx [m]")
        ax.set_ylabel(q, fontsize=8)
        ax.legend(fontsize=7)
        ax.grid(alpha=0.3)
    for j in range(len(qs), nr * nc):
        axes[j // nc][j % nc].set_visible(False)
    fig.suptitle("%s: convergence in dx" % study.scene_name, fontsize=10)
    fig.tight_layout()
    path = os.path.join(folder, "convergence.png")
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path


def _cost_error(study, rows, section, folder):
    import matplotlib.pyplot as plt
    from .convergence import _err
    qs = study.collect
    nr, nc = _grid(max(len(qs), 1))
    fig, axes = plt.subplots(nr, nc, figsize=(4.2 * nc, 3.4 * nr),
                             squeeze=False)
    cost = section["cost"]
    best = section["cheapest_within_tolerance"]
    for i, q in enumerate(qs):
        ax = axes[i // nc][i % nc]
        pts = {r["case"]: (r.get(cost), _err(r, q)) for r in rows
               if r["case"] != section["reference"]}
        pts = {n: p for n, p in pts.items()
               if _number(p[0]) and _number(p[1]) and p[1] > 0}
        if pts:
            ax.plot([p[0] for p in pts.values()],
                    [p[1] for p in pts.values()], "o", color="0.5",
                    label="cases")
            for n, (c, e) in pts.items():
                ax.annotate(n, (c, e), fontsize=6, xytext=(3, 3),
                            textcoords="offset points")
            front = [pts[n] for n in section["pareto_front"][q] if n in pts]
            if front:
                ax.plot([p[0] for p in front], [p[1] for p in front], "s-",
                        color="C3", mfc="none", label="Pareto front")
            if best in pts:
                ax.plot(*pts[best], "*", ms=14, color="C2",
                        label="cheapest within tolerance")
            _log_if_wide(ax, [p[0] for p in pts.values()], "x")
            _log_if_wide(ax, [p[1] for p in pts.values()], "y")
        ref_cost = next(r.get(cost) for r in rows
                        if r["case"] == section["reference"])
        if _number(ref_cost):
            ax.axvline(ref_cost, color="k", ls=":", lw=1,
                       label="reference's cost")
        if q in study.tolerance:
            ax.axhline(study.tolerance[q], color="C2", ls="--", lw=1,
                       label="tolerance")
        rel = any(r.get(q + "_rel_error") is not None for r in rows)
        ax.set_xlabel(cost)
        ax.set_ylabel(("relative error of %s" if rel else "error of %s") % q,
                      fontsize=8)
        ax.legend(fontsize=7)
        ax.grid(alpha=0.3)
    for j in range(len(qs), nr * nc):
        axes[j // nc][j % nc].set_visible(False)
    fig.suptitle("%s: cost against error (reference %s)"
                 % (study.scene_name, section["reference"]), fontsize=10)
    fig.tight_layout()
    path = os.path.join(folder, "cost_error.png")
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path
