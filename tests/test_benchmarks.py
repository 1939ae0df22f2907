"""The benchmarks' own yardsticks measure what they say they measure.

``benchmarks/lockstep.py`` is the machine's ceiling for a parallel
speed-up (a lock-step job with geosph's loop structure and no overhead);
its rate is only a ceiling if every run does the same, full work on one
thread and on two.  A plain-Python transcription of the program's
arithmetic (its lattice neighbours, gathers and chains) on a small
lattice must give the program's checksum to rounding, which one
iteration or one neighbour less per item would miss by orders of
magnitude.
"""
import json
import math
import os
import subprocess
import sys

import pytest

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, os.path.join(os.path.dirname(HERE), "benchmarks"))

import lockstep  # noqa: E402


def _reference(n, ny, steps, loops):
    """The checksum ``lockstep.c`` must print, computed item by item."""
    nx = -(-n // ny)
    nbrs = []
    for i in range(n):
        c, r = divmod(i, ny)
        nbrs.append([(c + dc) * ny + r + dr for dc in range(-3, 4)
                     for dr in range(-3, 4)
                     if dc * dc + dr * dr <= 9 and 0 <= c + dc < nx and
                     0 <= r + dr < ny and (c + dc) * ny + r + dr < n])
    a = [[[1.0 + 1e-3 * m + 1e-9 * i for i in range(n)] for m in range(4)]
         for _ in range(2)]
    s = 0
    for _ in range(steps):
        for spec in loops:
            w = int(spec[1:])
            if spec[0] == "p":
                for m in range(4):
                    src, out = a[s][m], a[1 - s][m]
                    for i in range(n):
                        acc = 0.0
                        for j in nbrs[i]:
                            v = src[j] - 0.5 * src[i]
                            for _ in range(w):
                                v = v * 0.999 + 1e-3
                            acc += v
                        out[i] = acc / len(nbrs[i]) + 0.5 * src[i]
                s = 1 - s
            else:
                for m in range(4):
                    x = a[s][m]
                    for i in range(n):
                        for _ in range(w):
                            x[i] = x[i] * 0.999999 + 1e-6
    return sum(sum(col) for half in a for col in half), sum(map(len, nbrs))


@pytest.fixture(scope="module")
def exe():
    try:
        return lockstep.build()
    except FileNotFoundError as e:      # no C compiler: nothing to measure
        pytest.skip(str(e))


@pytest.mark.parametrize("threads", [1, 2])
def test_lockstep_does_all_its_work_on_any_thread_count(exe, threads):
    n, ny, steps, warmup, loops = 70, 6, 2, 1, ("e3", "p2", "e1", "p1")
    env = dict(os.environ, OMP_NUM_THREADS=str(threads))
    p = subprocess.run([exe, str(n), str(ny), str(steps), str(warmup),
                        ",".join(loops)], env=env, capture_output=True,
                       text=True, check=True)
    r = json.loads(p.stdout)
    expected, pairs = _reference(n, ny, steps + warmup, loops)
    assert r["threads"] == threads and r["loops_per_step"] == 4
    assert r["pairs"] == pairs
    assert r["checksum"] == pytest.approx(expected, rel=1e-12)
    # one chain iteration less in one loop moves it by far more
    fewer, _ = _reference(n, ny, steps + warmup, ("e3", "p1", "e1", "p1"))
    assert abs(fewer - expected) > 1e6 * 1e-12 * expected


def test_lockstep_runs_the_throughput_scene(exe, monkeypatch):
    monkeypatch.setenv("OMP_NUM_THREADS", "2")
    res = lockstep.run(scale=1, steps=3, warmup=1, exe=exe)
    assert lockstep.particles(1) == (5408, 50)
    assert res["particles"]["total"] == 5408 and res["threads"] == 2
    assert res["loops_per_step"] == len(lockstep.LOOPS) == 15
    # geosph's lists hold 28.5-28.7 soil neighbours per particle
    assert 27.0 < res["neighbours_per_item"] < 29.0
    assert res["particle_steps_per_s"] == pytest.approx(
        5408 * 3 / res["timed_s"])


def test_lockstep_gives_the_same_numbers_on_one_thread_and_two(exe):
    out = []
    for threads in (1, 2):
        env = dict(os.environ, OMP_NUM_THREADS=str(threads))
        p = subprocess.run([exe, "1000", "20", "3", "0", "p3,e7"], env=env,
                           capture_output=True, text=True, check=True)
        out.append(p.stdout.split('"checksum": ')[1].strip(" }\n"))
    assert out[0] == out[1]            # each item computed alike, bitwise
    assert math.isfinite(float(out[0]))


def test_lockstep_refuses_bad_arguments(exe):
    for args in (["0", "5", "3", "0", "e5"], ["10", "5", "3", "0", "x5"],
                 ["10", "5", "3", "0", "p0"]):
        p = subprocess.run([exe] + args, capture_output=True, text=True)
        assert p.returncode == 2 and "bad arguments" in p.stderr


@pytest.mark.parametrize("script,argv,needle", [
    ("throughput", ["--only", "bogus", "--json", "x.json"],
     "--only bogus: no such configuration"),
    ("throughput", ["--repeat", "3"], "unrecognized arguments: --repeat 3"),
    ("time_to_result", ["--cases", "quick"], "--cases: quick not valid"),
    ("time_to_result", ["--starts", "reuse", "--json", "x.json"],
     "--starts reuse needs a start that settles first"),
    ("retaining_wall_tradeoff", ["--only", "0.1"], "give a case as dx,V"),
    # a start the study never ran at that setting
    ("retaining_wall_tradeoff", ["--only", "0.2,0.01,k0", "--json", "x.json"],
     "--only 0.2,0.01,k0: not a case of the study"),
    ("fault_study", ["tradeoff", "--jobs", "0"], "--jobs and --threads must "
     "be at least 1"),
    ("fault_softening", ["--sets", "table,diagnosis"],
     "--sets: unknown diagnosis; use table, ladder, diagnose and/or"),
])
def test_benchmark_scripts_refuse_bad_calls(capsys, script, argv, needle):
    """A call that names no valid case or option stops before running
    anything."""
    mod = __import__(script)
    with pytest.raises(SystemExit) as e:
        mod.main(argv)
    assert e.value.code == 2
    assert needle in capsys.readouterr().err


def test_tradeoff_reruns_a_case_that_did_not_complete(tmp_path, monkeypatch):
    """A case folder whose summary says interrupted is run again, not read
    as a result (it has no metrics); a completed one is read."""
    import retaining_wall_tradeoff as rt
    d = tmp_path / rt.case_name(0.1, 0.1, "settled")
    d.mkdir()
    (d / "summary.json").write_text(json.dumps({"status": "interrupted"}))
    ran = []

    class Done(Exception):
        pass

    def fake_run(cmd, **kw):
        ran.append(cmd)
        raise Done
    monkeypatch.setattr(rt.subprocess, "run", fake_run)
    with pytest.raises(Done):
        rt.run_case(str(tmp_path), 0.1, 0.1, "settled", 1)
    assert ran and "--overwrite" in ran[0]
    (d / "summary.json").write_text(json.dumps({"status": "completed",
                                                "metrics": {}}))
    assert rt.run_case(str(tmp_path), 0.1, 0.1, "settled", 1)["metrics"] == {}


def test_record_writes_the_current_file_and_appends_to_the_history(
        tmp_path, monkeypatch):
    """A measurement replaces the current file and adds one line to the
    history; the earlier lines stay as they were."""
    import results_file as rf
    monkeypatch.setattr(rf, "git_commit", lambda cwd=rf.ROOT: "abc123")
    d = str(tmp_path)
    first = rf.record("demo", dict(rate=1.5e6, runs=[1, 2]), results=d)
    second = rf.record("demo", dict(rate=2.0e6, runs=[3]),
                       figures=dict(rate=2.0e6), results=d)
    with open(os.path.join(d, "demo.json")) as f:
        cur = json.load(f)
    assert cur["rate"] == 2.0e6 and cur["runs"] == [3]
    assert cur["recorded"]["commit"] == "abc123"
    assert cur["recorded"]["date"] == second["date"]
    lines = open(os.path.join(d, "demo_history.jsonl")).read().splitlines()
    assert len(lines) == 2
    hist = [json.loads(x) for x in lines]
    assert hist == rf.read_history("demo", d)
    assert [set(h) for h in hist] == [{"date", "commit", "machine",
                                       "figures"}] * 2
    assert hist[0]["figures"] == dict(rate=1.5e6, runs=[1, 2])
    assert hist[1]["figures"] == dict(rate=2.0e6)
    assert hist[0]["date"] == first["date"] and hist[0]["commit"] == "abc123"
    m = hist[0]["machine"]
    assert m["cpu_count"] == os.cpu_count() and m["python"]
    # the date is ISO 8601 with its zone
    import datetime
    assert datetime.datetime.fromisoformat(hist[1]["date"]).tzinfo


def test_record_of_part_adds_to_the_history_only(tmp_path, monkeypatch):
    """A run of part of a benchmark leaves the current file alone; a
    second kind of result gets its own named file beside it."""
    import results_file as rf
    monkeypatch.setattr(rf, "git_commit", lambda cwd=rf.ROOT: None)
    d = str(tmp_path)
    rf.record("demo", dict(rate=1.0), results=d)
    rf.record("demo", dict(rate=5.0), current=False, results=d)
    rf.record("demo", dict(table=[1]), part="settings", results=d)
    with open(os.path.join(d, "demo.json")) as f:
        assert json.load(f)["rate"] == 1.0
    with open(os.path.join(d, "demo_settings.json")) as f:
        assert json.load(f)["table"] == [1]
    figs = [h["figures"] for h in rf.read_history("demo", d)]
    assert figs == [dict(rate=1.0), dict(rate=5.0), dict(table=[1])]
    assert sorted(os.listdir(d)) == ["demo.json", "demo_history.jsonl",
                                     "demo_settings.json"]


def test_git_commit_names_the_checkout():
    import results_file as rf
    c = rf.git_commit()
    if c is None:
        pytest.skip("not a git work tree")
    assert len(c.split("+")[0]) == 40
    assert rf.git_commit(cwd="/") is None


def test_save_writes_elsewhere_alone_or_records(tmp_path):
    """A result given its own path is written there and nowhere else; the
    default records it (current file and history), or adds to the history
    alone for part of a benchmark."""
    import results_file as rf
    d = tmp_path / "results"
    other = str(tmp_path / "trial" / "x.json")
    assert rf.save("demo", dict(a=1), other, results=str(d)) == other
    assert json.load(open(other)) == dict(a=1) and not d.exists()
    assert rf.save("demo", dict(a=2), current=False, results=str(d)) is None
    assert not (d / "demo.json").exists()
    assert rf.save("demo", dict(a=3), results=str(d)) == str(d / "demo.json")
    assert json.load(open(d / "demo.json"))["a"] == 3
    assert [h["figures"]["a"] for h in rf.read_history("demo", str(d))] == \
        [2, 3]
