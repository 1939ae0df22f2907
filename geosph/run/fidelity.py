"""Fidelity presets: ``--fidelity fast|balanced|paper`` of the scenes.

A preset is a set of scene options (resolution, loading rate, start) picked
from a measured speed/accuracy study of that scene, never guessed.  Each
entry keeps what was measured for it: the wall time of the whole run
(settling included), the machine, and its error against the paper setting,
so that what a user is told when choosing is a measurement.

The table is one dict per scene (:data:`PRESETS`); a scene adds its own by
adding an entry (``PRESETS["fault_propagation"] = {...}``) with the same
keys.  ``tests/test_fidelity.py`` checks every entry against the results
file it names, so the numbers here cannot drift from the study.

Rules used for the retaining wall (study: ``geosph study
studies/retaining_wall_convergence.toml``, its table kept in
``benchmarks/results/retaining_wall_convergence.json``; its reference is
its finest, slowest run, dx = 0.05 m at 0.01 m/s, settled, and its
tolerances are a band angle within 1 degree (0.019 of it) and ``P_n`` at
0.16 m within 3 % of it; cost is counted in particle-steps, settling
included, because wall times depend on the threads and the machine's
load; the study names ``fast`` and ``balanced`` itself, its ``presets``):

* ``paper``: the paper's setting (dx = 0.1 m, wall speed 0.01 m/s, damped
  settling).  It is itself 0.67 degrees from the reference: at dx = 0.1
  the band is 0.2-1.4 degrees flatter than at dx = 0.05.
* ``fast``: the cheapest run inside the tolerances (the study's
  ``recommended``).
* ``balanced``: the cheapest run inside half the tolerances.

Each entry states its errors against the reference and against the paper
setting (the study's ``*_paper`` errors).
A preset's options are the defaults of the options the command line does
not give (:func:`apply`, called once the command line is parsed,
:mod:`geosph.run.command_line`): explicit options always win, so
``--fidelity fast --dx 0.1`` runs at dx = 0.1 with the other options of
``fast``.
"""
import os
import sys

__all__ = ["PRESETS", "LEVELS", "preset", "apply", "describe",
           "timed", "add_option"]

LEVELS = ("fast", "balanced", "paper")

