"""``geosph study``: a study file's cases run through automan.

* a three-case convergence study of the geostatic column (coarse, 2.8 m
  high, one case at a time) writes one row per case with the summaries'
  values, the errors against the finest case, Richardson estimates that
  follow from the table's own values, and its figures;
* a study stopped by SIGTERM after its first case, then run again, runs
  only the cases not done (the cut-off one resumed), and its table is the
  uninterrupted study's but for the wall times;
* an unknown scene, option, top-level key or quantity is refused in one
  line naming it, before any case runs (a quantity: as soon as the first
  case's summary shows it is not there, before any other case starts);
* the shipped study files hold what they say (the paper's 18 fault
  cases, the retaining wall's dx ladder).
"""
import csv
import glob
import json
import math
import os
import shutil
import signal
import subprocess
import sys
import time
import tomllib

import pytest

from geosph.study import convergence, spec

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(HERE)
STUDIES = os.path.join(ROOT, "studies")

COLUMN = """\
scene = "geostatic_column"
kind = "convergence"
collect = ["checks.lateral_ratio.measured",
           "checks.vertical_stress.base_value",
           "checks.settlement.measured"]
tolerance = {"checks.settlement.measured" = 0.1}

[fixed]
height = 2.8
width = 1.6

[vary]
dx = [0.4, 0.2, 0.1]
"""
NAMES = ["dx-0.4", "dx-0.2", "dx-0.1"]

#: the paper's 18 fault cases in the shared material options, --cohesion
#: [Pa] and --psi (studies/fault_cases.toml adds the slip and the figure's
#: quantities)
FAULT = """\
scene = "fault_propagation"
collect = ["metrics.d_cr_over_H"]
[fixed]
fidelity = "fast"
[vary]
regime = ["extension", "contraction"]
dip = [30.0, 45.0, 60.0]
[vary.group.cohesionless]
cohesion = 0.0
psi = 0.0
[vary.group.cohesive]
cohesion = 100e3
psi = 0.0
[vary.group.dilatant]
cohesion = 0.0
psi = 11.0
[plot]
x = "dip"
panels = "regime"
"""


def env():
    # the cases import the geosph of this checkout, one thread each
    return dict(os.environ, OMP_NUM_THREADS="1",
                PYTHONPATH=os.pathsep.join(
                    [ROOT] + [p for p in [os.environ.get("PYTHONPATH")]
                              if p]))


def study(args, timeout=900, **kw):
    return subprocess.run([sys.executable, "-m", "geosph.cli", "study"] +
                          [str(a) for a in args], capture_output=True,
                          text=True, env=env(), timeout=timeout, **kw)


def write(path, text):
    path.write_text(text)
    return path


def table(directory):
    with open(os.path.join(directory, "study.csv")) as f:
        return list(csv.DictReader(f))


def summary(directory, case):
    with open(os.path.join(directory, "cases", case, "summary.json")) as f:
        return json.load(f)


def attempts(directory, case):
    with open(os.path.join(directory, "cases", case,
                           "study_case.json")) as f:
        return json.load(f)["attempts"]


@pytest.fixture(scope="module")
def column(tmp_path_factory):
    """The column study run once, uninterrupted."""
    d = tmp_path_factory.mktemp("study")
    f = write(d / "column.toml", COLUMN)
    r = study([f, "-d", d / "out", "--jobs", "1"])
    assert r.returncode == 0, r.stdout[-3000:] + r.stderr[-3000:]
    return f, d / "out", r


