"""The error every layer raises for bad input.

A :class:`UserError` is reported as one line without a traceback, and the
command exits with status 2 before any step runs.
"""


class UserError(ValueError):
    """Bad input: reported as one line, no traceback, exit status 2."""
