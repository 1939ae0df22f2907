"""Fault propagation: a blind fault in rigid basement rupturing a weak layer.

Section 5 and Table 2 of the paper.  A weak layer 40 m high and 150 m long
rests on rigid basement rock split by a blind fault of dip ``--dip``
whose tip is under the middle of the layer.  The foot wall (left block
and its side wall) is fixed; the hanging wall (right block and its side
wall) slides along the fault at ``--slip-velocity``: down-dip in
extension (a normal fault), up-dip in contraction (a reverse fault),
until it has slipped ``--slip``.  A shear band grows from the fault tip
to the surface; its surface angle is compared with the Coulomb, Roscoe
and Arthur angles, and the surface displacement profile is recorded.

Stages: the layer first settles under gravity (saved, reusable with
``--init-from DIR`` for any dip and regime of the same material and
geometry), then the basement moves.  ``--k0-start`` replaces the
settling by a K0 stress state.

Outputs: PySPH files (stress, plastic and volumetric strain, velocity,
displacement, marker ``layer``), ``summary.json``, ``surface_profile.csv``
and figures (``fields.png``, whose first panel shows the marker layers,
``stress.png``, ``profiles.png``).  ``geosph analyse fault_propagation
DIR`` recomputes them from the files.
"""
import math
import sys


from geosph.analysis import fault
from geosph.run import fidelity, validate
from geosph.core.errors import UserError
from geosph.analysis.status import partial
from geosph.run.messages import say
from geosph.core.geometry import (at_rest_stress, fault_basement,
                                  marker_layers, rectangle, soil_array,
                                  wall_array, wall_layers_needed)
from geosph.core.scheme import NO_PERIODIC_OUTPUT, GeoScheme
from geosph.run.material_options import (add_material_options,
                                         material_from,
                                         retire_option)
from geosph.run.stages import (StagedApplication, add_start_options,
                               k0_choice, merge_summary, output_schedule,
                               run_two_stage)
from geosph.run.settle import add_settling_option

DESCRIPTION = ("blind fault through a weak layer (paper section 5): "
               "shear band from the fault tip, critical slip, surface "
               "rupture and displacement")

#: Table 2 of the paper: the layer's material, cohesionless and
#: non-dilatant (the paper's other groups: --cohesion 100e3, --psi 11),
#: and the layer's height and length [m]
TABLE2 = dict(E=20.16e6, nu=0.3, rho=1800.0, phi=30.0, psi=0.0, c=0.0)
HEIGHT, LENGTH = 40.0, 150.0


def scene_options(parser):
    """Options of the scene (shared by both stages)."""
    parser.add_argument("--regime", choices=("extension", "contraction"),
                        default="contraction", help="normal fault pulled "
                        "down-dip (extension) or reverse fault pushed "
                        "up-dip (contraction); default contraction")
    parser.add_argument("--dip", type=float, default=30.0,
                        help="blind fault dip theta [deg] (paper: 30, 45, "
                        "60; default 30)")
    add_material_options(parser, TABLE2, notes=dict(
        c="paper: 0 or 100e3", psi="paper: 0 or 11"))
    retire_option(parser, "--cohesion-kpa", "give --cohesion in Pa (e.g. "
                  "--cohesion 100e3 for 100 kPa)")
    retire_option(parser, "--dilation", "give the dilation angle as --psi "
                  "[deg]")
    parser.add_argument("--slip", type=float, default=None,
                        help="final fault slip d [m] (default 12)")
    parser.add_argument("--slip-velocity", type=float, default=0.01,
                        dest="slip_velocity",
                        help="hanging-wall speed V [m/s] (paper 0.01)")
    parser.add_argument("--dx", type=float, default=1.0,
                        help="particle spacing [m] (paper 1)")
    parser.add_argument("--height", type=float, default=HEIGHT,
                        help="layer height H [m] (default 40)")
    parser.add_argument("--length", type=float, default=LENGTH,
                        help="layer length [m] (default 150)")
    parser.add_argument("--markers", type=int, default=8,
                        help="number of coloured marker layers (default 8)")
    parser.add_argument("--output-every", type=float, default=0.5,
                        dest="output_every", help="slip between outputs "
                        "[m] (default 0.5; five times finer up to "
                        "--fine-until)")
    parser.add_argument("--fine-until", type=float, default=3.0,
                        dest="fine_until", help="slip [m] up to which "
                        "outputs are five times finer (default 3)")
    add_start_options(parser, "the sediment")
    fidelity.add_option(parser, "fault_propagation")
    add_settling_option(parser)


