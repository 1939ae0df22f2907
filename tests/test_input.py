"""Bad input of every scene option: one line ``geosph: error: ...``, no
traceback, exit status 2, and nothing made (no particle file written).

Most cases run in-process (the scene's ``main`` exits before any particle
is made, so they cost milliseconds); two go through the real command line
to show the whole path prints one line."""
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
    (["--ke-ratio", "1.5"], "--ke-ratio 1.5 is invalid; valid: 0 < ke-ratio < 1"),
    (["--tf", "-1"], "--tf -1 is invalid; valid: > 0 s"),
    (["--pfreq", "0"], "--pfreq 0 is invalid; valid: >= 1"),
    (["--max-steps", "-3"], "--max-steps -3 is invalid; valid: >= 0"),
    (["--cfl", "0.9"], "--cfl 0.9 is invalid; valid: 0 < cfl <= "),
    (["--nu", "0.5"], "nu (Poisson's ratio) = 0.5 is invalid"),
    (["--phi", "0", "--psi", "0", "--cohesion", "0"], "phi = 0 and c = 0 leave the "
     "material no strength"),
    (["--omp-schedule", "dynamic,0"], "--omp-schedule dynamic,0 is invalid; "
     "valid: static, dynamic or guided"),
    (["--omp-schedule", "fastest"], "--omp-schedule fastest is invalid"),
    (["--mpi-wait", "spin"], "argument --mpi-wait: invalid choice: 'spin' "
     "(choose from 'sleep', 'poll')"),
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
    (["--init-from", "somewhere", "--k0-start"],
     "--init-from and --k0-start exclude each other"),
    (["--tf", "2"], "--tf conflicts with --wall-displacement"),
    (["--pfreq", "5", "--outputs", "10"], "--pfreq and --outputs both set"),
    (["--mode", "passive", "--length", "1", "--wall-displacement", "0.6"],
     "pushes the wall more than half the backfill length"),
    (["--ke-ratio", "0"], "--ke-ratio 0 is invalid"),
]


@pytest.mark.parametrize("args,needle", WALL)
def test_retaining_wall_bad_input(tmp_path, capsys, args, needle):
    """All options are checked before the settling stage starts."""
    out = str(tmp_path / "out")
    code, err = run_scene("retaining_wall", ["-d", out] + args, capsys)
    assert_one_line(code, err, needle, out)
    assert not os.path.isdir(os.path.join(out, "geostatic"))


def test_output_folder_that_cannot_be_written(tmp_path, capsys):
    blocker = tmp_path / "a_file"
    blocker.write_text("x")
    for target, needle in ((blocker, "is a file, not a folder"),
                           (blocker / "sub", "cannot be written")):
        code, err = run_scene("geostatic_column", ["-d", str(target)], capsys)
        assert_one_line(code, err, needle, str(tmp_path / "none"))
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
