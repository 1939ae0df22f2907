"""The cases of a study as automan tasks.

automan (PySPH's companion for automating simulations) does the
scheduling: each case is a :class:`CaseTask` (an automan ``CommandTask``
running ``geosph run SCENE ... -d DIR/cases/NAME`` through
:mod:`geosph.study.case`), the study is a :class:`StudyProblem` (an
automan ``Problem`` whose ``run`` writes the table and figures once every
case is done), and automan's ``TaskRunner`` with a ``Scheduler`` runs
them: on this machine, or on the remote workers of an automan cluster
configuration (``config.json``).

Two things differ from automan's defaults, both on this machine only:

* :class:`StudyWorker` counts the cores the study's own cases hold
  (``jobs x threads``) instead of measuring the machine's load: automan's
  local worker starts a job only when ``psutil`` sees enough idle cores,
  so on a machine shared with other work a study would wait for them, and
  ``--jobs N`` would not be what runs.
* :meth:`CaseTask.complete` takes a case as done when its ``summary.json``
  says how it ended, whatever the exit status: an unstable case (exit 3)
  is a result, not a reason to stop the study.
"""
import json
import os
import signal
import sys
import time

from automan.automation import CommandTask, Problem, SolveProblem, TaskRunner
from automan.jobs import LocalWorker, Scheduler

from .case import read_record
from .spec import MISSING, StudyError, lookup

__all__ = ["FINAL", "case_summary", "case_state", "CaseTask", "StudyWorker",
           "StudyScheduler", "StudyProblem", "run_cases"]

#: the summary statuses of a run that ended as asked (``unstable``: the run
#: guard stopped it; it is a result and is not run again)
FINAL = ("completed", "stopped_at_max_steps", "unstable")


def case_summary(case_dir):
    """The ``summary.json`` of a case that ended (status in
    :data:`FINAL`), else ``None``."""
    try:
        with open(os.path.join(case_dir, "summary.json")) as f:
            s = json.load(f)
    except (FileNotFoundError, ValueError):
        return None
    return s if s.get("status") in FINAL else None


def _has_output(folder):
    """Whether a run left output files there (``NAME_<step>.hdf5``)."""
    try:
        names = os.listdir(folder)
    except OSError:
        return False
    return any(n.endswith((".hdf5", ".npz")) and
               n.rsplit("_", 1)[-1].split(".")[0].isdigit() for n in names)


def _alive(pid):
    try:
        os.kill(pid, 0)
    except (ProcessLookupError, PermissionError):
        return False
    return True


def case_state(case_dir):
    """``"done"``, ``"running"`` (an earlier study's case still runs
    here), ``"resume"`` (cut off after writing output: ``--resume``) or
    ``"fresh"``."""
    if case_summary(case_dir) is not None:
        return "done"
    last = (read_record(case_dir)["attempts"] or [None])[-1]
    if last and last.get("exit") is None and last.get("host") == \
            os.uname().nodename and _alive(last.get("pid", -1)):
        return "running"
    if _has_output(case_dir) or _has_output(os.path.join(case_dir,
                                                         "geostatic")):
        return "resume"
    return "fresh"


def _settings(command):
    """The scene and options of a recorded ``geosph run`` command, without
    what only says where it runs (``-d``, ``--resume``, ``--openmp``)."""
    try:
        i = command.index("geosph.cli")
    except ValueError:
        return command
    args, out, skip = command[i + 2:], [], 0
    for a in args:
        if skip:
            skip -= 1
        elif a in ("-d", "--directory", "--resume"):
            skip = 1
        elif a != "--openmp":
            out.append(a)
    return out


