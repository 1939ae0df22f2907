"""Fidelity presets: the table follows the measured study, explicit
options win, and ``--fidelity`` reaches the run."""
import json
import os
import subprocess
import sys

import pytest

from geosph.run import fidelity
from geosph.core.errors import UserError

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def _study(scene):
    """The study a scene's presets name (``_source``); the fault scene's
    trade-off is the section ``tradeoff`` of the fault study's settings
    file."""
    with open(os.path.join(ROOT, fidelity.PRESETS[scene]["_source"])) as f:
        d = json.load(f)
    return d.get("tradeoff", d)


_CLASSES = {"retaining_wall": "RetainingWall",
            "fault_propagation": "FaultPropagation"}


def _chosen(scene, argv, out=None):
    """``(options, preset words)`` of ``geosph run SCENE argv``: the
    scene's parser, its preset as defaults; what was chosen is written to
    ``out``."""
    from geosph.run.scenes import applications_dir, load_scene
    mod = load_scene(os.path.join(applications_dir(), scene + ".py"))
    app = getattr(mod, _CLASSES[scene])("load", fname=scene)
    o = app.parse(argv)
    if out is not None:
        out.write(app.preset_text)
    return o, app.preset_args


def _history(script):
    """Every measurement of ``benchmarks/<script>.py``, oldest first."""
    with open(os.path.join(ROOT, "benchmarks", "results",
                           script + "_history.jsonl")) as f:
        return [json.loads(line)["figures"] for line in f if line.strip()]


def _case_of(entry):
    """The study's case name of a retaining-wall preset."""
    o = entry["options"]
    return "dx-%g_wall-velocity-%g_start-%s" % (
        o["--dx"], o["--wall-velocity"], entry["start"])


def test_retaining_wall_presets_follow_the_study():
    """Each preset is the case ``geosph study`` chose from the committed
    table of ``studies/retaining_wall_convergence.toml`` (``fast``: the
    cheapest case in particle-steps inside the tolerances, ``balanced``:
    inside half of them; ``paper``: the paper's setting), and its cost
    and errors are that table's."""
    d = _study("retaining_wall")
    t = fidelity.PRESETS["retaining_wall"]
    conv = d["convergence"]
    assert conv["reference"] == "dx-0.05_wall-velocity-0.01_start-settled"
    assert conv["cost"] == "particle_steps"
    assert conv["tolerance"] == {"metrics.band_angle_surface_deg": 0.019,
                                 "metrics.Pn_final": 0.03}
    assert {k: p["fraction"] for k, p in conv["presets"].items()} == {
        "fast": 1.0, "balanced": 0.5}
    for level in ("fast", "balanced"):
        assert conv["presets"][level]["case"] == _case_of(t[level]), level
    rows = {r["case"]: r for r in d["table"]}
    angle, pn = "metrics.band_angle_surface_deg", "metrics.Pn_final"
    paper = rows[_case_of(t["paper"])]
    for level in fidelity.LEVELS:
        e, r = t[level], rows[_case_of(t[level])]
        assert r["status"] == "completed"
        if e["start"] == "k0":
            assert r["k0-start"] is True and r["k0"] == e["k0"] == \
                e["options"]["--k0"]
        assert e["particle_steps"] == pytest.approx(r["particle_steps"],
                                                    rel=0.005), level
        assert e["wall_time_s"] == pytest.approx(r["wall_time_s"], abs=0.1)
        assert e["angle_error_deg"] == pytest.approx(
            abs(r[angle + "_error"]), abs=0.005), level
        assert e["Pn_error"] == pytest.approx(r[pn + "_rel_error"],
                                              abs=5e-5), level
        assert e["angle_error_paper_deg"] == pytest.approx(
            abs(r[angle] - paper[angle]), abs=0.005), level
        assert e["Pn_error_paper"] == pytest.approx(
            abs(r[pn] - paper[pn]) / paper[pn], abs=5e-5), level
    # the presets are ordered by cost
    assert (t["fast"]["particle_steps"] < t["balanced"]["particle_steps"] <
            t["paper"]["particle_steps"])


def test_retaining_wall_table_is_the_shipped_studys():
    """The committed table is the whole study the repository ships: every
    case of the study file, each completed, with nothing outside the
    repository named."""
    from geosph.study import spec
    d = _study("retaining_wall")
    assert d["study"] == "studies/retaining_wall_convergence.toml"
    assert d["complete"]
    s = spec.load(os.path.join(ROOT, d["study"]))
    assert [c["name"] for c in d["cases"]] == [c.name for c in s.cases]
    assert [r["case"] for r in d["table"]] == [c.name for c in s.cases]
    assert all(r["status"] == "completed" for r in d["table"])
    for c in d["cases"]:
        folder = c["command"][c["command"].index("-d") + 1]
        assert not os.path.isabs(folder), folder


