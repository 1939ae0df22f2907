"""Bad input of every scene option: one line ``geosph: error: ...``, no
traceback, exit status 2, and nothing made (no particle file written).

Most cases run in-process (the scene's ``main`` exits before any particle
is made, so they cost milliseconds); two go through the real command line
to show the whole path prints one line."""
import json
import os
import subprocess
import sys

import pytest

from geosph.cli import _load, applications_dir


def run_scene(name, argv, capsys):
    mod = _load(os.path.join(applications_dir(), name + ".py"))
    with pytest.raises(SystemExit) as e:
        mod.main(argv)
    err = capsys.readouterr().err
    return e.value.code, err


def assert_one_line(code, err, needle, out):
    assert code == 2, err
    lines = [l for l in err.splitlines() if l.startswith("geosph: error")]
    assert len(lines) == 1, err
    assert needle in lines[0], err
    assert "Traceback" not in err
    assert not os.path.isdir(out) or not [
        f for f in os.listdir(out) if f.endswith((".hdf5", ".npz"))]


COLUMN = [
    (["--no-such-option", "1"], "unrecognized arguments: --no-such-option"),
    (["--dx", "abc"], "argument --dx: invalid float value: 'abc'"),
    (["--width", "0"], "--width 0 is invalid; valid: > 0 m"),
    (["--height", "-5"], "--height -5 is invalid; valid: > 0 m"),
    (["--dx", "0"], "--dx 0 is invalid; valid: > 0 m"),
    # 1 m / 0.3 m = 3 particles, fewer than MIN_ACROSS = 4
    (["--dx", "0.3"], "--width = 1 m holds only 3 particles at dx = 0.3 m; "
     "at least 4 are needed across a layer (use dx <= 0.25 m)"),
    (["--height", "0.3"], "--height = 0.3 m holds only 3 particles"),
    # a dx that does not divide the column: 1 m / 0.15 m = 6.67 particles
    (["--dx", "0.15"], "--width = 1 m is not a whole number of particles at "
     "dx = 0.15 m (6.667); the layer would be 1.05 m: give --width 1.05 (7 "
     "particles) or a --dx that divides 1 m"),
    # the oedometer check needs 7 rows
    (["--height", "0.6"], "--height = 0.6 m holds only 6 particles at dx = "
     "0.1 m; at least 7 are needed across a layer (use dx <= 0.0857143 m)"),
    (["--ke-ratio", "1.5"], "--ke-ratio 1.5 is invalid; valid: 0 < ke-ratio < 1"),
    (["--tf", "-1"], "--tf -1 is invalid; valid: > 0 s"),
    (["--pfreq", "0"], "--pfreq 0 is invalid; valid: >= 1"),
    (["--max-steps", "-3"], "--max-steps -3 is invalid; valid: >= 1"),
    (["--max-steps", "0"], "--max-steps 0 is invalid; valid: >= 1"),
    (["--cfl", "0.9"], "--cfl 0.9 is invalid; valid: 0 < cfl <= "),
    (["--artificial-stress", "-0.1"], "--artificial-stress -0.1 is invalid; "
     "valid: 0 <= EPS <= 2 (0: none)"),
    (["--hourglass", "3"], "--hourglass 3 is invalid; valid: 0 <= XI <= 2"),
    (["--nu", "0.5"], "--nu = 0.5 is invalid"),
    (["--phi", "0", "--psi", "0", "--cohesion", "0"], "--phi 0 and --cohesion "
     "0 leave the material no strength"),
    (["--omp-schedule", "dynamic,0"], "--omp-schedule dynamic,0 is invalid; "
     "valid: static, dynamic or guided"),
    (["--omp-schedule", "fastest"], "--omp-schedule fastest is invalid"),
    (["--mpi-wait", "spin"], "argument --mpi-wait: invalid choice: 'spin' "
     "(choose from 'sleep', 'poll')"),
    # PySPH options a scene cannot honour: its analysis reads its files by
    # the scene's name; the stratified searches crashed (segfault) with
    # the neighbour skin; gpu_octree without a GPU backend was a traceback
    (["-o", "mine"], "-o/--fname mine is not supported: this scene names "
     "its output files geostatic_column_<step>"),
    (["--nnps", "strat_hash"], "--nnps strat_hash is not supported"),
    (["--nnps", "gpu_octree"], "--nnps gpu_octree runs on a GPU backend "
     "only (with --opencl or --cuda); valid on the CPU: ll, box"),
    (["--post-process", "x"], "--post-process is not supported by geosph "
     "scenes; 'geosph analyse NAME DIR'"),
    (["--n-damp", "-1"], "--n-damp -1 is invalid; valid: >= 0"),
    (["--logfile", "/nonexistent/x.log"], "--logfile /nonexistent/x.log: "
     "folder /nonexistent does not exist"),
    (["--disable-output"], "this scene reads its output files for its "
     "results; use --pfreq to write fewer"),
]