def test_local_study_writes_one_row_per_case(column):
    f, out, r = column
    rows = table(out)
    assert [row["case"] for row in rows] == NAMES
    assert [float(row["dx"]) for row in rows] == [0.4, 0.2, 0.1]
    for row in rows:
        s = summary(out, row["case"])
        assert row["status"] == "completed"
        # the collected values are the summary's, to the last digit
        assert float(row["checks.lateral_ratio.measured"]) == \
            s["checks"]["lateral_ratio"]["measured"]
        assert float(row["checks.settlement.measured"]) == \
            s["checks"]["settlement"]["measured"]
        assert int(row["particle_steps"]) == \
            s["particles_total"] * s["steps"]
        assert float(row["wall_time_s"]) > 0
        # and they are the physics: K0 = nu / (1 - nu) of the elastic
        # column within 3 %, the base stress within 10 % of rho g H
        assert float(row["checks.lateral_ratio.measured"]) == \
            pytest.approx(0.3 / 0.7, rel=0.03)
        assert float(row["checks.vertical_stress.base_value"]) == \
            pytest.approx(-2000 * 9.81 * 2.8, rel=0.1)
        # each case ran once, as geosph run SCENE ... -d DIR/cases/NAME
        (a,) = attempts(out, row["case"])
        assert a["exit"] == 0 and a["command"][-2:] == [
            "-d", str(out / "cases" / row["case"])]
    doc = json.load(open(out / "study.json"))
    assert doc["complete"] and doc["kind"] == "convergence"
    assert [c["options"]["dx"] for c in doc["cases"]] == [0.4, 0.2, 0.1]
    for name in ("convergence.png", "cost_error.png"):
        assert os.path.getsize(out / "figures" / name) > 10000
    assert "3 cases, 3 run now" in r.stdout


def test_convergence_errors_and_richardson_follow_from_the_table(column):
    f, out, r = column
    rows = {row["case"]: row for row in table(out)}
    conv = json.load(open(out / "study.json"))["convergence"]
    assert conv["reference"] == "dx-0.1"        # the finest
    q = "checks.vertical_stress.base_value"
    ref = float(rows["dx-0.1"][q])
    for name, row in rows.items():
        e = float(row[q]) - ref
        assert float(row[q + "_error"]) == pytest.approx(e, abs=1e-9)
        assert float(row[q + "_rel_error"]) == pytest.approx(
            abs(e) / abs(ref), rel=1e-12)
    # three spacings with ratio 2: the observed order and the estimate
    # are those of the three values (the base stress converges: p > 0)
    (est,) = [e for e in conv["richardson"] if e["quantity"] == q]
    q1, q2, q3 = (float(rows[n][q]) for n in NAMES)
    p = math.log((q1 - q2) / (q2 - q3)) / math.log(2.0)
    assert est["ratio"] == 2.0 and est["order"] == pytest.approx(p)
    assert p > 0 and est["estimate"] == pytest.approx(
        q3 + (q3 - q2) / (2.0 ** p - 1.0))
    # the cheapest case inside the settlement tolerance: inside it, and
    # no cheaper case is
    tol = 0.1
    inside = [n for n, row in rows.items()
              if float(row["checks.settlement.measured_rel_error"]) <= tol]
    best = min(inside, key=lambda n: float(rows[n]["wall_time_s"]))
    assert conv["cheapest_within_tolerance"] == best
    assert [row["within_tolerance"] for row in rows.values()] == [
        str(n in inside) for n in rows]


def test_exclude_leaves_out_the_combinations_it_names(tmp_path):
    """An ``exclude`` entry drops every case of the product that has all
    its values (an axis label or an option); the others stay, in order."""
    f = write(tmp_path / "x.toml", COLUMN.replace(
        'tolerance = {', 'exclude = [{dx = 0.1, soil = "dense"}]\n'
        'tolerance = {') + "[vary.soil.loose]\n[vary.soil.dense]\n"
        "phi = 35.0\n")
    s = spec.load(str(f))
    assert [c.name for c in s.cases] == [
        "dx-0.4_soil-loose", "dx-0.4_soil-dense", "dx-0.2_soil-loose",
        "dx-0.2_soil-dense", "dx-0.1_soil-loose"]
    assert s.cases[1].argv[-2:] == ["--phi", "35.0"]
    assert "--phi" not in s.cases[0].argv


