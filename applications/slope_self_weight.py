"""Slope under its own weight: a cut slope that fails, or stands.

A soil body ``--height`` high with a flat crest ``--crest`` long on the
left and a slope face at ``--angle`` degrees to the horizontal on the
right rests on a rough base that runs on past the toe; a free-slip wall
holds it on the left.  It starts from an at-rest stress under its local
overburden (the material's own K0, or ``--k0``) and gravity acts from
t = 0, with no damping.  For a cohesionless soil the infinite-slope
factor of safety is ``tan(phi) / tan(angle)``: below 1 (the default 45
deg slope, phi = 20 deg) the face slides and the crest moves on; with
cohesion (``--cohesion 20e3``) the same slope stands with only an
elastic adjustment.  This is the example of ``docs/write_your_own_scene.rst``.

Outputs: PySPH files, ``crest.csv`` (crest displacement against time),
``summary.json`` and ``slope.png`` (final state coloured by displacement).
``geosph run slope_self_weight`` or ``python applications/
slope_self_weight.py``; ``geosph analyse slope_self_weight DIR``.
"""
import math
import sys

import numpy as np

from geosph.analysis import slope
from geosph.analysis.slope import is_crest, slope_surface
from geosph.core.geometry import (box_walls, rectangle, soil_array,
                                  wall_array, wall_layers_needed)
from geosph.core.scheme import GeoScheme
from geosph.io.summary import partial
from geosph.run import validate
from geosph.run.app import GeoApplication
from geosph.run.material_options import (add_material_options, layers_from,
                                         material_record)
from geosph.run.messages import say

DESCRIPTION = ("cut slope under its own weight (example scene): a "
               "cohesionless slope steeper than phi fails, a cohesive one "
               "stands")
#: the slope's material (the material options' defaults): Table 1's
#: stiffness and density, a friction angle below the face's 45 deg
MATERIAL = dict(E=26e6, nu=0.3, rho=2000.0, phi=20.0, psi=0.0, c=0.0)


class SlopeSelfWeight(GeoApplication):
    description = DESCRIPTION
    progress_stage = "self-weight"

    # 1. Options: geometry, material, resolution.
    def add_user_options(self, group):
        add = group.add_argument
        add("--height", type=float, default=2.0, help="slope height [m]")
        add("--crest", type=float, default=2.0, help="crest length [m]")
        add("--angle", type=float, default=45.0,
            help="slope angle from the horizontal [deg] (default 45)")
        add("--runout", type=float, default=3.0,
            help="length of base beyond the toe [m] (default 3)")
        add("--dx", type=float, default=0.1, help="particle spacing [m]")
        add_material_options(group, MATERIAL)
        add("--k0", default="material", help="at-rest ratio "
            "sigma_h/sigma_v of the start: 'material' (the default: the "
            "material's own at-rest ratio, on its cone where nu/(1-nu) "
            "lies outside), 'jaky' (1 - sin(phi)) or a number")

    def create_scheme(self):
        return GeoScheme(soils=["soil"], walls=["wall"])

    def consume_user_options(self):
        o = self.options
        validate.inclination("--angle", o.angle)
        o.height = validate.particles_across("--height", o.height, o.dx,
                                             minimum=5) * o.dx
        o.crest = validate.particles_across("--crest", o.crest, o.dx,
                                            minimum=5) * o.dx
        o.runout = validate.particles_across("--runout", o.runout, o.dx,
                                             minimum=3) * o.dx
        # one material, or horizontal layers of --material FILE, their
        # depths from the crest down
        self.layers = layers_from(o, o.height)
        self.scheme.set_materials(self.layers.materials,
                                 self.layers.softening)
        o.k0 = validate.at_rest_ratio(o.k0, self.layers, o.height)
        self.scheme.dx = o.dx

    def configure_scheme(self):
        super().configure_scheme()
        self.scheme.configure_solver(tf=1.0, pfreq=500)

    # 2. Geometry: lattice cut by the surface, a base and a left wall.
    def create_particles(self):
        o, s = self.options, self.scheme
        toe = o.crest + o.height / math.tan(math.radians(o.angle))
        x, y = rectangle(0.0, toe, 0.0, o.height, o.dx)
        surface = slope_surface(x, o.height, o.crest, o.angle)
        keep = y < surface
        x, y, surface = x[keep], y[keep], surface[keep]
        # at-rest stress under the local overburden
        depth = o.height - y
        stress = self.layers.at_rest_stress(depth, o.k0,
                                            surface=o.height - surface)
        soil = soil_array("soil", x, y, self.layers, o.dx, s.hdx,
                          stress=stress, depth=depth)
        layers = wall_layers_needed(s.hdx)
        parts = box_walls(toe + o.runout, o.height, o.dx, layers,
                          right=False, top_extra=0.5 * o.height)
        wall = wall_array("wall", parts, self.layers.materials[-1].rho,
                          o.dx, s.hdx,
                          contact={"left": "free"})
        return [soil, wall]

    # 3. What the progress lines show: the crest's movement.
    def soil(self):
        return next(pa for pa in self.particles if pa.name == "soil")

    def crest_displacement(self):
        """Mean displacement magnitude of the crest particles [m] (every
        rank calls it: it sums over ranks)."""
        o, soil = self.options, self.soil()
        sel = (soil.tag == 0) & is_crest(soil, o.height, o.crest, o.dx)
        d = np.hypot(soil.ux[sel], soil.uy[sel])
        total = self.allreduce_sum(float(d.sum()))
        count = self.allreduce_sum(int(sel.sum()))
        return total / max(count, 1)

    def progress_quantity(self, t):
        return "crest displacement [m]", self.crest_displacement(), None

    # 4. Results, from the output files (rank 0).
    needs_output = True

    def run_params(self):
        o = self.options
        return dict(height=o.height, crest=o.crest, angle=o.angle,
                    runout=o.runout, dx=o.dx, hdx=self.scheme.hdx, k0=o.k0,
                    **material_record(self.layers),
                    cfl=self.scheme.cfl,
                    kernel_correction=self.scheme.kernel_correction)

    def finish(self):
        stats = self.run_statistics()
        if self.rank != 0:
            return
        summary = slope.analyse(self.output_dir)
        summary.update(stats)
        self.write_summary(summary)
        self._message(partial(summary) + slope.headline(summary))


def analyse(directory):
    """``geosph analyse slope_self_weight DIR``: ``crest.csv``,
    ``slope.png`` and the summary's metrics again from the output files
    (``summary.json`` is left as the run wrote it)."""
    summary = slope.analyse(directory)
    say(slope.headline(summary))
    return summary


def main(argv=None):
    app = SlopeSelfWeight(fname="slope_self_weight")
    app.run(argv)


if __name__ == "__main__":
    main(sys.argv[1:])