@pytest.mark.parametrize("args,needle", COLUMN)
def test_column_bad_input(tmp_path, capsys, args, needle):
    out = str(tmp_path / "out")
    code, err = run_scene("geostatic_column", ["-d", out] + args, capsys)
    assert_one_line(code, err, needle, out)


WALL = [
    (["--wall-displacement", "-0.1"],
     "--wall-displacement -0.1 is invalid; valid: > 0 m"),
    (["--wall-displacement", "0"], "--wall-displacement 0 is invalid"),
    (["--wall-velocity", "0"], "--wall-velocity 0 is invalid; valid: > 0 m/s"),
    # Table 1: c = sqrt(E/rho) = 114 m/s, 0.1 c = 11.4 m/s
    (["--wall-velocity", "50"], "--wall-velocity 50 m/s is above 0.1 x the "
     "sound speed 114 m/s"),
    (["--wall-friction", "sticky"], "--wall-friction 'sticky' is invalid"),
    (["--wall-friction", "95"], "--wall-friction: wall friction angle "
     "delta = 95 is invalid"),
    (["--mode", "sideways"], "argument --mode: invalid choice: 'sideways'"),
    (["--outputs", "1"], "--outputs 1 is invalid; valid: >= 2"),
    (["--length", "-10"], "--length -10 is invalid; valid: > 0 m"),
    (["--height", "0.3"], "--height = 0.3 m holds only 3 particles"),
    (["--dx", "1.2"], "--length = 10 m holds only 8 particles"),
    (["--dx", "0.3"], "--length = 10 m is not a whole number of particles "
     "at dx = 0.3 m (33.33); the layer would be 9.9 m: give --length 9.9"),
    (["--init-from", "somewhere", "--k0-start"],
     "--init-from and --k0-start exclude each other"),
    # Table 1 (phi 23.1, c 0): inside the cone for 0.5403 <= K0 <= 2.187
    (["--k0-start", "--k0", "0.5"], "--k0: K0 = 0.5 puts the soil outside "
     "its yield cone at 5 m depth (phi = 23.1 deg, c = 0 Pa); valid there: "
     "0.5403 <= K0 <= 2.187, or '--k0 material' (the material's own "
     "at-rest ratio, 0.5403 there)"),
    (["--k0-start", "--k0", "3"], "valid there: 0.5403 <= K0 <= 2.187"),
    (["--k0-start", "--k0", "elastic"], "--k0 'elastic' is invalid; valid: "
     "jaky, material or a ratio sigma_h/sigma_v > 0"),
    (["--k0-start", "--k0", "-1"], "--k0 '-1' is invalid"),
    (["--k0", "material"], "--k0 material sets the K0 start's ratio and "
     "needs --k0-start"),
    (["--tf", "2"], "--tf conflicts with --wall-displacement"),
    (["--pfreq", "5", "--outputs", "10"], "--pfreq and --outputs both set"),
    (["--mode", "passive", "--length", "1", "--wall-displacement", "0.6"],
     "pushes the wall more than half the backfill length"),
    (["--ke-ratio", "0"], "--ke-ratio 0 is invalid"),
    # PySPH options geosph does not support, or that would lose results
    (["--kernel", "Gaussian"], "--kernel Gaussian is not supported"),
    (["--adaptive-timestep"], "--adaptive-timestep is not supported"),
    (["--rescale-dt", "0"], "--rescale-dt 0 is invalid; valid: > 0"),
    (["--rescale-dt", "2"], "--rescale-dt 2 makes the restart's time step "
     "larger"),
    (["--disable-output"], "--disable-output: this scene reads its output "
     "files for its results; use --pfreq or --outputs to write fewer"),
    (["-o", "mine"], "-o/--fname mine is not supported: this scene names "
     "its output files retaining_wall_<step>"),
    (["--restart-file", "x.hdf5"], "--restart-file: this scene runs in two "
     "stages; continue a run with --resume DIR"),
    (["--progress-every", "-1"], "--progress-every -1 is invalid"),
    # options are matched in full (an abbreviation would slip past
    # --fidelity's reading of argv)
    (["--wall-vel", "0.1"], "unrecognized arguments: --wall-vel"),
]