def test_explicit_options_override_the_preset():
    """The preset's options are the defaults: what the command line gives
    wins, the rest is the preset's, and the words the preset added are
    what the run records beside the user's own."""
    o, added = _chosen("retaining_wall", ["--fidelity", "balanced",
                                          "--dx=0.2"])
    assert o.dx == 0.2 and "--dx" not in added
    assert o.wall_velocity == 0.03
    assert added[added.index("--wall-velocity") + 1] == "0.03"
    assert o.k0_start and o.k0 == "jaky" and "--k0-start" in added
    # a saved state replaces the preset's K0 start (they exclude each
    # other) and its K0 ratio with it
    o, added = _chosen("retaining_wall", ["--fidelity", "balanced",
                                          "--init-from", "s"])
    assert not o.k0_start and o.k0 is None and o.init_from == "s"
    assert "--k0-start" not in added and "--k0" not in added
    o, added = _chosen("retaining_wall", ["-q"])
    assert added == [] and o.fidelity is None and o.dx == 0.1


def test_init_from_is_named_only_where_the_timing_included_settling():
    """The fault presets were timed from a saved settled state: a run
    --init-from one is the set-up measured, with nothing to warn of; the
    retaining wall's were timed with their settling, so --init-from
    there is named."""
    import io
    for scene, level, named in (("fault_propagation", "fast", False),
                                ("retaining_wall", "fast", True),
                                ("retaining_wall", "paper", True)):
        out = io.StringIO()
        _chosen(scene, ["--fidelity", level, "--init-from", "s/geostatic"],
                out)
        said = out.getvalue()
        assert ("given explicitly, not from the preset: --init-from"
                in said) == named, (scene, level, said)


def test_another_k0_is_named_as_not_from_the_preset():
    """balanced's errors were measured from Jaky's K0, which the preset
    passes: a run given its own --k0 is told the quoted errors are not
    its own."""
    import io
    out = io.StringIO()
    o, added = _chosen("retaining_wall", ["--fidelity", "balanced",
                                          "--k0=material"], out)
    assert "given explicitly, not from the preset: --k0 material" in \
        out.getvalue()
    assert "--k0" not in added and o.k0 == "material"
    # the preset's own values, given explicitly, are not named
    for own in (["--k0", "jaky"], ["--k0=jaky", "--dx", "0.1", "--k0-start"]):
        out = io.StringIO()
        _chosen("retaining_wall", ["--fidelity", "balanced"] + own, out)
        assert "given explicitly" not in out.getvalue(), (own,
                                                          out.getvalue())


def test_unknown_level_or_scene_is_a_clear_error(capsys):
    with pytest.raises(SystemExit) as e:
        _chosen("retaining_wall", ["--fidelity", "best"])
    assert e.value.code == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "--fidelity" in err and \
        "'fast', 'balanced', 'paper'" in err, err
    with pytest.raises(UserError, match="valid: fast|balanced|paper"):
        fidelity.preset("retaining_wall", "best")
    with pytest.raises(UserError, match="no presets for scene"):
        fidelity.preset("no_such_scene", "fast")


def test_fidelity_reaches_the_run(tmp_path):
    """``--fidelity fast`` prints its choice and the run uses it (3 steps
    from a K0 start; the preset's own start is a settling stage)."""
    d = str(tmp_path / "rw")
    r = subprocess.run([sys.executable, "-m", "geosph.cli", "run",
                        "retaining_wall", "--fidelity", "fast", "--k0-start",
                        "--max-steps", "3", "-q", "-d", d],
                       capture_output=True, text=True, timeout=600,
                       cwd=ROOT, env=dict(os.environ, OMP_NUM_THREADS="1"))
    assert r.returncode == 0, r.stderr[-3000:]
    assert "fidelity fast: --dx 0.2 --wall-velocity 0.03" in r.stdout
    assert "given explicitly, not from the preset: --k0-start" in r.stdout
    with open(os.path.join(d, "params.json")) as f:
        p = json.load(f)
    assert (p["dx"], p["wall_velocity"], p["fidelity"], p["start"]) == (
        0.2, 0.03, "fast", "k0")


