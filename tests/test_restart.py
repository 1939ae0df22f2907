"""Restart and nothing lost.

* A run continued from one of its output files (``--restart-file``) or
  after a SIGTERM (``--resume DIR``) matches the uninterrupted run over the
  next 40 steps: bit for bit in serial (same particle order, same sums),
  to round-off (1e-11 of each field's largest value; measured 1.2e-14) on 2
  MPI ranks, where
  the restarted run partitions the particles afresh and sums in another
  order.
* Output files are never half-written: a write that dies midway leaves no
  file under an output name, and a run killed with SIGKILL while writing
  every step leaves every listed file loadable.
"""
import glob
import json
import os
import signal
import subprocess
import sys
import time

import numpy as np
import pytest
from pysph.solver.utils import get_files, load
from support import mpirun

GEOSPH = [sys.executable, "-m", "geosph.cli", "run", "geostatic_column"]
#: a coarse column: 5 x 10 soil particles, ~1 ms a step
SMALL = ["--dx", "0.2", "--height", "2", "-q"]
FIELDS = ("x", "y", "u", "v", "rho", "s00", "s01", "s11", "s22", "ux", "uy",
          "eps_vol")


def env():
    e = dict(os.environ)
    e["OMP_NUM_THREADS"] = "1"
    return e


def run(args, mpi=0, timeout=600):
    cmd = GEOSPH + SMALL + list(args)
    if mpi:
        cmd = mpirun(mpi) + cmd
    r = subprocess.run(cmd, capture_output=True, text=True, env=env(),
                       timeout=timeout)
    assert r.returncode == 0, r.stderr[-3000:]
    return r


def soil(path):
    """Soil fields ordered by reference position (rank-independent)."""
    pa = load(path)["arrays"]["soil"]
    order = np.lexsort((pa.y0, pa.x0))
    return {p: pa.get(p)[order] for p in FIELDS}


def max_rel_diff(a, b):
    """Largest difference of each field over its largest magnitude."""
    fa, fb = soil(a), soil(b)
    return max(np.abs(fa[p] - fb[p]).max() / max(np.abs(fa[p]).max(), 1e-300)
               for p in FIELDS)


def out_file(d, count):
    """The output of step ``count`` (``geostatic_column_0_<count>`` under
    MPI: PySPH puts the rank in the name)."""
    found = glob.glob(os.path.join(str(d), "geostatic_column_*%05d.hdf5"
                                   % count))
    return found[0] if len(found) == 1 else os.path.join(
        str(d), "geostatic_column_%05d.hdf5" % count)


@pytest.mark.parametrize("mpi,tol", [(0, 0.0), (2, 1e-11)])
def test_restart_file_matches_uninterrupted_run(tmp_path, mpi, tol):
    full, cont = tmp_path / "full", tmp_path / "cont"
    run(["-d", str(full), "--max-steps", "60", "--pfreq", "20"], mpi=mpi)
    run(["-d", str(cont), "--max-steps", "60", "--pfreq", "20",
         "--restart-file", out_file(full, 20)], mpi=mpi)
    sd = load(out_file(cont, 60))["solver_data"]
    assert int(sd["count"]) == 60
    assert float(sd["t"]) == pytest.approx(
        float(load(out_file(full, 60))["solver_data"]["t"]), rel=1e-14)
    d = max_rel_diff(out_file(full, 60), out_file(cont, 60))
    assert d <= tol, d
    # the motion over these 40 steps is real (the check is not vacuous)
    assert max_rel_diff(out_file(full, 20), out_file(full, 60)) > 1e-3
    # the settling criterion's memory came back with the file
    s_full = json.load(open(full / "summary.json"))["settling"]
    s_cont = json.load(open(cont / "summary.json"))["settling"]
    assert s_cont["ke_peak"] == pytest.approx(s_full["ke_peak"], rel=1e-9)
    assert s_cont["checks"] == s_full["checks"]