FAULT = [
    (["--tf", "10"], "--tf conflicts with --slip and --slip-velocity"),
    (["--cohesion", "-5"], "--cohesion = -5 is invalid; valid range: c >= 0 "
     "Pa"),
    # the old spellings name the new options
    (["--cohesion-kpa", "100"], "--cohesion-kpa is no longer an option; "
     "give --cohesion in Pa (e.g. --cohesion 100e3 for 100 kPa)"),
    (["--dilation", "5"], "--dilation is no longer an option; give the "
     "dilation angle as --psi [deg]"),
    (["--psi", "40"], "--psi 40 exceeds --phi 30: the dilation angle is at "
     "most the friction angle; give --psi <= 30"),
    (["--disable-output"], "use --pfreq or --output-every to write fewer"),
    # Table 2 (phi 30) with 100 kPa cohesion: the range is narrowest at
    # the base, 40 m down (706 kPa): there 0.3 lies outside, the elastic
    # nu/(1-nu) = 0.4286 inside (so it is the material's own ratio)
    (["--k0-start", "--k0", "0.3", "--cohesion", "100e3"], "--k0: K0 = 0.3 "
     "puts the soil outside its yield cone at 40 m depth (phi = 30 deg, c "
     "= 100000 Pa); valid there: 0.3336 <= K0 <= 3.327, or '--k0 "
     "material' (the material's own at-rest ratio, 0.4286 there)"),
    # the 40 m layer, the tip at 75 m: 50 m of slip at 60 deg drops the
    # hanging wall 43 m, deeper than the layer; at 10 deg 80 m moves it
    # 79 m, more than 80 % of its width (extension as contraction)
    (["--regime", "extension", "--dip", "60", "--slip", "50"], "--slip 50 "
     "m drops the hanging wall 43.3 m, more than the layer height 40.0 m; "
     "use --slip <= 46.2"),
    (["--regime", "extension", "--dip", "10", "--slip", "80"], "--slip 80 m "
     "moves the hanging wall 78.8 m away from the foot wall, more than 80 % "
     "of its 75.0 m; use --slip <= 60.9"),
    (["--slip", "80"], "--slip 80 m moves the hanging wall 69.3 m towards "
     "the foot wall side, more than 80 % of its 75.0 m; use --slip <= 69.3"),
]


@pytest.mark.parametrize("scene,args,needle",
                         [("retaining_wall", a, n) for a, n in WALL] +
                         [("fault_propagation", a, n) for a, n in FAULT])
def test_two_stage_scene_bad_input(tmp_path, capsys, scene, args, needle):
    """All options are checked before the settling stage starts."""
    out = str(tmp_path / "out")
    code, err = run_scene(scene, ["-d", out] + args, capsys)
    assert_one_line(code, err, needle, out)
    assert not os.path.isdir(os.path.join(out, "geostatic"))


def test_output_folder_that_cannot_be_written(tmp_path, capsys):
    blocker = tmp_path / "a_file"
    blocker.write_text("x")
    for target, needle in ((blocker, "is a file, not a folder"),
                           (blocker / "sub", "cannot be written")):
        code, err = run_scene("geostatic_column", ["-d", str(target)], capsys)
        assert_one_line(code, err, needle, str(target))
        assert not (blocker / "sub").exists()
        assert "choose another with -d DIR" in err or "is a file" in err


@pytest.mark.parametrize("args,needle", [
    (["--no-such-option"], "unrecognized arguments: --no-such-option"),
    (["--width", "-1"], "--width -1 is invalid"),
])
def test_command_line_prints_one_line(tmp_path, args, needle):
    r = subprocess.run([sys.executable, "-m", "geosph.cli", "run",
                        "geostatic_column", "-d", str(tmp_path)] + args,
                       capture_output=True, text=True, timeout=120)
    assert r.returncode == 2
    assert r.stderr.strip().splitlines() == [r.stderr.strip()]
    assert r.stderr.startswith("geosph: error: ") and needle in r.stderr
    assert not os.listdir(tmp_path)


def _has_module(name):
    import importlib.util
    return importlib.util.find_spec(name) is not None


@pytest.mark.parametrize("flag,env,needle", [
    # no pycuda on this machine: the package is named
    ("--cuda", {}, "--cuda needs pycuda"),
    # an ICD loader that finds no driver: the missing device is named
    ("--opencl", {"OCL_ICD_VENDORS": "/nonexistent"},
     "--opencl: no OpenCL device"),
])
def test_gpu_backend_without_device(tmp_path, flag, env, needle):
    """``--cuda`` / ``--opencl`` where the package or the device is missing
    stops with one line before anything is made (PySPH would stop with a
    traceback from inside its set-up)."""
    if flag == "--cuda" and _has_module("pycuda"):
        pytest.skip("pycuda is installed here")
    if flag == "--opencl" and not _has_module("pyopencl"):
        pytest.skip("pyopencl is not installed here")
    r = subprocess.run([sys.executable, "-m", "geosph.cli", "run",
                        "geostatic_column", "-d", str(tmp_path), flag],
                       capture_output=True, text=True, timeout=120,
                       env=dict(os.environ, **env))
    assert r.returncode == 2, r.stderr[-2000:]
    assert r.stderr.strip().splitlines() == [r.stderr.strip()], r.stderr
    assert r.stderr.startswith("geosph: error: ") and needle in r.stderr
    assert not os.listdir(tmp_path)


