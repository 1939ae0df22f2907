"""How a run ended, as its results say it: a result of a run that did not
reach its end is marked as partial wherever it is printed."""

__all__ = ["partial"]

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
