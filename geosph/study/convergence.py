"""Errors, Richardson extrapolation and cost against error for a ladder
of resolutions.

* error of each quantity against the reference case (the finest, or
  ``reference = {...}``): ``value - reference`` and its relative size;
* Richardson extrapolation where three spacings ``h1 > h2 > h3`` have a
  constant ratio ``r = h1/h2 = h2/h3``: the observed order
  ``p = ln((q1 - q2) / (q2 - q3)) / ln r`` and the converged estimate
  ``q3 + (q3 - q2) / (r^p - 1)`` (monotone convergence only: the two
  differences of one sign, shrinking: ``p > 0``);
* the Pareto front of cost against error (no case both cheaper and more
  accurate), the cheapest case inside the given tolerances, and, for each
  of the study's ``presets``, the cheapest case inside its fraction of
  them (the fidelity presets are chosen so: ``fast`` inside the
  tolerances, ``balanced`` inside half of them).
"""
import math

__all__ = ["errors", "richardson", "pareto_front", "cheapest", "analyse"]

#: spacings whose ratios differ by less than this count as one ratio
RATIO_TOL = 1e-6


def _number(v):
    return isinstance(v, (int, float)) and not isinstance(v, bool) and \
        math.isfinite(v)


def errors(value, ref):
    """``(value - ref, |value - ref| / |ref|)``; ``None`` where either is
    not a number (the relative error also where ``ref`` is 0)."""
    if not (_number(value) and _number(ref)):
        return None, None
    e = value - ref
    return e, (abs(e) / abs(ref) if ref != 0 else None)


def richardson(points):
    """Richardson estimate from ``points`` ``[(h, q)]`` of one ladder: the
    finest three spacings with a constant ratio.  A dict with ``dx``,
    ``ratio``, ``values``, ``order`` and ``estimate``, or with ``reason``
    where no estimate can be made."""
    pts = sorted(((h, q) for h, q in points if _number(q)),
                 key=lambda p: -p[0])
    for i in range(len(pts) - 3, -1, -1):
        (h1, q1), (h2, q2), (h3, q3) = pts[i:i + 3]
        r = h1 / h2
        if abs(r - h2 / h3) > RATIO_TOL * r or not r > 1:
            continue
        out = dict(dx=[h1, h2, h3], ratio=r, values=[q1, q2, q3])
        d1, d2 = q1 - q2, q2 - q3
        if d2 == 0 or d1 == 0:
            return dict(out, reason="two values equal: converged to the "
                        "values' precision, or not resolved")
        if (d1 > 0) != (d2 > 0):
            return dict(out, reason="the differences change sign "
                        "(oscillatory convergence): no observed order")
        p = math.log(d1 / d2) / math.log(r)
        if not p > 0:
            return dict(out, order=p, reason="the differences grow with "
                        "refinement (observed order %.3g <= 0): not in "
                        "the asymptotic range" % p)
        return dict(out, order=p, estimate=q3 + (q3 - q2) / (r ** p - 1.0))
    if len(pts) < 3:
        return dict(reason="fewer than three spacings with a value")
    return dict(reason="no three spacings with a constant ratio")


def pareto_front(points):
    """Names of the points ``[(name, cost, error)]`` that no other point
    beats on both (cheaper and at most as large an error, or as cheap and
    smaller), cheapest first."""
    pts = sorted((p for p in points if _number(p[1]) and _number(p[2])),
                 key=lambda p: (p[1], p[2]))
    front, best = [], math.inf
    for name, cost, err in pts:
        if err < best:
            front.append(name)
            best = err
    return front


def cheapest(rows, tolerance, cost, fraction=1.0):
    """The row of least ``cost`` whose relative error of every quantity
    in ``tolerance`` is within ``fraction`` of it (``None``: none is).
    The rows carry their errors (``QUANTITY_rel_error``)."""
    ok = [r for r in rows if _number(r.get(cost)) and all(
        _number(r.get(q + "_rel_error")) and
        r[q + "_rel_error"] <= fraction * tol for q, tol in tolerance.items())]
    return min(ok, key=lambda r: r[cost]) if ok else None


def analyse(study, rows):
    """Add the errors to ``rows`` (one dict per case, in study order,
    with the collected quantities under their keys) and return the
    convergence section of ``study.json``."""
    ref_case = study.reference_case()
    by_name = {r["case"]: r for r in rows}
    ref = by_name[ref_case.name]
    for r in rows:
        within = bool(study.tolerance)
        for q in study.collect:
            e, rel = errors(r.get(q), ref.get(q))
            r[q + "_error"] = e
            r[q + "_rel_error"] = rel
            if q in study.tolerance:
                within = within and rel is not None and \
                    rel <= study.tolerance[q]
        if study.tolerance:
            r["within_tolerance"] = within
    # the ladders: the cases alike in every axis but the one setting dx
    dx_axis = next(a for a, v in study.axes
                   if a == "dx" or (isinstance(v, dict) and any(
                       "dx" in opts for opts in v.values())))
    ladders = {}
    for c in study.cases:
        key = tuple((a, c.labels[a]) for a in study.varied if a != dx_axis)
        ladders.setdefault(key, []).append(c)
    extrap = []
    for key, cases in ladders.items():
        for q in study.collect:
            est = richardson([(c.options["dx"], by_name[c.name].get(q))
                              for c in cases])
            extrap.append(dict(est, quantity=q, ladder=dict(key)))
    fronts = {}
    for q in study.collect:
        pts = [(r["case"], r.get(study.cost), _err(r, q)) for r in rows
               if r["case"] != ref_case.name]
        fronts[q] = pareto_front(pts)
    best = cheapest(rows, study.tolerance, study.cost) \
        if study.tolerance else None
    presets = {}
    for name, frac in study.presets.items():
        row = cheapest(rows, study.tolerance, study.cost, frac)
        presets[name] = dict(fraction=frac,
                             case=row["case"] if row else None)
    return dict(reference=ref_case.name, cost=study.cost,
                tolerance=dict(study.tolerance), richardson=extrap,
                pareto_front=fronts,
                cheapest_within_tolerance=best["case"] if best else None,
                presets=presets)


def _err(row, q):
    """The error a figure and the front use: relative where the
    reference is not zero, else absolute."""
    rel = row.get(q + "_rel_error")
    if rel is not None:
        return rel
    e = row.get(q + "_error")
    return abs(e) if e is not None else None