def test_gpu_runs_in_double_precision():
    """``--opencl`` without ``--use-double`` still runs in double precision
    (in single precision a step's movement at the paper's wall speed, about
    1e-6 m, is the round-off of a position near 10 m)."""
    from compyle.config import get_config
    mod = _load(os.path.join(applications_dir(), "geostatic_column.py"))
    cfg = get_config()
    old = cfg.use_double
    try:
        cfg.use_double = False
        app = mod.GeostaticColumn()
        app.check_options([])
        app._configure_global_config()   # what PySPH's setup does
        assert cfg.use_double is True
    finally:
        cfg.use_double = old


def test_openmp_schedule_default_is_static():
    """geosph's OpenMP loops give each thread one contiguous block
    (benchmarks/README.md, section 3: with 2 threads 6-16 % a step faster
    at 5k particles and 4-22 % at 20k than PySPH's dynamic chunks); a
    given ``--omp-schedule`` still wins."""
    from compyle.config import get_config
    mod = _load(os.path.join(applications_dir(), "geostatic_column.py"))
    cfg = get_config()
    old = cfg.omp_schedule
    try:
        cases = (([], ("static", None)),
                 (["--omp-schedule", "dynamic,64"], ("dynamic", 64)))
        for argv, want in cases:
            app = mod.GeostaticColumn()
            app.check_options(argv)
            app._configure_global_config()   # what PySPH's setup does
            assert cfg.omp_schedule == want
    finally:
        cfg.omp_schedule = old


# -- output folders, saved states and resumed runs --------------------------
def fake_output(path):
    """A file named like an output file (its content is not one)."""
    os.makedirs(os.path.dirname(path), exist_ok=True)
    with open(path, "w") as f:
        f.write("not an output file")


def test_folder_of_an_earlier_run_is_refused(tmp_path, capsys):
    """A run into a folder that holds another run's output files would mix
    them into its analysis: refused, the files untouched; for a two-stage
    scene the hint names the top folder."""
    out = tmp_path / "col"
    old = out / "geostatic_column_00100.hdf5"
    fake_output(str(old))
    code, err = run_scene("geostatic_column", ["-d", str(out)], capsys)
    assert_one_line(code, err, "already holds 1 output files of an earlier "
                    "run", str(tmp_path / "none"))   # out: checked below
    assert "--resume %s" % out in err and "--overwrite" in err
    assert os.listdir(out) == [old.name]        # untouched, nothing added
    rw = tmp_path / "rw"
    fake_output(str(rw / "geostatic" / "geostatic_00040.hdf5"))
    code, err = run_scene("retaining_wall", ["-d", str(rw)], capsys)
    assert code == 2 and "already holds 1 output files" in err
    assert "--resume %s " % rw in err


def test_overwrite_removes_only_the_earlier_runs_files(tmp_path):
    from geosph.run.validate import fresh_output_dir
    d = tmp_path / "d"
    for n in ("scene_00000.hdf5", "scene_00010.hdf5", "summary.json",
              "params.json", "settled_state.hdf5", "settled_state.json",
              "notes.txt", "other_00010.hdf5"):
        fake_output(str(d / n))
    fresh_output_dir(str(d), "scene", overwrite=True, remove=False)
    assert len(os.listdir(d)) == 8          # a check that removes nothing
    fresh_output_dir(str(d), "scene", overwrite=True,
                     keep=[str(d / "settled_state.hdf5")])
    assert sorted(os.listdir(d)) == ["notes.txt", "other_00010.hdf5",
                                     "settled_state.hdf5",
                                     "settled_state.json"]
    fresh_output_dir(str(d), "scene")        # nothing left to refuse


def test_resume_of_a_two_stage_run_with_nothing_there(tmp_path, capsys):
    code, err = run_scene("retaining_wall", ["--resume", str(tmp_path)],
                          capsys)
    assert code == 2 and "no output of a retaining_wall run there" in err
    assert not os.listdir(tmp_path)


def test_resume_of_another_scenes_run(tmp_path, capsys):
    fake_output(str(tmp_path / "fault_propagation_00100.hdf5"))
    (tmp_path / "fault_propagation.info").write_text("{}")
    fake_output(str(tmp_path / "geostatic" / "geostatic_00040.hdf5"))
    code, err = run_scene("retaining_wall", ["--resume", str(tmp_path)],
                          capsys)
    assert code == 2 and err.rstrip().endswith(
        "this folder holds a run of fault_propagation, not of "
        "retaining_wall"), err