def test_retaining_wall_preset_times_are_the_time_to_result_runs():
    """The seconds a preset quotes are those benchmarks/time_to_result.py
    measured for its options and start, all from one of its measurements
    (the current one or an earlier line of its history; the study's own
    wall times were taken beside other runs on older code)."""
    t = fidelity.PRESETS["retaining_wall"]
    with open(os.path.join(ROOT, t["_time_source"])) as f:
        measured = [json.load(f)] + _history("time_to_result")

    def preset_runs(m):
        return {r["level"]: r for r in m["runs"]
                if r.get("asked", "preset") == "preset"}
    quoted = [preset_runs(m) for m in measured if all(
        level in preset_runs(m) and abs(
            t[level]["time_to_result_s"] -
            preset_runs(m)[level]["wall_time_s"]) < 0.1
        for level in fidelity.LEVELS)]
    assert quoted, "no time_to_result measurement has the presets' times"
    for level in fidelity.LEVELS:
        e = t[level]
        run = quoted[0][level]
        assert (run["dx"], run["wall_velocity"]) == (
            e["options"]["--dx"], e["options"]["--wall-velocity"])
        assert run["start"] == e["start"]
        assert run.get("k0") == e.get("k0")
        assert abs(e["time_to_result_s"] - run["wall_time_s"]) < 0.1
        # the same run as the study's (settling included)
        assert abs(run["particle_steps"] - e["particle_steps"]) < \
            0.005 * e["particle_steps"], level
        # what the seconds cover: a settled start's include the settling
        # (the benchmark timed one), a K0 start has none
        covers = (", settling included" if run.get("settling_wall_time_s")
                  else " (a K0 start: no settling)")
        assert (run.get("settling_wall_time_s") is None) == (
            e["start"] == "k0")
        assert "measured %.0f s wall time for the whole command%s (%s" % (
            e["time_to_result_s"], covers, t["_time_source"]) in \
            fidelity.describe("retaining_wall", level)


def test_fault_presets_follow_the_study(monkeypatch):
    """fast = the fastest setting inside the study's tolerance, balanced =
    the fastest at the reference's resolution inside it, paper = the
    reference (the paper's setting), each with its cost and errors."""
    d = _study("fault_propagation")
    t = fidelity.PRESETS["fault_propagation"]
    inside = [r for r in d["settings"] if r.get("within") and
              r["dx"] == d["reference"]["dx"]]
    reference = [r for r in d["settings"]
                 if (r["dx"], r["velocity"]) == (d["reference"]["dx"],
                                                 d["reference"]["velocity"])]
    picks = (("fast", d["fastest_within"]),
             ("balanced", min(inside, key=lambda r: r["wall_time_s"])),
             ("paper", reference[0]))
    for level, r in picks:
        e = t[level]
        assert (e["options"]["--dx"], e["options"]["--slip-velocity"]) == (
            r["dx"], r["velocity"])
        assert abs(e["wall_time_s"] - r["wall_time_s"]) < 0.1
        assert abs(e["theta_error_deg"] - r["theta_error"]) < 0.005
        assert abs(e["d_cr_error_m"] - r["d_cr_error"]) < 1e-6
        assert abs(e["profile_rms_over_H"] - r["profile_rms_over_H"]) < 5e-5
    assert (d["reference"]["dx"], d["reference"]["velocity"]) == (1.0, 0.01)
    # a preset without a measurement says so instead of inventing a cost
    monkeypatch.setitem(t, "paper", dict(t["paper"], wall_time_s=None))
    paper = fidelity.describe("fault_propagation", "paper")
    assert "not measured" in paper and "measured for" not in paper
    # what the seconds cover follows the preset's start (balanced starts
    # from K0: nothing settles)
    assert "(a K0 start: no settling)" in fidelity.describe(
        "retaining_wall", "balanced")
    assert "settling included" in fidelity.describe("retaining_wall",
                                                    "fast")
    assert "d_cr +0.00 m, surface angle -2.73 deg" in fidelity.describe(
        "fault_propagation", "fast")
    # the case the costs were measured for is the study's, and is said
    c, study = d["case"], t["_study"]
    assert (study["--regime"], study["--dip"], study["--slip"]) == (
        c["regime"], c["dip"], c["slip"])
    assert c["group"] == "cohesionless" and study["--cohesion"] == 0.0
    assert "measured for --regime contraction --dip 30" in \
        fidelity.describe("fault_propagation", "fast")


