"""Progress lines: stage, fraction done, time left, live quantity; none with
-q; once (rank 0) under MPI."""
import io
import os
import re
import subprocess
import sys
from types import SimpleNamespace

import pytest

from geosph.run import progress
from geosph.run.progress import Progress, format_duration
from support import mpirun

GEOSPH = [sys.executable, "-m", "geosph.cli", "run", "geostatic_column"]
LINE = re.compile(r"geosph: settling +(\d+)% \| step (\d+) \| t [0-9.e-]+ s "
                  r"\| ([0-9.:]+(?: s)?) elapsed, ~([0-9.:]+(?: s)?) left"
                  r"(?: \| KE/KE_peak ([0-9.e+-]+))?")


def run(args, mpi=0):
    cmd = GEOSPH + args
    if mpi:
        cmd = mpirun(mpi) + cmd
    env = dict(os.environ, OMP_NUM_THREADS="1")
    return subprocess.run(cmd, capture_output=True, text=True, env=env,
                          timeout=600)


def test_column_run_prints_stage_progress_eta_and_energy(tmp_path):
    r = run(["-d", str(tmp_path), "--progress-every", "0"])
    assert r.returncode == 0, r.stderr[-2000:]
    out = r.stdout.splitlines()
    start = [l for l in out if l.startswith("geosph: settling: 500 soil")]
    assert len(start) == 1 and "228 wall" in start[0]
    lines = [LINE.search(l) for l in out]
    lines = [m for m in lines if m]
    # a line every 10 steps, 1,540 steps (the settled count of this column)
    assert len(lines) > 100
    pct = [int(m.group(1)) for m in lines]
    steps = [int(m.group(2)) for m in lines]
    assert pct == sorted(pct) and steps == sorted(steps)
    assert pct[-1] >= 90 and pct[0] < 50
    # (the first two lines come before the first energy measurement)
    ratios = [float(m.group(5)) for m in lines if m.group(5)]
    assert len(ratios) >= len(lines) - 2
    # the live quantity is the real kinetic-energy ratio: it decays by
    # orders of magnitude to the stage's criterion (1e-6)
    assert ratios[-1] < 1e-5 and max(ratios) > 1e-2
    done = [l for l in out if l.startswith("geosph: settling: done")]
    assert len(done) == 1 and "1540 steps" in done[0]


def test_a_stage_cut_by_max_steps_is_not_done(tmp_path):
    r = run(["-d", str(tmp_path), "--progress-every", "0", "--max-steps",
             "30"])
    assert r.returncode == 0, r.stderr[-2000:]
    last = [l for l in r.stdout.splitlines()
            if l.startswith("geosph: settling: ") and "steps in" in l]
    assert len(last) == 1 and last[0].startswith(
        "geosph: settling: stopped at --max-steps 30 at t = "), last
    # and PySPH's h5py warning is not shown
    assert "H5pyDeprecationWarning" not in r.stderr


def test_quiet_prints_no_progress(tmp_path):
    r = run(["-d", str(tmp_path), "-q", "--progress-every", "0",
             "--max-steps", "200"])
    assert r.returncode == 0, r.stderr[-2000:]
    assert "geosph: settling" not in r.stdout + r.stderr


def test_mpi_prints_once_from_rank_0(tmp_path):
    r = run(["-d", str(tmp_path), "--progress-every", "0", "--max-steps",
             "200"], mpi=2)
    assert r.returncode == 0, r.stderr[-2000:]
    out = r.stdout.splitlines()
    starts = [l for l in out if l.startswith("geosph: settling: ")
              and "particles" in l]
    assert len(starts) == 1
    # counts summed over ranks, not one rank's share
    assert "500 soil + 228 wall" in starts[0]
    steps = [int(m.group(2)) for m in map(LINE.search, out) if m]
    assert steps == list(range(10, 201, 10))      # each step once
    # PySPH's own messages once too (it prints ranks 0 and 1, each behind
    # "Rank N:")
    assert not [l for l in out if l.startswith("Rank ")], out
    assert len([l for l in out if l.startswith("geosph: set up in ")]) == 1
    assert len([l for l in out if l.startswith("geosph: output: ")]) == 1


def test_pysph_banner_is_logged_not_printed(tmp_path):
    """What PySPH prints at start-up and end (the output folder, a block
    of particle counts, "Setup took", "Run took") geosph's own lines
    restate: they go to the log only, and every printed line is geosph's."""
    r = run(["-d", str(tmp_path), "--progress-every", "0", "--max-steps",
             "30"])
    assert r.returncode == 0, r.stderr[-2000:]
    out = r.stdout.splitlines()
    assert out and all(l.startswith("geosph: ") for l in out), out
    for banner in ("Generating output in", "No of particles", "Setup took",
                   "Run took"):
        assert banner not in r.stdout
    setup = [l for l in out if l.startswith("geosph: set up in ")]
    assert len(setup) == 1
    # the settling line restates the counts; the log keeps PySPH's lines
    assert any("500 soil + 228 wall particles" in l for l in out)
    log = open(os.path.join(str(tmp_path), "geostatic_column.log")).read()
    for banner in ("Generating output in", "No of particles",
                   "Setup took", "Run took"):
        assert banner in log


PRETEND = os.path.join(os.path.dirname(os.path.abspath(__file__)),
                       "pretend_compile.py")