@pytest.mark.parametrize("what", ["missing", "file"])
def test_resume_of_no_folder_is_one_line(tmp_path, capsys, what):
    target = tmp_path / "run"
    if what == "file":
        target.write_text("not a run")
    for scene in ("retaining_wall", "fault_propagation"):
        code, err = run_scene(scene, ["--resume", str(target)], capsys)
        assert code == 2 and "Traceback" not in err
        assert err.rstrip().endswith(
            "--resume %s: %s (give the folder of the run to continue)"
            % (target, {"missing": "no such folder",
                        "file": "a file, not a folder"}[what])), err
    assert os.path.exists(target) == (what == "file")


@pytest.mark.parametrize("scene, args", [
    ("retaining_wall", ["--dx", "0.25"]),
    ("geostatic_column", []),
])
def test_a_run_into_another_scenes_folder_is_refused(tmp_path, capsys,
                                                     scene, args):
    """A folder holding another scene's run (its NAME.info): a new run
    there would replace that run's summary.json and params.json, with
    --overwrite too; refused before anything is written (a two-stage
    scene's settling included)."""
    other = ("fault_propagation" if scene == "retaining_wall"
             else "slope_self_weight")
    fake_output(str(tmp_path / ("%s_00100.hdf5" % other)))
    (tmp_path / ("%s.info" % other)).write_text("{}")
    (tmp_path / "summary.json").write_text('{"scene": "%s"}' % other)
    before = sorted(os.listdir(tmp_path))
    for extra in ([], ["--overwrite"]):
        code, err = run_scene(scene, args + ["-d", str(tmp_path)] + extra,
                              capsys)
        assert code == 2, err
        assert ("output folder %s holds a run of %s (%s.info)"
                % (tmp_path, other, other)) in err, err
    assert sorted(os.listdir(tmp_path)) == before
    assert json.loads((tmp_path / "summary.json").read_text()) == {
        "scene": other}


def test_resume_with_other_settings_is_refused(tmp_path, capsys):
    """Resuming continues the same run: other settings are refused with the
    differences and the original options named; with the same settings
    the run goes on to read its last file (here not a real one: a clear
    error too)."""
    mod = _load(os.path.join(applications_dir(), "retaining_wall.py"))
    first = ["--k0-start", "--wall-velocity", "0.05", "--dx", "0.25"]
    app = mod.RetainingWall("load", fname="retaining_wall")
    app.check_options(first + ["-d", str(tmp_path / "first")])
    out = tmp_path / "run"
    fake_output(str(out / "retaining_wall_00200.hdf5"))
    import json
    with open(out / "params.json", "w") as f:
        json.dump(app.folder.params_json(), f)
    code, err = run_scene("retaining_wall", ["--resume", str(out),
                                             "--k0-start", "--dx", "0.25"],
                          capsys)
    assert code == 2, err
    assert "wall_velocity 0.05 then, 0.01 now" in err
    assert "give that run's options: " + " ".join(first) in err
    code, err = run_scene("retaining_wall", ["--resume", str(out)] + first,
                          capsys)
    assert_one_line(code, err, "--resume %s cannot be read"
                    % (out / "retaining_wall_00200.hdf5"), str(tmp_path / "x"))
    # nothing written beside the run's own files
    assert sorted(os.listdir(out)) == ["params.json",
                                       "retaining_wall_00200.hdf5"]
    # another K0 is another run; a K0 start recorded before the --k0
    # option existed has no k0: it started from Jaky's
    code, err = run_scene("retaining_wall", ["--resume", str(out), "--k0",
                                             "jaky"] + first, capsys)
    assert code == 2 and 'k0 "material" then, "jaky" now' in err, err
    old = dict(app.folder.params_json())
    del old["k0"]
    with open(out / "params.json", "w") as f:
        json.dump(old, f)
    code, err = run_scene("retaining_wall", ["--resume", str(out)] + first,
                          capsys)
    assert code == 2 and 'k0 "jaky" then, "material" now' in err, err
    # a run made with --fidelity recorded the preset's options written
    # out: the options to give are those, without --fidelity (the preset
    # may have changed since)
    old["command"] = ["--fidelity", "balanced"] + first
    with open(out / "params.json", "w") as f:
        json.dump(old, f)
    code, err = run_scene("retaining_wall", ["--resume", str(out)] + first,
                          capsys)
    assert code == 2 and err.rstrip().endswith(
        "give that run's options: " + " ".join(first)), err
    # ... and giving them is accepted: the preset's name is not a setting
    # (the run goes on to read its last file)
    old.update(fidelity="balanced", k0="material")
    with open(out / "params.json", "w") as f:
        json.dump(old, f)
    code, err = run_scene("retaining_wall", ["--resume", str(out)] + first,
                          capsys)
    assert "cannot be read" in err and "then," not in err, err
    # the state folder as recorded (absolute), not as typed where the run
    # was started; no --max-steps, which would stop the resumed run where
    # the first one stopped
    old["command"] = ["--init-from", "rel/geostatic", "--max-steps", "500",
                      "--dx", "0.25"]
    old["init_from"] = "/runs/rw/geostatic/settled_state.hdf5"
    with open(out / "params.json", "w") as f:
        json.dump(old, f)
    code, err = run_scene("retaining_wall", ["--resume", str(out), "--dx",
                                             "0.2"], capsys)
    assert code == 2 and err.rstrip().endswith(
        "give that run's options: --init-from "
        "/runs/rw/geostatic/settled_state.hdf5 --dx 0.25"), err


