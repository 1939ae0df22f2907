"""The repository stands alone: no file it holds names a path outside it.

Results files record where a measurement was made (its command, its run
folders); ``benchmarks/results_file.portable`` writes those relative to
the repository, or as ``<outside>/NAME`` for a folder elsewhere, so a
checkout on another machine reads nothing that is not there."""
import os
import re
import subprocess
import sys

import pytest

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
sys.path.insert(0, os.path.join(ROOT, "benchmarks"))
import results_file  # noqa: E402

#: a path outside the checkout: an absolute one under the usual roots of
#: a machine's folders, or the sibling folder of a workplace
OUTSIDE = re.compile(r"(?<![\w.<>-])/(?:tmp|work|root|home|Users)/|"
                     r"\.\./shared\b")


def tracked():
    """The repository's files (git's list, else every file but .git)."""
    try:
        r = subprocess.run(["git", "ls-files"], cwd=ROOT, capture_output=True,
                           text=True, timeout=60)
    except OSError:
        r = None
    if r is not None and r.returncode == 0 and r.stdout.strip():
        return r.stdout.split("\n")[:-1]
    out = []
    for folder, dirs, names in os.walk(ROOT):
        dirs[:] = [d for d in dirs if d != ".git"]
        out += [os.path.relpath(os.path.join(folder, n), ROOT) for n in names]
    return out


def test_no_file_names_a_path_outside_the_repository():
    found = []
    for rel in tracked():
        path = os.path.join(ROOT, rel)
        if not os.path.isfile(path) or rel.endswith(".png"):
            continue
        try:
            with open(path, encoding="utf-8") as f:
                text = f.read()
        except UnicodeDecodeError:
            continue
        for n, line in enumerate(text.splitlines(), 1):
            if OUTSIDE.search(line):
                found.append("%s:%d: %s" % (rel, n, line.strip()[:100]))
    assert not found, "\n".join(found[:20])


#: a folder outside the checkout, written so that this file does not
#: itself name one
TMP = "/" + "tmp"


def test_the_rule_sees_an_outside_path():
    assert OUTSIDE.search('"folder": "%s/clamp/L0.1"' % TMP)
    assert OUTSIDE.search("see ../" + "shared/SPEC.md")
    assert not OUTSIDE.search("dx 0.05 m/s, 1/2, <outside>/L0.1")


@pytest.mark.parametrize("recorded, portable", [
    (sys.executable + " " + os.path.join(ROOT, "benchmarks", "lockstep.py")
     + " --steps 10", "python benchmarks/lockstep.py --steps 10"),
    (os.path.join(ROOT, "benchmarks", "runs", "k0_start", "dx0.1"),
     "benchmarks/runs/k0_start/dx0.1"),
    (TMP + "/clamp/bench/L0.1_dx0.004", "<outside>/L0.1_dx0.004"),
    ("python x.py --out %s/clamp/bench" % TMP,
     "python x.py --out <outside>/bench"),
    ("0.03 m/s, 1/2", "0.03 m/s, 1/2"),
])
def test_results_are_recorded_without_outside_paths(recorded, portable):
    assert results_file.portable({"a": [recorded]}) == {"a": [portable]}
