"""The runner and bad input: one clear line, no traceback, non-zero exit,
nothing run."""
import os
import subprocess
import sys

import pytest

GEOSPH = [sys.executable, "-m", "geosph.cli"]


def geosph(*args):
    return subprocess.run(GEOSPH + list(args), capture_output=True,
                          text=True, timeout=300)


def test_run_lists_scenes():
    r = geosph("run")
    assert r.returncode == 0
    assert "geostatic_column" in r.stdout and "oedometer" in r.stdout
    # geosph list and geosph scenes say the same
    for word in ("list", "scenes"):
        assert geosph(word).stdout == r.stdout


def test_version_is_the_package_version():
    import geosph as g
    r = geosph("--version")
    assert r.returncode == 0 and r.stdout == "geosph %s\n" % g.__version__


def test_the_installed_command_runs_from_any_folder(tmp_path):
    """The README's first command calls ``geosph`` after ``install.sh``:
    the command is on PATH and, started outside the checkout (where the
    source tree is not on sys.path by accident), imports this checkout's
    package.  install.sh once skipped the install when run from the
    checkout, which found the source tree and took it as installed."""
    import shutil
    exe = shutil.which("geosph")
    assert exe, "no geosph command on PATH: run bash install.sh"
    r = subprocess.run([exe, "run"], capture_output=True, text=True,
                       cwd=str(tmp_path), timeout=300)
    assert r.returncode == 0 and "geostatic_column" in r.stdout, r.stderr
    r = subprocess.run([sys.executable, "-c",
                        "import geosph; print(geosph.__file__)"],
                       capture_output=True, text=True, cwd=str(tmp_path))
    here = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
    assert r.stdout.strip() == os.path.join(here, "geosph", "__init__.py"), \
        (r.stdout, r.stderr)