def _state_file(path, settled=True, meta=True):
    """A real PySPH file (a few particles) as a saved state."""
    import json
    from pysph.base.utils import get_particle_array
    from pysph.solver.utils import dump
    pa = get_particle_array(name="soil", x=[0.0, 1.0], y=[0.0, 0.0])
    dump(path, [pa], dict(t=0.0, dt=1e-4, count=0))
    if meta:
        with open(os.path.splitext(path)[0] + ".json", "w") as f:
            json.dump(dict(scene="retaining_wall", settling=dict(
                settled=settled, ke_ratio=1e-5, ke_peak=2.0,
                ke_final=0.5)), f)


@pytest.mark.parametrize("case,needle", [
    ("text", "is not a PySPH output file (.hdf5 or .npz)"),
    ("cut", "cannot be read"),
    ("no_meta", "has no metadata beside it"),
    ("unsettled", "did not settle: the kinetic energy fell to 0.25 of its "
     "peak, not below --ke-ratio 1e-05"),
])
def test_bad_saved_state_is_refused(tmp_path, capsys, case, needle):
    path = str(tmp_path / "state" / "settled_state.hdf5")
    os.makedirs(os.path.dirname(path))
    if case == "text":
        path = path.replace(".hdf5", ".txt")
        fake_output(path)
    elif case == "cut":
        _state_file(path)
        with open(path, "r+b") as f:
            f.truncate(200)
    else:
        _state_file(path, settled=case != "unsettled",
                    meta=case != "no_meta")
    out = str(tmp_path / "out")
    code, err = run_scene("retaining_wall", ["--init-from", path, "-d", out,
                                             "--dx", "0.25"], capsys)
    assert_one_line(code, err, needle, out)


def test_saved_state_meets_this_loading(tmp_path):
    """A saved state is loaded with this loading's wall contact (not the
    settling's), and refused when its base is too short for this
    loading's wall travel."""
    import numpy as np
    mod = _load(os.path.join(applications_dir(), "retaining_wall.py"))
    from geosph.analysis import retaining_wall as rw
    app = mod.RetainingWall("load", state="settled", fname="retaining_wall")
    app.check_options(["--dx", "0.25", "--wall-friction", "20",
                       "--init-from", "settled", "-d", str(tmp_path)])
    soil, wall = app.geometry()          # settled with a rough wall
    mobile = wall.part == rw.MOBILE
    wall.mu[:] = -1.0
    app.load_saved_state = lambda: {"soil": soil, "wall": wall}
    soil2, wall2 = app.create_particles()
    assert np.allclose(wall2.mu[mobile], np.tan(np.radians(20.0)))
    assert np.all(wall2.mu[~mobile] == -1.0) and np.all(wall2.slid == 0)
    assert np.all(wall2.uw[mobile] == -0.01)
    # settled for 0.16 m of travel; a loading of 1 m needs more base
    app.options.wall_displacement = 1.0
    with pytest.raises(mod.UserError, match="enough for about 0.25 m of "
                       "active wall movement; --wall-displacement 1 needs"):
        app.create_particles()


def test_outputs_that_would_fill_the_disk_are_refused(tmp_path, capsys):
    """--pfreq 1 over a run of 2**31 steps would write some hundred
    terabytes: refused before the first output file, naming the
    option."""
    out = str(tmp_path / "out")
    code, err = run_scene("geostatic_column", ["-d", out, "--pfreq", "1",
                                               "--tf", "1e7"], capsys)
    assert_one_line(code, err, "this run would write about 2147483", out)
    assert "write fewer (--pfreq) or give another -d DIR" in err


def test_two_stage_outputs_are_checked_before_the_settling(tmp_path,
                                                           capsys):
    """A loading that would fill the disk is refused before the settling
    stage starts (nothing of either stage made), naming --pfreq (which
    overrides the scene's own --outputs)."""
    out = str(tmp_path / "rw")
    code, err = run_scene("retaining_wall", ["-d", out, "--dx", "0.25",
                                             "--pfreq", "1",
                                             "--wall-velocity", "1e-6"],
                          capsys)
    assert_one_line(code, err, "this run would write about", out)
    assert "write fewer (--pfreq)" in err
    assert not os.path.exists(os.path.join(out, "geostatic"))


