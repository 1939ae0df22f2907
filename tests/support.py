"""Small helpers shared by the test modules."""
import shutil

import pytest


def shared(*fixtures):
    """Parameters that name shared-run fixtures a test asks for at run
    time (``request.getfixturevalue``), each marked so that the worker that
    makes the run also runs the test (``conftest.py``)."""
    return [pytest.param(f, marks=pytest.mark.shares(f)) for f in fixtures]


def mpirun(ranks):
    """The ``mpirun`` prefix of a command on ``ranks`` ranks; the calling
    test is skipped, with the reason, where ``mpirun`` is not installed (a
    ``pip install`` without the system MPI)."""
    if shutil.which("mpirun") is None:
        pytest.skip("mpirun not found: install the system MPI (Debian: "
                    "openmpi-bin libopenmpi-dev; install.sh does)")
    return ["mpirun", "--allow-run-as-root", "--oversubscribe", "-np",
            str(ranks)]


class StepProbe:
    """Post-step callback of the probe scenes: every ``every`` steps a row
    (``self.row(step, t)``, of the state after the step) in ``rows``."""

    def __init__(self, app, every):
        self.app, self.every, self.rows = app, every, []

    def __call__(self, solver):
        if (solver.count + 1) % self.every:
            return
        self.rows.append(self.row(solver.count + 1, solver.t + solver.dt))

    def row(self, step, t):
        raise NotImplementedError