def test_each_preset_is_the_cheapest_case_inside_its_fraction():
    """``presets = {fast = 1.0, balanced = 0.5}``: the cheapest case inside
    the tolerances, and inside half of them; a case outside either
    quantity's share is not chosen, however cheap."""
    tol = {"a": 0.1, "b": 0.02}
    rows = [dict(case="cheap_bad_b", cost=1, a_rel_error=0.0,
                 b_rel_error=0.03),
            dict(case="fast", cost=2, a_rel_error=0.09, b_rel_error=0.019),
            dict(case="balanced", cost=5, a_rel_error=0.04,
                 b_rel_error=0.01),
            dict(case="dear", cost=9, a_rel_error=0.0, b_rel_error=0.0),
            dict(case="no_value", cost=0, a_rel_error=None,
                 b_rel_error=0.0)]
    assert convergence.cheapest(rows, tol, "cost")["case"] == "fast"
    assert convergence.cheapest(rows, tol, "cost", 0.5)["case"] == \
        "balanced"
    assert convergence.cheapest(rows, tol, "cost", 0.01)["case"] == "dear"
    assert convergence.cheapest(rows[:1], tol, "cost") is None


def test_richardson_recovers_a_known_order():
    # q = 1 + 3 h^2: order 2, limit 1, from any three halvings
    pts = [(h, 1 + 3 * h * h) for h in (0.8, 0.4, 0.2, 0.1)]
    est = convergence.richardson(pts)
    assert est["dx"] == [0.4, 0.2, 0.1]          # the finest three
    assert est["order"] == pytest.approx(2.0)
    assert est["estimate"] == pytest.approx(1.0)
    # no constant ratio, or an oscillation: no estimate, and why
    assert "constant ratio" in convergence.richardson(
        [(0.4, 1.0), (0.3, 1.1), (0.1, 1.2)])["reason"]
    assert "sign" in convergence.richardson(
        [(0.4, 1.0), (0.2, 1.2), (0.1, 1.1)])["reason"]


def test_pareto_front_keeps_only_cases_nothing_beats():
    pts = [("a", 1.0, 0.5), ("b", 2.0, 0.6), ("c", 3.0, 0.1),
           ("d", 4.0, 0.2), ("e", 5.0, 0.01)]
    assert convergence.pareto_front(pts) == ["a", "c", "e"]


def test_a_stopped_study_resumes_and_gives_the_same_table(column, tmp_path):
    f, reference, _ = column
    out = tmp_path / "out"
    cmd = [sys.executable, "-m", "geosph.cli", "study", str(f), "-d",
           str(out), "--jobs", "1"]
    p = subprocess.Popen(cmd, env=env(), stdout=subprocess.PIPE,
                         stderr=subprocess.PIPE, text=True)

    def done(case):
        try:
            return summary(out, case)["status"] == "completed"
        except (OSError, ValueError):
            return False

    # stop it once a case has finished and the next one has written its
    # first output (so that one is cut off midway and must resume)
    t0, first, cut = time.time(), None, None
    while time.time() - t0 < 600 and p.poll() is None:
        fin = [c for c in NAMES if done(c)]
        busy = [c for c in NAMES if not done(c) and glob.glob(
            str(out / "cases" / c / "geostatic_column_0*.hdf5"))]
        if fin and busy:
            first, cut = fin[0], busy[0]
            break
        time.sleep(0.02)
    assert first, "no case finished while the next one ran"
    p.send_signal(signal.SIGTERM)
    err = p.communicate(timeout=600)[1]
    assert p.returncode == 128 + signal.SIGTERM, err[-3000:]
    assert "study stopped by SIGTERM: 1 of 3 cases done" in err
    # the running case got the signal once, wrote its state and said so
    assert summary(out, cut)["status"] == "interrupted"
    untouched = [c for c in NAMES if c not in (first, cut)]
    assert not os.path.exists(out / "cases" / untouched[0] /
                              "summary.json")

    r = study([f, "-d", out, "--jobs", "1"])
    assert r.returncode == 0, r.stdout[-3000:] + r.stderr[-3000:]
    assert "3 cases, 2 run now" in r.stdout
    assert len(attempts(out, first)) == 1          # not run again
    a, b = attempts(out, cut)                      # cut off, resumed
    assert a["exit"] == 128 + signal.SIGTERM and b["exit"] == 0
    assert b["command"][-2:] == ["--resume", str(out / "cases" / cut)]
    assert len(attempts(out, untouched[0])) == 1
    # the table is the uninterrupted study's, but for the wall times
    strip = [{k: v for k, v in row.items() if k != "wall_time_s"}
             for row in table(out)]
    assert strip == [{k: v for k, v in row.items() if k != "wall_time_s"}
                     for row in table(reference)]
    # the cut-off case's wall time is both its commands'
    row = {r_["case"]: r_ for r_ in table(out)}[cut]
    assert float(row["wall_time_s"]) == pytest.approx(
        a["wall_time_s"] + b["wall_time_s"])


