"""Where the time of a geosph step goes.

Runs the throughput scene of ``benchmarks/throughput.py`` (5,000 soil + 408
wall particles, correction on) with PySPH's own profiler (``--profile``:
a timer around every group, every destination/source loop and every
``post_loop`` of the generated code) and prints milliseconds per step for
each, with the share of the step::

    python benchmarks/profile_step.py [--openmp] [--steps N]
        [--neighbour-skin S] [--json PATH] [any throughput.py option]
    mpirun -np 2 python benchmarks/profile_step.py --scale 2 --json P.json

The table goes to ``benchmarks/results/profile_step.json`` with a line
of ``benchmarks/results/profile_step_history.jsonl`` (the options given,
the milliseconds per step, every row; under MPI rank 0's);
``--json PATH`` writes it there instead (under MPI one per rank,
``P.rankN.json``).  The profiler's timers cost a few microseconds per
loop, so the totals are a little above an unprofiled run.
"""
import json
import os
import sys

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, HERE)


def table(info, steps):
    """Rows (level, name, ms per step, calls) from compyle's profile."""
    rows = []
    for level, d in sorted(info.items()):
        for name, v in sorted(d.items(), key=lambda kv: -kv[1]["time"]):
            rows.append(dict(level=int(level), name=name,
                             ms_per_step=1e3 * v["time"] / steps,
                             calls=int(v["calls"])))
    return rows


def main(argv=None):
    argv = list(sys.argv[1:] if argv is None else argv)
    options = list(argv)
    out = None
    if "--json" in argv:
        i = argv.index("--json")
        if i + 1 >= len(argv) or argv[i + 1].startswith("-"):
            sys.exit("profile_step.py: error: --json needs a file name")
        out = argv[i + 1]
        del argv[i:i + 2]
    import results_file
    import throughput as tp
    from compyle.profile import get_profile_info
    app = tp._geosph_app()
    argv += ["--profile", "--disable-output", "-q"]
    if not any(a in ("-d", "--directory") for a in argv):
        import tempfile
        argv += ["-d", tempfile.mkdtemp(prefix="geosph_profile_")]
    res = app.run(argv)
    steps = res["steps"] + res["warmup"]
    rows = table(get_profile_info(), steps)
    rank = int(os.environ.get("OMPI_COMM_WORLD_RANK",
                              os.environ.get("PMI_RANK", "0")))
    if tp._in_mpi():
        # every rank reports its own table (the ranks wait for each other
        # inside the ghost refreshes and reductions)
        print("\n-- rank %d" % rank)
        if out:
            out = "%s.rank%d%s" % (os.path.splitext(out)[0], rank,
                                   os.path.splitext(out)[1])
    step_ms = sum(r["ms_per_step"] for r in rows if r["level"] == 0)
    print("\n%-62s %9s %6s" % ("part of the step", "ms/step", "share"))
    for r in rows:
        if r["ms_per_step"] < 1e-3 * step_ms:
            continue
        print("%-62s %9.3f %5.1f%%" % ("  " * r["level"] + r["name"],
                                      r["ms_per_step"],
                                      100 * r["ms_per_step"] / step_ms))
    print("%-62s %9.3f" % ("step (sum of level 0)", step_ms))
    if out:
        with open(out, "w") as f:
            json.dump(dict(result=res, step_ms=step_ms, rows=rows), f,
                      indent=2)
            f.write("\n")
    elif rank == 0:
        results_file.record("profile_step", dict(
            options=options, result=res, step_ms=step_ms, rows=rows),
            figures=dict(options=options, step_ms=step_ms, rows=rows,
                         particles=res.get("particles"),
                         ranks=res.get("ranks"),
                         omp_num_threads=res.get("omp_num_threads")))
    return rows


if __name__ == "__main__":
    main()
