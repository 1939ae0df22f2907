"""Keep a finished study's table as a benchmark result.

``geosph study FILE -d DIR`` writes its table into ``DIR`` beside the
cases' output files, which stay out of the repository.  This script
copies the table into ``benchmarks/results/NAME.json`` (``study.json``
with the date, commit and machine added) and ``NAME.csv``, each of the
study's figures ``DIR/figures/F.png`` into ``NAME_F.png``, and appends
the presets and each case's collected values to ``NAME_history.jsonl``.  Paths are
written relative to the repository (the study file) and to ``DIR`` (the
cases' folders), so the result names nothing outside it.

    python benchmarks/study_table.py DIR NAME
    python benchmarks/study_table.py rw_convergence retaining_wall_convergence
"""
import argparse
import json
import os
import shutil
import sys

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(HERE)
sys.path.insert(0, HERE)
import results_file  # noqa: E402


def portable(doc, directory):
    """``study.json`` with the study file relative to the repository and
    each case's output folder relative to the study's folder."""
    out = dict(doc)
    study = os.path.abspath(doc["study"])
    if study.startswith(ROOT + os.sep):
        out["study"] = os.path.relpath(study, ROOT)
    base = os.path.abspath(directory)
    cases = []
    for c in doc["cases"]:
        c = dict(c)
        cmd = list(c["command"])
        i = cmd.index("-d") + 1
        cmd[i] = os.path.relpath(os.path.abspath(cmd[i]), base)
        c["command"] = cmd
        cases.append(c)
    out["cases"] = cases
    return out


def figures(doc):
    """What the history keeps: the presets, the reference and each case's
    cost and collected values."""
    conv = doc.get("convergence") or {}
    keep = ["case", "status", "wall_time_s", "particle_steps"] + \
        list(doc["collect"])
    return dict(study=doc["study"], reference=conv.get("reference"),
                presets=conv.get("presets"),
                cheapest_within_tolerance=conv.get(
                    "cheapest_within_tolerance"),
                table=[{k: r.get(k) for k in keep} for r in doc["table"]])


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("directory", metavar="DIR", help="the study's folder")
    p.add_argument("name", metavar="NAME", help="the result's name")
    o = p.parse_args(argv)
    path = os.path.join(o.directory, "study.json")
    try:
        with open(path) as f:
            doc = json.load(f)
    except FileNotFoundError:
        p.error("%s: no study.json (run geosph study FILE -d %s first)"
                % (o.directory, o.directory))
    if not doc.get("complete"):
        p.error("%s: the study is not complete; finish it first" % path)
    doc = portable(doc, o.directory)
    results_file.record(o.name, doc, figures=figures(doc))
    shutil.copyfile(os.path.join(o.directory, "study.csv"),
                    os.path.join(results_file.RESULTS, o.name + ".csv"))
    figures_dir = os.path.join(o.directory, "figures")
    for png in sorted(os.listdir(figures_dir)) if os.path.isdir(
            figures_dir) else []:
        if png.endswith(".png"):
            shutil.copyfile(os.path.join(figures_dir, png), os.path.join(
                results_file.RESULTS, "%s_%s" % (o.name, png)))
    print("wrote %s" % results_file.current_path(o.name))


if __name__ == "__main__":
    main()
