"""The base of scenes that settle their soil, then load it.

:class:`StagedApplication` is built as ``cls(stage, state=..., fname=...)``
with ``stage`` one of ``"settle"`` and ``"load"``
(:func:`geosph.run.stages.run_two_stage` runs both): it adds the options
every such scene has (material, start, preset, settling), checks them,
settles the soil on its kinetic energy and saves the state, or loads a
saved state (refusing one made for another scene, material or geometry)
and finishes the loading with the scene's analysis.

Why one long module: the staged application's hooks (options, checks,
stages, saved state, results) are one class that every loading scene
extends.
"""
import math
import os

import numpy as np

from geosph.core.constants import GRAVITY
from geosph.core.scheme import NO_PERIODIC_OUTPUT, GeoScheme
from geosph.run import fidelity
from geosph.run.app import GeoApplication
from geosph.run.folder import write_json
from geosph.core.errors import UserError
from geosph.io.summary import merge_summary, partial
from geosph.run import validate
from geosph.run.material_options import (add_material_options, layers_from,
                                         material_record, timestep_note)
from geosph.run.messages import say
from geosph.run.settle import (KineticEnergySettling, add_settling_option,
                               check_state, load_state,
                               save_state)

__all__ = ["StagedApplication", "add_start_options", "k0_choice",
           "settle_time", "output_schedule", "steps_between_outputs",
           "reanalyse"]



def add_start_options(parser, what="the soil"):
    """The options that choose how a scene's loading starts: settled (the
    default), ``--init-from DIR`` or ``--k0-start`` with ``--k0``."""
    parser.add_argument("--init-from", default=None, dest="init_from",
                        help="folder (or file) of a saved geostatic state to "
                        "start the loading from")
    parser.add_argument("--k0-start", action="store_true", dest="k0_start",
                        default=False, help="start the loading from a K0 "
                        "stress state of %s instead of settling it (see "
                        "--k0)" % what)
    parser.add_argument("--k0", default=None, dest="k0",
                        help="lateral ratio sigma_h/sigma_v of --k0-start: "
                        "'material' (the default: the ratio the material "
                        "takes at rest, on its yield cone where the elastic "
                        "nu/(1-nu) lies outside it, as the settling "
                        "leaves it), 'jaky' (1 - sin(phi)) or a number")


def settle_time(height, material):
    """End time [s] of a settling stage over soil ``height`` [m]: forty
    crossings of the height by the material's sound wave, and at least
    1 s.  The kinetic-energy criterion (``--ke-ratio``) ends the stage
    well before it; this bound only stops a settling that never calms."""
    return max(40.0 * height / material.sound_speed, 1.0)


def k0_choice(options, material, depth, g=GRAVITY):
    """Checks ``--k0`` against ``--k0-start`` and the material down to
    ``depth`` (``material``: one material, or the soil's
    :class:`~geosph.core.material_file.Layers`, each checked down to its
    own base under the weight of those above); sets ``options.k0`` to
    ``"material"`` (the default), ``"jaky"`` or the number (``None``
    without ``--k0-start``).

    The default is the material's own at-rest ratio because it is the
    state the settling leaves (``benchmarks/k0_start.py``) and the one
    the paper describes for Table 1's backfill: "at K0 condition all
    points within the backfill yield from imposing the gravity load
    alone" -- on the cone, where Jaky's 0.608 lies inside it."""
    from geosph.core.errors import UserError
    from geosph.run.validate import at_rest_ratio, exclusive
    exclusive(options, "--init-from", "--k0-start")
    if not options.k0_start:
        if options.k0 is not None:
            raise UserError("--k0 %s sets the K0 start's ratio and needs "
                            "--k0-start (the settling makes its own at-rest "
                            "state)" % options.k0)
        return
    options.k0 = at_rest_ratio("material" if options.k0 is None else
                               options.k0, material, depth, g)