#: ``{scene: {level: entry}}``; ``options`` are the command-line options the
#: preset adds (a value of ``None`` means a flag without value)
PRESETS = {
    "retaining_wall": {
        # the table of geosph study studies/retaining_wall_convergence.toml
        # (dx 0.2, 0.1, 0.05 m; 0.01 and 0.03 m/s; settled or Jaky's K0):
        # fast and balanced are its presets, paper its paper-setting case
        "_source": "benchmarks/results/retaining_wall_convergence.json",
        # the case the study ran (scene defaults); other values of these
        # make the measured cost and error not apply
        "_study": {"--mode": "active", "--wall-displacement": 0.16,
                   "--length": 10.0, "--height": 5.0,
                   "--wall-friction": "rough"},
        # what the quoted seconds cover ({settling}: what the preset's
        # start adds)
        "_timed": "the whole command{settling}",
        "_measured_on": "2-core AMD EPYC VM, the study's cases one "
                        "thread each, two at a time",
        # time_to_result_s: the preset timed alone on the machine by
        # benchmarks/time_to_result.py (wall_time_s is the study's run)
        "_time_source": "benchmarks/results/time_to_result.json",
        "fast": dict(
            options={"--dx": 0.2, "--wall-velocity": 0.03},
            start="settled", wall_time_s=57.2, time_to_result_s=24.1,
            particle_steps=3.37e7,
            angle_error_deg=0.9447, Pn_error=0.02134,
            angle_error_paper_deg=0.2716, Pn_error_paper=0.01234),
        # Jaky's K0 (the study's K0 starts): from the material's own K0 the
        # same run is 0.55 deg off, just outside half the tolerances; with
        # the wall speed moved 10 % either way both starts average 0.42-0.43
        # deg off (results/k0_start_noise.json): the difference is scatter
        "balanced": dict(
            options={"--dx": 0.1, "--wall-velocity": 0.03,
                     "--k0-start": None, "--k0": "jaky"},
            start="k0", k0="jaky", wall_time_s=499.0,
            time_to_result_s=120.8, particle_steps=2.22e8,
            angle_error_deg=0.3156, Pn_error=0.01157,
            angle_error_paper_deg=0.3575, Pn_error_paper=0.00247),
        "paper": dict(
            options={"--dx": 0.1, "--wall-velocity": 0.01},
            start="settled", wall_time_s=1059.5, time_to_result_s=326.9,
            particle_steps=6.85e8,
            angle_error_deg=0.6730, Pn_error=0.00912,
            angle_error_paper_deg=0.0, Pn_error_paper=0.0),
        "_errors": "band angle {angle_error_deg:.2f} deg and P_n "
                   "{Pn_error:.1%} from the finest run (dx 0.05, 0.01 m/s), "
                   "{angle_error_paper_deg:.2f} deg and {Pn_error_paper:.1%} "
                   "from the paper setting (band fit x(y))",
    },
    # study: benchmarks/fault_study.py tradeoff (the 30-degree reverse
    # fault to 4 m of slip; tolerances: d_cr within max(0.25 m, 25 %), mean
    # surface angle within 5 deg, final profile within 1 % of H); the
    # reference is the paper's setting, dx = 1 m at 0.01 m/s.
    # fast: the fastest setting inside the tolerances; balanced: the
    # fastest at the paper's resolution inside them
    "fault_propagation": {
        "_source": "benchmarks/results/fault_study_settings.json",
        "_study": {"--regime": "contraction", "--dip": 30.0,
                   "--cohesion": 0.0, "--psi": 0.0, "--slip": 4.0},
        # the scene's own values of study options it does not default to
        # (a run that keeps them is not the case the study measured)
        "_defaults": {"--slip": 12.0},
        "_timed": "the loading only (2 OpenMP threads), 4 m of slip from a "
                  "saved settled state",
        # so --init-from a settled state is the set-up measured
        "_timed_from_saved_state": True,
        "_measured_on": "2-core VM, 2 OpenMP threads",
        "fast": dict(
            options={"--dx": 2.0, "--slip-velocity": 0.5},
            start="settled", wall_time_s=6.6, d_cr_error_m=0.0,
            theta_error_deg=-2.73, profile_rms_over_H=0.0028),
        "balanced": dict(
            options={"--dx": 1.0, "--slip-velocity": 0.1},
            start="settled", wall_time_s=153.0, d_cr_error_m=-0.1,
            theta_error_deg=-2.03, profile_rms_over_H=0.0002),
        # timed with nothing else running (a first run beside test runs:
        # 1,703 s, the same results)
        "paper": dict(
            options={"--dx": 1.0, "--slip-velocity": 0.01},
            start="settled", wall_time_s=1321.3, d_cr_error_m=0.0,
            theta_error_deg=0.0, profile_rms_over_H=0.0),
        "_errors": "d_cr {d_cr_error_m:+.2f} m, surface angle "
                   "{theta_error_deg:+.2f} deg, profile "
                   "{profile_rms_over_H:.2%} of H from the paper setting "
                   "(dx 1 m, 0.01 m/s, 4 m of slip)",
    },
}


def preset(scene, level):
    """The entry of ``level`` for ``scene``; a clear error otherwise."""
    from geosph.core.errors import UserError
    table = PRESETS.get(scene)
    if table is None:
        raise UserError("--fidelity: no presets for scene %r yet (scenes "
                        "with presets: %s)" % (scene, ", ".join(
                            sorted(PRESETS))))
    if level not in table or level.startswith("_"):
        raise UserError("--fidelity %s is invalid; valid: %s"
                        % (level, "|".join(LEVELS)))
    return table[level]


def seconds(scene, level):
    """``(seconds, where measured)`` of a preset: the time-to-result
    benchmark's where it timed it, else the study's; ``(None, None)``."""
    e, table = preset(scene, level), PRESETS[scene]
    if e.get("time_to_result_s") is not None:
        return e["time_to_result_s"], "%s, 2 threads" % table["_time_source"]
    if e["wall_time_s"] is not None:
        return e["wall_time_s"], table["_source"]
    return None, None


def describe(scene, level):
    """One line saying what ``level`` chose and what it costs."""
    e = preset(scene, level)
    opts = " ".join(k if v is None else "%s %s" % (k, _text(v))
                    for k, v in e["options"].items())
    table = PRESETS[scene]
    sec, where = seconds(scene, level)
    study = " ".join("%s %s" % (k, "%g" % v if isinstance(v, float) else v)
                     for k, v in table["_study"].items())
    if sec is None:
        return ("fidelity %s: %s (%s start); its cost and error are not "
                "measured (too long for this machine; the other presets "
                "were, in %s, for %s)" % (level, opts, e["start"],
                                          table["_source"], study))
    errors = table["_errors"].format(**e)
    cost = "measured %s s wall time for %s%s, %s" % (
        "%.1f" % sec if sec < 10 else "%.0f" % sec, timed(scene, e["start"]),
        "" if where == table["_source"] else " (%s)" % where, errors)
    start = "%s start" % e["start"] + (" with the %s K0" % e["k0"]
                                       if "k0" in e else "")
    return "fidelity %s: %s (%s); %s (%s; measured for %s)" % (
        level, opts, start, cost, table["_source"], study)