def test_sigterm_writes_final_state_and_resume_matches(tmp_path):
    """SIGTERM mid-run: exit 143, a final output at the step where it
    stopped, summary status 'interrupted'; --resume continues it and after
    40 more steps it equals a run never interrupted."""
    d = tmp_path / "run"
    long_run = ["-d", str(d), "--tf", "100", "--ke-ratio", "1e-15",
                "--pfreq", "100000"]
    p = subprocess.Popen(GEOSPH + SMALL + long_run, env=env(),
                         stderr=subprocess.PIPE, text=True)
    t0 = time.time()
    while not os.path.exists(out_file(d, 0)) and time.time() - t0 < 300:
        time.sleep(0.05)
    time.sleep(0.3)
    p.send_signal(signal.SIGTERM)
    err = p.communicate(timeout=300)[1]
    assert p.returncode == 128 + signal.SIGTERM, err[-2000:]
    assert "interrupted by SIGTERM" in err and "Traceback" not in err
    s = json.load(open(d / "summary.json"))
    assert s["status"] == "interrupted" and s["signal"] == "SIGTERM"
    stop = s["steps"]
    assert stop > 0 and s["last_output"] == out_file(d, stop)
    assert int(load(out_file(d, stop))["solver_data"]["count"]) == stop

    end = stop + 40
    run(long_run + ["--resume", str(d), "--max-steps", str(end)])
    ref = tmp_path / "ref"
    run(["-d", str(ref), "--tf", "100", "--ke-ratio", "1e-15", "--pfreq",
         "100000", "--max-steps", str(end)])
    assert max_rel_diff(out_file(ref, end), out_file(d, end)) == 0.0
    s = json.load(open(d / "summary.json"))
    # --max-steps ended it before --tf: not a completed run
    assert s["status"] == "stopped_at_max_steps" and s["t_planned"] == 100
    # the resumed process did 40 steps, and its rate counts only those
    assert s["steps"] == end and s["steps_this_run"] == 40
    total = s["particles_total"]
    assert s["particle_steps_per_s"] == pytest.approx(
        total * 40 / s["wall_time_s"], rel=1e-12)


def test_resume_without_output_is_refused(tmp_path):
    r = subprocess.run(GEOSPH + SMALL + ["--resume", str(tmp_path)],
                       capture_output=True, text=True, env=env(),
                       timeout=120)
    assert r.returncode == 2
    assert r.stderr.startswith("geosph: error: --resume ")
    assert "no output file geostatic_column_<step>" in r.stderr


def test_a_write_that_dies_leaves_no_output_file(tmp_path, monkeypatch):
    """The HDF5 writer fails after the first array group: the output name
    never appears, the file already there stays intact."""
    from pysph.base.utils import get_particle_array
    from pysph.solver import output
    from geosph.run.restart import atomic_dump
    pa = get_particle_array(name="soil", x=np.arange(10.0), y=np.ones(10))
    good = atomic_dump(str(tmp_path / "run_00000"), [pa], dict(t=0.0))
    real = output.HDFOutput._set_properties

    def dies(self, *a, **kw):
        real(self, *a, **kw)
        raise KeyboardInterrupt("killed while writing")

    monkeypatch.setattr(output.HDFOutput, "_set_properties", dies)
    for name in ("run_00010", "run_00000"):
        with pytest.raises(KeyboardInterrupt):
            atomic_dump(str(tmp_path / name), [pa], dict(t=1.0))
    assert not (tmp_path / "run_00010.hdf5").exists()
    assert float(load(good)["solver_data"]["t"]) == 0.0
    # the control: PySPH's own writer leaves an incomplete file under the
    # output name in this case (it loads, but has lost its time)
    from pysph.solver.utils import dump
    with pytest.raises(KeyboardInterrupt):
        dump(str(tmp_path / "plain_00010"), [pa], dict(t=1.0))
    assert "t" not in load(str(tmp_path / "plain_00010.hdf5"))["solver_data"]


