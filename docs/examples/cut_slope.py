"""A cut slope under its own weight: the scene the manual's "Write your own
scene" page builds, block by block.  Copy it into a folder of scenes and
run it with ``GEOSPH_APPS=FOLDER geosph run cut_slope``."""
# -- imports
import math
import sys

import numpy as np

from geosph.core.geometry import (at_rest_stress, box_walls, rectangle,
                                  soil_array, wall_array, wall_layers_needed)
from geosph.core.scheme import GeoScheme
from geosph.run import validate
from geosph.run.app import GeoApplication
from geosph.run.material_options import add_material_options, material_from

# -- material
MATERIAL = dict(E=26e6, nu=0.3, rho=2000.0, phi=20.0, psi=0.0, c=0.0)
HEIGHT, CREST, RUNOUT = 2.0, 2.0, 3.0        # [m]

# -- description
DESCRIPTION = "cut slope under its own weight (the manual's example)"


class CutSlope(GeoApplication):
    progress_stage = "self-weight"

    # -- options
    def add_user_options(self, group):
        group.add_argument("--angle", type=float, default=45.0,
                           help="slope angle from the horizontal [deg]")
        group.add_argument("--dx", type=float, default=0.1,
                           help="particle spacing [m]")
        add_material_options(group, MATERIAL)

    # -- scheme
    def create_scheme(self):
        return GeoScheme(soils=["soil"], walls=["wall"])

    # -- checks
    def consume_user_options(self):
        o = self.options
        validate.inclination("--angle", o.angle)
        self.height = validate.particles_across("--dx", HEIGHT, o.dx,
                                                minimum=5) * o.dx
        self.scheme.material = material_from(o)
        self.scheme.dx = o.dx

    # -- stage
    def configure_scheme(self):
        super().configure_scheme()
        self.scheme.configure_solver(tf=1.0, pfreq=500)

    # -- geometry
    def create_particles(self):
        o, s, H = self.options, self.scheme, self.height
        mat = s.material
        t = math.tan(math.radians(o.angle))
        toe = CREST + H / t
        x, y = rectangle(0.0, toe, 0.0, H, o.dx)
        surface = np.clip(H - (x - CREST) * t, 0.0, H)
        keep = y < surface
        x, y, surface = x[keep], y[keep], surface[keep]
        soil = soil_array("soil", x, y, mat, o.dx, s.hdx,
                          stress=at_rest_stress(mat, surface - y))
        parts = box_walls(toe + RUNOUT, H, o.dx, wall_layers_needed(s.hdx),
                          right=False)
        wall = wall_array("wall", parts, mat.rho, o.dx, s.hdx,
                          contact={"left": "free"})
        return [soil, wall]

    # -- progress
    def progress_quantity(self, t):
        soil = self.particles[0]
        top = (soil.tag == 0) & (soil.y0 > self.height - self.options.dx)
        d = self.allreduce_sum(float(np.hypot(soil.ux[top],
                                              soil.uy[top]).sum()))
        n = self.allreduce_sum(int(top.sum()))
        return "crest displacement [m]", d / max(n, 1), None

    # -- results
    def finish(self):
        stats = self.run_statistics()       # every rank takes part
        if self.rank == 0:
            self.write_summary(dict(scene="cut_slope", **stats))


# -- main
def main(argv=None):
    CutSlope(fname="cut_slope").run(argv)


if __name__ == "__main__":
    main(sys.argv[1:])
