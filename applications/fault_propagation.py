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
from geosph.core.errors import UserError
from geosph.core.geometry import (fault_basement_for,
                                  fault_slip_limit, marker_layers, rectangle,
                                  soil_array, wall_array)
from geosph.core.scheme import NO_PERIODIC_OUTPUT
from geosph.run import validate
from geosph.run.material_options import retire_option
from geosph.run.staged import StagedApplication, output_schedule, reanalyse
from geosph.run.stages import run_two_stage

DESCRIPTION = ("blind fault through a weak layer (paper section 5): "
               "shear band from the fault tip, critical slip, surface "
               "rupture and displacement")

#: Table 2 of the paper: the layer's material, cohesionless and
#: non-dilatant (the paper's other groups: --cohesion 100e3, --psi 11),
#: and the layer's height and length [m]
TABLE2 = dict(E=20.16e6, nu=0.3, rho=1800.0, phi=30.0, psi=0.0, c=0.0)
HEIGHT, LENGTH = 40.0, 150.0


class FaultPropagation(StagedApplication):
    description = DESCRIPTION
    scene, analysis = "fault_propagation", fault
    duration_options = ("--slip", "--slip-velocity")
    loading = ("fault slip [m]", "slip_velocity", "slip")
    output_option = "--output-every"

    material = TABLE2
    material_notes = dict(c="paper: 0 or 100e3", psi="paper: 0 or 11")
    soil_name = "the sediment"
    rough_walls = ("wall",)     # the basement sticks
    soil_outputs = ("layer",)   # the marker layers

    def scene_options(self, parser):
        """The scene's own options (shared by both stages)."""
        add = parser.add_argument
        add("--regime", choices=("extension", "contraction"),
            default="contraction", help="normal fault pulled "
            "down-dip (extension) or reverse fault pushed "
            "up-dip (contraction); default contraction")
        add("--dip", type=float, default=30.0,
            help="blind fault dip theta [deg] (paper: 30, 45, "
            "60; default 30)")
        retire_option(parser, "--cohesion-kpa", "give --cohesion in Pa (e.g. "
                      "--cohesion 100e3 for 100 kPa)")
        retire_option(parser, "--dilation", "give the dilation angle as --psi "
                      "[deg]")
        add("--slip", type=float, default=None,
            help="final fault slip d [m] (default 12)")
        add("--slip-velocity", type=float, default=0.01,
            help="hanging-wall speed V [m/s] (paper 0.01)")
        add("--dx", type=float, default=1.0,
            help="particle spacing [m] (paper 1)")
        add("--height", type=float, default=HEIGHT,
            help="layer height H [m] (default 40)")
        add("--length", type=float, default=LENGTH,
            help="layer length [m] (default 150)")
        add("--markers", type=int, default=8,
            help="number of coloured marker layers (default 8)")
        add("--output-every", type=float, default=0.5,
            dest="output_every", help="slip between outputs "
            "[m] (default 0.5; five times finer up to "
            "--fine-until)")
        add("--fine-until", type=float, default=3.0,
            dest="fine_until", help="slip [m] up to which "
            "outputs are five times finer (default 3)")

    # Geometry and loading, checked before anything runs (the material,
    # --tf and the start: StagedApplication).
    def consume_scene_options(self, o):
        if o.slip is None:
            o.slip = 12.0
        validate.positive("--slip", o.slip, "m")
        validate.positive("--output-every", o.output_every, "m")
        validate.non_negative("--fine-until", o.fine_until, "m")
        validate.at_least("--markers", o.markers, 1)
        validate.inclination("--dip", o.dip)
        o.length = validate.particles_across("--length", o.length, o.dx,
                                             minimum=20) * o.dx
        o.height = validate.particles_across("--height", o.height, o.dx,
                                             minimum=8) * o.dx
        # the tip sits on a lattice line so each block owns whole columns
        o.x_tip = round(0.5 * o.length / o.dx) * o.dx
        if self.stage == "load":
            # the slip keeps the scene's geometry
            limit, why = fault_slip_limit(o.slip, o.dip, o.x_tip, o.height,
                                          o.regime == "extension")
            if o.slip > limit:
                raise UserError("--slip %g m %s; use --slip <= %.1f"
                                % (o.slip, why, limit))
        validate.wall_speed("--slip-velocity", o.slip_velocity,
                            self.layers.slowest)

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
        parts = fault_basement_for(o.length, o.height, o.dx, s.hdx, o.x_tip,
                                   o.dip, o.slip, flat=self.stage == "settle")
        vel = {}
        if self.stage == "load":
            vel["hangingwall"] = self.hanging_velocity()
        return wall_array("wall", parts, self.layers.materials[-1].rho, o.dx,
                          s.hdx, velocity=vel)

    def soil(self):
        o, s = self.options, self.scheme
        x, y = rectangle(0.0, o.length, 0.0, o.height, o.dx)
        depth = o.height - y
        stress = None
        if o.k0_start:
            stress = self.layers.at_rest_stress(depth, o.k0)
        pa = soil_array("soil", x, y, self.layers, o.dx, s.hdx,
                        stress=stress, depth=depth)
        pa.add_property("layer", data=marker_layers(y, o.height, o.markers))
        return pa

    def state_extra(self):
        return dict(markers=self.options.markers)

    def create_particles(self):
        if self.stage == "load" and self.state:
            soil = self.load_saved_state()["soil"]
        else:
            soil = self.soil()
        return [soil, self.walls()]

    # Results.
    def loading_params(self):
        o = self.options
        return dict(regime=o.regime, dip=o.dip, slip=o.slip,
                    slip_velocity=o.slip_velocity, length=o.length,
                    height=o.height, x_tip=o.x_tip, markers=o.markers)


def analyse(directory):
    """``geosph analyse fault_propagation DIR``: metrics, profiles and
    figures again from the output files; ``summary.json`` updated."""
    return reanalyse(directory, fault)


def main(argv=None):
    argv = sys.argv[1:] if argv is None else argv
    run_two_stage(FaultPropagation, argv, fname="fault_propagation",
                  default_dir="fault_propagation_output")


if __name__ == "__main__":
    main(sys.argv[1:])
