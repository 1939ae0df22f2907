"""Oscillating plate: an elastic cantilever clamped by a rough wall.

The oscillating-plate benchmark of Gray et al. (2001), as PySPH's
``examples/solid_mech/oscillating_plate.py`` sets it up: a plate ``--length``
long and ``--thickness`` thick (default 0.2 m x 0.02 m, rho 1000 kg/m^3,
E = 2 MPa, nu = 0.3975), no gravity, started with the first bending mode's
velocity profile of amplitude ``--vf`` times the bulk sound speed.  The
material's cohesion (1 GPa) keeps it elastic.  ``--support`` says how it is
held:

``wall``
    its left end touches the face of a rigid rough wall block (two layers
    thick, a few rows taller than the plate): the rough wall is the clamp;
``embedded``
    PySPH's clamp: the plate goes on ``--length / 4`` into the wall, between
    wall layers above and below and against a wall at its far end;
``free``
    no wall: the plate is free at both ends (free-free first mode).

The period of the tip's vertical velocity is compared with Euler-Bernoulli
beam theory, ``f = (beta L)^2 / (2 pi L^2) sqrt(E' I / (rho A))`` with the
plane-strain modulus ``E' = E / (1 - nu^2)`` (a plate, not a beam: the strain
along z is held), ``beta L = 1.875`` clamped-free, ``4.730`` free-free.
Outputs ``tip.csv`` (time, tip velocity and displacement, root slip) and
``summary.json`` (period, theory, relative error, the largest displacement
of the root along the wall).  ``geosph run oscillating_plate``.
"""
import csv
import math
import sys

import numpy as np

from geosph.run import validate
from geosph.run.app import GeoApplication
from geosph.io.summary import partial
from geosph.core.geometry import rectangle, soil_array, wall_array, \
    wall_layers_needed
from geosph.core.scheme import NO_PERIODIC_OUTPUT, GeoScheme
from geosph.run.material_options import add_material_options, material_from

DESCRIPTION = ("elastic plate clamped by a rough wall (oscillating-plate "
               "benchmark): bending period against beam theory")

#: the plate's material (the material options' defaults), as PySPH's
#: example: no friction, and a cohesion that keeps it elastic
MATERIAL = dict(E=2e6, nu=0.3975, rho=1000.0, phi=0.0, psi=0.0, c=1e9)

#: beta L of the first bending mode: clamped-free and free-free
BETA_L = {"wall": 1.875, "embedded": 1.875, "free": 4.730}
SUPPORTS = tuple(BETA_L)


def beam_period(length, thickness, E, nu, rho, support="wall",
                plane_strain=True):
    """Euler-Bernoulli first-mode period [s] of a plate ``length`` x
    ``thickness`` (per unit width), with ``E / (1 - nu^2)`` in plane
    strain."""
    Ep = E / (1.0 - nu * nu) if plane_strain else E
    bl = BETA_L[support]
    f = bl * bl / (2.0 * math.pi * length ** 2) * math.sqrt(
        Ep * thickness ** 2 / (12.0 * rho))
    return 1.0 / f


def mode_shape(x, length, support="wall"):
    """First bending mode at ``x`` (0 at the root, ``length`` at the tip),
    scaled as PySPH's example scales it (about 1 at a clamped plate's tip),
    0 for ``x < 0``."""
    x = np.asarray(x, dtype=float)
    if support == "free":
        bl = BETA_L["free"]
        k = bl / length
        s = (math.cosh(bl) - math.cos(bl)) / (math.sinh(bl) - math.sin(bl))
        phi = (np.cosh(k * x) + np.cos(k * x) -
               s * (np.sinh(k * x) + np.sin(k * x)))
        return 0.5 * phi
    kl = BETA_L["wall"]
    k = kl / length
    m = math.sin(kl) + math.sinh(kl)
    n = math.cos(kl) + math.cosh(kl)
    q = 2.0 * (math.cos(kl) * math.sinh(kl) - math.sin(kl) * math.cosh(kl))
    phi = (m * (np.cos(k * x) - np.cosh(k * x)) -
           n * (np.sin(k * x) - np.sinh(k * x))) / q
    return np.where(x > 0.0, phi, 0.0)


