"""Throughput of several commits measured side by side, in one run.

Did a change make geosph slower?  Speed differs from one machine to the
next and from one hour to the next on a shared machine, so the commits
are measured in the same run, interleaved: each round runs every commit's
own ``benchmarks/throughput.py`` (its single-run mode: the 5,000-particle
backfill, ``--steps`` timed steps after the warm-up, compilation never
timed) once per configuration, serial and ``--openmp`` with 2 threads,
and the fastest of the rounds counts.  The first commit is the baseline;
each other's rate is given as a ratio to it.

    python benchmarks/compare_commits.py BASE COMMIT [COMMIT ...]
        [--rounds 3] [--steps 1000] [--json PATH]

Each commit is checked out in a temporary git worktree and run with
``PYTHONPATH`` set to it (nothing is installed).  Writes
``benchmarks/results/compare_commits.json`` (or ``--json PATH``) and a
line of ``compare_commits_history.jsonl``.  Use it on an idle machine:
a second process on a 2-core machine takes what it measures.
"""
import argparse
import json
import os
import shutil
import subprocess
import sys
import tempfile

import results_file

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(HERE)

#: (key, OMP_NUM_THREADS, extra options)
CONFIGS = (("serial", "1", []), ("omp2", "2", ["--openmp"]))


def worktree(commit, where):
    """A checkout of ``commit`` in the folder ``where`` (a git worktree)."""
    subprocess.run(["git", "worktree", "add", "--detach", "-q", where,
                    commit], cwd=ROOT, check=True)
    full = subprocess.run(["git", "rev-parse", commit], cwd=ROOT, check=True,
                          capture_output=True, text=True).stdout.strip()
    return full


def rate(tree, threads, extra, steps, out):
    """Particle-steps per second of one single run in ``tree``."""
    env = dict(os.environ, PYTHONPATH=tree, OMP_NUM_THREADS=threads)
    cmd = [sys.executable, os.path.join(tree, "benchmarks", "throughput.py"),
           "--scheme", "geosph", "--steps", str(steps), "--result", out,
           "--disable-output", "-q", "-d", out + "_run", "--overwrite"] + \
        extra
    r = subprocess.run(cmd, cwd=tree, env=env, capture_output=True,
                       text=True, timeout=1800)
    if r.returncode != 0:
        raise RuntimeError("%s failed in %s:\n%s" % (" ".join(cmd), tree,
                                                     r.stderr[-2000:]))
    with open(out) as f:
        return json.load(f)["particle_steps_per_s"]


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("commits", nargs="+", help="the baseline, then the "
                   "commits to compare with it")
    p.add_argument("--rounds", type=int, default=3)
    p.add_argument("--steps", type=int, default=1000)
    p.add_argument("--json", default=None)
    a = p.parse_args(argv)
    if len(a.commits) < 2:
        p.error("give a baseline and at least one commit to compare")
    tmp = tempfile.mkdtemp(prefix="geosph_compare_")
    trees, full = {}, {}
    try:
        for i, c in enumerate(a.commits):
            trees[c] = os.path.join(tmp, "tree%d" % i)
            full[c] = worktree(c, trees[c])
        # compile every commit's configurations before anything is timed
        for c in a.commits:
            for _, threads, extra in CONFIGS:
                rate(trees[c], threads, extra, 10, os.path.join(tmp, "w"))
        best = {c: {k: 0.0 for k, _, _ in CONFIGS} for c in a.commits}
        rounds = {c: {k: [] for k, _, _ in CONFIGS} for c in a.commits}
        for r in range(a.rounds):
            for key, threads, extra in CONFIGS:
                for c in a.commits:
                    v = rate(trees[c], threads, extra, a.steps,
                             os.path.join(tmp, "r.json"))
                    rounds[c][key].append(v)
                    best[c][key] = max(best[c][key], v)
                    print("round %d %-6s %s %.3g particle-steps/s"
                          % (r + 1, key, c, v), flush=True)
    finally:
        for c in trees.values():
            subprocess.run(["git", "worktree", "remove", "--force", c],
                           cwd=ROOT, capture_output=True)
        shutil.rmtree(tmp, ignore_errors=True)
    base = a.commits[0]
    ratios = {c: {k: best[c][k] / best[base][k] for k in best[c]}
              for c in a.commits[1:]}
    print("%-14s %s" % ("commit", "  ".join("%-18s" % k for k, _, _ in
                                            CONFIGS)))
    for c in a.commits:
        print("%-14s %s" % (c[:12], "  ".join(
            "%.3g M/s%s" % (best[c][k] / 1e6, "" if c == base else
                            " (%.3f)" % ratios[c][k]) for k, _, _ in
            CONFIGS)))
    out = dict(benchmark="throughput of commits side by side",
               baseline=full[base], commits=[full[c] for c in a.commits],
               steps=a.steps, rounds=a.rounds,
               best_particle_steps_per_s={full[c]: best[c]
                                          for c in a.commits},
               every_round={full[c]: rounds[c] for c in a.commits},
               ratio_to_baseline={full[c]: ratios[c]
                                  for c in a.commits[1:]})
    if a.json:
        with open(a.json, "w") as f:
            json.dump(out, f, indent=1)
    else:
        results_file.record("compare_commits", out, figures=dict(
            baseline=full[base], ratio_to_baseline=out["ratio_to_baseline"]))
    return out


if __name__ == "__main__":
    main()
