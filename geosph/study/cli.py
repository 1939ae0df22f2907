"""``geosph study``: run a study file's cases and tabulate them.

    geosph study FILE -d DIR [--jobs N] [--threads T] [--cluster CONFIG]
    geosph study FILE -d DIR --list
    geosph study --add-node HOST [--home DIR] [--nfs] [--cluster CONFIG]
    geosph study --update-remote [--cluster CONFIG]
"""
import argparse
import os
import sys

__all__ = ["main", "local_cores"]


class _Parser(argparse.ArgumentParser):
    def error(self, message):
        sys.stderr.write("geosph: error: %s\n" % message)
        sys.exit(2)


def local_cores():
    """The cores this process may run on."""
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:
        return os.cpu_count() or 1


def _parser():
    p = _Parser(prog="geosph study", description="Run the cases of a study "
                "file (TOML: scene, [fixed], [vary], collect; see "
                "docs/studies.rst) with automan, as many at once as the "
                "cores allow, skipping finished cases and resuming cut-off "
                "ones, and write DIR/study.csv, DIR/study.json and "
                "DIR/figures/.")
    p.add_argument("file", nargs="?", metavar="FILE", help="the study file")
    p.add_argument("-d", "--directory", metavar="DIR", default=None,
                   help="the study's folder: cases in DIR/cases/NAME, the "
                   "table in DIR (default: the study file's name without "
                   ".toml, in the current folder)")
    p.add_argument("--jobs", "-j", type=int, default=None, metavar="N",
                   help="cases run at once on this machine (default: cores "
                   "// threads; jobs x threads may not exceed the cores)")
    p.add_argument("--threads", type=int, default=None, metavar="T",
                   help="OpenMP threads per case (default: the file's "
                   "threads, else 1; above 1 a case runs with --openmp)")
    p.add_argument("--list", action="store_true", default=False,
                   help="check the file, list its cases, their commands "
                   "and state (done, resume, fresh), and run nothing")
    p.add_argument("--cluster", metavar="CONFIG", default=None,
                   help="automan's cluster configuration (config.json, "
                   "written by --add-node): run cases on its workers too")
    p.add_argument("--add-node", metavar="HOST", default=None,
                   help="add the ssh host HOST as an automan worker to "
                   "--cluster CONFIG (default config.json) and set it up "
                   "(automan's ClusterManager), then exit")
    p.add_argument("--home", default="", help="with --add-node: the folder "
                   "on HOST holding automan's copy of this project")
    p.add_argument("--nfs", action="store_true", default=False,
                   help="with --add-node: HOST shares this file system")
    p.add_argument("--update-remote", action="store_true", default=False,
                   help="copy this project's files to the workers of "
                   "--cluster CONFIG again and rerun their update script "
                   "(automan's ClusterManager.update), then exit")
    p.add_argument("--poll", type=float, default=1.0, metavar="S",
                   help="seconds between automan's checks of the running "
                   "cases (default 1)")
    return p


def _refuse(message):
    sys.stderr.write("geosph: error: %s\n" % message)
    return 2