def test_sigkill_while_writing_leaves_every_listed_file_loadable(tmp_path):
    d = tmp_path / "run"
    p = subprocess.Popen(GEOSPH + SMALL + ["-d", str(d), "--pfreq", "1",
                                           "--tf", "100"], env=env(),
                         stderr=subprocess.DEVNULL)
    t0 = time.time()
    while len(glob.glob(str(d / "*_*.hdf5"))) < 30 and time.time() - t0 < 300:
        time.sleep(0.02)
    p.send_signal(signal.SIGKILL)
    p.wait(timeout=60)
    files = get_files(str(d), "geostatic_column")
    assert len(files) >= 30
    for f in files:
        data = load(f)
        assert len(data["arrays"]["soil"].x) == 50
        # whole files: the last group written (the time, the step) is there
        # and so is every array (PySPH's own writer, cut off, loses them)
        assert {"t", "dt", "count"} <= set(data["solver_data"])
        assert set(data["arrays"]) == {"soil", "wall"}
        assert len(data["arrays"]["wall"].x) > 0


def test_snapshot_keeps_the_callbacks_memory_of_its_own_step():
    """The last good state written after a failure carries the settling
    criterion's memory as it was at that state's step, not at the failing
    step: a run resumed from it must not count the steps between twice."""
    from types import SimpleNamespace
    from geosph.run.restart import Snapshot
    from geosph.run.settle import KineticEnergySettling
    ke = KineticEnergySettling.__new__(KineticEnergySettling)
    ke.history, ke.peak, ke.below = [(20, 0.1, 5.0)], 5.0, 0
    ke.settled, ke.settled_time = False, None
    app = SimpleNamespace(particles=[], safety=SimpleNamespace(
        extra_state=lambda: dict(callbacks={
            "KineticEnergySettling_0": ke.get_state()})))
    snap = Snapshot(app)
    solver = SimpleNamespace(t=0.2, dt=1e-4, count=30)
    snap(solver)
    # ten more steps: the criterion records a check and counts it below
    ke.history.append((40, 0.2, 1e-9))
    ke.below, ke.peak = 1, 6.0
    kept = snap.extra_state["callbacks"]["KineticEnergySettling_0"]
    assert kept["history"] == [(20, 0.1, 5.0)]
    assert (kept["below"], kept["peak"]) == (0, 5.0)
    assert snap.solver_data["count"] == 30


def test_a_resumed_run_steps_at_its_own_time_step(tmp_path):
    """Continued to a later --tf, a finished run steps at the CFL bound
    a h / c, not at the file's last step (shortened to land on the old
    --tf)."""
    from geosph.core.materials import DruckerPrager
    # the column's defaults: Table 1 with c = 1 MPa, h = 1.5 dx, cfl 0.1
    bound = DruckerPrager(E=26e6, nu=0.3, rho=2000, phi=23.1, psi=10.6,
                          c=1e6).critical_dt(1.5 * 0.2, 0.1)
    d = tmp_path / "run"
    run(["-d", str(d), "--tf", "0.0101", "--ke-ratio", "1e-15"])
    s = json.load(open(d / "summary.json"))
    assert s["dt"] == pytest.approx(bound, rel=1e-12)
    last = float(load(out_file(d, s["steps"]))["solver_data"]["dt"])
    assert last < 0.5 * bound          # the shortened last step
    run(["-d", str(d), "--tf", "0.0201", "--ke-ratio", "1e-15", "--resume",
         str(d)])
    s2 = json.load(open(d / "summary.json"))
    assert s2["dt"] == pytest.approx(bound, rel=1e-12)
    # 0.01 s more at the bound, not at the shortened step
    assert abs(s2["steps"] - s["steps"] - 0.01 / bound) <= 2
    # a step above the bound given to the first run does not carry over:
    # a resume without it is another step, refused (next test)


def test_a_second_signal_stops_at_once_and_quietly(tmp_path):
    """Ctrl-C twice: the first asks for a stop at the next step boundary,
    the second stops at once with one line (no traceback), status 130."""
    from geosph.run.restart import Interrupter
    code = ("import os, signal, time\n"
            "from geosph.run.restart import Interrupter\n"
            "i = Interrupter()\n"
            "i.install()\n"
            "os.kill(os.getpid(), signal.SIGINT)\n"
            "os.kill(os.getpid(), signal.SIGINT)\n"
            "time.sleep(5)\n")
    assert Interrupter.SIGNALS
    r = subprocess.run([sys.executable, "-c", code], capture_output=True,
                       text=True, timeout=60)
    assert r.returncode == 128 + signal.SIGINT, r.stderr
    assert "Traceback" not in r.stderr
    assert r.stderr.startswith("geosph: SIGINT again: stopped without a "
                               "final output"), r.stderr