def zero_crossings(t, u):
    """Times at which ``u(t)`` changes sign (linearly interpolated)."""
    t = np.asarray(t, dtype=float)
    u = np.asarray(u, dtype=float)
    s = np.signbit(u)
    i = np.nonzero(s[1:] != s[:-1])[0]
    return t[i] - u[i] * (t[i + 1] - t[i]) / (u[i + 1] - u[i])


def period_from_displacement(t, u):
    """Period of a displacement ``u(t)`` that starts at 0 (t = 0 with the
    initial velocity): twice the mean spacing of its zero crossings, the
    start counted; ``None`` before the first half period.  (The tip's
    velocity carries the higher modes the start excites and crosses zero
    more often than the fundamental does; its displacement does not.)"""
    tc = zero_crossings(t, u)
    if len(tc) < 1:
        return None
    return 2.0 * float(tc[-1]) / len(tc)


class TipRecorder(object):
    """Post-step callback: the tip's mean vertical velocity and
    displacement, and the root's displacement along the wall (largest
    ``|uy|`` of the plate's first column, at the wall face)."""

    def __init__(self, soil, tip, root, every=1):
        self.soil = soil
        self.tip = tip
        self.root = root
        self.every = every
        self.rows = []

    def __call__(self, solver):
        if solver.count % self.every:
            return
        s = self.soil
        tip = self.tip
        root = self.root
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
                         rough_walls=["wall"], bonded_walls=["wall"])

    def consume_user_options(self):
        o = self.options
        validate.positive("--vf", o.vf)
        validate.positive("--periods", o.periods)
        o.length = validate.particles_across("--length", o.length,
                                             o.dx) * o.dx
        o.thickness = validate.particles_across("--thickness", o.thickness,
                                                o.dx) * o.dx
        self.scheme.material = material_from(o)
        self.scheme.dx = o.dx
        if o.wall_contact == "rough":
            self.scheme.bonded_walls = []
        if o.support == "free":
            self.scheme.walls = []
            self.scheme.rough_walls = []
            self.scheme.bonded_walls = []

    def theory(self):
        o = self.options
        return beam_period(o.length, o.thickness, o.E, o.nu, o.rho,
                           o.support)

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
        plate = soil_array("plate", x, y, mat, dx, s.hdx)
        cs = math.sqrt(mat.K / mat.rho)
        plate.v[:] = o.vf * cs * mode_shape(x, L, o.support)
        arrays = [plate]
        if o.support == "wall":
            parts = {"clamp": rectangle(-t, 0.0, -0.5 * H - t, 0.5 * H + t,
                                        dx)}
            arrays.append(wall_array("wall", parts, mat.rho, dx, s.hdx,
                                     normals={"clamp": (1.0, 0.0)}))
        elif o.support == "embedded":
            parts = {"top": rectangle(-inside, 0.0, 0.5 * H, 0.5 * H + t, dx),
                     "base": rectangle(-inside, 0.0, -0.5 * H - t, -0.5 * H,
                                       dx),
                     "left": rectangle(-inside - t, -inside, -0.5 * H - t,
                                       0.5 * H + t, dx)}
            arrays.append(wall_array("wall", parts, mat.rho, dx, s.hdx))
        return arrays

    def create_tools(self):
        o = self.options
        p = self.particles[0]
        tip = p.x0 > o.length - o.dx
        root = (p.x0 > 0.0) & (p.x0 < o.dx)
        if o.wall_contact == "rough":
            self.scheme.bonded_walls = []
        if o.support == "free":
            root[:] = False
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
        period = period_from_displacement(rows[:, 0], rows[:, 2])
        theory = self.theory()
        summary = dict(scene="oscillating_plate", support=o.support,
                       wall_contact=o.wall_contact,
                       dx=o.dx, vf=o.vf, length=o.length,
                       thickness=o.thickness, period_s=period,
                       theory_period_s=theory,
                       relative_error=(None if period is None else
                                       period / theory - 1.0),
                       root_slip_m=float(rows[:, 3].max()) if len(rows)
                       else 0.0,
                       tip_amplitude_m=float(np.abs(rows[:, 2]).max())
                       if len(rows) else 0.0)
        summary.update(stats)
        self.write_summary(summary)
        self._message("%speriod %s s (beam theory %.4g s), root slip %.3g m"
                      % (partial(summary), "%.4g" % period if period else "-", theory,
                         summary["root_slip_m"]))


def main(argv=None):
    OscillatingPlate(fname="oscillating_plate").run(argv)


if __name__ == "__main__":
    main(sys.argv[1:])