def _refused(r):
    lines = r.stderr.strip().splitlines()
    assert r.returncode == 2, r.stdout[-2000:] + r.stderr[-2000:]
    assert len(lines) == 1 and lines[0].startswith("geosph: error: "), \
        r.stderr
    return lines[0]


@pytest.mark.parametrize("text, named", [
    ('scene = "geostatic_colum"\n', "scene 'geostatic_colum' is unknown"),
    ('scene = "geostatic_column"\n[fixed]\nhieght = 2.0\n',
     "[fixed] hieght: scene geostatic_column has no option --hieght "
     "(did you mean height?)"),
    ('scene = "geostatic_column"\n[vary]\ndxx = [0.2, 0.4]\n',
     "[vary] dxx: scene geostatic_column has no option --dxx"),
    ('scene = "geostatic_column"\ncolect = ["steps"]\n',
     "unknown key 'colect' (did you mean collect?)"),
    ('scene = "geostatic_column"\n[fixed]\ndx = "fine"\n',
     "[fixed] dx = 'fine': --dx takes a float"),
    ('scene = "geostatic_column"\n[fixed]\nresume = "x"\n',
     "the study sets --resume for every case itself"),
    ('scene = "geostatic_column"\nexclude = [{dxx = 0.2}]\n[vary]\n'
     'dx = [0.4, 0.2]\n',
     "exclude {dxx = 0.2}: dxx is not a varied option or axis (varied: dx)"),
    ('scene = "geostatic_column"\nexclude = [{dx = 0.3}]\n[fixed]\n'
     'height = 2.8\nwidth = 1.6\n[vary]\n'
     'dx = [0.4, 0.2]\n', "exclude {dx = 0.3} matches no case"),
    ('scene = "geostatic_column"\nkind = "convergence"\ncollect = '
     '["steps"]\ntolerance = {steps = 0.1}\npresets = {fast = 2.0}\n'
     '[vary]\ndx = [0.4, 0.2]\n',
     "presets.fast = 2.0: give the fraction of the tolerances it must "
     "meet, > 0 and <= 1"),
    # the scene's own checks, as a run makes them before its first step
    ('scene = "geostatic_column"\n[vary]\ndx = [0.5, 0.25]\n',
     "case dx-0.5: --width = 1 m holds only 2 particles at dx = 0.5 m"),
])
def test_bad_study_files_are_refused_before_any_case_runs(tmp_path, text,
                                                           named):
    f = write(tmp_path / "bad.toml", text)
    line = _refused(study([f, "-d", tmp_path / "out"]))
    assert named in line
    assert not os.path.exists(tmp_path / "out")


