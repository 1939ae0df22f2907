"""Where a benchmark's results go: one current file and one history.

Each benchmark script ``benchmarks/<script>.py`` keeps its latest result in
``benchmarks/results/<script>.json`` (replaced by each whole run) and adds
one line per measurement to ``benchmarks/results/<script>_history.jsonl``:
a JSON object with the date (ISO 8601, UTC), the git commit measured
(``git rev-parse HEAD``, with ``+dirty`` where the work tree had changes
to tracked files), the machine (CPU model, core count, platform, Python)
and the measurement's headline figures.  The history is only ever
appended to, so every measurement stays readable with its date and
commit after the current file has moved on.

    from results_file import record
    record("throughput", out, figures=headline(out))
"""
import datetime
import json
import os
import platform
import re
import subprocess
import sys

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(HERE)
RESULTS = os.path.join(HERE, "results")


#: an absolute path outside the repository, in a recorded string (a run
#: folder under /tmp, the interpreter): what :func:`portable` rewrites
OUTSIDE = re.compile(r"(?<![\w.<>-])/(?:[^\s/\"']+/)*([^\s/\"']+)")


def portable(value, root=ROOT):
    """``value`` (a result: dicts, lists, strings) with no path outside the
    repository: the interpreter becomes ``python``, a path inside the
    repository is made relative to it, and any other absolute path
    becomes ``<outside>/`` and its last part (a run folder's name, which
    is what identifies it)."""
    if isinstance(value, dict):
        return {k: portable(v, root) for k, v in value.items()}
    if isinstance(value, list):
        return [portable(v, root) for v in value]
    if not isinstance(value, str) or "/" not in value:
        return value
    out = value
    for exe in {sys.executable, os.path.realpath(sys.executable)}:
        out = out.replace(exe + " ", "python ")
        if out == exe:
            out = "python"
    out = re.sub(re.escape(root.rstrip(os.sep)) + r"(/|(?=[\s\"']|$))",
                 lambda m: "" if m.group(1) else ".", out)
    return OUTSIDE.sub(lambda m: "<outside>/" + m.group(1), out)


def now():
    """The present moment as an ISO 8601 string, UTC, to the second."""
    return datetime.datetime.now(datetime.timezone.utc).isoformat(
        timespec="seconds")


def git_commit(cwd=ROOT):
    """The commit checked out in ``cwd`` (``+dirty`` with uncommitted
    changes to tracked files), or None outside a git work tree."""
    try:
        head = subprocess.run(["git", "rev-parse", "HEAD"], cwd=cwd,
                              capture_output=True, text=True, timeout=30)
        if head.returncode != 0:
            return None
        dirty = subprocess.run(["git", "status", "--porcelain",
                                "--untracked-files=no"], cwd=cwd,
                               capture_output=True, text=True, timeout=30)
    except (OSError, subprocess.SubprocessError):
        return None
    return head.stdout.strip() + ("+dirty" if dirty.stdout.strip() else "")


def cpu_model():
    """The CPU's model name from ``/proc/cpuinfo`` (Linux), else what the
    platform module says, else None."""
    try:
        with open("/proc/cpuinfo") as f:
            for line in f:
                if line.startswith("model name"):
                    return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or None


def machine():
    """What a measurement ran on."""
    return dict(cpu_model=cpu_model(), cpu_count=os.cpu_count(),
                platform=platform.platform(),
                python=platform.python_version())


def current_path(script, part=None, results=RESULTS):
    """``results/<script>.json``, or ``results/<script>_<part>.json`` for a
    script's one result of another kind."""
    name = script if part is None else "%s_%s" % (script, part)
    return os.path.join(results, name + ".json")


def history_path(script, results=RESULTS):
    return os.path.join(results, script + "_history.jsonl")


def history_entry(figures, date=None, commit=None, machine_=None):
    """One line of a history: where and when ``figures`` were measured."""
    return dict(date=date or now(), commit=commit, machine=machine_,
                figures=figures)


def append_history(script, entry, results=RESULTS):
    """Append ``entry`` (see ``history_entry``) as one line."""
    os.makedirs(results, exist_ok=True)
    with open(history_path(script, results), "a") as f:
        f.write(json.dumps(entry, sort_keys=True) + "\n")


def read_history(script, results=RESULTS):
    """Every entry of a benchmark's history, oldest first."""
    path = history_path(script, results)
    if not os.path.exists(path):
        return []
    with open(path) as f:
        return [json.loads(line) for line in f if line.strip()]


def record(script, result, figures=None, part=None, current=True,
           results=RESULTS):
    """Record one measurement of ``benchmarks/<script>.py``.

    ``result`` (a dict) becomes the current file, with the key
    ``recorded`` (date, commit, machine) added, unless ``current`` is
    false (a run of part of a benchmark, which adds to the history only);
    ``figures`` (default: ``result`` itself) is what the history line
    keeps.  Returns the history entry."""
    result = portable(result)
    entry = history_entry(portable(result if figures is None else figures),
                          commit=git_commit(), machine_=machine())
    os.makedirs(results, exist_ok=True)
    if current:
        out = dict(result)
        out["recorded"] = dict(date=entry["date"], commit=entry["commit"],
                               machine=entry["machine"])
        with open(current_path(script, part, results), "w") as f:
            json.dump(out, f, indent=1)
            f.write("\n")
    append_history(script, entry, results)
    return entry


def save(script, result, path=None, figures=None, part=None, current=True,
         results=RESULTS):
    """``record`` a measurement unless ``path`` names a file other than
    the current one (a trial result written elsewhere: that file alone,
    as it is).  Returns the path written (None for the history alone)."""
    if path is not None and os.path.abspath(path) != os.path.abspath(
            current_path(script, part, results)):
        if os.path.dirname(path):
            os.makedirs(os.path.dirname(path), exist_ok=True)
        with open(path, "w") as f:
            json.dump(portable(result), f, indent=1)
            f.write("\n")
        return path
    record(script, result, figures=figures, part=part, current=current,
           results=results)
    return current_path(script, part, results) if current else None
