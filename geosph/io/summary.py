"""A run's ``summary.json``: how the run ended, as its printed results say
it (a result of a run that did not reach its end is marked as partial
wherever it is printed), and a re-analysis merged into it."""
import json
import os

__all__ = ["partial", "merge_summary"]

#: how a summary's ``status`` reads in front of a result that is not final
_NOT_FINAL = {"stopped_at_max_steps": "stopped at --max-steps",
              "interrupted": "interrupted", "unstable": "stopped unstable"}


def partial(summary):
    """``""`` for a run that reached its end, else the words that go in
    front of each of its results: ``"partial (stopped at --max-steps): "``
    (the summary's ``status`` says the same in ``summary.json``)."""
    status = summary.get("status", "completed")
    if status == "completed":
        return ""
    return "partial (%s): " % _NOT_FINAL.get(status, status.replace("_", " "))


def merge_summary(directory, summary):
    """Update ``DIR/summary.json`` with ``summary`` (the run's counts and
    timings are kept) after a re-analysis; returns the merged dict."""
    path = os.path.join(directory, "summary.json")
    if os.path.exists(path):
        with open(path) as f:
            old = json.load(f)
        old.update(summary)
        summary = old
    tmp = path + ".tmp"
    with open(tmp, "w") as f:
        json.dump(summary, f, indent=2)
    os.replace(tmp, path)
    return summary