class StagedApplication(GeoApplication):
    """A scene run as a settling stage then a loading stage.

    ``stage`` is ``"settle"`` or ``"load"``; ``state`` the saved geostatic
    state a loading starts from (``None``: the scene builds its particles).
    Subclasses give ``state_metadata()`` (what a state must match to be
    reused) and read :attr:`damping` when they build their scheme.
    """

    #: the scene's name (``geosph run NAME``; its settling stage's files
    #: are named ``geostatic``)
    scene = None
    #: the scene's analysis: a module with ``analyse(directory, params)``,
    #: ``headline(summary)`` and ``report(summary)``
    analysis = None
    #: the options that set the loading's duration (``--tf`` is refused)
    duration_options = ()
    #: the material options' defaults (``E, nu, rho, phi, psi, c``: the
    #: paper's table for the scene) and notes for their help
    material = None
    material_notes = None
    #: what the start options' help calls the soil
    soil_name = "the soil"
    #: the wall arrays on which soil does not slip
    rough_walls = ()
    #: damping factor ``xi`` of the settling stage (paper eq. 46)
    settling_damping = 0.1
    #: the stages read their output files (the settled state, the analysis)
    needs_output = True

    def __init__(self, stage, state=None, **kw):
        if stage not in ("settle", "load"):
            raise ValueError("stage %r is not 'settle' or 'load'" % stage)
        self.stage = stage
        self.state = state
        super().__init__(**kw)

    @property
    def damping(self):
        return self.settling_damping if self.stage == "settle" else 0.0

    def state_metadata(self):
        """Scene, material and geometry a saved state records (what a
        loading that reuses it must share); :meth:`state_extra` adds a
        scene's own."""
        o, s = self.options, self.scheme
        return dict(scene=self.scene, **material_record(self.layers),
                    length=o.length, height=o.height, dx=o.dx, hdx=s.hdx,
                    **self.state_extra())

    def state_extra(self):
        """More a saved state of this scene must match (override)."""
        return {}

    def create_scheme(self):
        """One soil array and one wall array (``soil``, ``wall``); the
        settling stage damped."""
        return GeoScheme(soils=["soil"], walls=["wall"], damping=self.damping,
                         rough_walls=list(self.rough_walls))

    def add_user_options(self, group):
        """The scene's options (:meth:`scene_options`), then those every
        staged scene has: the material, the start, the preset (where the
        scene has one) and the end of the settling."""
        self.scene_options(group)
        add_material_options(group, self.material, self.material_notes)
        add_start_options(group, self.soil_name)
        if self.scene in fidelity.PRESETS:
            fidelity.add_option(group, self.scene)
        add_settling_option(group)

    def scene_options(self, group):
        """The scene's own options (override)."""

    def apply_presets(self, options, given, out):
        """``--fidelity LEVEL``: its options are the defaults of those the
        command line does not give (:func:`geosph.run.fidelity.apply`)."""
        if self.scene not in fidelity.PRESETS:
            return []
        return fidelity.apply(self.scene, self.arg_parse, options, given, out)

    def consume_user_options(self):
        """The material, the checks every staged scene shares, the scene's
        own (:meth:`consume_scene_options`), then the start (K0 or
        settled) and the spacing; all before any particle is made."""
        o = self.options
        # one material, or the layers of --material FILE (top down),
        # fitted to the height once the scene has rounded it
        self.layers = layers_from(o, None)
        self.scheme.set_materials(self.layers.materials,
                                 self.layers.softening)
        if o.final_time is not None:
            raise UserError("--tf conflicts with %s, which set the duration; "
                            "give those instead"
                            % " and ".join(self.duration_options))
        validate.open_fraction("--ke-ratio", o.ke_ratio)
        self.consume_scene_options(o)
        if o.material is not None:
            self.layers.check_height(o.height, o.material)
        k0_choice(o, self.layers, o.height)
        self.scheme.dx = o.dx

    def consume_scene_options(self, o):
        """The scene's own checks of its options (override)."""

    def configure_scheme(self):
        """The settling stage ends on its kinetic energy (bounded by
        :func:`settle_time` over the soil's ``--height``) and writes no
        periodic output; the loading is the scene's
        (:meth:`configure_loading`)."""
        super().configure_scheme()
        s = self.scheme
        note = timestep_note(self.layers, s)
        if note and not self._checking and (self.stage == "settle" or
                                            self.options.k0_start or
                                            self.options.init_from):
            self._message(note)
        if self.stage == "settle":
            s.configure_solver(tf=settle_time(self.options.height,
                                              self.layers.slowest),
                               pfreq=NO_PERIODIC_OUTPUT)
        else:
            self.configure_loading()

    def configure_loading(self):
        """The loading stage's end time and outputs.  Override."""
        raise NotImplementedError

    def loading_params(self):
        """The scene's own settings of the loading stage (geometry,
        loading); :meth:`run_params` adds what every loading records.
        Override."""
        return None

    def run_params(self):
        """``params.json``: the scene's loading settings with the
        material, the numerics (the analyses rebuild the run's own), the
        start and the preset; the settling's state metadata."""
        if self.stage == "settle":
            return dict(self.state_metadata(), stage="settle",
                        ke_ratio=self.options.ke_ratio)
        own = self.loading_params()
        if own is None:
            return None
        o, s = self.options, self.scheme
        return dict(own, dx=o.dx, hdx=s.hdx, **material_record(self.layers),
                    cfl=s.cfl, alpha=s.alpha, beta=s.beta,
                    contact_distance=s.contact_distance,
                    kernel_correction=s.kernel_correction,
                    artificial_stress=s.uses_artificial_stress(),
                    artificial_stress_eps=(s.eps_as if
                                           s.uses_artificial_stress()
                                           else None),
                    start="k0" if o.k0_start else "settled", k0=o.k0,
                    fidelity=getattr(o, "fidelity", None),
                    init_from=self.state_record())

    def _resume_dir_for(self, output_dir):
        d = os.path.abspath(output_dir)
        return os.path.dirname(d) if self.stage == "settle" else d

    def check_run_options(self, o):
        # PySPH's restart of one stage cannot know the other stage:
        # --resume DIR continues both
        if o.restart_file and not o.resume:
            raise UserError("--restart-file: this scene runs in two stages; "
                            "continue a run with --resume DIR (its output "
                            "folder) instead")
        super().check_run_options(o)

    def estimate_arrays(self):
        # the scene's own geometry: the saved state may not exist yet
        state, self.state = self.state, None
        try:
            return super().estimate_arrays()
        finally:
            self.state = state

    def load_saved_state(self):
        """Particle arrays of :attr:`state`, refused (:class:`UserError`)
        when it was made for another scene, material or geometry."""
        from geosph.io.files import output_file
        output_file("--init-from", self.state)
        arrays, meta = load_state(self.state)
        if not meta:
            raise UserError(
                "%s has no metadata beside it (%s); geosph writes one with "
                "every saved state, so this is not one, or its saving was "
                "cut off: settle again" % (self.state, os.path.splitext(
                    self.state)[0] + ".json"))
        settling = meta.get("settling") or {}
        if settling.get("settled") is False:
            raise UserError(
                "%s did not settle: the kinetic energy fell to %s of its "
                "peak, not below --ke-ratio %s, in the settling time; settle "
                "again with a larger --ke-ratio" % (
                    self.state, _ratio(settling), settling.get("ke_ratio")))
        try:
            check_state(meta, self.state_metadata())
        except ValueError as e:
            raise UserError(str(e))
        return arrays

    def create_tools(self):
        if self.stage == "settle":
            self.settling = KineticEnergySettling(
                self, self.scheme.soils, ke_ratio=self.options.ke_ratio)
            self.solver.add_post_step_callback(self.settling)
        return []

    #: the loading as the progress lines show it: its label and the
    #: options giving its rate and its total (e.g. wall speed [m/s] and
    #: final wall movement [m])
    loading = ("loading", None, None)

    def loading_amount(self):
        """``(rate, total)`` of the loading stage."""
        _, rate, total = self.loading
        return getattr(self.options, rate), getattr(self.options, total)

    def progress_quantity(self, t):
        """Live quantity of :mod:`geosph.run.progress`: the amount of loading
        while loading (the default, KE/KE_peak, while settling)."""
        if self.stage != "load":
            return None
        rate, total = self.loading_amount()
        d = rate * t
        return self.loading[0], d, d / total

    def finish(self):
        """After the solve (every rank): the settled state, or the
        scene's results (:meth:`finish_loading`, rank 0)."""
        stats = self.run_statistics()
        if self.rank != 0:
            return
        if self.stage == "settle":
            self.save_settled_state(stats)
        else:
            self.finish_loading(stats)

    def finish_loading(self, stats):
        """Analyse the loading stage, write its summary and print its
        headline (rank 0)."""
        # what params.json holds, so that the summary's parameters are
        # those ``geosph analyse`` reads back from it
        params = self.folder.params_json()
        self.folder.write_params()
        summary = self.analysis.analyse(self.output_dir, params)
        summary.update(stats)
        if self.state:
            summary["geostatic_state"] = self.state
        self.write_summary(summary)
        self._message(partial(summary) + self.analysis.headline(summary))
        self._message("summary: %s" % self.output_path("summary.json"))

    def state_record(self):
        """The state this loading starts from, as ``params.json`` records
        it: relative to the output folder when it lies inside (the run's
        own settling), so a run folder copied or moved still resumes;
        ``None`` for a K0 start."""
        if not self.state:
            return None
        state = os.path.abspath(self.state)
        out = os.path.abspath(self.options.output_dir)
        if state.startswith(out + os.sep):
            return os.path.relpath(state, out)
        return state

    def scene_name(self):
        try:
            return self.state_metadata()["scene"]
        except (AttributeError, KeyError, TypeError):  # options not read yet
            return self.fname

    def write_summary(self, data, name="summary.json"):
        # a settling that stops early (interrupted, unstable) says so in
        # the top folder too, where the user looks and --resume points
        path = super().write_summary(data, name)
        if path and self.stage == "settle":
            write_json(os.path.join(os.path.dirname(self.output_dir), name),
                       dict(data, stage="settle"))
        return path

    def save_settled_state(self, stats):
        """End of the settling stage (rank 0): history and saved state;
        a summary an earlier, interrupted settling left is removed (in the
        stage folder and the top folder: the loading writes its own)."""
        for d in (self.output_dir, os.path.dirname(self.output_dir)):
            try:
                os.remove(os.path.join(d, "summary.json"))
            except FileNotFoundError:
                pass
        meta = self.state_metadata()
        self.settling.write_history(self.output_path("settling.csv"))
        meta["settling"] = dict(self.settling.report(), **stats)
        save_state(self.output_files[-1],
                   self.output_path("settled_state.hdf5"), meta)


