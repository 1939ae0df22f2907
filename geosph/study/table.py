"""The study's table: ``DIR/study.csv`` and ``DIR/study.json``.

One row per case: its name, the value of every varied axis and option,
how it ended (the summary's ``status``; ``not run`` or ``failed`` where
there is none), its wall time (every attempt's, a resumed case's
included), its particle-steps (particles x steps of each stage the
summaries record) and every collected quantity; for a convergence study
also each quantity's error against the reference case.  ``study.json``
holds the same rows, each case's options and command, and the
convergence analysis (:mod:`geosph.study.convergence`).
"""
import csv
import json
import os

from .case import read_record
from .spec import MISSING, lookup
from .tasks import case_summary

__all__ = ["rows_of", "write", "case_cost"]


def case_cost(case_dir, summary):
    """``(wall_time_s, particle_steps)`` of a finished case: the wall time
    of every command that ran it (the summary's where no record is
    there), and particles x steps of the run and of its settling stage
    (``geostatic/settled_state.json``) where the summaries record them."""
    walls = [a["wall_time_s"] for a in read_record(case_dir)["attempts"]
             if a.get("wall_time_s") is not None]
    wall = sum(walls) if walls else summary.get("wall_time_s")
    steps = None
    if summary.get("particles_total") is not None and \
            summary.get("steps") is not None:
        steps = summary["particles_total"] * summary["steps"]
        path = os.path.join(case_dir, "geostatic", "settled_state.json")
        try:
            with open(path) as f:
                settling = json.load(f).get("settling") or {}
            steps += settling["particles_total"] * settling["steps"]
        except (FileNotFoundError, ValueError, KeyError, TypeError):
            pass
    return wall, steps


def _columns(study):
    """The option columns: each varied axis (a named axis's label, then
    the options it sets)."""
    cols = []
    for axis, values in study.axes:
        cols.append(axis)
        if isinstance(values, dict):
            cols += [k for opts in values.values() for k in opts
                     if k not in cols]
    return cols


def rows_of(problem, failed=()):
    """One dict per case, in the study's order."""
    study, rows = problem.study, []
    for c in study.cases:
        d = problem.tasks[c.name].case_dir
        row = dict(case=c.name)
        for col in _columns(study):
            row[col] = c.value(col)
        s = case_summary(d)
        if s is None:
            row["status"] = "failed" if c.name in failed else "not run"
            wall = steps = None
        else:
            row["status"] = s.get("status")
            wall, steps = case_cost(d, s)
        row["wall_time_s"], row["particle_steps"] = wall, steps
        for q in study.collect:
            v = lookup(s, q) if s is not None else None
            row[q] = None if v is MISSING else v
        rows.append(row)
    return rows


def write(problem, failed=()):
    """Write the table (and figures); returns the paths written."""
    from . import convergence, figures
    study, out = problem.study, problem.directory
    rows = rows_of(problem, failed)
    section = None
    complete = all(r["status"] not in ("not run", "failed") for r in rows)
    if study.kind == "convergence" and complete:
        section = convergence.analyse(study, rows)
    written = [_write_csv(os.path.join(out, "study.csv"), rows)]
    doc = dict(study=os.path.abspath(study.path), scene=study.scene,
               kind=study.kind, description=study.description,
               collect=study.collect, varied=study.varied,
               fixed=study.fixed, complete=complete,
               cases=[dict(name=c.name, labels=c.labels, options=c.options,
                           command=["geosph", "run", study.scene_name] +
                           c.argv + ["-d", problem.tasks[c.name].case_dir])
                      for c in study.cases],
               table=rows)
    if section is not None:
        doc["convergence"] = section
    path = os.path.join(out, "study.json")
    with open(path + ".tmp", "w") as f:
        json.dump(doc, f, indent=2)
    os.replace(path + ".tmp", path)
    written.append(path)
    if complete:
        written += figures.draw(study, rows, section,
                                os.path.join(out, "figures"))
    return written


def _cell(v):
    if v is None:
        return ""
    if isinstance(v, (dict, list)):
        return json.dumps(v)
    if isinstance(v, float):
        return repr(v)
    return v


def _write_csv(path, rows):
    cols = []
    for r in rows:
        cols += [k for k in r if k not in cols]
    with open(path + ".tmp", "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(cols)
        for r in rows:
            w.writerow([_cell(r.get(k)) for k in cols])
    os.replace(path + ".tmp", path)
    return path