@pytest.mark.parametrize("scene", ["retaining_wall", "fault_propagation"])
def test_a_two_stage_run_refused_for_its_state_leaves_no_folder(
        tmp_path, capsys, scene):
    """--init-from a state that is not there: refused, and the output
    folder the check made is gone again (it was left empty)."""
    out = tmp_path / "out"
    code, err = run_scene(scene, ["-d", str(out), "--init-from",
                                  str(tmp_path / "none")], capsys)
    assert_one_line(code, err, "no geostatic state at", str(out))
    assert not out.exists(), os.listdir(out)


@pytest.mark.parametrize("scene", ["geostatic_column", "retaining_wall"])
def test_a_run_refused_after_set_up_leaves_the_folder_as_it_was(
        tmp_path, capsys, scene):
    """Refused once PySPH's set-up has run (here: its outputs would not
    fit), a run removes the log, info and viewer files set-up wrote, and
    the folder if it made it; a folder that was there keeps what it held."""
    args = ["--pfreq", "1", "--tf", "1e7"] if scene == "geostatic_column" \
        else ["--dx", "0.25", "--pfreq", "1", "--wall-velocity", "1e-6"]
    new = tmp_path / "new"
    code, err = run_scene(scene, ["-d", str(new)] + args, capsys)
    assert code == 2 and "this run would write about" in err, err
    assert not new.exists(), os.listdir(new)
    there = tmp_path / "there"
    there.mkdir()
    (there / "notes.txt").write_text("mine")
    (there / (scene + ".log")).write_text("an earlier log")
    code, err = run_scene(scene, ["-d", str(there)] + args, capsys)
    assert code == 2 and "this run would write about" in err, err
    assert sorted(os.listdir(there)) == sorted(["notes.txt", scene + ".log"])
    # a --logfile in another folder is the user's: a refused run leaves it
    own = tmp_path / "logs" / "mine.log"
    own.parent.mkdir()
    own.write_text("earlier lines")
    code, err = run_scene(scene, ["-d", str(new), "--logfile", str(own)]
                          + args, capsys)
    assert code == 2 and own.exists() and not new.exists(), err


def test_overwrite_keeps_the_earlier_run_when_the_new_one_is_refused(
        tmp_path, capsys):
    """--overwrite removes the earlier run's files only once the new run
    is known to fit: refused for its outputs, the earlier run is kept."""
    out = tmp_path / "col"
    old = out / "geostatic_column_00100.hdf5"
    fake_output(str(old))
    code, err = run_scene("geostatic_column", ["-d", str(out), "--overwrite",
                                               "--pfreq", "1", "--tf", "1e7"],
                          capsys)
    assert code == 2 and "this run would write about" in err, err
    assert old.exists()


def test_planned_outputs_bound_the_files_written(tmp_path, capsys):
    """The number announced before the run is the most it writes: the
    files a short column run writes (every 7th step, its first and last)
    are that number or at most two fewer (the settling may stop early),
    and their size is the announced one within 20 %."""
    import re
    out = tmp_path / "out"
    mod = _load(os.path.join(applications_dir(), "geostatic_column.py"))
    mod.main(["-d", str(out), "--width", "0.5", "--height", "0.7",
              "--tf", "0.02", "--pfreq", "7"])
    said = capsys.readouterr().out
    m = re.search(r"output: at most (\d+) files of about ([\d.]+) kB", said)
    assert m, said
    files = sorted(f for f in os.listdir(out) if f.endswith(".hdf5") and
                   f.startswith("geostatic_column_"))
    n = int(m.group(1))
    assert n - 2 <= len(files) <= n, (n, files)
    size = os.path.getsize(out / files[-1]) / 1e3
    assert abs(size - float(m.group(2))) < 0.2 * size, (size, m.group(2))


def test_planned_outputs_count_only_the_times_max_steps_reaches(tmp_path,
                                                                capsys):
    """Output times beyond what --max-steps reaches are not counted: 5e6
    outputs on the fine schedule (3.8 TB, refused as a full run) with
    --max-steps 2 write the first file and the last."""
    out = tmp_path / "rw"
    r = subprocess.run(
        [sys.executable, "-m", "geosph.cli", "run", "retaining_wall", "--dx",
         "0.25", "--k0-start", "--fine-until", "0.1", "--outputs", "5000000",
         "--max-steps", "2", "-q", "-d", str(out)],
        capture_output=True, text=True, timeout=300,
        env=dict(os.environ, OMP_NUM_THREADS="1"))
    assert r.returncode == 0, r.stderr[-2000:]
    assert sorted(f for f in os.listdir(out) if f.endswith(".hdf5")) == [
        "retaining_wall_00000.hdf5", "retaining_wall_00002.hdf5"]
    code, err = run_scene("retaining_wall", [
        "--dx", "0.25", "--k0-start", "--fine-until", "0.1", "--outputs",
        "5000000", "-q", "-d", str(tmp_path / "full")], capsys)
    assert code == 2 and "this run would write about" in err, err


