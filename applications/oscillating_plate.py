"""Oscillating plate: an elastic cantilever clamped by a rough wall.

The oscillating-plate benchmark of Gray et al. (2001), set up as PySPH's
``examples/solid_mech/oscillating_plate.py``: a plate ``--length`` by
``--thickness`` (default 0.2 m x 0.02 m, rho 1000 kg/m^3, E = 2 MPa, nu =
0.3975; a cohesion of 1 GPa keeps it elastic), no gravity, started with
the first bending mode's velocity, ``--vf`` times the sound speed.
``--support``: ``wall`` (its left end against a rigid rough wall block,
the clamp), ``embedded`` (PySPH's clamp: the plate goes ``--length / 4``
into the wall) or ``free`` (free-free first mode).  ``--material FILE``
gives layers across the thickness, from the top down.

The tip's period is compared with Euler-Bernoulli beam theory, ``f =
(beta L)^2 / (2 pi L^2) sqrt(E' I / (rho A))``, ``E' = E / (1 - nu^2)`` in
plane strain, ``beta L = 1.875`` clamped-free, ``4.730`` free-free (a
layered plate: the composite section's ``E' I``).  Outputs ``tip.csv``
(tip velocity and displacement, root slip) and ``summary.json``.
"""
import csv
import math
import sys

import numpy as np

from geosph.analysis.plate import (SUPPORTS, beam_period, headline,
                                   layered_beam_period, mode_shape,
                                   tip_summary)
from geosph.core.geometry import (rectangle, set_material, soil_array,
                                  wall_array, wall_layers_needed)
from geosph.core.scheme import NO_PERIODIC_OUTPUT, GeoScheme
from geosph.io.summary import partial
from geosph.run import validate
from geosph.run.app import GeoApplication
from geosph.run.material_options import add_material_options, layers_from

DESCRIPTION = ("elastic plate clamped by a rough wall (oscillating-plate "
               "benchmark): bending period against beam theory")

#: the plate's material (the material options' defaults), as PySPH's
#: example: no friction, and a cohesion that keeps it elastic
MATERIAL = dict(E=2e6, nu=0.3975, rho=1000.0, phi=0.0, psi=0.0, c=1e9)
#: artificial stress epsilon: the paper's 0.2 lets the tension at --vf 0.05
#: grow an odd-even mode that breaks the plate (docs: the plate's page)
ARTIFICIAL_STRESS = 0.5


class TipRecorder(object):
    """Post-step callback: the tip's mean vertical velocity and
    displacement, and the root's displacement along the wall (largest
    ``|uy|`` of the plate's first column, at the wall face)."""

    def __init__(self, soil, tip, root):
        self.soil, self.tip, self.root, self.rows = soil, tip, root, []

    def __call__(self, solver):
        s, tip, root = self.soil, self.tip, self.root
        slip = float(np.abs(s.uy[root]).max()) if root.any() else 0.0
        self.rows.append((float(solver.t), float(s.v[tip].mean()),
                          float(s.uy[tip].mean()), slip))


