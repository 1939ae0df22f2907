"""A test application: a layered soil column settling under its own weight
in an oedometer (rough base, free-slip sides), its layers from
``--material FILE`` or one layer of the six material options.

The geostatic column's idea with the layers of
:mod:`geosph.core.material_file`: every particle takes the material of
its depth below the top of the soil; the scheme gets all of them.  The
run ends on the kinetic-energy criterion (or at ``--tf``); its
``summary.json`` holds, per layer, the vertical stress against ``g sum
rho_i h_i``, the lateral ratio against the layer's own ``nu/(1-nu)`` and
the surface settlement against the sum of the layers' oedometric
settlements, measured on the particles at least ``GEOSTATIC_MARGIN``
rows from the surface, the base and every interface.

``python tests/layered_column.py -d DIR [--material FILE] ...``
"""
import sys

import numpy as np

from geosph.analysis.column import layered_checks
from geosph.core.geometry import (box_walls, rectangle, soil_array,
                                  wall_array, wall_layers_needed)
from geosph.core.scheme import GeoScheme
from geosph.run.app import GeoApplication
from geosph.run.material_options import add_material_options, layers_from
from geosph.run.settle import KineticEnergySettling, add_settling_option

#: the six options' defaults: Table 1's stiffness, cohesive enough to
#: stay elastic
MATERIAL = dict(E=26e6, nu=0.3, rho=2000.0, phi=23.1, psi=10.6, c=1e6)


class LayeredColumn(GeoApplication):
    needs_output = True

    def add_user_options(self, group):
        group.add_argument("--width", type=float, default=0.5)
        group.add_argument("--height", type=float, default=2.0)
        group.add_argument("--dx", type=float, default=0.1)
        add_material_options(group, MATERIAL)
        add_settling_option(group, 1e-6)

    def create_scheme(self):
        return GeoScheme(soils=["soil"], walls=["wall"], damping=0.1)

    def consume_user_options(self):
        o = self.options
        self.layers = layers_from(o, o.height)
        self.scheme.set_materials(self.layers.materials)
        self.scheme.dx = o.dx

    def configure_scheme(self):
        super().configure_scheme()
        # the slowest sound wave crosses the column 20 times
        tf = 20.0 * self.options.height / self.layers.slowest.sound_speed
        self.scheme.configure_solver(tf=max(tf, 0.5), pfreq=100000)

    def create_particles(self):
        o, s = self.options, self.scheme
        x, y = rectangle(0.0, o.width, 0.0, o.height, o.dx)
        soil = soil_array("soil", x, y, self.layers, o.dx, s.hdx,
                          depth=o.height - y)
        parts = box_walls(o.width, o.height, o.dx, wall_layers_needed(s.hdx))
        base_rho = self.layers.materials[-1].rho
        wall = wall_array("wall", parts, base_rho, o.dx, s.hdx,
                          contact={"left": "free", "right": "free"})
        return [soil, wall]

    def create_tools(self):
        # the run ends once the column has settled (every rank alike)
        o = self.options
        self.settling = KineticEnergySettling(self, ["soil"], o.ke_ratio)
        self.solver.add_post_step_callback(self.settling)
        return []

    def run_params(self):
        o = self.options
        return dict(width=o.width, height=o.height, dx=o.dx,
                    layers=self.layers.as_dict())

    def finish(self):
        stats = self.run_statistics()  # collective: every rank takes part
        if self.rank != 0:
            return
        o = self.options
        checks = layered_checks(self.output_files[-1], self.layers,
                                o.height, o.dx)
        summary = dict(scene="layered_column",
                       timestep_material=self.scheme.timestep_material(),
                       dt=self.solver.dt, settling=self.settling.report(),
                       checks=checks)
        summary.update(stats)
        self.write_summary(summary)


def main(argv=None):
    LayeredColumn(fname="layered_column").run(argv)


if __name__ == "__main__":
    main(sys.argv[1:])
