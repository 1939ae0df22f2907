"""Test configuration: markers, and the CI-size scene runs shared by the
tests that read them.

Each scene run below is made once per pytest run, on first use, and its
output folder and summary are shared by every test module that asks for
it (the scene tests, the regression suite of ``test_regression.py``).
A test that changes a shared folder must leave what the others read as
it was.
"""
import json
import os
import shutil
import subprocess
import sys

import pytest

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(HERE)
sys.path.insert(0, os.path.join(ROOT, "applications"))

from regression import scene_command  # noqa: E402


def pytest_configure(config):
    config.addinivalue_line(
        "markers", "slow: validation runs CI skips (run with -m slow)")
    config.addinivalue_line(
        "markers", "mpi: starts mpirun (skipped when it is not installed)")
    config.addinivalue_line(
        "markers", "opencl: needs an OpenCL device (pyopencl and a driver)")


#: the test now running (written as each starts): a run that dies by a
#: signal leaves no report of its own, and ``.ci/run`` prints this file
RUNNING = os.path.join(ROOT, ".pytest_running")


def pytest_runtest_logstart(nodeid, location):
    with open(RUNNING, "w") as f:
        f.write(nodeid + "\n")


def pytest_sessionfinish(session, exitstatus):
    try:
        os.remove(RUNNING)
    except OSError:
        pass


def pytest_collection_modifyitems(config, items):
    no_mpi = shutil.which("mpirun") is None
    skip_mpi = pytest.mark.skip(
        reason="mpirun not found: install the system MPI (Debian: "
        "openmpi-bin libopenmpi-dev; install.sh does)")
    skip_slow = pytest.mark.skip(reason="slow validation run; use -m slow")
    for item in items:
        if no_mpi and "mpi" in item.keywords:
            item.add_marker(skip_mpi)
        if not config.getoption("-m") and "slow" in item.keywords:
            item.add_marker(skip_slow)


def _run_case(name, out, *extra):
    """Run the regression case ``name`` (``regression.CASES``) into
    ``out``, serially, and return its summary."""
    cmd = scene_command(name, str(out)) + list(extra)
    env = dict(os.environ, OMP_NUM_THREADS="1")
    r = subprocess.run(cmd, capture_output=True, text=True, env=env,
                       timeout=1800)
    assert r.returncode == 0, r.stdout[-2000:] + r.stderr[-3000:]
    with open(os.path.join(str(out), "summary.json")) as f:
        return json.load(f)


# -- the CI-size runs ------------------------------------------------------
@pytest.fixture(scope="session")
def settled(tmp_path_factory):
    """The geostatic column, settled: ``(folder, summary)``."""
    out = tmp_path_factory.mktemp("column")
    return out, _run_case("column", out)


@pytest.fixture(scope="session")
def active(tmp_path_factory):
    """Retaining wall, active, dx 0.25 m, 0.05 m/s: ``(folder, summary)``."""
    d = str(tmp_path_factory.mktemp("active"))
    return d, _run_case("wall_active", d)


@pytest.fixture(scope="session")
def passive(tmp_path_factory):
    """Retaining wall, passive, 0.4 m: ``(folder, summary)``."""
    d = str(tmp_path_factory.mktemp("passive"))
    return d, _run_case("wall_passive", d)


@pytest.fixture(scope="session")
def state(tmp_path_factory):
    """The fault scene's settled layer (dx 2.5 m): its ``geostatic``
    folder, the start of both fault runs."""
    d = tmp_path_factory.mktemp("fault_state")
    _run_case("fault_state", d)
    return str(d / "geostatic")


@pytest.fixture(scope="session")
def extension(state, tmp_path_factory):
    """60-degree normal fault, 2 m of slip: ``(summary, folder)``."""
    d = tmp_path_factory.mktemp("extension")
    return _run_case("fault_extension", d, "--init-from", state), d


@pytest.fixture(scope="session")
def contraction(state, tmp_path_factory):
    """60-degree reverse fault, 10 m of slip: ``(summary, folder)``."""
    d = tmp_path_factory.mktemp("contraction")
    return _run_case("fault_contraction", d, "--init-from", state), d


@pytest.fixture(scope="session")
def steep(tmp_path_factory):
    """The cohesionless 45-degree slope: its summary."""
    return _run_case("slope_steep", tmp_path_factory.mktemp("steep"))


@pytest.fixture(scope="session")
def cohesive(tmp_path_factory):
    """The same slope with c = 20 kPa: its summary."""
    return _run_case("slope_cohesive", tmp_path_factory.mktemp("cohesive"))