class CaseTask(CommandTask):
    """One case: its command, resumed (``--resume``) when an earlier
    attempt was cut off after writing output."""

    def __init__(self, study, case, case_dir, threads, env=None,
                 depends=None, probe=False):
        self.study, self.case, self.case_dir = study, case, case_dir
        self.probe = probe
        #: why the case failed (one line), when it did
        self.failure = None
        #: the study refused after this case: a quantity its summary lacks
        self.refusal = None
        self.state = case_state(case_dir)
        run = ["python", "-m", "geosph.cli", "run", study.scene_name]
        run += case.argv + ["-d", case_dir]
        if self.state == "resume":
            run += ["--resume", case_dir]
        if threads > 1:
            run.append("--openmp")
        self._check_same_case(run)
        command = ["python", "-m", "geosph.study.case", case_dir, "--"] + run
        super().__init__(command, case_dir,
                         job_info=dict(n_core=threads, n_thread=threads,
                                       env=env), depends=depends)

    def __str__(self):
        return "case %s" % self.case.name

    def _check_same_case(self, run):
        for attempt in read_record(self.case_dir)["attempts"]:
            then, now = _settings(attempt["command"]), _settings(run)
            if then != now:
                raise StudyError(
                    "study %s: case %s: %s holds a run with other options "
                    "(%s then, %s now); give another -d DIR or remove that "
                    "folder" % (self.study.path, self.case.name,
                                self.case_dir, " ".join(then),
                                " ".join(now)))

    def complete(self):
        if self.job_proxy is None:
            done = case_summary(self.case_dir) is not None
            if done and self.probe:
                self._check_quantities()
            return done
        if not self._finished:
            if self.job_proxy.status() not in ("done", "error"):
                return False
            # a remote case's folder is copied back first (automan)
            if self._copy_proc is None:
                self._copy_proc = self.job_proxy.copy_output(".")
            if not self._check_if_copy_complete():
                return False
            self._finished = True
        if case_summary(self.case_dir) is None:
            self._fail(self._why_failed())
        if self.probe:
            self._check_quantities()
        return True

    def _fail(self, message):
        self.failure = message
        print("\ngeosph: error: %s" % message, flush=True)
        raise StudyError(message)

    def _why_failed(self):
        tail = ""
        try:
            lines = [x for x in self.job_proxy.get_stderr().splitlines()
                     if x.strip()]
            tail = lines[-1] if lines else ""
        except Exception:     # a remote worker that went away
            pass
        return ("case %s ended without a summary (%s); its output is in %s"
                % (self.case.name, tail or "no message", self.case_dir))

    def _check_quantities(self):
        """The first case to finish shows whether the summary has every
        quantity the study collects (a case that ended unstable has none
        of the results, so it says nothing)."""
        s = case_summary(self.case_dir)
        if s is None or s.get("status") == "unstable":
            return
        missing = [q for q in self.study.collect if lookup(s, q) is MISSING]
        if missing:
            self.refusal = unknown_quantity(self.study, missing[0], s,
                                            self.case.name)
            self._fail(self.refusal)

    def running_pid(self, wait=2.0):
        """The pid of this case's command on this machine (``None``: not
        running here)."""
        if self.job_proxy is None or not isinstance(self.job_proxy.worker,
                                                    LocalWorker):
            return None
        t0 = time.time()
        while time.time() - t0 < wait:
            info = self.job.get_info()
            if info.get("status") != "running":
                return None
            if info.get("pid"):
                return info["pid"]
            time.sleep(0.05)
        return None


def unknown_quantity(study, key, summary, case):
    """The one-line refusal of a quantity ``summary`` does not hold."""
    parent, _, last = key.rpartition(".")
    node = lookup(summary, parent) if parent else summary
    if isinstance(node, dict):
        there = "%s holds: %s" % (parent or "the summary",
                                  ", ".join(sorted(node)))
    else:
        there = "the summary has no %s" % parent
    return ("study %s: collect %r: the summary.json of scene %s (case %s) "
            "has no such key; %s" % (study.path, key, study.scene_name,
                                     case, there))


class StudyWorker(LocalWorker):
    """automan's local worker with a fixed number of cores for the
    study's cases: a case starts when the cores the running ones hold
    leave room for it, whatever else the machine runs."""

    def __init__(self, cores):
        super().__init__()
        self._total_cores = cores

    def total_cores(self):
        return self._total_cores

    def free_cores(self):
        self._check_running_jobs()
        used = sum(self.cores_required(self.jobs[i].n_core)
                   for i in self.running_jobs)
        return self._total_cores - used

    def run(self, job):
        # the command names "python": this machine's, the one running the
        # study (a remote worker puts its own first on its PATH)
        job.substitute_in_command("python", sys.executable)
        return super().run(job)


class StudyScheduler(Scheduler):
    """automan's scheduler with :class:`StudyWorker` for this machine."""

    def __init__(self, local_cores, worker_config=(), wait=1.0):
        super().__init__(root=".", worker_config=worker_config, wait=wait)
        self.local_cores = local_cores

    def _create_worker(self):
        conf = self.worker_config[len(self.workers)]
        if conf.get("host") != "localhost":
            return super()._create_worker()
        w = StudyWorker(self.local_cores)
        self.workers.append(w)
        return w


