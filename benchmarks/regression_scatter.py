"""How far the regression suite's headline numbers move with the way a run
is executed: serial, 2 OpenMP threads, 2 MPI ranks.

Runs every case of ``tests/regression.py`` three ways (the fault runs each
from the settled state made the same way) and writes, per quantity, the
three values and the largest difference from the serial one to
``benchmarks/results/regression_scatter.json`` (a line is appended to
``regression_scatter_history.jsonl``).  The tolerances of
``tests/regression.json`` are set from this file::

    python benchmarks/regression_scatter.py -d scatter    # ~20 min, 2 cores

Run it on an otherwise idle machine only if you also want its timings;
the values do not depend on the load.
"""
import argparse
import json
import os
import subprocess
import sys
import time

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(HERE)
sys.path.insert(0, os.path.join(ROOT, "tests"))

from regression import headline, scene_command  # noqa: E402
import results_file  # noqa: E402

MODES = {
    "serial": ([], [], {"OMP_NUM_THREADS": "1"}),
    # passive waiting: on a loaded machine spinning threads stall each
    # other (the values do not depend on it)
    "openmp2": ([], ["--openmp"], {"OMP_NUM_THREADS": "2",
                                   "OMP_WAIT_POLICY": "passive"}),
    "mpi2": (["mpirun", "--allow-run-as-root", "--oversubscribe", "-np",
              "2"], [], {"OMP_NUM_THREADS": "1"}),
}
ORDER = ["column", "wall_active", "wall_passive", "fault_state",
         "fault_extension", "fault_contraction", "slope_steep",
         "slope_cohesive"]


def run(mode, case, top):
    prefix, extra, env = MODES[mode]
    out = os.path.join(top, mode, case)
    if os.path.exists(os.path.join(out, "summary.json")):
        return out, None
    cmd = prefix + scene_command(case, out) + extra
    if os.path.exists(out):
        cmd.append("--overwrite")      # a run cut off earlier
    if case.startswith("fault_") and case != "fault_state":
        cmd += ["--init-from", os.path.join(top, mode, "fault_state",
                                            "geostatic")]
    t0 = time.time()
    r = subprocess.run(cmd, capture_output=True, text=True,
                       env=dict(os.environ, **env))
    if r.returncode != 0:
        sys.exit("%s %s failed:\n%s" % (mode, case, r.stderr[-3000:]))
    return out, time.time() - t0


def main():
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("-d", "--directory", required=True,
                   help="where the runs go (kept; a rerun reuses them)")
    p.add_argument("--modes", default=",".join(MODES),
                   help="comma-separated subset of %s" % ", ".join(MODES))
    p.add_argument("--cases", default=",".join(ORDER),
                   help="comma-separated subset of %s (the fault loads "
                   "need fault_state)" % ", ".join(ORDER))
    p.add_argument("--results", default=os.path.join(HERE, "results"))
    a = p.parse_args()
    modes = a.modes.split(",")
    cases = [c for c in ORDER if c in a.cases.split(",")]
    wall = {}
    for mode in modes:
        for case in cases:
            out, took = run(mode, case, a.directory)
            print("%-8s %-18s %s" % (mode, case, "%.0f s" % took if took
                                     else "reused"), flush=True)
            wall.setdefault(mode, {})[case] = took
    # every run in the folder, of any mode, enters the table
    values = {}
    for mode in MODES:
        for case in ORDER:
            path = os.path.join(a.directory, mode, case, "summary.json")
            if case != "fault_state" and os.path.exists(path):
                with open(path) as f:
                    values.setdefault(case, {})[mode] = headline(
                        case, json.load(f))
    table = {}
    for case, by_mode in values.items():
        if "serial" not in by_mode:
            continue
        for q, v0 in by_mode["serial"].items():
            row = {m: by_mode[m].get(q) for m in by_mode}
            nums = [v for v in row.values() if v is not None]
            spread = (max(abs(v - v0) for v in nums)
                      if v0 is not None and len(nums) == len(row) > 1
                      else None)
            table.setdefault(case, {})[q] = dict(row, max_abs_diff=spread)
    results_file.record("regression_scatter", dict(
        modes={c: sorted(v) for c, v in values.items()}, wall_time_s=wall,
        quantities=table), results=a.results)
    for case, qs in table.items():
        for q, row in qs.items():
            print("%-18s %-36s %s" % (case, q, row["max_abs_diff"]))


if __name__ == "__main__":
    main()