def _ratio(settling):
    peak, final = settling.get("ke_peak"), settling.get("ke_final")
    if not peak or final is None:
        return "?"
    return "%.3g" % (final / peak)


def steps_between_outputs(total, outputs, rate, dt):
    """Steps between ``outputs`` evenly spaced outputs of a loading of
    ``total`` at ``rate`` per second with step ``dt``: ``ceil(per / dt)``,
    so that ``outputs`` of them reach the last step or pass it and none
    lands a few steps before the final output (rounding down made a
    near-copy of it); the 1e-9 keeps a ratio that is whole but for
    rounding as it is."""
    per = total / outputs / rate
    return max(1, math.ceil(per / dt - 1e-9))


def reanalyse(directory, analysis):
    """``geosph analyse NAME DIR`` of a staged scene: its ``analysis``
    module run again on the output files, ``summary.json`` updated (the
    run's counts and timings kept), its lines printed."""
    summary = merge_summary(directory, analysis.analyse(directory))
    for line in [analysis.headline(summary)] + analysis.report(summary):
        say(partial(summary) + line)
    return summary


def output_schedule(total, every, fine_until):
    """Amounts of loading (slip, wall displacement) at which a loading stage
    writes output: every ``every / 5`` up to ``fine_until`` (to resolve
    what happens early: onset, critical slip), then every ``every``, and
    the final ``total``."""
    fine = every / 5.0
    a = np.arange(1, int(np.floor(min(fine_until, total) / fine + 1e-9)) + 1)
    s = list(a * fine)
    start = s[-1] if s else 0.0
    n = int(np.floor((total - start) / every + 1e-9))
    s += list(start + every * np.arange(1, n + 1))
    if not s or total - s[-1] > 1e-9 * total:
        s.append(total)
    return np.array(s)