class FaultPropagation(StagedApplication):
    description = DESCRIPTION
    output_option = "--output-every"

    def add_user_options(self, group):
        scene_options(group)

    def create_scheme(self):
        return GeoScheme(soils=["soil"], walls=["wall"], damping=self.damping,
                         rough_walls=["wall"])   # the basement sticks

    # Material (Table 2 by default) and geometry, checked before anything
    # runs.
    def consume_user_options(self):
        o = self.options
        self.scheme.material = material_from(o)
        if o.final_time is not None:
            raise UserError("--tf conflicts with --slip and --slip-velocity, "
                            "which set the duration; give those instead")
        if o.slip is None:
            o.slip = 12.0
        validate.positive("--slip", o.slip, "m")
        validate.positive("--output-every", o.output_every, "m")
        validate.open_fraction("--ke-ratio", o.ke_ratio)
        validate.non_negative("--fine-until", o.fine_until, "m")
        validate.at_least("--markers", o.markers, 1)
        if not 0.0 < o.dip < 90.0:
            raise UserError("--dip %g is invalid; valid: 0 < dip < 90 deg"
                            % o.dip)
        o.length = validate.particles_across("--length", o.length, o.dx,
                                             minimum=20) * o.dx
        o.height = validate.particles_across("--height", o.height, o.dx,
                                             minimum=8) * o.dx
        # the tip sits on a lattice line so each block owns whole columns
        o.x_tip = round(0.5 * o.length / o.dx) * o.dx
        if self.stage == "load":
            self.check_slip(o)
        k0_choice(o, self.scheme.material, o.height)
        self.scheme.dx = o.dx
        validate.wall_speed("--slip-velocity", o.slip_velocity,
                            self.scheme.material)

    @staticmethod
    def check_slip(o):
        """The slip keeps the scene's geometry: the hanging wall moves by at
        most 80 % of its own width (contraction: towards the foot wall;
        extension: away from it, opening its side), and in extension it
        drops by at most the layer height (deeper, the foot wall's
        basement would stand as a cliff over the whole layer)."""
        a = math.radians(o.dip)
        cos_a, sin_a = math.cos(a), math.sin(a)
        limit = 0.8 * o.x_tip / cos_a
        why = ("moves the hanging wall %.1f m %s, more than 80 %% of its "
               "%.1f m" % (o.slip * cos_a, "towards the foot wall side"
                           if o.regime == "contraction" else
                           "away from the foot wall", o.x_tip))
        if o.regime == "extension" and o.height / sin_a < limit:
            limit = o.height / sin_a
            why = ("drops the hanging wall %.1f m, more than the layer "
                   "height %.1f m" % (o.slip * sin_a, o.height))
        if o.slip > limit:
            raise UserError("--slip %g m %s; use --slip <= %.1f"
                            % (o.slip, why, limit))

    def configure_loading(self):
        o, s = self.options, self.scheme
        slips = output_schedule(o.slip, o.output_every, o.fine_until)
        s.configure_solver(tf=o.slip / o.slip_velocity,
                           pfreq=NO_PERIODIC_OUTPUT,
                           output_at_times=slips / o.slip_velocity)

    def hanging_velocity(self):
        """``(u, v)`` of the hanging wall: along the fault, down-dip in
        extension, up-dip in contraction."""
        o = self.options
        a = math.radians(o.dip)
        sign = 1.0 if o.regime == "extension" else -1.0
        return (sign * o.slip_velocity * math.cos(a),
                -sign * o.slip_velocity * math.sin(a))

    def walls(self):
        """The basement: deep enough (and side walls high enough) for the
        whole slip of a loading run; a flat basement while settling."""
        o, s = self.options, self.scheme
        layers = wall_layers_needed(s.hdx)
        t = layers * o.dx
        rise = o.slip * math.sin(math.radians(o.dip))
        depth = t if self.stage == "settle" else rise + t + o.dx
        depth = math.ceil(depth / o.dx - 1e-9) * o.dx
        top = math.ceil((o.height + rise + t) / o.dx) * o.dx
        parts = fault_basement(o.length, o.dx, layers, o.x_tip, o.dip,
                               depth, top)
        vel = {}
        if self.stage == "load":
            vel["hangingwall"] = self.hanging_velocity()
        return wall_array("wall", parts, s.material.rho, o.dx, s.hdx,
                          velocity=vel)

    def soil(self):
        o, s = self.options, self.scheme
        mat = s.material
        x, y = rectangle(0.0, o.length, 0.0, o.height, o.dx)
        stress = None
        if o.k0_start:
            stress = at_rest_stress(mat, o.height - y, o.k0)
        pa = soil_array("soil", x, y, mat, o.dx, s.hdx, stress=stress)
        pa.add_property("layer", data=marker_layers(y, o.height, o.markers))
        return pa

    def state_metadata(self):
        o = self.options
        return dict(scene="fault_propagation",
                    material=self.scheme.material.as_dict(),
                    length=o.length, height=o.height, dx=o.dx,
                    hdx=self.scheme.hdx, markers=o.markers)

    def create_particles(self):
        if self.stage == "load" and self.state:
            soil = self.load_saved_state()["soil"]
        else:
            soil = self.soil()
        return [soil, self.walls()]

    def _create_particles(self, particle_factory, *args, **kw):
        super()._create_particles(particle_factory, *args, **kw)
        for pa in self.particles:
            if pa.name == "soil":
                pa.add_output_arrays(["layer"])

    loading_label = "fault slip [m]"

    def loading_amount(self):
        return self.options.slip_velocity, self.options.slip

    # Results.
    def loading_params(self):
        o = self.options
        return dict(regime=o.regime, dip=o.dip, slip=o.slip,
                    slip_velocity=o.slip_velocity, length=o.length,
                    height=o.height, x_tip=o.x_tip, markers=o.markers)

    def finish_loading(self, stats):
        params = self.run_params()
        self.write_params()
        summary = fault.analyse(self.output_dir, params)
        summary.update(stats)
        self.write_summary(summary)
        self._message(partial(summary) + fault.headline(summary))
        self._message("summary: %s" % self.output_path("summary.json"))


def analyse(directory):
    """``geosph analyse fault_propagation DIR``: metrics, profiles and
    figures again from the output files; ``summary.json`` updated."""
    summary = merge_summary(directory, fault.analyse(directory))
    for line in [fault.headline(summary)] + fault.report(summary):
        say(partial(summary) + line)
    return summary


def main(argv=None):
    argv = sys.argv[1:] if argv is None else argv
    run_two_stage(FaultPropagation, argv, fname="fault_propagation",
                  default_dir="fault_propagation_output")


if __name__ == "__main__":
    main(sys.argv[1:])