class StudyProblem(Problem):
    """The study as an automan problem: its cases are the commands, its
    ``run`` writes the table and figures (:mod:`geosph.study.table`)."""

    task_cls = CaseTask

    def __init__(self, study, directory, threads, write):
        self.study, self.directory, self.threads = study, directory, threads
        self._write = write
        super().__init__(simulation_dir=directory, output_dir=directory)

    def get_name(self):
        return "cases"

    def setup(self):
        s = self.study
        env = {"GEOSPH_APPS": _near(s.scene_dir)} if s.scene_dir else None
        dirs = {c.name: _near(self.input_path(c.name)) for c in s.cases}
        done = [c for c in s.cases if case_summary(dirs[c.name])]
        for c in done:
            summary = case_summary(dirs[c.name])
            if summary.get("status") == "unstable":
                continue
            missing = [q for q in s.collect
                       if lookup(summary, q) is MISSING]
            if missing:
                raise StudyError(unknown_quantity(s, missing[0], summary,
                                                  c.name))
            break
        else:
            done = []
        probe = None
        if not done and s.collect and len(s.cases) > 1:
            # no summary to check the quantities against yet: one case
            # (the coarsest) runs first, the others after it
            probe = max(s.cases, key=lambda c: _coarse(c))
        self.tasks = {}
        first = None
        if probe is not None:
            first = CaseTask(s, probe, dirs[probe.name], self.threads, env,
                             probe=True)
            self.tasks[probe.name] = first
        for c in s.cases:
            if c.name not in self.tasks:
                self.tasks[c.name] = CaseTask(
                    s, c, dirs[c.name], self.threads, env,
                    depends=[first] if first is not None else None)
        for c in s.cases:
            if self.tasks[c.name].state == "running":
                raise StudyError(
                    "study %s: case %s is still running in %s (started by "
                    "an earlier study command): wait for it or stop it "
                    "first" % (s.path, c.name, dirs[c.name]))

    def get_requires(self):
        return [("cases.%s" % n, t) for n, t in self.tasks.items()]

    def get_outputs(self):
        return [os.path.join(self.directory, "study.csv"),
                os.path.join(self.directory, "study.json")]

    def run(self):
        self._write(self)


def _coarse(case):
    dx = case.options.get("dx")
    return dx if isinstance(dx, (int, float)) else 0.0


def _near(path):
    """``path`` relative to this folder when inside it (how an automan
    remote worker, which runs in its copy of this folder, finds it)."""
    path = os.path.abspath(path)
    here = os.getcwd()
    if path == here or path.startswith(here + os.sep):
        return os.path.relpath(path, here)
    return path


class _Stopped(BaseException):
    """A signal stopping the study (not an ``Exception``: automan takes
    those for a failed task and goes on)."""

    def __init__(self, signum):
        super().__init__(signum)
        self.signum = signum


def run_cases(problem, scheduler, poll=1.0):
    """Run the problem's cases with automan (skipping finished ones) and
    then its ``run``.  Returns ``(errors, signum)``: the number of failed
    tasks, and the signal that stopped the study (``None``: not stopped).
    SIGTERM or Ctrl-C stops it: each running case gets one SIGTERM, stops
    at a step boundary with its state written (rerun to resume it), and
    the study waits for them."""
    study_pid = os.getpid()

    def stop(signum, frame):
        if os.getpid() != study_pid:
            # automan's process that waits for a case: it keeps waiting,
            # to record how the case ended
            return
        raise _Stopped(signum)

    old = {s: signal.signal(s, stop) for s in (signal.SIGTERM,
                                               signal.SIGINT)}
    try:
        runner = TaskRunner([SolveProblem(problem, force=True)], scheduler)
        try:
            return runner.run(wait=poll), None
        except _Stopped as e:
            signal.signal(signal.SIGTERM, signal.SIG_IGN)
            signal.signal(signal.SIGINT, signal.SIG_IGN)
            for task in problem.tasks.values():
                pid = task.running_pid()
                if pid:
                    try:
                        os.kill(pid, signal.SIGTERM)
                    except ProcessLookupError:
                        pass
            for task in problem.tasks.values():
                if task.job_proxy is not None and getattr(
                        task.job, "proc", None) is not None:
                    task.job.proc.join()
            return 0, e.signum
    finally:
        for s, h in old.items():
            signal.signal(s, h)