def test_an_installed_copy_carries_its_scenes(tmp_path):
    """A plain (not editable) install of the package finds the scene
    scripts without the checkout: setup.py ships applications/ as
    geosph/applications.  The package as a build lays it out (setuptools'
    build_py, the step an install copies from; nothing is installed)."""
    here = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
    target = tmp_path / "site"
    r = subprocess.run([sys.executable, "setup.py", "-q", "build_py",
                        "--build-lib", str(target)], cwd=here,
                       capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr
    for sub in ("core", "io", "run", "analysis", "study"):
        assert (target / "geosph" / sub / "__init__.py").exists(), sub
    env = dict(os.environ, PYTHONPATH=str(target))
    env.pop("GEOSPH_APPS", None)
    r = subprocess.run([sys.executable, "-c",
                        "import geosph.cli as c; print(c.applications_dir())"
                        "; print(sorted(c.list_applications()))"],
                       capture_output=True, text=True, env=env, cwd="/")
    assert r.returncode == 0, r.stderr
    where, names = r.stdout.splitlines()
    assert where == str(target / "geosph" / "applications"), r.stdout
    assert names == str(sorted(["fault_propagation", "geostatic_column",
                                "oscillating_plate", "retaining_wall",
                                "slope_self_weight"]))


def test_unknown_scene():
    r = geosph("run", "no_such_scene")
    assert r.returncode == 2 and "no scene 'no_such_scene'" in r.stderr


def test_help_of_the_commands():
    for args, needle in ((["run", "--help"], "geostatic_column"),
                         (["analyse", "-h"], "usage: geosph analyse NAME DIR"),
                         (["--help"], "geosph export DIR")):
        r = geosph(*args)
        assert r.returncode == 0 and needle in r.stdout, (args, r.stderr)


def test_help_of_a_scene_says_how_to_run_it():
    """``geosph run NAME -h``: the usage line is the geosph command (PySPH's
    named a script and "/path/to/your/python %prog"), and no option shows
    a default that misleads ("(default: None)" beside the real default
    its help names, "--no-kernel-correction ... (default: True)")."""
    r = geosph("run", "retaining_wall", "-h")
    assert r.returncode == 0, r.stderr
    text = " ".join(r.stdout.split())
    assert text.startswith("usage: geosph run retaining_wall [options]")
    assert "mpirun -np 2 geosph run retaining_wall [options]" in text
    assert "%prog" not in text and "(default: None)" not in text
    assert "--cfl CFL CFL factor a in dt = a h / c (default 0.1) --hdx" in \
        text
    assert "--no-kernel-correction Bonet-Lok kernel gradient correction " \
        "off --cfl" in text


def test_analyse_of_a_folder_that_is_not_a_run(tmp_path):
    """geosph analyse names what the folder lacks, in one line: no folder,
    no output files of that scene, a settling stage (its loading is the
    folder above), a run of another scene, no params.json (the run's
    settings)."""
    empty = tmp_path / "empty"
    empty.mkdir()
    settle = tmp_path / "run" / "geostatic"
    settle.mkdir(parents=True)
    (settle / "settled_state.hdf5").write_text("x")
    (settle / "geostatic.info").write_text("{}")
    # a column run saves a settled state too, but is not a stage
    column = tmp_path / "column"
    column.mkdir()
    for f in ("settled_state.hdf5", "geostatic_column.info",
              "geostatic_column_00000.hdf5"):
        (column / f).write_text("x")
    bare = tmp_path / "bare"
    bare.mkdir()
    (bare / "retaining_wall_00000.hdf5").write_text("x")
    for d, needle in (
            (tmp_path / "none", "no such folder"),
            (empty, "no output files of a retaining_wall run there "
             "(retaining_wall_<step>.hdf5)"),
            (settle, "this is the settling stage of a run; its loading is "
             "analysed in the folder above, %s" % (tmp_path / "run")),
            (column, "this folder holds a run of geostatic_column "
             "(geostatic_column.info), not of retaining_wall"),
            (bare, "no params.json there")):
        r = geosph("analyse", "retaining_wall", str(d))
        assert r.returncode == 2, r.stderr
        assert r.stderr.startswith("geosph: error: geosph analyse "
                                   "retaining_wall %s: %s" % (d, needle)), \
            r.stderr
        assert len(r.stderr.splitlines()) == 1


def test_export_of_a_file_that_is_not_output(tmp_path):
    bad = tmp_path / "retaining_wall_00010.hdf5"
    bad.write_text("not hdf5")
    for target in (bad, tmp_path / "notes.txt"):
        target.write_text("x") if not target.exists() else None
        r = geosph("export", str(target))
        assert r.returncode == 2, r.stderr
        assert r.stderr.startswith("geosph: error: geosph export %s"
                                   % target)
        assert "Traceback" not in r.stderr


@pytest.mark.parametrize("args,needle", [
    (["--nu", "0.5"], "--nu = 0.5 is invalid"),
    (["--E", "-1"], "--E = -1 is invalid"),
    (["--phi", "95"], "--phi = 95"),
    (["--psi", "30"], "--psi 30 exceeds --phi 23.1"),
    # --psi left at its default (10.6) is named with its value
    (["--phi", "0"], "--psi 10.6 exceeds --phi 0: the dilation angle is at "
     "most the friction angle; give --psi <= 0"),
    (["--E", "26"], "--E = 26 Pa is below 100000 Pa"),
    (["--cohesion", "-1"], "--cohesion = -1"),
    (["--rho", "0"], "--rho = 0"),
    (["--timestep", "1e-3"], "exceeds the CFL bound"),
    (["--dx", "0.4"], "--width = 1 m holds only 2 particles"),
    (["--width", "0.2"], "holds only 2 particles"),
    (["--dx", "-0.1"], "--dx -0.1 is invalid; valid: > 0 m"),
    (["--cfl", "3"], "--cfl 3 is invalid"),
    (["--ghost-layers", "1"], "--ghost-layers 1 is too thin for geosph"),
])
def test_bad_input_stops_before_any_step(tmp_path, args, needle):
    out = tmp_path / "out"
    r = geosph("run", "geostatic_column", "-d", str(out), *args)
    assert r.returncode == 2, r.stderr
    assert needle in r.stderr
    assert "Traceback" not in r.stderr
    lines = [l for l in r.stderr.splitlines() if l.startswith("geosph: error")]
    assert len(lines) == 1
    # no step was taken: no particle output written
    assert not out.exists() or not [f for f in os.listdir(out)
                                    if f.endswith(".hdf5")]


def test_large_dt_can_be_forced(tmp_path):
    r = geosph("run", "geostatic_column", "-d", str(tmp_path), "-q",
               "--timestep", "1.5e-4", "--allow-large-dt", "--max-steps", "5")
    assert r.returncode == 0, r.stderr[-2000:]
    import json
    with open(tmp_path / "summary.json") as f:
        s = json.load(f)
    assert s["dt"] == 1.5e-4 and s["steps"] == 5   # the step asked for


def test_unstable_run_stops_with_where_and_when_and_keeps_good_output(tmp_path):
    """A step 23x above the CFL bound, forced: the guard stops the run,
    names time, step, array, particle and quantity, exits 3, and every
    output file left is a finite state."""
    import json
    import glob
    import numpy as np
    from pysph.solver.utils import load
    r = geosph("run", "geostatic_column", "-d", str(tmp_path), "-q",
               "--timestep", "3e-3", "--allow-large-dt", "--pfreq", "5")
    assert r.returncode == 3, r.stderr[-2000:]
    assert "run became unstable at t = " in r.stderr
    assert "soil particle" in r.stderr and "Traceback" not in r.stderr
    s = json.load(open(tmp_path / "summary.json"))
    assert s["status"] == "unstable" and s["unstable"]["array"] == "soil"
    files = sorted(glob.glob(str(tmp_path / "geostatic_column_*.hdf5")))
    assert s["last_good_output"] == files[-1]
    for f in files:
        soil = load(f)["arrays"]["soil"]
        assert np.isfinite(soil.s11).all()
        assert np.sqrt(soil.u ** 2 + soil.v ** 2).max() < 114.1


ESCAPE = '''
import sys
sys.path.insert(0, %(apps)r)
import geostatic_column as gc


class Thrown(gc.GeostaticColumn):
    """The column thrown upwards at 50 m/s (below the 114 m/s sound
    speed), undamped: it leaves the padded domain box before anything
    else fails."""

    def create_scheme(self):
        s = super().create_scheme()
        s.damping = 0.0
        return s

    def create_particles(self):
        soil, wall = super().create_particles()
        soil.v[:] = 50.0
        return [soil, wall]


Thrown(fname="geostatic_column").run(sys.argv[1:])
'''


def test_particle_escaping_the_domain_stops_the_run(tmp_path):
    """The escape check: exit 3, the message names time, step, array,
    particle and the box; summary.json says how the run ended; the last
    good state (the latest snapshot, at most ``Snapshot.every`` steps
    before the failing one) is written and is inside the box."""
    import json
    import glob
    from pysph.solver.utils import load
    script = tmp_path / "thrown.py"
    apps = os.path.join(os.path.dirname(os.path.dirname(
        os.path.abspath(__file__))), "applications")
    script.write_text(ESCAPE % dict(apps=apps))
    out = tmp_path / "out"
    r = subprocess.run([sys.executable, str(script), "-d", str(out), "-q",
                        "--dx", "0.2", "--height", "2", "--pfreq", "100000"],
                       capture_output=True, text=True, timeout=300)
    assert r.returncode == 3, r.stderr[-2000:]
    assert "Traceback" not in r.stderr
    assert "soil particle" in r.stderr
    assert "position (outside the domain" in r.stderr
    s = json.load(open(out / "summary.json"))
    info = s["unstable"]
    assert s["status"] == "unstable" and info["array"] == "soil"
    assert info["quantity"].startswith("position")
    # box: the particles' bounding box [-0.3, 1.3] x [-0.3, 1.9] m (cell
    # centres) widened by its larger side 2.2 m -> top at 4.1 m; the top row
    # starts at 1.9 m and moves at 47-50 m/s (the tie to the base slows it
    # a little), so it crosses after 2.2 / (47..50) = 0.044-0.047 s: the
    # stop must come then, at the box edge
    assert 0.04 < info["t"] < 0.05 and 4.1 < info["y"] < 4.2
    assert "y in [-2.5, 4.1] m" in info["quantity"]
    files = sorted(glob.glob(str(out / "geostatic_column_*.hdf5")))
    assert s["last_good_output"] == files[-1]
    last = load(files[-1])
    from geosph.run.restart import Snapshot
    count = int(last["solver_data"]["count"])
    assert info["step"] - Snapshot.every <= count < info["step"]
    assert count % Snapshot.every == 0
    assert last["arrays"]["soil"].y.max() <= 4.1 + 1e-9


def test_a_result_of_a_run_cut_short_is_marked_partial(tmp_path):
    """A run stopped by --max-steps prints its numbers as partial, as its
    summary's status says; a completed run's lines carry no mark."""
    from geosph.io.summary import partial
    assert partial({}) == "" and partial(dict(status="completed")) == ""
    assert partial(dict(status="stopped_at_max_steps")) == \
        "partial (stopped at --max-steps): "
    r = geosph("run", "geostatic_column", "--dx", "0.25", "--max-steps",
               "20", "-d", str(tmp_path / "c"))
    assert r.returncode == 0, r.stderr
    errors = [line for line in r.stdout.splitlines()
              if "relative error" in line]
    assert len(errors) == 3 and all(
        line.startswith("geosph:   partial (stopped at --max-steps): ")
        for line in errors), errors


def test_solve_does_what_pysph_solve_does():
    """GeoApplication.solve repeats PySPH's Application.solve with the
    solver's progress bar off; if PySPH's changes what it does, this fails
    (and geosph's must follow)."""
    import inspect
    from pysph.solver.application import Application
    from geosph.run.app import GeoApplication
    theirs = inspect.getsource(Application.solve)
    ours = inspect.getsource(GeoApplication.solve)
    calls = ("self.solver.solve(", '"Run took: %.5f secs"', "self._write_info(",
             "self.info_filename, completed=True, cpu_time=",
             "self._stop_interfaces()", "self._write_profile_info()")
    for c in calls:
        assert c in theirs, c
        assert c in ours, c
    import re
    # nothing else: the solver, its quiet option (geosph's bar is off
    # regardless), the message, the info file and the two stops
    assert set(re.findall(r"self\.(\w+)", theirs)) == {
        "solver", "options", "_message", "_write_info", "info_filename",
        "_stop_interfaces", "_write_profile_info"}, theirs


def test_the_compile_count_hook_matches_compyle():
    """geosph counts compiles by wrapping compyle's ExtModule.build: the
    method still takes ``force`` and decides with ``should_recompile``."""
    import inspect
    from compyle.ext_module import ExtModule
    from geosph.run.compiles import watch_compiles
    watch_compiles()
    wrapped = ExtModule.build
    assert getattr(wrapped, "geosph_counts", False)
    original = inspect.getclosurevars(wrapped).nonlocals["build"]
    params = list(inspect.signature(original).parameters)
    assert params[:2] == ["self", "force"], params
    assert "should_recompile" in inspect.getsource(original)
    assert callable(ExtModule.should_recompile)


@pytest.mark.parametrize("scene", ["geostatic_column", "retaining_wall",
                                   "fault_propagation", "slope_self_weight",
                                   "oscillating_plate"])
def test_help_shows_the_scene_and_its_material_first(scene):
    """Every scene's --help: its own options first, then the same six
    material options, the numerics and how to run it; PySPH's options
    geosph refuses are left out; one default style."""
    r = geosph("run", scene, "-h")
    assert r.returncode == 0, r.stderr
    heads = [line for line in r.stdout.splitlines()
             if line.endswith(":") and not line.startswith(" ")]
    assert heads[:5] == ["%s options:" % scene, "material (Drucker-Prager):",
                         "numerics:", "running:", "PySPH options:"], heads
    material = r.stdout.split("material (Drucker-Prager):")[1].split(
        "numerics:")[0]
    for option in ("--E", "--nu", "--rho", "--phi", "--psi", "--cohesion"):
        assert "\n  %s X " % option in material, option
    for hidden in ("--kernel ", "--xml-rpc", "--post-process", "--fname",
                   "--adaptive-timestep", "Interfaces:"):
        assert hidden not in r.stdout, hidden
    assert "(default:" not in r.stdout


def test_a_refused_preset_run_prints_only_its_error(tmp_path):
    """With --fidelity the preset's choice is printed once every option
    is checked: a refused run prints its one line and nothing else."""
    r = geosph("run", "retaining_wall", "--fidelity", "fast",
               "--wall-velocity", "-1", "-d", str(tmp_path / "r"))
    assert r.returncode == 2
    assert r.stdout == ""
    assert r.stderr == ("geosph: error: --wall-velocity -1 is invalid; "
                        "valid: > 0 m/s\n")
    assert not (tmp_path / "r").exists()