def test_an_unknown_quantity_stops_the_study_after_its_first_case(tmp_path):
    f = write(tmp_path / "q.toml", COLUMN.replace(
        '"checks.settlement.measured"]',
        '"checks.settlement.measured", "checks.lateral_ratio.mesured"]'))
    line = _refused(study([f, "-d", tmp_path / "out", "--jobs", "1"]))
    assert "collect 'checks.lateral_ratio.mesured'" in line
    assert "lateral_ratio holds: measured" in line
    # the coarsest case ran first and showed it; no other case started
    ran = sorted(os.listdir(tmp_path / "out" / "cases"))
    assert ran == ["dx-0.4"]


def test_an_unknown_quantity_is_refused_at_once_given_a_finished_case(
        column, tmp_path):
    f, out, _ = column
    mine = tmp_path / "out"
    shutil.copytree(out, mine)
    g = write(tmp_path / "more.toml", COLUMN.replace(
        '"checks.settlement.measured"]',
        '"checks.settlement.measured", "checks.nothing"]'))
    before = {c: attempts(mine, c) for c in NAMES}
    line = _refused(study([g, "-d", mine]))
    assert "collect 'checks.nothing'" in line
    assert {c: attempts(mine, c) for c in NAMES} == before
    # and a folder whose cases ran with other options is refused too
    h = write(tmp_path / "other.toml", COLUMN.replace("width = 1.6",
                                                      "width = 2.0"))
    line = _refused(study([h, "-d", mine]))
    assert "holds a run with other options" in line


def test_list_shows_each_case_and_its_state(column):
    f, out, _ = column
    r = study([f, "-d", out, "--list"])
    assert r.returncode == 0, r.stderr
    lines = r.stdout.splitlines()
    assert "scene geostatic_column, kind convergence, 3 cases" in lines[0]
    for name, line in zip(NAMES, lines[1:]):
        assert line.split()[:2] == [name, "done"]
        assert "geosph run geostatic_column --height 2.8 --width 1.6" in line


def test_jobs_times_threads_may_not_exceed_the_cores(column):
    from geosph.study.cli import local_cores
    f, out, _ = column
    line = _refused(study([f, "-d", out, "--jobs", local_cores() + 1]))
    assert "--jobs %d x 1 thread(s) needs %d cores" % (
        local_cores() + 1, local_cores() + 1) in line


def test_named_axes_make_the_paper_fault_cases(tmp_path):
    f = write(tmp_path / "fault.toml", FAULT)
    s = spec.load(str(f))
    assert len(s.cases) == 18
    c = next(c for c in s.cases
             if c.name == "regime-contraction_dip-45_group-dilatant")
    assert c.argv == ["--fidelity", "fast", "--regime", "contraction",
                      "--dip", "45.0", "--cohesion", "0.0",
                      "--psi", "11.0"]
    assert c.labels == {"regime": "contraction", "dip": 45.0,
                        "group": "dilatant"}


def test_a_sweep_draws_each_quantity_against_its_x_per_panel(tmp_path):
    """The fault study's figure from a table: d_cr/H against the dip, a
    panel per regime, a line per material group (made-up values)."""
    from geosph.study import figures
    f = write(tmp_path / "fault.toml", FAULT)
    s = spec.load(str(f))
    rows = []
    for c in s.cases:
        # a case that never ruptured the surface has no d_cr: no point
        dcr = None if c.name == "regime-contraction_dip-60_group-cohesive" \
            else 0.01 * c.labels["dip"] / 30.0
        rows.append(dict(case=c.name, **c.labels,
                         **{"metrics.d_cr_over_H": dcr}))
    import matplotlib
    matplotlib.use("Agg")
    from matplotlib import pyplot as plt
    saved = []
    real_savefig = plt.Figure.savefig

    def keep(fig, path, **kw):
        saved.append(fig)
        return real_savefig(fig, path, **kw)

    plt.Figure.savefig = keep
    try:
        (path,) = figures.draw(s, rows, None, str(tmp_path / "figures"))
    finally:
        plt.Figure.savefig = real_savefig
    assert os.path.basename(path) == "metrics.d_cr_over_H.png"
    panels = [ax for ax in saved[0].axes if ax.get_visible()]
    assert [ax.get_title() for ax in panels] == ["regime extension",
                                                 "regime contraction"]
    for ax in panels:
        lines = {ln.get_label(): ln for ln in ax.get_lines()}
        assert sorted(lines) == ["group cohesionless", "group cohesive",
                                 "group dilatant"]
        assert ax.get_xlabel() == "dip"
    con = {ln.get_label(): ln for ln in panels[1].get_lines()}
    assert list(con["group cohesive"].get_xdata()) == [30.0, 45.0]
    assert list(con["group dilatant"].get_ydata()) == pytest.approx(
        [0.01, 0.015, 0.02])


