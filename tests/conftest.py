"""Test configuration: markers, the test run spread over the machine's
cores, and the CI-size scene runs shared by the tests that read them.

Each scene run below is made once per pytest run, on first use, and its
output folder and summary are shared by every test module that asks for
it (the scene tests, the regression suite of ``test_regression.py``).
A test that changes a shared folder must leave what the others read as
it was.

Most tests run a simulation on one core, so the suite runs on every core
the machine gives it, through pytest-xdist (one worker per core; ``-n 0``
runs it in one process, and without pytest-xdist it runs in one process
anyway).  The tests that read one shared run, a fixture of this folder
made once per test run or per module, go to the same worker, so each such run is still
made once.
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


def _cores():
    try:
        return len(os.sched_getaffinity(0))
    except (AttributeError, OSError):
        return os.cpu_count() or 1


def pytest_configure(config):
    # a run on several cores unless the command line chose (-n N, -p
    # no:xdist) or this is a worker; pytest-xdist's own configure runs
    # after this one (trylast) and starts the workers asked for here
    if (config.pluginmanager.hasplugin("xdist")
            and not hasattr(config, "workerinput")
            and config.getoption("numprocesses", None) is None
            and config.getoption("dist", "no") == "no"
            and not config.getoption("collectonly")
            and not config.getoption("usepdb")
            and _cores() > 1):
        config.option.numprocesses = _cores()
        config.option.dist = "loadgroup"
        config.option.tx = ["popen"] * _cores()
    # a worker parses the command line again, without the distribution
    # chosen here: it sends the tests' groups only when told to
    workerinput = getattr(config, "workerinput", None)
    if workerinput is not None and workerinput.get("geosph_loadgroup"):
        config.option.loadgroup = True
    config.addinivalue_line(
        "markers", "slow: validation runs CI skips (run with -m slow)")
    config.addinivalue_line(
        "markers", "mpi: starts mpirun (skipped when it is not installed)")
    config.addinivalue_line(
        "markers", "opencl: needs an OpenCL device (pyopencl and a driver)")
    config.addinivalue_line(
        "markers", "shares(fixture, ...): reads these shared runs, asked "
        "for by name at run time (one worker makes each run)")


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


@pytest.hookimpl(optionalhook=True)
def pytest_configure_node(node):
    """(pytest-xdist) Tell each worker whether the run is distributed by
    groups."""
    node.workerinput["geosph_loadgroup"] = \
        node.config.getoption("dist") == "loadgroup"


def _shared_runs(item):
    """The shared runs ``item`` reads: the fixtures of this folder made once per
    test run or per module that it asks for, and those a test names with the ``shares``
    marker (a test that asks for its fixture by name at run time).  A
    module fixture is made once per module, a session fixture once."""
    module = item.nodeid.split("::")[0]
    scopes = {}
    defs = getattr(getattr(item, "_fixtureinfo", None), "name2fixturedefs",
                   {})
    for name in getattr(item, "fixturenames", ()):
        for d in defs.get(name, ()):
            if d.baseid and d.scope in ("session", "module"):
                scopes[name] = d.scope
    for mark in item.iter_markers("shares"):
        for name in mark.args:
            scopes[name] = "module"
    return {name if name in SESSION_RUNS else "%s::%s" % (module, name)
            for name in scopes}


def _group_shared_runs(items):
    """Mark the tests that share a run, directly or through another test,
    with one ``xdist_group``, so that one worker makes the run once."""
    parent = {}

    def root(x):
        while parent.setdefault(x, x) != x:
            x = parent[x]
        return x

    uses = [(item, sorted(_shared_runs(item))) for item in items]
    for _, runs in uses:
        for a, b in zip(runs, runs[1:]):
            parent[root(a)] = root(b)
    for item, runs in uses:
        if runs:
            item.add_marker(pytest.mark.xdist_group(root(runs[0])))


def pytest_collection_modifyitems(config, items):
    if config.pluginmanager.hasplugin("xdist"):
        _group_shared_runs(items)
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
#: the fixtures below made once per test run, each a scene run
SESSION_RUNS = ("settled", "active", "passive", "state", "extension",
                "contraction", "steep", "cohesive")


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
