"""A probe scene for tests/test_walls.py (not collected by pytest).

A rectangle of soil ``--width`` x ``--height`` on a floor ``--length``
long, against a free-slip wall on the left (the granular collapse of Bui
et al. 2008: a column of aluminium bars 0.2 m wide, 0.1 m high, released
to run out to the right), built as a user builds a scene: ``soil_array``,
``box_walls``, ``wall_array``, ``GeoScheme`` without damping.  The floor
is rough or free-slip (``--floor``).  With ``--drop GAP`` the soil starts
``GAP`` above the floor, ``--x0`` from the left end, and falls onto it.
``--right-wall`` closes the floor's right end with a free-slip wall
(the left one is always there).

Every ``--probe-every`` steps a post-step callback records the lowest
soil centre and the one nearest the left wall face (in units of dx; the
faces are y = 0 and x = 0), the soil mass and particle count, the
kinetic energy and, for the lowest particle, what holds it up: its
stress, its soil neighbours within the kernel support and the mean
extrapolated stress of the wall particles in its support.  Written to
``probe.json`` at the end, also when the run guard stops the run, with
the deposit's run-out (the largest ``x`` of a soil centre) and height at
the wall (the largest ``y`` of a soil centre within 2 dx of it).
"""
import json
import sys

import numpy as np

from geosph.run.app import GeoApplication
from geosph.core.geometry import (box_walls, rectangle, soil_array,
                                  wall_array, wall_layers_needed)
from geosph.core.materials import DruckerPrager
from geosph.core.scheme import GeoScheme
from support import StepProbe

G = 9.81


class Probe(StepProbe):
    def row(self, step, t):
        app, o = self.app, self.app.options
        soil, wall = app.particles
        dx, h = o.dx, app.scheme.h
        k = int(np.argmin(soil.y))
        r = np.hypot(soil.x - soil.x[k], soil.y - soil.y[k])
        rw = np.hypot(wall.x - soil.x[k], wall.y - soil.y[k])
        near = rw < 2.0 * h
        wall_p = float(-(wall.s00[near] + wall.s11[near]).mean() / 2.0) \
            if near.any() else 0.0
        return dict(
            step=step, t=t,
            below=float(-soil.y.min() / dx),
            beyond_left=float(-soil.x.min() / dx),
            beyond_right=float((soil.x.max() - o.length) / dx)
            if o.right_wall else -1e9,
            mass=float(soil.m.sum()), count=int(len(soil.x)),
            ke=0.5 * float(np.sum(soil.m * (soil.u ** 2 + soil.v ** 2))),
            low=dict(index=k, x=float(soil.x[k]), y=float(soil.y[k]),
                     v=float(soil.v[k]), s11=float(soil.s11[k]),
                     p=float(-(soil.s00[k] + soil.s11[k] + soil.s22[k])
                             / 3.0),
                     soil_neighbours=int(np.count_nonzero(r < 2.0 * h)) - 1,
                     wall_neighbours=int(np.count_nonzero(near)),
                     nearest_wall=float(rw.min() / dx),
                     wall_pressure=wall_p))

    def write(self, status):
        app = self.app
        soil = app.particles[0]
        o = app.options
        at_wall = soil.x < 2.0 * o.dx
        out = dict(rows=self.rows, status=status, dx=o.dx,
                   material=app.scheme.material.as_dict(),
                   mass0=float(soil.m.sum()) if not self.rows else
                   self.rows[0]["mass"],
                   final=self.row(app.solver.count, app.solver.t),
                   runout=float(soil.x.max()),
                   height_at_wall=float(soil.y[at_wall].max())
                   if at_wall.any() else 0.0,
                   x=soil.x.tolist(), y=soil.y.tolist())
        with open(app.output_path("probe.json"), "w") as f:
            json.dump(out, f)


class Collapse(GeoApplication):
    description = "soil collapse or drop onto a floor (test probe)"

    def add_user_options(self, group):
        add = group.add_argument
        add("--width", type=float, default=0.2)
        add("--height", type=float, default=0.1)
        add("--length", type=float, default=0.5, help="floor length [m]")
        add("--dx", type=float, default=0.005)
        add("--E", type=float, default=0.84e6)
        add("--nu", type=float, default=0.3)
        add("--rho", type=float, default=2650.0)
        add("--phi", type=float, default=19.8)
        add("--psi", type=float, default=0.0)
        add("--cohesion", type=float, default=0.0)
        add("--floor", choices=["rough", "free"], default="rough")
        add("--drop", type=float, default=None,
            help="start GAP above the floor")
        add("--right-wall", action="store_true", default=False)
        add("--x0", type=float, default=0.1)
        add("--probe-every", type=int, default=50)
        add("--layers", type=int, default=None)

    def create_scheme(self):
        return GeoScheme(soils=["soil"], walls=["wall"], dx=0.005,
                         material=DruckerPrager(E=0.84e6, nu=0.3, rho=2650.0,
                                                phi=19.8, psi=0.0, c=0.0))

    def consume_user_options(self):
        o = self.options
        self.scheme.material = DruckerPrager(E=o.E, nu=o.nu, rho=o.rho,
                                             phi=o.phi, psi=o.psi,
                                             c=o.cohesion)
        self.scheme.dx = o.dx

    def configure_scheme(self):
        super().configure_scheme()
        self.scheme.configure_solver(tf=1.0, pfreq=2000)

    def create_particles(self):
        o, s = self.options, self.scheme
        mat = s.material
        x0 = 0.0 if o.drop is None else o.x0
        y0 = 0.0 if o.drop is None else o.drop
        x, y = rectangle(x0, x0 + o.width, y0, y0 + o.height, o.dx)
        soil = soil_array("soil", x, y, mat, o.dx, s.hdx)
        layers = o.layers or wall_layers_needed(s.hdx)
        parts = box_walls(o.length, o.height, o.dx, layers,
                          right=o.right_wall, top_extra=max(o.drop or 0.0,
                                                            o.height))
        wall = wall_array("wall", parts, mat.rho, o.dx, s.hdx,
                          contact={"left": "free", "right": "free",
                                   "base": o.floor})
        return [soil, wall]

    def create_tools(self):
        self.probe = Probe(self, self.options.probe_every)
        self.solver.add_post_step_callback(self.probe)
        return []

    def _stop_unstable(self, e):
        self.probe.write("unstable: %s" % e)
        super()._stop_unstable(e)

    def finish(self):
        self.probe.write("completed")


if __name__ == "__main__":
    Collapse(fname="collapse").run(sys.argv[1:])