def test_the_shipped_fault_cases_are_the_papers():
    with open(os.path.join(STUDIES, "fault_cases.toml"), "rb") as f:
        data = tomllib.load(f)
    assert set(data) <= set(spec.TOP_KEYS)
    v = data["vary"]
    assert v["regime"] == ["extension", "contraction"]
    assert v["dip"] == [30.0, 45.0, 60.0]
    # section 5: cohesionless c = 0, psi = 0; cohesive c = 100 kPa;
    # dilatant psi = 11 deg
    assert v["group"] == {
        "cohesionless": {"cohesion": 0.0, "psi": 0.0},
        "cohesive": {"cohesion": 100e3, "psi": 0.0},
        "dilatant": {"cohesion": 0.0, "psi": 11.0}}
    assert "metrics.d_cr_over_H" in data["collect"]
    assert data["plot"] == {"x": "dip", "panels": "regime"}
    # and the scene's own parser and checks accept every case
    assert len(spec.load(os.path.join(STUDIES, "fault_cases.toml")).cases) \
        == 18


def test_the_shipped_retaining_wall_ladder_loads():
    """The presets' study: dx 0.2, 0.1 and 0.05 m, two wall speeds, the
    settled and the K0 start; at dx 0.05 only the reference (settled, the
    paper's speed); the presets as fractions of the tolerances."""
    s = spec.load(os.path.join(STUDIES, "retaining_wall_convergence.toml"))
    assert s.kind == "convergence" and len(s.cases) == 9
    assert sorted({c.options["dx"] for c in s.cases}) == [0.05, 0.1, 0.2]
    assert s.reference_case().name == \
        "dx-0.05_wall-velocity-0.01_start-settled"
    assert [c.name for c in s.cases if c.options["dx"] == 0.05] == [
        "dx-0.05_wall-velocity-0.01_start-settled"]
    assert s.presets == {"fast": 1.0, "balanced": 0.5}
    from geosph.run.fidelity import PRESETS
    rw = PRESETS["retaining_wall"]
    # every preset's setting is a case of the study
    for level in ("fast", "balanced", "paper"):
        o = rw[level]["options"]
        assert any(c.options["dx"] == o["--dx"] and
                   c.options["wall-velocity"] == o["--wall-velocity"] and
                   c.labels["start"] == rw[level]["start"]
                   for c in s.cases), level


def test_a_study_table_is_kept_with_paths_inside_the_repository(column):
    """``benchmarks/study_table.py`` keeps a finished study's table: each
    case's folder relative to the study's folder, and the history line
    holds every case's cost and collected values."""
    sys.path.insert(0, os.path.join(ROOT, "benchmarks"))
    import study_table
    f, out, r = column
    doc = study_table.portable(json.load(open(out / "study.json")), out)
    assert [c["command"][c["command"].index("-d") + 1]
            for c in doc["cases"]] == [os.path.join("cases", n)
                                       for n in NAMES]
    line = study_table.figures(doc)
    assert [row["case"] for row in line["table"]] == NAMES
    assert all(row["particle_steps"] > 0 and
               row["checks.settlement.measured"] is not None
               for row in line["table"])
