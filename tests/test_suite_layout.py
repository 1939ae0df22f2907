"""The suite's distribution over cores (``conftest.py``): the tests that
read one shared run go to one worker, so the run is made once."""
import os
import shutil
import subprocess
import sys

import pytest

HERE = os.path.dirname(os.path.abspath(__file__))

SHARED = '''
import os, time, pytest
from support import shared

def note(what):
    with open(os.environ["LOG"], "a") as f:
        f.write("%s %d\\n" % (what, os.getpid()))

@pytest.fixture(scope="module")
def made():
    note("made")
    time.sleep(0.5)

def test_one(made):
    note("one")

def test_two(made):
    note("two")

@pytest.mark.parametrize("name", shared("made"))
def test_by_name(name, request):
    request.getfixturevalue(name)
    note("by_name")

@pytest.mark.parametrize("i", range(6))
def test_other(i):
    time.sleep(0.2)
    note("other")
'''


def test_tests_of_one_shared_run_share_a_worker(tmp_path):
    """A module fixture read by three tests (one asking for it by name at
    run time) is made once, and the three run in the process that made
    it, while the other tests spread over the workers."""
    pytest.importorskip("xdist")
    if len(os.sched_getaffinity(0)) < 2:
        pytest.skip("one core: the suite runs in one process")
    d = tmp_path / "tests"
    d.mkdir()
    for f in ("conftest.py", "support.py"):
        shutil.copy(os.path.join(HERE, f), d / f)
    (d / "regression.py").write_text("def scene_command(*a):\n    return []\n")
    (d / "test_shared.py").write_text(SHARED)
    log = tmp_path / "log"
    r = subprocess.run([sys.executable, "-m", "pytest", "-q", "-p",
                        "no:cacheprovider", str(d)], cwd=str(tmp_path),
                       env=dict(os.environ, LOG=str(log)),
                       capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stdout[-3000:] + r.stderr[-2000:]
    rows = [line.split() for line in log.read_text().splitlines()]
    made = [pid for what, pid in rows if what == "made"]
    readers = {pid for what, pid in rows if what in ("one", "two",
                                                     "by_name")}
    assert len(made) == 1 and readers == set(made), rows
    # and the run was spread: two worker processes
    assert len({pid for _, pid in rows}) == 2, rows