def timed(scene, start=None):
    """What the quoted seconds of ``scene``'s presets cover, for a preset
    with ``start`` (``None``: said for all of them)."""
    settling = {"settled": ", settling included",
                "k0": " (a K0 start: no settling)",
                None: ", settling included for the settled starts"}[start]
    return PRESETS[scene]["_timed"].format(settling=settling)


def add_option(parser, scene):
    """The ``--fidelity`` option of ``scene``, its costs in the help."""
    parser.add_argument(
        "--fidelity", choices=LEVELS, default=None,
        help="preset of resolution, loading rate and start from the "
        "measured speed/accuracy study (%s: %s); explicit options override "
        "it" % (", ".join("%s: %s" % (k, "%.0f s" % sec if sec else
                                      "not measured")
                          for k, sec in ((k, seconds(scene, k)[0])
                                         for k in LEVELS)),
                timed(scene)))


def _text(v):
    """An option's value as the command line gives it."""
    return v if isinstance(v, str) else repr(v)


def _same(given, studied):
    try:
        return float(given) == float(studied)
    except (TypeError, ValueError):
        return given == studied


#: options that replace a preset's start option when given explicitly
_STARTS = ("--k0-start", "--init-from")


def apply(scene, parser, options, given, out=sys.stdout):
    """Set the options of ``--fidelity LEVEL`` on the parsed ``options``
    where the command line (``given``: the destinations it set) gave none
    of its own: the preset's values are the defaults, explicit options
    win.  Prints what was chosen to ``out`` and returns the preset's
    options as command-line words (what the run's recorded command
    adds); without ``--fidelity`` returns ``[]``."""
    level = getattr(options, "fidelity", None)
    if level is None:
        return []
    from geosph.run.command_line import dest_of, set_option
    e = preset(scene, level)

    def has(k):
        return dest_of(parser, k) in given

    def value(k):
        return getattr(options, dest_of(parser, k))

    added, kept = [], []
    replaced = []
    for k, v in e["options"].items():
        if k in _STARTS + ("--k0",) and has("--init-from"):
            replaced.append(k if v is None else "%s %s" % (k, _text(v)))
            continue            # a saved state replaces the preset's start
        if has(k):
            # the user's own value: named where it is not the preset's
            if v is not None and not _same(value(k), v):
                kept.append("%s %s" % (k, value(k)))
            continue
        set_option(parser, options, k, v)
        added += [k] if v is None else [k, _text(v)]
    if replaced:
        kept.append("--init-from (in place of %s)" % " ".join(replaced))
    measured_from_state = (e["start"] == "settled" and
                           PRESETS[scene].get("_timed_from_saved_state"))
    kept += [k for k in _STARTS if has(k) and
             k not in e["options"] and not replaced and
             not (k == "--init-from" and measured_from_state)]
    kept += ["%s %s" % (k, value(k))
             for k, v in PRESETS[scene]["_study"].items()
             if has(k) and not _same(value(k), v)]
    # study options left at a scene default other than the study's value
    unlike = ["%s %g (the study ran %g)" % (k, d, PRESETS[scene]["_study"][k])
              for k, d in PRESETS[scene].get("_defaults", {}).items()
              if not has(k)]
    if out is not None:
        out.write("geosph: %s\n" % describe(scene, level))
        if kept:
            out.write("geosph: given explicitly, not from the preset: %s "
                      "(the measured cost and error do not apply)\n"
                      % ", ".join(kept))
        if unlike:
            out.write("geosph: left at the scene's default, unlike the "
                      "study: %s (the measured cost and error do not apply)"
                      "\n" % ", ".join(unlike))
        if not has("--openmp") and not os.environ.get(
                "OMPI_COMM_WORLD_SIZE"):
            # the times were measured with two threads
            out.write("geosph: this run is serial; the measured time is "
                      "with --openmp (2 threads): add --openmp\n")
    return added