@pytest.mark.parametrize("ranks, compiling_rank", [(0, 0), (2, 1)])
def test_setup_line_notes_a_compile_on_any_rank(tmp_path, ranks,
                                                compiling_rank):
    """A set-up in which compyle compiled says so (under MPI also when
    another rank than rank 0 compiled); one that loaded cached modules
    does not."""
    args = ["run", "geostatic_column", "--max-steps", "5",
            "--progress-every", "0"]
    cached = run(args[2:] + ["-d", str(tmp_path / "cached")], mpi=ranks)
    assert cached.returncode == 0, cached.stderr[-2000:]
    lines = [l for l in cached.stdout.splitlines()
             if l.startswith("geosph: set up in")]
    assert len(lines) == 1 and "compiling" not in lines[0]
    cmd = [sys.executable, PRETEND] + args + ["-d", str(tmp_path / "new")]
    if ranks:
        cmd = mpirun(ranks) + cmd
    env = dict(os.environ, OMP_NUM_THREADS="1",
               GEOSPH_PRETEND_COMPILE_RANK=str(compiling_rank))
    r = subprocess.run(cmd, capture_output=True, text=True, env=env,
                       timeout=600)
    assert r.returncode == 0, r.stderr[-2000:]
    lines = [l for l in r.stdout.splitlines()
             if l.startswith("geosph: set up in")]
    assert len(lines) == 1 and "(compiling the equations" in lines[0]


def test_setup_line_says_when_it_compiled():
    from geosph.run.messages import setup_line
    assert setup_line(0.12, False) == "geosph: set up in 0.1 s"
    assert setup_line(14.0, True).startswith(
        "geosph: set up in 14.0 s (compiling the equations")


def test_bad_interval_is_one_line_error(tmp_path):
    r = run(["-d", str(tmp_path), "--progress-every", "-1"])
    assert r.returncode == 2
    assert "geosph: error: --progress-every -1 is invalid" in r.stderr
    assert "Traceback" not in r.stderr


class FakeSolver:
    def __init__(self, tf):
        self.t, self.dt, self.tf, self.count = 0.0, 0.5, tf, 0


def fake_app(rank=0, hook=None):
    app = SimpleNamespace(rank=rank, comm=None, mpi_comm=None, particles=[],
                          scheme=SimpleNamespace(damping=0.0),
                          allreduce_sum=lambda v: v)
    if hook:
        app.progress_quantity = hook
    return app


def test_scene_hook_sets_fraction_and_time_left(monkeypatch):
    """A scene's hook reports a quarter done after 10 s: 30 s are left."""
    clock = [100.0]
    monkeypatch.setattr(progress.time, "time", lambda: clock[0])
    app = fake_app(hook=lambda t: ("wall displacement [m]", 0.01 * t,
                                   0.01 * t / 0.4))
    buf = io.StringIO()
    p = Progress(app, every=5.0, stream=buf)
    s = FakeSolver(tf=1000.0)        # t/tf alone would say 1 %
    p(s)                             # first call: the stage line
    assert buf.getvalue().startswith("geosph: loading: ")
    s.count, s.t = 9, 9.5            # step 10 reaches t = 10 s: 0.1 m moved
    clock[0] = 110.0
    p(s)
    last = buf.getvalue().splitlines()[-1]
    assert "loading  25% | step 10" in last
    assert "10.0 s elapsed, ~30.0 s left" in last
    assert "wall displacement [m] 0.1" in last
    # before --progress-every seconds have passed: no new line
    s.count, clock[0] = 19, 112.0
    p(s)
    assert p.lines == 2


def test_resumed_run_estimates_from_progress_since_its_start(monkeypatch):
    """A run resumed at half of tf that has done another tenth in 10 s has
    40 s left (not the 10 s the whole fraction would say)."""
    clock = [100.0]
    monkeypatch.setattr(progress.time, "time", lambda: clock[0])
    buf = io.StringIO()
    p = Progress(fake_app(), every=5.0, stream=buf)
    s = FakeSolver(tf=100.0)
    s.t = 50.0
    p(s)
    s.count, s.t = 9, 59.5           # step 10 reaches t = 60: 60 % done
    clock[0] = 110.0
    p(s)
    last = buf.getvalue().splitlines()[-1]
    assert " 60% | step 10" in last
    assert "10.0 s elapsed, ~40.0 s left" in last


def test_other_ranks_and_quiet_print_nothing():
    for kw in (dict(rank=1), dict(rank=0)):
        buf = io.StringIO()
        p = Progress(fake_app(rank=kw["rank"]), every=0.0, stream=buf,
                     quiet=kw["rank"] == 0)
        s = FakeSolver(tf=10.0)
        for n in range(30):
            s.count = n
            p(s)
        p.finish(s)
        assert buf.getvalue() == ""


def test_settling_fraction_on_log_scale():
    st = SimpleNamespace(history=[(20, 0.1, 1e-3)], peak=1.0, ke_ratio=1e-6)
    label, value, frac = progress._settling_quantity(st)
    assert label == "KE/KE_peak" and value == pytest.approx(1e-3)
    assert frac == pytest.approx(0.5)     # half way, in decades, to 1e-6


@pytest.mark.parametrize("s,text", [(3.21, "3.2 s"), (75, "1:15"),
                                    (3725, "1:02:05"), (None, "?")])
def test_format_duration(s, text):
    assert format_duration(s) == text

