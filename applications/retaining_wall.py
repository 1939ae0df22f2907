"""Retaining wall: a backfill failing in the active or passive state.

Section 4 and Table 1 of the paper.  A backfill 5 m high (10 m long when
active, 20 m when passive) rests on a rough base between a mobile wall on
the left and a static wall on the right.  It first settles under gravity
(damped geostatic stage, ended on kinetic energy); then the mobile wall is
pulled away (active) or pushed in (passive) at ``--wall-velocity`` until it
has moved ``--wall-displacement``.  A shear band forms without a seed; its
angle at the surface is compared with the Coulomb, Roscoe and Arthur
angles, and the force on the wall with the Rankine and Coulomb limit
values.  ``--init-from DIR`` reuses a settled backfill; ``--k0-start``
replaces the settling by a K0 stress state.

Outputs: PySPH files, ``wall_force.csv``, ``summary.json`` and figures
(``fields.png``, ``wall_force.png``, ``band.png``).  ``geosph analyse
retaining_wall DIR`` recomputes them from the files.
"""
import sys

from geosph.analysis import retaining_wall as rw
from geosph.core.errors import UserError
from geosph.core.geometry import (PART_CODES, base_start,
                                  base_travel, box_walls, rectangle,
                                  set_wall_part, soil_array, wall_array,
                                  wall_layers_needed)
from geosph.core.scheme import NO_PERIODIC_OUTPUT
from geosph.run import validate
from geosph.run.staged import (StagedApplication, output_schedule,
                               reanalyse, steps_between_outputs)
from geosph.run.stages import run_two_stage

DESCRIPTION = ("backfill behind a moving retaining wall (paper section 4): "
               "active/passive shear band, wall forces, band angle")

#: Table 1 of the paper: the backfill's material (the material options'
#: defaults) and height [m]
TABLE1 = dict(E=26e6, nu=0.3, rho=2000.0, phi=23.1, psi=10.6, c=0.0)
HEIGHT = 5.0