@pytest.mark.parametrize("scene", ["geostatic_column", "retaining_wall"])
def test_resume_into_another_folder_is_refused(tmp_path, capsys, scene):
    """--resume A -d B: A's files, settings and analysis are in A; a run
    continued into B would compare nothing and analyse half a run."""
    a, b = str(tmp_path / "a"), str(tmp_path / "b")
    os.makedirs(a)
    code, err = run_scene(scene, ["--resume", a, "-d", b], capsys)
    assert_one_line(code, err, "--resume %s continues the run in that "
                    "folder and writes into it; -d %s names another one"
                    % (a, b), b)
    assert not os.path.exists(b) and os.listdir(a) == []
    # the same folder by another name is not another folder
    link = str(tmp_path / "link")
    os.symlink(a, link)
    code, err = run_scene(scene, ["--resume", link, "-d", a], capsys)
    assert code == 2 and "names another one" not in err, err


@pytest.mark.parametrize("scene", ["geostatic_column", "retaining_wall"])
def test_resume_with_the_default_folder_named_is_refused(
        tmp_path, capsys, monkeypatch, scene):
    """-d given as the scene's default folder is still another folder than
    --resume's: it is refused as any other, not taken for "no -d"."""
    monkeypatch.chdir(tmp_path)
    a = str(tmp_path / "a")
    os.makedirs(a)
    default = scene + "_output"
    code, err = run_scene(scene, ["--resume", a, "-d", default], capsys)
    assert_one_line(code, err, "--resume %s continues the run in that "
                    "folder and writes into it; -d %s names another one"
                    % (a, tmp_path / default), default)
    assert not os.path.exists(default) and os.listdir(a) == []


@pytest.mark.parametrize("args,needle", [
    # phi 40: Jaky's 1 - sin(40) = 0.357 lies below the cone's 0.3845 (a
    # start beyond yield, not at rest): refused with what would do (the
    # default, the material's own K0, is there the elastic nu/(1-nu) =
    # 0.4286, which lies inside this wider cone)
    (["--phi", "40", "--k0", "jaky"], "--k0: K0 = Jaky's 1 - sin(phi) = "
     "0.3572 puts the soil outside its yield cone at 2 m depth (phi = 40 "
     "deg, c = 0 Pa); valid there: 0.3845 <= K0 <= 4.432, or '--k0 "
     "material' (the material's own at-rest ratio, 0.4286 there)"),
    (["--k0", "2.5"], "valid there: 0.5811 <= K0 <= 1.949"),
    (["--k0", "none"], "--k0 'none' is invalid"),
])
def test_slope_bad_start(tmp_path, capsys, args, needle):
    out = str(tmp_path / "out")
    code, err = run_scene("slope_self_weight", ["-d", out] + args, capsys)
    assert_one_line(code, err, needle, out)


def test_headlines_say_what_a_run_found():
    """The one line a run ends with: a band not yet formed or a surface
    not yet reached is said in words, not printed as ``None``."""
    from geosph.analysis import fault as fp, retaining_wall as rw
    ref = dict(arthur_angle=53.43)
    m = dict(band_angle_surface_deg=None, band_traced_fraction_final=0.125,
             Pn_final=5.27e5, final_wall_displacement=0.02)
    assert rw.headline(dict(metrics=m, references=ref)).startswith(
        "band angle at the surface: no band yet (its centres chain over "
        "12 % of the height)")
    m["band_angle_surface_deg"] = 52.634
    assert "52.6 deg (Arthur 53.43 deg); P_n final 5.27e+05 N/m at 0.020 m" \
        in rw.headline(dict(metrics=m, references=ref))
    rows = [dict(slip=0.1), dict(slip=0.3)]
    m = dict(d_cr=None, d_cr_over_H=None, theta_final_deg=None,
             band_final_slip=None)
    assert fp.headline(dict(metrics=m, per_output=rows)) == (
        "the band has not reached the surface by 0.30 m of slip "
        "(d_cr > 0.30 m)")
    m.update(d_cr=2.0, d_cr_over_H=0.05, theta_final_deg=31.46,
             band_final_slip=0.3)
    assert fp.headline(dict(metrics=m, per_output=rows)) == (
        "critical slip d_cr = 2.00 m (d_cr/H = 0.0500); surface band angle "
        "31.5 deg at 0.30 m")
