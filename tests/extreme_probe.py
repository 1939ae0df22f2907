"""A probe scene for tests/test_extremes.py (not collected by pytest).

The geostatic column, optionally undamped (``--undamped``: an elastic
block released from rest onto its base, whose total energy must not grow),
with a post-step callback that every ``--probe-every`` steps records the
kinetic, elastic and gravitational energy, the largest yield function
value, the continuity error of the density, the worst wall
penetration and the soil's mass and particle count; they are
written to ``probe.json`` at the end (also when the guard stops the run).
"""
import json
import os
import sys

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, os.path.join(os.path.dirname(HERE), "applications"))
import geostatic_column as gc  # noqa: E402
from support import StepProbe  # noqa: E402

G = 9.81


def elastic_energy(pa, mat):
    """Sum over particles of V (p^2 / 2K + ||s||^2 / 4G), V = m / rho."""
    p = (pa.s00 + pa.s11 + pa.s22) / 3.0
    d0, d1, d2 = pa.s00 - p, pa.s11 - p, pa.s22 - p
    ss = d0 * d0 + d1 * d1 + d2 * d2 + 2.0 * pa.s01 * pa.s01
    vol = pa.m / pa.rho
    return float(np.sum(vol * (p * p / (2.0 * mat.K) + ss / (4.0 * mat.G))))


def yield_values(pa, mat):
    """F = ||s|| + alpha_phi I1 - k_c of every particle, and the scale
    ||s|| + alpha_phi |I1| + k_c (at least 1 Pa: a stress-free surface
    particle of a cohesionless soil has scale 0) it is compared against."""
    I1 = pa.s00 + pa.s11 + pa.s22
    p = I1 / 3.0
    ns = np.sqrt((pa.s00 - p) ** 2 + (pa.s11 - p) ** 2 + (pa.s22 - p) ** 2
                 + 2.0 * pa.s01 ** 2)
    scale = ns + mat.alpha_phi * abs(I1) + mat.k_c
    return ns + mat.alpha_phi * I1 - mat.k_c, np.maximum(scale, 1.0)


class Probe(StepProbe):
    def row(self, step, t):
        app, mat = self.app, self.app.scheme.material
        soil = [pa for pa in app.particles if pa.name == "soil"][0]
        o = app.options
        ke = 0.5 * float(np.sum(soil.m * (soil.u ** 2 + soil.v ** 2)))
        F, scale = yield_values(soil, mat)
        # penetration: how far a soil centre lies beyond a wall face
        # (faces x = 0, x = width, y = 0), in units of dx
        pen = max(float(-soil.x.min()), float(soil.x.max() - o.width),
                  float(-soil.y.min())) / o.dx
        return dict(
            step=step, t=t, ke=ke,
            elastic=elastic_energy(soil, mat),
            grav=float(np.sum(soil.m * G * soil.y)),
            f_max=float(np.max(F / scale)),
            finite=bool(np.all(np.isfinite(soil.s00 + soil.s11 + soil.s01
                                           + soil.u + soil.v + soil.x))),
            # continuity: rho = rho0 exp(-eps_vol), released at rho0
            continuity=float(np.max(np.abs(
                soil.rho / (mat.rho * np.exp(-soil.eps_vol)) - 1.0))),
            eps_vol=float(np.max(np.abs(soil.eps_vol))),
            penetration=pen, mass=float(soil.m.sum()),
            count=int(soil.get_number_of_particles()),
            speed=float(np.sqrt(
                (soil.u ** 2 + soil.v ** 2).max())))

    def write(self):
        with open(self.app.output_path("probe.json"), "w") as f:
            soil = [pa for pa in self.app.particles if pa.name == "soil"][0]
            # released from rest, stress free: the initial total energy
            e0 = float(np.sum(soil.m * G * soil.y0))
            o = self.app.options
            # the column as made: (width / dx) x (height / dx) particles
            # of mass rho dx^2
            n0 = int(round(o.width / o.dx)) * int(round(o.height / o.dx))
            json.dump(dict(rows=self.rows, e0=e0, count0=n0,
                           mass0=n0 * self.app.scheme.material.rho
                           * o.dx * o.dx, material=self.app.scheme
                           .material.as_dict(), dt=self.app.solver.dt), f)


class ProbeColumn(gc.GeostaticColumn):
    # blocks of 4 x 4 particles: what the tests read is the probe
    checks_oedometer = False

    def add_user_options(self, group):
        super().add_user_options(group)
        group.add_argument("--undamped", action="store_true", default=False)
        group.add_argument("--probe-every", type=int, default=10)

    def consume_user_options(self):
        super().consume_user_options()
        if self.options.undamped:
            self.scheme.damping = 0.0

    def create_tools(self):
        tools = super().create_tools()
        self.probe = Probe(self, self.options.probe_every)
        self.solver.add_post_step_callback(self.probe)
        return tools

    def _stop_unstable(self, e):
        self.probe.write()
        super()._stop_unstable(e)

    def finish(self):
        self.probe.write()
        try:
            super().finish()
        except ValueError:
            # the column's oedometer analysis needs interior particles a
            # 4 x 4 block lacks; the probe is what the tests read
            pass


if __name__ == "__main__":
    ProbeColumn(fname="geostatic_column").run(sys.argv[1:])
