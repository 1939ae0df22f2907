"""Geostatic column: a soil column settles under its own weight.

A column of soil (default 1 m wide, 5 m high, Table 1 density and
stiffness) rests on a rough rigid base between free-slip side walls, so it
deforms as in an oedometer.  Gravity and damping (paper eqs. 45-46) bring it
to rest; the stage ends on a kinetic-energy criterion.  Checks, written to
``summary.json``:

* vertical stress against ``rho g depth``;
* lateral stress ratio ``sigma_xx / sigma_yy`` against ``nu / (1 - nu)``
  (elastic: the default cohesion is large enough that nothing yields);
* self-weight settlement of the surface against ``rho g H^2 / (2 M)``.

The settled state, accumulators reset, is saved as ``settled_state.hdf5``
for any later run.  ``python applications/geostatic_column.py`` or
``geosph run geostatic_column``.
"""
import sys


from geosph.run.app import GeoApplication
from geosph.io.summary import partial
from geosph.run import validate
from geosph.core.geometry import (box_walls, rectangle, soil_array,
                                  wall_array, wall_layers_needed)
from geosph.core.scheme import GeoScheme
from geosph.run.material_options import (add_material_options, layers_from,
                                         material_record, timestep_note)
from geosph.run.settle import (KineticEnergySettling, add_settling_option,
                               save_state)
from geosph.analysis import column as analysis

#: Table 1's stiffness and density, cohesive enough to stay elastic (the
#: material options' defaults)
MATERIAL = dict(E=26e6, nu=0.3, rho=2000.0, phi=23.1, psi=10.6, c=1e6)

DESCRIPTION = ("soil column settling under gravity in an oedometer; checks "
               "rho g z, K0 = nu/(1-nu) and the settlement")


class GeostaticColumn(GeoApplication):
    description = DESCRIPTION

    #: the run ends with the oedometer check (it needs 7 rows or more)
    checks_oedometer = True

    def add_user_options(self, group):
        group.add_argument("--width", type=float, default=1.0,
                           help="column width [m] (default 1)")
        group.add_argument("--height", type=float, default=5.0,
                           help="column height H [m] (default 5)")
        group.add_argument("--dx", type=float, default=0.1,
                           help="particle spacing [m] (default 0.1)")
        add_material_options(group, MATERIAL, notes=dict(
            c="1 MPa keeps the column elastic"))
        group.add_argument("--rough-walls", action="store_true",
                           default=False,
                           help="rough side walls instead of free-slip")
        add_settling_option(group, 1e-6, why="a decade below the "
                            "loading scenes': the oedometer checks read "
                            "the settled column")

    def create_scheme(self):
        return GeoScheme(soils=["soil"], walls=["wall"], damping=0.1)

    def consume_user_options(self):
        o = self.options
        # rough side walls: every wall particle sticks (no friction check)
        self.scheme.rough_walls = ["wall"] if o.rough_walls else []
        # whole numbers of particles: the column is n dx wide and high
        o.width = validate.particles_across("--width", o.width, o.dx) * o.dx
        # the oedometer check reads a row a kernel support (3 dx) away
        # from both the surface and the base: 7 rows at least
        rows = 2 * analysis.GEOSTATIC_MARGIN + 1 if self.checks_oedometer \
            else validate.MIN_ACROSS
        o.height = validate.particles_across("--height", o.height, o.dx,
                                             minimum=rows) * o.dx
        validate.open_fraction("--ke-ratio", o.ke_ratio)
        # one material, or the layers of --material FILE (top down)
        self.layers = layers_from(o, o.height)
        self.scheme.set_materials(self.layers.materials,
                                 self.layers.softening)
        self.scheme.dx = o.dx

    def configure_scheme(self):
        super().configure_scheme()
        # the slowest sound wave crosses the column twenty times
        tf = 20.0 * self.options.height / self.layers.slowest.sound_speed
        self.scheme.configure_solver(tf=max(tf, 0.5), pfreq=500)
        note = timestep_note(self.layers, self.scheme)
        if note and not self._checking:
            self._message(note)

    # Geometry: the column, and three wall layers below and beside it.
    def create_particles(self):
        o, s = self.options, self.scheme
        x, y = rectangle(0.0, o.width, 0.0, o.height, o.dx)
        soil = soil_array("soil", x, y, self.layers, o.dx, s.hdx,
                          depth=o.height - y)
        parts = box_walls(o.width, o.height, o.dx, wall_layers_needed(s.hdx))
        side = "rough" if o.rough_walls else "free"
        # the walls take the density of the layer at the base
        wall = wall_array("wall", parts, self.layers.materials[-1].rho,
                          o.dx, s.hdx,
                          contact={"left": side, "right": side})
        return [soil, wall]

    # Settling ends on the kinetic-energy criterion (every rank decides alike).
    def create_tools(self):
        self.settling = KineticEnergySettling(self, ["soil"],
                                              ke_ratio=self.options.ke_ratio)
        self.solver.add_post_step_callback(self.settling)
        return []

    # Results: checks against the analytic oedometer, and the saved state.
    needs_output = True

    def run_params(self):
        o = self.options
        return dict(width=o.width, height=o.height, dx=o.dx,
                    hdx=self.scheme.hdx, cfl=self.scheme.cfl,
                    side_walls="rough" if o.rough_walls else "free-slip",
                    kernel_correction=self.scheme.kernel_correction,
                    ke_ratio=o.ke_ratio, **material_record(self.layers))

    def finish(self):
        stats = self.run_statistics()  # collective: every rank takes part
        if self.rank != 0:
            return
        o, last = self.options, self.output_files[-1]
        single = len(self.layers.materials) == 1
        mat = self.layers.materials[0]
        if single:
            checks = analysis.geostatic_checks(last, height=o.height,
                                               dx=o.dx, material=mat)
        else:   # per layer, away from the interfaces
            checks = analysis.layered_checks(last, self.layers, o.height,
                                             o.dx)
        self.settling.write_history(self.output_path("settling.csv"))
        state = save_state(last, self.output_path("settled_state.hdf5"),
                           metadata=dict(scene="geostatic_column",
                                         width=o.width, height=o.height,
                                         dx=o.dx, hdx=self.scheme.hdx,
                                         **material_record(self.layers)))
        params = self.run_params()
        params.pop("ke_ratio")
        summary = dict(scene="geostatic_column", parameters=params,
                       settling=self.settling.report(),
                       checks=checks, state_file=state)
        summary.update(stats)
        self.write_summary(summary)
        self._message("summary: %s" % self.output_path("summary.json"))
        if not single:
            for layer in checks["layers"]:
                self._message("  %slayer %-10s vertical stress error %.3g, "
                              "lateral ratio error %.3g" % (
                                  partial(summary), layer["name"],
                                  layer["vertical_stress"],
                                  layer["lateral_ratio_error"]))
            if "settlement_error" in checks:
                self._message("  %ssettlement error %.3g" % (
                    partial(summary), checks["settlement_error"]))
            return
        analysis.plot_geostatic(last, checks, self.output_path(
            "geostatic_column.png"), height=o.height, material=mat)
        for k, v in checks["relative_errors"].items():
            self._message("  %s%-22s relative error %.3g"
                          % (partial(summary), k, v))


def main(argv=None):
    app = GeostaticColumn(fname="geostatic_column")
    app.run(argv)


if __name__ == "__main__":
    main(sys.argv[1:])
