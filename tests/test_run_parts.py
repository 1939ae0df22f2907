"""The collaborators of GeoApplication, each on its own with a stand-in
application: the run folder, the option checks, the printed lines and
the run's statistics."""
import os
from types import SimpleNamespace

import pytest

from geosph.core.errors import UserError
from geosph.run.folder import RunFolder
from geosph.run.messages import report
from geosph.run.options import check_pysph_options
from geosph.run.statistics import run_statistics


def _app(tmp_path, **kw):
    o = SimpleNamespace(output_dir=str(tmp_path), logfile=None, fname="scene",
                        quiet=False, post_process=None, n_damp=None,
                        nnps="ll", with_opencl=False, with_cuda=False)
    return SimpleNamespace(options=o, fname="scene", rank=0, num_procs=1,
                           mpi_comm=None, **kw)


def test_a_refused_run_leaves_the_folder_as_it_found_it(tmp_path):
    """What set-up wrote goes; what was there before stays."""
    (tmp_path / "mine.txt").write_text("the user's")
    (tmp_path / "scene.info").write_text("the earlier run's info")
    folder = RunFolder(_app(tmp_path))
    folder.note()
    # PySPH's set-up: a log, the info rewritten, the viewer file
    (tmp_path / "scene.log").write_text("log")
    (tmp_path / "scene.info").write_text("this run's info")
    (tmp_path / "mayavi_config.py").write_text("viewer")
    folder.remove_setup_files()
    assert sorted(os.listdir(tmp_path)) == ["mine.txt", "scene.info"]
    assert (tmp_path / "scene.info").read_text() == "the earlier run's info"


def test_a_folder_the_run_made_is_removed_when_it_is_refused(tmp_path):
    new = tmp_path / "new"
    folder = RunFolder(_app(new))
    folder.note()
    new.mkdir()
    (new / "scene.log").write_text("log")
    folder.remove_setup_files()
    assert not new.exists()


@pytest.mark.parametrize("change,needle", [
    (dict(fname="other"), "-o/--fname other is not supported"),
    (dict(post_process="x"), "--post-process is not supported"),
    (dict(nnps="octree"), "--nnps octree is not supported"),
    (dict(nnps="gpu_octree"), "runs on a GPU backend only"),
])
def test_pysph_options_geosph_cannot_honour_are_named(tmp_path, change,
                                                      needle):
    app = _app(tmp_path)
    vars(app.options).update(change)
    with pytest.raises(UserError, match=needle.replace("(", r"\(")):
        check_pysph_options(app, app.options)
    check_pysph_options(_app(tmp_path), _app(tmp_path).options)


def test_every_printed_line_begins_with_geosph_and_prints_once(
        tmp_path, capsys):
    app = _app(tmp_path)
    report(app, "a line")
    report(app, "Generating output in /x")       # PySPH's banner: logged
    app.rank, app.num_procs = 1, 2
    report(app, "from rank 1")                   # logged only
    assert capsys.readouterr().out == "geosph: a line\n"


def test_a_run_short_of_its_end_time_says_so():
    solver = SimpleNamespace(count=50, max_steps=50, t=0.01, tf=1.0, dt=1e-4)
    pa = SimpleNamespace(name="soil", tag=[0, 0, 0])
    app = SimpleNamespace(solver=solver, particles=[pa], wall_time=2.0,
                          num_procs=1, real_mask=lambda p: [True] * 3,
                          allreduce_sum=lambda v: v)
    s = run_statistics(app)
    assert s["status"] == "stopped_at_max_steps" and s["t_planned"] == 1.0
    assert s["particles_total"] == 3 and s["particle_steps_per_s"] == 75.0
    solver.t = 1.0
    assert run_statistics(app)["status"] == "completed"


def test_the_wall_force_uses_the_runs_numerics():
    """The wall-force analysis rebuilds the run's artificial viscosity and
    contact range from params.json, and the defaults the scheme runs with
    where a run did not record them."""
    from geosph.analysis.retaining_wall import WallForce
    from geosph.core.materials import DruckerPrager
    from geosph.core.scheme import GeoScheme
    mat = DruckerPrager(E=26e6, nu=0.3, rho=2000.0, phi=23.1)
    f = WallForce.of_run(dict(dx=0.1, alpha=0.5, beta=0.0,
                              contact_distance=0.5), mat)
    assert (f.alpha, f.beta, f.contact_distance, f.dx) == (0.5, 0.0, 0.5,
                                                           0.1)
    old = WallForce.of_run(dict(dx=0.1), mat)
    s = GeoScheme(["soil"], ["wall"], mat, 0.1)
    assert (old.alpha, old.beta, old.contact_distance) == (
        s.alpha, s.beta, s.contact_distance)


def test_free_cores_leave_one_core_per_busy_process():
    from geosph.run.threads import free_cores
    # 2 cores, 10 s: this run used 20 CPU-s, nothing else
    assert free_cores(busy=20.0, own=20.0, wall=10.0, cores=2) == 2
    # one other CPU-bound process (10 CPU-s of it), however this run fared
    assert free_cores(busy=20.0, own=10.0, wall=10.0, cores=2) == 1
    assert free_cores(busy=16.0, own=9.0, wall=10.0, cores=2) == 1
    # a little background (a tenth of a core) takes no core
    assert free_cores(busy=21.0, own=20.0, wall=10.0, cores=2) == 2
    # at least one core stays, however busy the machine
    assert free_cores(busy=40.0, own=2.0, wall=10.0, cores=2) == 1


def test_the_thread_count_follows_the_load():
    """Fewer threads when another process takes a core, back when it goes;
    every change asked of OpenMP and recorded."""
    from geosph.run.threads import ThreadCount
    asked = []
    lib = SimpleNamespace(omp_set_num_threads=asked.append)
    t = [0.0]
    busy, own = [0.0], [0.0]
    tc = ThreadCount(2, lib=lib, clock=lambda: t[0], busy=lambda: busy[0],
                     own=lambda: own[0])

    def after(seconds, others, mine, count):
        t[0] += seconds
        busy[0] += (others + mine) * seconds
        own[0] += mine * seconds
        tc(SimpleNamespace(count=count))

    after(0.0, 0.0, 0.0, 1)         # the first look only starts the clock
    after(0.2, 0.0, 2.0, 5)         # too soon for the first look
    assert tc._looked is False
    after(0.4, 0.0, 2.0, 8)         # the first, after half a second
    assert tc._looked is True
    after(3.0, 0.0, 2.0, 10)        # idle: 2 threads stay
    assert asked == [] and tc.threads == 2
    after(3.0, 1.0, 1.0, 20)        # one process beside: 1 thread
    assert asked == [1] and tc.changes == [(20, 1)]
    after(1.0, 0.0, 1.0, 25)        # too soon to look again
    assert asked == [1]
    after(3.0, 0.0, 1.0, 30)        # it went: 2 threads again, no more
    assert asked == [1, 2] and tc.changes == [(20, 1), (30, 2)]
    after(3.0, 0.0, 2.0, 40)
    assert asked == [1, 2] and tc.threads == tc.most == 2