class OscillatingPlate(GeoApplication):
    description = DESCRIPTION
    progress_stage = "oscillation"

    def add_user_options(self, group):
        add = group.add_argument
        add("--length", type=float, default=0.2,
            help="free length L of the plate [m]")
        add("--thickness", type=float, default=0.02,
            help="plate thickness [m]")
        add("--dx", type=float, default=0.002, help="particle spacing [m]")
        add("--vf", type=float, default=0.01,
            help="initial velocity amplitude, fraction of the sound speed "
            "(PySPH's example: 0.05)")
        add("--support", choices=SUPPORTS, default="wall",
            help="wall: root against a rough wall block; embedded: PySPH's "
            "clamp; free: no wall")
        add("--periods", type=float, default=1.5,
            help="run length in beam-theory periods")
        add("--wall-contact", choices=("bonded", "rough"), default="bonded",
            help="bonded: the wall's stress follows its own velocity "
            "gradient (a clamp); rough: no slip, the stress extrapolated "
            "from the soil (the paper's walls)")
        add("--layers", type=int, default=None,
            help="wall layers (default as many as fill the kernel)")
        add_material_options(group, MATERIAL, notes=dict(
            c="1 GPa keeps the plate elastic"))

    def create_scheme(self):
        return GeoScheme(soils=["plate"], walls=["wall"], gravity=(0.0, 0.0),
                         rough_walls=["wall"], bonded_walls=["wall"],
                         eps_as=ARTIFICIAL_STRESS)

    def consume_user_options(self):
        o = self.options
        validate.positive("--vf", o.vf)
        validate.positive("--periods", o.periods)
        o.length = validate.particles_across("--length", o.length,
                                             o.dx) * o.dx
        o.thickness = validate.particles_across("--thickness", o.thickness,
                                                o.dx) * o.dx
        # one material, or layers across the thickness (--material)
        self.layers = layers_from(o, o.thickness)
        self.scheme.set_materials(self.layers.materials,
                                 self.layers.softening)
        self.scheme.dx = o.dx
        if o.wall_contact == "rough":
            self.scheme.bonded_walls = []
        if o.support == "free":
            self.scheme.walls = []
            self.scheme.rough_walls = []
            self.scheme.bonded_walls = []

    def theory(self):
        o = self.options
        if len(self.layers) == 1:
            m = self.layers.materials[0]
            return beam_period(o.length, o.thickness, m.E, m.nu, m.rho,
                               o.support)
        bottoms = list(self.layers.interfaces) + [o.thickness]
        tops = [0.0] + bottoms[:-1]
        return layered_beam_period(o.length, [
            (b - t, m.E, m.nu, m.rho) for t, b, m in zip(
                tops, bottoms, self.layers.materials)], o.support)

    def configure_scheme(self):
        super().configure_scheme()
        tf = self.options.periods * self.theory()
        self.scheme.configure_solver(tf=tf, pfreq=NO_PERIODIC_OUTPUT)

    def create_particles(self):
        o, s = self.options, self.scheme
        mat, dx, L, H = s.material, o.dx, o.length, o.thickness
        layers = o.layers or wall_layers_needed(s.hdx)
        t = layers * dx
        inside = L / 4.0 if o.support == "embedded" else 0.0
        x, y = rectangle(-inside, L, -0.5 * H, 0.5 * H, dx)
        plate = soil_array("plate", x, y, self.layers, dx, s.hdx,
                           depth=0.5 * H - y)
        cs = math.sqrt(mat.K / mat.rho)
        plate.v[:] = o.vf * cs * mode_shape(x, L, o.support)
        if o.support == "free":
            return [plate]
        if o.support == "wall":
            parts = {"clamp": rectangle(-t, 0.0, -0.5 * H - t, 0.5 * H + t,
                                        dx)}
            wall = wall_array("wall", parts, mat.rho, dx, s.hdx,
                              normals={"clamp": (1.0, 0.0)})
        else:
            parts = {"top": rectangle(-inside, 0.0, 0.5 * H, 0.5 * H + t, dx),
                     "base": rectangle(-inside, 0.0, -0.5 * H - t, -0.5 * H,
                                       dx),
                     "left": rectangle(-inside - t, -inside, -0.5 * H - t,
                                       0.5 * H + t, dx)}
            wall = wall_array("wall", parts, mat.rho, dx, s.hdx)
        # a bonded wall of a layered plate: the layer beside each particle
        set_material(wall, self.layers.materials,
                     self.layers.index_at(0.5 * H - wall.y))
        return [plate, wall]

    def create_tools(self):
        o = self.options
        p = self.particles[0]
        tip = p.x0 > o.length - o.dx
        root = (p.x0 > 0.0) & (p.x0 < o.dx) & (o.support != "free")
        self.recorder = TipRecorder(p, tip, root)
        self.solver.add_post_step_callback(self.recorder)
        return []

    def progress_quantity(self, t):
        rows = self.recorder.rows
        return "tip velocity [m/s]", rows[-1][1] if rows else 0.0, None

    def finish(self):
        stats = self.run_statistics()
        if self.rank != 0:
            return
        o = self.options
        rows = np.array(self.recorder.rows).reshape(-1, 4)
        with open(self.output_path("tip.csv"), "w", newline="") as f:
            w = csv.writer(f)
            w.writerow(["t", "v_tip", "uy_tip", "root_slip"])
            w.writerows(rows.tolist())
        summary = dict(scene="oscillating_plate", support=o.support,
                       wall_contact=o.wall_contact, dx=o.dx, vf=o.vf,
                       length=o.length, thickness=o.thickness,
                       **tip_summary(rows, self.theory()))
        summary.update(stats)
        self.write_summary(summary)
        self._message(partial(summary) + headline(summary))


def main(argv=None):
    OscillatingPlate(fname="oscillating_plate").run(argv)


if __name__ == "__main__":
    main(sys.argv[1:])