def test_an_interrupted_settling_says_so_in_the_top_folder(tmp_path):
    """SIGTERM while a two-stage scene settles: the top folder's
    summary.json says so (scene, stage, status, the --resume to give);
    once resumed and settled, no stale 'interrupted' summary is left in
    either folder."""
    d = tmp_path / "rw"
    cmd = [sys.executable, "-m", "geosph.cli", "run", "retaining_wall",
           "--dx", "0.5", "--ke-ratio", "1e-7", "-q", "-d", str(d)]
    p = subprocess.Popen(cmd, env=env(), stderr=subprocess.PIPE, text=True)
    first = d / "geostatic" / "geostatic_00000.hdf5"
    t0 = time.time()
    while not first.exists() and time.time() - t0 < 300:
        time.sleep(0.05)
    time.sleep(0.3)
    p.send_signal(signal.SIGTERM)
    err = p.communicate(timeout=300)[1]
    assert p.returncode == 128 + signal.SIGTERM, err[-2000:]
    top = json.load(open(d / "summary.json"))
    assert (top["scene"], top["stage"], top["status"]) == (
        "retaining_wall", "settle", "interrupted")
    assert top["resume"] == "--resume %s" % d
    r = subprocess.run(cmd + ["--resume", str(d), "--max-steps", "5"],
                       env=env(), capture_output=True, text=True, timeout=600)
    assert r.returncode == 0, r.stderr[-3000:]
    assert not (d / "geostatic" / "summary.json").exists()
    top = json.load(open(d / "summary.json"))
    assert top["scene"] == "retaining_wall" and "stage" not in top


def test_a_copied_run_folder_resumes(tmp_path):
    """params.json records the run's own settled state relative to its
    folder: a copy of an interrupted two-stage run resumes with the same
    options (an absolute path made the copy 'another run')."""
    import shutil
    d = tmp_path / "rw"
    cmd = [sys.executable, "-m", "geosph.cli", "run", "retaining_wall",
           "--dx", "0.5", "-q"]
    r = subprocess.run(cmd + ["-d", str(d), "--max-steps", "5"], env=env(),
                       capture_output=True, text=True, timeout=600)
    assert r.returncode == 0, r.stderr[-3000:]
    params = json.load(open(d / "params.json"))
    assert params["init_from"] == os.path.join("geostatic",
                                               "settled_state.hdf5")
    copy = tmp_path / "copy"
    shutil.copytree(d, copy)
    r = subprocess.run(cmd + ["--resume", str(copy), "--max-steps", "10"],
                       env=env(), capture_output=True, text=True, timeout=600)
    assert r.returncode == 0, r.stderr[-3000:]
    assert json.load(open(copy / "summary.json"))["steps"] == 10


def test_one_output_per_step_after_a_resume_on_other_ranks(tmp_path):
    """A 2-rank run resumed serially writes its restart step again under
    the serial name; the analyses and the export read one file per step
    (the later one), so no wall-force row or band increment is doubled."""
    from geosph.io.files import one_per_step
    names = ["rw_0_00000.hdf5", "rw_0_02150.hdf5", "rw_02150.hdf5",
             "rw_04000.hdf5"]
    for i, n in enumerate(names):
        p = tmp_path / n
        p.write_text("x")
        os.utime(p, (1000 + i, 1000 + i))
    got = one_per_step(get_files(str(tmp_path), "rw"))
    assert [os.path.basename(f) for f in got] == [
        "rw_0_00000.hdf5", "rw_02150.hdf5", "rw_04000.hdf5"]