def main(argv=None):
    """``geosph study``; returns the exit status."""
    o = _parser().parse_args(sys.argv[1:] if argv is None else argv)
    if o.add_node:
        from automan.cluster_manager import ClusterManager
        cm = ClusterManager(config_fname=o.cluster or "config.json")
        cm.add_worker(o.add_node, o.home, o.nfs)
        return 0
    if o.update_remote:
        config = o.cluster or "config.json"
        if not os.path.isfile(config):
            return _refuse("--update-remote: no cluster configuration %s "
                           "(make one with --add-node HOST)" % config)
        from automan.cluster_manager import ClusterManager
        ClusterManager(config_fname=config).update()
        return 0
    if not o.file:
        return _refuse("geosph study FILE: give the study file (geosph "
                       "study -h)")
    from .spec import StudyError, load
    try:
        study = load(o.file)
    except StudyError as e:
        return _refuse(str(e))
    threads = o.threads if o.threads is not None else study.threads
    cores = local_cores()
    if threads < 1:
        return _refuse("--threads %d: give 1 or more" % threads)
    if threads > cores:
        return _refuse("--threads %d: this machine has %d cores"
                       % (threads, cores))
    jobs = o.jobs if o.jobs is not None else max(1, cores // threads)
    if jobs < 1 or jobs * threads > cores:
        return _refuse("--jobs %d x %d thread(s) needs %d cores; this "
                       "machine has %d (valid: 1 <= jobs <= %d)"
                       % (jobs, threads, jobs * threads, cores,
                          cores // threads))
    directory = o.directory or os.path.splitext(
        os.path.basename(o.file))[0]
    if os.path.exists(directory) and not os.path.isdir(directory):
        return _refuse("-d %s is a file, not a folder" % directory)
    worker_config = [dict(host="localhost")]
    if o.cluster:
        if not os.path.isfile(o.cluster):
            return _refuse("--cluster %s: no such file (make one with "
                           "geosph study --add-node HOST --cluster %s)"
                           % (o.cluster, o.cluster))
        from automan.cluster_manager import ClusterManager
        cm = ClusterManager(config_fname=o.cluster)
        worker_config = cm.create_scheduler().worker_config
    from . import table
    from .tasks import StudyProblem, StudyScheduler, run_cases
    if not o.list:
        os.makedirs(os.path.join(directory, "cases"), exist_ok=True)
    try:
        problem = StudyProblem(study, directory, threads, table.write)
    except StudyError as e:
        return _refuse(str(e))
    if o.list:
        return _list(problem)
    scheduler = StudyScheduler(jobs * threads, worker_config, wait=o.poll)
    errors, signum = run_cases(problem, scheduler, poll=o.poll)
    ran = [n for n, t in problem.tasks.items() if t.job_proxy is not None]
    refused = [t.refusal for t in problem.tasks.values() if t.refusal]
    if refused:
        # the first case's summary lacks a quantity: nothing else ran
        return _refuse(refused[0])
    if signum is not None or errors:
        failed = [n for n, t in problem.tasks.items() if t.failure]
        table.write(problem, failed=failed)
        left = [n for n, t in problem.tasks.items()
                if table.case_summary(t.case_dir) is None]
        if signum is not None:
            import signal
            sys.stderr.write("geosph: study stopped by %s: %d of %d cases "
                             "done; the same command continues it (cut-off "
                             "cases resume)\n" % (
                                 signal.Signals(signum).name,
                                 len(study.cases) - len(left),
                                 len(study.cases)))
            return 128 + signum
        sys.stderr.write("geosph: error: study %s: %d case(s) failed (%s); "
                         "%d not done; the partial table is in %s\n"
                         % (o.file, len(failed), ", ".join(failed),
                            len(left), os.path.join(directory, "study.csv")))
        return 1
    print("geosph: study %s: %d cases, %d run now; table %s"
          % (o.file, len(study.cases), len(ran),
             os.path.join(directory, "study.csv")))
    _report(problem)
    return 0


def _list(problem):
    study = problem.study
    print("study %s: scene %s, kind %s, %d cases" % (
        study.path, study.scene_name, study.kind, len(study.cases)))
    for name, task in problem.tasks.items():
        print("  %-40s %-7s geosph run %s %s" % (
            name, task.state, study.scene_name,
            " ".join(task.case.argv + ["-d", task.case_dir])))
    return 0


def _report(problem):
    import json
    path = os.path.join(problem.directory, "study.json")
    with open(path) as f:
        doc = json.load(f)
    conv = doc.get("convergence")
    if not conv:
        return
    print("  reference case: %s" % conv["reference"])
    for est in conv["richardson"]:
        where = ", ".join("%s %s" % kv for kv in est["ladder"].items())
        what = ("observed order %.3g, estimate %.6g" % (est["order"],
                                                       est["estimate"])
                if "estimate" in est else "no estimate: " + est["reason"])
        print("  Richardson %s%s: %s" % (est["quantity"],
                                         " (%s)" % where if where else "",
                                         what))
    if conv["tolerance"]:
        print("  cheapest case within the tolerances: %s"
              % (conv["cheapest_within_tolerance"] or "none"))
        for name, p in conv.get("presets", {}).items():
            print("  preset %s (within %g of the tolerances): %s"
                  % (name, p["fraction"], p["case"] or "none"))
