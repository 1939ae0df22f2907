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

Rules used for the retaining wall (study:
``benchmarks/retaining_wall_tradeoff.py``, tolerances there: band angle
within 1 degree, ``P_n`` at 0.16 m within 3 % of the reference):

* ``paper``: the paper's setting (dx = 0.1 m, wall speed 0.01 m/s, damped
  settling); it is the study's reference (dx = 0.05 m was not run).
* ``balanced``: the fastest run at the paper's resolution that is inside the
  tolerances.
* ``fast``: the fastest run of any resolution inside the tolerances (the
  study's ``recommended``).

Explicit options always win: ``--fidelity fast --dx 0.1`` runs at dx = 0.1
with the other options of ``fast``.
"""
import sys

__all__ = ["PRESETS", "LEVELS", "preset", "expand_argv", "describe"]

LEVELS = ("fast", "balanced", "paper")

#: ``{scene: {level: entry}}``; ``options`` are the command-line options the
#: preset adds (a value of ``None`` means a flag without value)
PRESETS = {
    "retaining_wall": {
        "_source": "benchmarks/results/retaining_wall_tradeoff.json",
        "_measured_on": "2-core Intel Xeon VM, 2 OpenMP threads, "
                        "geosph before the neighbour skin",
        "fast": dict(
            options={"--dx": 0.2, "--wall-velocity": 0.03},
            start="settled", wall_time_s=35.8,
            angle_error_deg=0.20, Pn_error=0.0103),
        "balanced": dict(
            options={"--dx": 0.1, "--wall-velocity": 0.1,
                     "--k0-start": None},
            start="k0", wall_time_s=66.8,
            angle_error_deg=0.72, Pn_error=0.0040),
        "paper": dict(
            options={"--dx": 0.1, "--wall-velocity": 0.01},
            start="settled", wall_time_s=855.6,
            angle_error_deg=0.0, Pn_error=0.0),
    },
}


def preset(scene, level):
    """The entry of ``level`` for ``scene``; a clear error otherwise."""
    from .app import UserError
    table = PRESETS.get(scene)
    if table is None:
        raise UserError("--fidelity: no presets for scene %r yet (scenes "
                        "with presets: %s)" % (scene, ", ".join(
                            sorted(PRESETS))))
    if level not in table or level.startswith("_"):
        raise UserError("--fidelity %s is invalid; valid: %s"
                        % (level, "|".join(LEVELS)))
    return table[level]


def describe(scene, level):
    """One line saying what ``level`` chose and what it costs."""
    e = preset(scene, level)
    opts = " ".join(k if v is None else "%s %g" % (k, v)
                    for k, v in e["options"].items())
    return ("fidelity %s: %s (%s start); measured %.0f s wall time, band "
            "angle %.2f deg and P_n %.1f %% from the paper setting (%s)"
            % (level, opts, e["start"], e["wall_time_s"],
               e["angle_error_deg"], 100 * e["Pn_error"],
               PRESETS[scene]["_source"]))


def _given(argv, name):
    return any(a == name or a.startswith(name + "=") for a in argv)


#: options that replace a preset's start option when given explicitly
_STARTS = ("--k0-start", "--init-from")


def expand_argv(scene, argv, out=sys.stdout):
    """``argv`` with the options of its ``--fidelity LEVEL`` added where
    ``argv`` does not give them itself; prints what was chosen.  Without
    ``--fidelity`` returns ``argv`` unchanged."""
    argv = list(argv)
    level = None
    for i, a in enumerate(argv):
        if a == "--fidelity":
            if i + 1 >= len(argv):
                from .app import UserError
                raise UserError("--fidelity needs a value: %s"
                                % "|".join(LEVELS))
            level = argv[i + 1]
        elif a.startswith("--fidelity="):
            level = a.split("=", 1)[1]
    if level is None:
        return argv
    e = preset(scene, level)
    added, kept = [], []
    for k, v in e["options"].items():
        if k in _STARTS and any(_given(argv, s) for s in _STARTS):
            kept.append(k)
            continue
        if _given(argv, k):
            kept.append(k)
            continue
        added += [k] if v is None else [k, repr(v)]
    kept += [k for k in _STARTS if _given(argv, k) and k not in kept and
             k not in e["options"]]
    if out is not None:
        out.write("geosph: %s\n" % describe(scene, level))
        if kept:
            out.write("geosph: given explicitly, not from the preset: %s "
                      "(the measured cost and error do not apply)\n"
                      % ", ".join(kept))
    return argv + added