def test_options_outside_the_study_say_the_measurement_does_not_apply():
    """Options the study held fixed, given with other values, are named
    with the warning that the measured cost and error do not apply."""
    import io
    out = io.StringIO()
    _chosen("retaining_wall", ["--fidelity", "fast", "--mode", "passive",
                               "--length=20"], out)
    line, = [l for l in out.getvalue().splitlines()
             if "not from the preset" in l]
    assert "--mode passive" in line and "--length 20" in line
    assert "do not apply" in line
    out = io.StringIO()
    _chosen("retaining_wall", ["--fidelity", "fast", "--mode", "active"],
            out)
    assert "not from the preset" not in out.getvalue()
    # the times were measured with 2 threads: a serial run is told so
    assert out.getvalue().splitlines()[-1] == (
        "geosph: this run is serial; the measured time is with --openmp "
        "(2 threads): add --openmp")
    out = io.StringIO()
    _chosen("retaining_wall", ["--fidelity", "fast", "--openmp"], out)
    assert "serial" not in out.getvalue()


def test_fault_preset_says_what_its_time_covers_and_the_default_slip():
    """The fault study timed the loading alone, to 4 m of slip, from a
    saved state; a run that keeps the scene's 12 m is told it is not the
    case measured (three times the slip), one with --slip 4 is not."""
    import io
    out = io.StringIO()
    _chosen("fault_propagation", ["--fidelity", "fast"], out)
    said = out.getvalue()
    assert "wall time for the loading only (2 OpenMP threads), 4 m of slip " \
        "from a saved settled state" in said
    assert "left at the scene's default, unlike the study: --slip 12 (the " \
        "study ran 4)" in said
    out = io.StringIO()
    _chosen("fault_propagation", ["--fidelity", "fast", "--slip", "4"], out)
    assert "left at the scene's default" not in out.getvalue()


def test_a_two_stage_run_parses_its_command_line_once(monkeypatch,
                                                      tmp_path):
    """The driver parses the command line once, with the preset as
    defaults, and hands both stages those options: the settling with its
    own folder, file name and duration, the loading with the run's."""
    from geosph.run import command_line, stages
    from geosph.run.scenes import applications_dir, load_scene
    mod = load_scene(os.path.join(applications_dir(), "retaining_wall.py"))
    parses, ran = [], []
    real = command_line.parse_once
    monkeypatch.setattr(command_line, "parse_once",
                        lambda *a: parses.append(a) or real(*a))
    monkeypatch.setattr(mod.RetainingWall, "run", lambda self, argv=None:
                        ran.append((self.stage, self.fname, self.options
                                    if self.solver else self.parsed,
                                    argv)))
    out = tmp_path / "run"
    argv = ["--fidelity", "fast", "--max-steps", "7", "-d", str(out),
            "--phi", "30"]
    stages.run_two_stage(mod.RetainingWall, argv, "retaining_wall",
                         str(tmp_path / "default"))
    assert len(parses) == 1
    (s_stage, s_name, s, s_argv), (l_stage, l_name, l, l_argv) = ran
    assert (s_stage, s_name, l_stage, l_name) == (
        "settle", "geostatic", "load", "retaining_wall")
    assert s.output_dir == str(out / "geostatic") and \
        l.output_dir == str(out)
    assert s.max_steps == 2 ** 31 and l.max_steps == 7 and \
        s.fname == "geostatic" and l.fname == "retaining_wall"
    # the preset's options and the user's reach both stages
    for o in (s, l):
        assert o.dx == 0.2 and o.wall_velocity == 0.03 and o.phi == 30.0
    # what both record as the command: the user's words, then the preset's
    assert s_argv == l_argv == argv + ["--dx", "0.2", "--wall-velocity",
                                       "0.03"]


@pytest.mark.parametrize("argv", [
    [], ["--dx", "0.25", "--openmp"], ["--dx=0.25", "-d", "x", "--k0-start",
                                       "--k0", "jaky", "--pfreq", "3"]])
def test_parsed_once_equals_argparse(argv):
    """The one parse gives what argparse itself gives, defaults included,
    and knows which options the command line set."""
    from geosph.run.command_line import parse_once
    from geosph.run.scenes import applications_dir, load_scene
    mod = load_scene(os.path.join(applications_dir(), "retaining_wall.py"))
    parser = mod.RetainingWall("load", fname="retaining_wall").arg_parse
    o, given = parse_once(parser, argv)
    assert vars(o) == vars(parser.parse_args(argv))
    named = {parser._option_string_actions[a.split("=")[0]].dest
             for a in argv if a.startswith("-")}
    assert given == named