class RetainingWall(StagedApplication):
    description = DESCRIPTION
    scene, analysis = "retaining_wall", rw
    duration_options = ("--wall-displacement", "--wall-velocity")
    loading = ("wall displacement [m]", "wall_velocity", "wall_displacement")
    output_option = "--outputs"

    material = TABLE1
    soil_name = "the backfill"

    def scene_options(self, parser):
        """The scene's own options (shared by both stages)."""
        add = parser.add_argument
        add("--mode", choices=("active", "passive"), default="active",
            help="pull (active) or push (passive) the wall")
        add("--dx", type=float, default=0.1,
            help="particle spacing [m] (paper: 0.1; 0.05, 0.15)")
        add("--wall-velocity", type=float, default=0.01,
            help="wall speed [m/s]")
        add("--wall-displacement", type=float, default=None,
            help="final wall movement [m] (default 0.16 active, 0.8 passive)")
        add("--wall-friction", default="rough", help="'rough' (default), "
            "'free' or a wall friction angle delta [deg]")
        add("--length", type=float, default=None,
            help="backfill length [m] (default 10 active, 20 passive)")
        add("--height", type=float, default=HEIGHT,
            help="backfill height H [m]")
        add("--fine-until", type=float, default=0.0, help="wall displacement "
            "[m] up to which outputs are five times more frequent (resolves "
            "onset and trace; 0: uniform)")
        add("--outputs", type=int, default=None, help="number of outputs "
            "along the wall movement, evenly spaced in steps, the last at "
            "its end (default 32)")

    # Geometry and loading, checked before anything runs (the material,
    # --tf and the start: StagedApplication).
    def consume_scene_options(self, o):
        if o.freq is not None and o.outputs is not None:
            raise UserError("--pfreq and --outputs both set the output "
                            "interval; give only one")
        if o.outputs is None:
            o.outputs = 32
        if o.length is None:
            o.length = 10.0 if o.mode == "active" else 20.0
        if o.wall_displacement is None:
            o.wall_displacement = 0.16 if o.mode == "active" else 0.8
        validate.positive("--wall-displacement", o.wall_displacement, "m")
        validate.wall_speed("--wall-velocity", o.wall_velocity,
                            self.layers.slowest)
        validate.at_least("--outputs", o.outputs, 2)
        validate.non_negative("--fine-until", o.fine_until, "m")
        validate.contact("--wall-friction", o.wall_friction)
        # base and static wall are rough; the mobile wall as asked
        self.scheme.rough_walls = (["wall"] if o.wall_friction in
                                   (None, "rough") else [])
        # whole numbers of particles (dx = 0.15 gives 10.05 m x 4.95 m)
        o.length = validate.particles_across("--length", o.length, o.dx,
                                             minimum=10) * o.dx
        o.height = validate.particles_across("--height", o.height, o.dx,
                                             minimum=5) * o.dx
        if o.mode == "passive" and o.wall_displacement >= 0.5 * o.length:
            raise UserError("--wall-displacement %g m pushes the wall more "
                            "than half the backfill length %g m; use a "
                            "longer --length or a smaller displacement"
                            % (o.wall_displacement, o.length))

    def configure_loading(self):
        o, s = self.options, self.scheme
        d, v = o.wall_displacement, o.wall_velocity
        if o.fine_until > 0:
            at = output_schedule(d, d / o.outputs, o.fine_until) / v
            s.configure_solver(tf=d / v, pfreq=NO_PERIODIC_OUTPUT,
                               output_at_times=at)
        else:
            dt = o.time_step or s.get_timestep()   # the step the run takes
            s.configure_solver(tf=d / v, pfreq=steps_between_outputs(
                d, o.outputs, v, dt))

    def geometry(self):
        """Soil and walls: the base reaches under the wall's whole travel."""
        o, s = self.options, self.scheme
        x, y = rectangle(0.0, o.length, 0.0, o.height, o.dx)
        depth = o.height - y
        stress = None
        if o.k0_start:
            stress = self.layers.at_rest_stress(depth, o.k0)
        soil = soil_array("soil", x, y, self.layers, o.dx, s.hdx,
                          stress=stress, depth=depth)
        layers = wall_layers_needed(s.hdx)
        parts = box_walls(o.length, o.height, o.dx, layers,
                          top_extra=0.3 * o.height)
        t = layers * o.dx
        parts["base"] = rectangle(self.base_x_min(), o.length + t, -t, 0.0,
                                  o.dx)
        wall = wall_array("wall", parts, self.layers.materials[-1].rho,
                          o.dx, s.hdx,
                          contact={"left": o.wall_friction})
        return soil, wall

    def create_particles(self):
        o = self.options
        if self.stage == "load" and self.state:
            arrays = self.load_saved_state()
            soil, wall = arrays["soil"], arrays["wall"]
        else:
            soil, wall = self.geometry()
        if self.stage == "load":
            if self.state:
                self.check_base_reach(wall)
            v = -o.wall_velocity if o.mode == "active" else o.wall_velocity
            set_wall_part(wall, rw.MOBILE, (v, 0.0), o.wall_friction)
        return [soil, wall]

    def base_x_min(self):
        """Left end of the base this run needs: under the wall's whole
        travel (active) and the wall's own layers."""
        o = self.options
        return base_start(o.dx, self.scheme.hdx, o.wall_displacement
                          if o.mode == "active" else 0.0)

    def check_base_reach(self, wall):
        """Refuse a saved state whose base ends before this loading's
        wall travel does (it was settled for a shorter displacement)."""
        o = self.options
        reach, have = base_travel(float(wall.x[wall.part == PART_CODES[
            "base"]].min()), o.dx, self.scheme.hdx)
        need = self.base_x_min()
        if have > need + 1e-9 * o.dx:
            raise UserError(
                "--init-from %s: the base of that state reaches %.3g m "
                "behind the wall, enough for about %.3g m of active wall "
                "movement; --wall-displacement %g needs %.3g m.  Settle "
                "again with --wall-displacement %g (the base is laid for "
                "it)" % (self.state, -have, reach, o.wall_displacement,
                         -need, o.wall_displacement))

    # Results.
    def loading_params(self):
        o = self.options
        return dict(mode=o.mode, wall_velocity=o.wall_velocity,
                    wall_displacement=o.wall_displacement,
                    wall_friction=o.wall_friction, length=o.length,
                    height=o.height)


def analyse(directory):
    """``geosph analyse retaining_wall DIR``: metrics, ``wall_force.csv``
    and figures again from the output files, ``summary.json`` updated."""
    return reanalyse(directory, rw)


def main(argv=None):
    argv = sys.argv[1:] if argv is None else argv
    run_two_stage(RetainingWall, argv, fname="retaining_wall",
                  default_dir="retaining_wall_output")


if __name__ == "__main__":
    main(sys.argv[1:])
