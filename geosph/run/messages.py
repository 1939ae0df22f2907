"""geosph's own lines on the terminal: each begins with ``geosph: ``, and a
result of a run that did not reach its end says so."""

__all__ = ["say", "partial"]

#: how a summary's ``status`` reads in front of a result that is not final
_NOT_FINAL = {"stopped_at_max_steps": "stopped at --max-steps",
              "interrupted": "interrupted", "unstable": "stopped unstable"}


def say(text):
    """Print one line of geosph's output, beginning with "geosph: " as
    every line of a run does (analyses and exports too)."""
    print("geosph: " + text)


def partial(summary):
    """``""`` for a run that reached its end, else the words that go in
    front of each of its results: ``"partial (stopped at --max-steps): "``
    (the summary's ``status`` says the same in ``summary.json``)."""
    status = summary.get("status", "completed")
    if status == "completed":
        return ""
    return "partial (%s): " % _NOT_FINAL.get(status, status.replace("_", " "))