def test_a_resume_with_another_time_step_is_refused(tmp_path):
    """The step is one of the settings a run's results depend on: a run
    made with --timestep is not continued at another step."""
    d = tmp_path / "run"
    run(["-d", str(d), "--max-steps", "3", "--timestep", "1e-4"])
    assert json.load(open(d / "params.json"))["time_step"] == 1e-4
    r = subprocess.run(GEOSPH + SMALL + ["-d", str(d), "--max-steps", "6",
                                         "--resume", str(d)],
                       capture_output=True, text=True, env=env(), timeout=600)
    assert r.returncode == 2, r.stderr[-2000:]
    assert "time_step 0.0001 then, " in r.stderr
    run(["-d", str(d), "--max-steps", "6", "--timestep", "1e-4", "--resume",
         str(d)])


def test_resuming_a_finished_run_changes_nothing(tmp_path):
    """A run resumed after it reached its end (its final time, or the
    --max-steps it was given) makes no step: it says so, exits 0 and
    leaves every file as it was -- the summary keeps the wall time and
    rate of the run that made it (it was overwritten with 0 steps and a
    rate of 0), the last output file and the info file are not
    rewritten; a larger --max-steps goes on."""
    d = tmp_path / "run"
    run(["-d", str(d), "--tf", "0.02"])
    before = {p.name: p.read_bytes() for p in d.iterdir() if p.is_file()}
    r = run(["-d", str(d), "--tf", "0.02", "--resume", str(d)])
    assert "nothing to continue" in r.stdout and "reached its end" in \
        r.stdout
    after = {p.name: p.read_bytes() for p in d.iterdir() if p.is_file()}
    assert set(after) == set(before)
    changed = [k for k in before if after[k] != before[k]]
    assert changed == ["geostatic_column.log"], changed   # appended to
    summary = json.loads(after["summary.json"])
    assert summary["particle_steps_per_s"] > 0 and "steps_this_run" not in \
        summary
    # ended by its settling criterion (before the stage's longest time):
    # the criterion restores the end it set, so the resume has nothing to
    # do either (it used to run on to the longest time, rewriting the
    # column's results)
    c = tmp_path / "settled"
    run(["-d", str(c)])
    s = json.load(open(c / "summary.json"))
    assert s["settling"]["settled"] and s["t_end"] == pytest.approx(
        s["settling"]["settled_time_s"])
    last = get_files(str(c))[-1]
    r = run(["-d", str(c), "--resume", str(c)])
    assert "nothing to continue" in r.stdout
    assert get_files(str(c))[-1] == last
    assert json.load(open(c / "summary.json")) == s
    # stopped by --max-steps: the same limit has nothing left, a larger
    # one continues
    e = tmp_path / "short"
    run(["-d", str(e), "--tf", "0.02", "--max-steps", "20"])
    r = run(["-d", str(e), "--tf", "0.02", "--max-steps", "20", "--resume",
             str(e)])
    assert "made the 20 steps --max-steps allows" in r.stdout
    assert json.load(open(e / "summary.json"))["steps"] == 20
    run(["-d", str(e), "--tf", "0.02", "--max-steps", "30", "--resume",
         str(e)])
    s = json.load(open(e / "summary.json"))
    assert s["steps"] == 30 and s["steps_this_run"] == 10


def test_a_refused_resume_keeps_the_info_file(tmp_path):
    """PySPH's set-up rewrites NAME.info ("completed": false, the new
    command); a run refused after set-up (here: a restart file written by
    another scene) puts the folder's own back."""
    import h5py
    from geosph.run.restart import STATE_GROUP, read_extra_state
    d = tmp_path / "run"
    run(["-d", str(d), "--max-steps", "5"])
    info = (d / "geostatic_column.info").read_bytes()
    assert json.loads(info)["completed"] is True
    last = get_files(str(d))[-1]
    state = read_extra_state(last)
    state["scene"] = "RetainingWall"
    with h5py.File(last, "a") as f:
        del f[STATE_GROUP]["state"]
        f[STATE_GROUP]["state"] = json.dumps(state)
    r = subprocess.run(GEOSPH + SMALL + ["-d", str(d), "--max-steps", "9",
                                         "--restart-file", last],
                       capture_output=True, text=True, env=env(), timeout=600)
    assert r.returncode == 2 and "written by scene RetainingWall" in \
        r.stderr, r.stderr[-2000:]
    assert (d / "geostatic_column.info").read_bytes() == info
