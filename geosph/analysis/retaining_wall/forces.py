"""The force the soil exerts on the mobile wall (the reaction of the
soil-wall pair terms of the solver's momentum equation), the retained
height and the kinematic bound priced on a deformed backfill.
"""
import math

import numpy as np

from geosph.analysis.earth_pressure import (Surface, active_lower_bound_on,
                                            mechanism_corners, mechanism_force,
                                            passive_upper_bound_on)
from geosph.core.constants import GRAVITY
from geosph.core.scheme import ALPHA, BETA, CONTACT_DISTANCE, GeoScheme




#: ``part`` code of the mobile wall (the left wall of :func:`box_walls`)
MOBILE = 1


G = GRAVITY


# -- forces ----------------------------------------------------------------
class WallForce:
    """The force the soil exerts on a wall part, from the arrays of output
    files, with the run's own artificial viscosity (``alpha``, ``beta``)
    and contact range (``contact_distance``, a fraction of ``dx``).  One
    PySPH evaluator is built and reused for every file of a run."""

    def __init__(self, material, dx, part=MOBILE, alpha=ALPHA, beta=BETA,
                 contact_distance=CONTACT_DISTANCE):
        self.material = material
        self.dx = dx
        self.part = part
        self.alpha, self.beta = alpha, beta
        self.contact_distance = contact_distance
        self.ev = None

    @classmethod
    def of_run(cls, params, material):
        """The force as the run of ``params.json`` computed it (a run
        recorded before its numerics were: the defaults it ran with)."""
        numerics = {k: params[k] for k in ("alpha", "beta",
                                           "contact_distance")
                    if params.get(k) is not None}
        return cls(material, params["dx"], **numerics)

    @staticmethod
    def _arrays(arrays):
        soil, wall = arrays["soil"], arrays["wall"]
        for p in ("bl00", "bl01", "bl10", "bl11", "au", "av", "aw"):
            if p not in wall.properties:
                wall.add_property(p)
        return soil, wall

    def __call__(self, arrays):
        """``(Fx, Fy)`` [N/m] on the wall particles of ``part``; ``arrays``
        as an output file's ``load(f)["arrays"]`` (the wall gets the
        evaluator's properties)."""
        soil, wall = self._arrays(arrays)
        if self.ev is None:
            from pysph.base.kernels import WendlandQuintic
            from pysph.sph.equation import Group
            from pysph.tools.sph_evaluator import SPHEvaluator
            from geosph.core.equations import (MomentumEquation,
                                               MonaghanArtificialViscosity,
                                               WallContact)
            scheme = GeoScheme(["soil"], ["wall"], self.material, self.dx,
                               contact_distance=self.contact_distance)
            eqs = [Group(equations=[
                MomentumEquation(dest="wall", sources=["soil"], gx=0.0,
                                 gy=0.0),
                MonaghanArtificialViscosity(
                    dest="wall", sources=["soil"],
                    c0=self.material.sound_speed, alpha=self.alpha,
                    beta=self.beta),
                WallContact(dest="wall", sources=["soil"],
                            r0=scheme.contact_range(),
                            D=scheme.contact_strength())])]
            # post-processing on the host also after an --opencl run
            self.ev = SPHEvaluator([soil, wall], eqs, dim=2,
                                   kernel=WendlandQuintic(dim=2),
                                   backend="cython")
        else:
            self.ev.update_particle_arrays([soil, wall])
        self.ev.evaluate(t=0.0, dt=0.0)
        sel = wall.part == self.part
        return (float(np.sum(wall.m[sel] * wall.au[sel])),
                float(np.sum(wall.m[sel] * wall.av[sel])))


def force_row(force, data, velocity):
    """The row ``(t, wall displacement, P_n, P_v, Fx, Fy)`` of one loaded
    output file (``data = load(f)``).  The soil is on the +x side of the
    mobile wall in both modes, so it pushes the wall towards -x:
    ``P_n = -Fx``; ``P_v = -Fy`` is positive when the soil drags the wall
    down."""
    t = float(data["solver_data"]["t"])
    fx, fy = force(data["arrays"])
    return (t, velocity * t, -fx, -fy, fx, fy)


def retained_height(soil, wall_x, dx):
    """Height of the soil against the mobile wall (face at ``wall_x``): the
    highest soil particle within 2 dx of the face, plus dx/2.  Behind a wall
    moving away the backfill subsides, behind one pushed in it heaves."""
    near = soil.x < wall_x + 2.0 * dx
    return float(soil.y[near].max() + 0.5 * dx) if near.any() else 0.0


def mobilised_delta(pn, pv):
    """Wall friction angle the force mobilises, ``atan(|P_v| / P_n)``, in
    degrees (None without a normal force)."""
    return math.degrees(math.atan2(abs(pv), pn)) if pn > 0.0 else None


def backfill_surface(soil, wall_x, dx, length):
    """The backfill's surface in front of the wall face at ``wall_x``, as a
    :class:`geosph.analysis.earth_pressure.Surface` in units of the retained height
    ``H_w`` (:func:`retained_height`), and ``H_w``: the top particle of
    each column dx wide, plus dx/2, from 2 dx off the face (nearer, the
    columns make ``H_w``) to the far wall, seen from the top corner
    (:meth:`~geosph.analysis.earth_pressure.Surface.seen_from_top`: where the
    surface drops from soil dragged up the wall, the shadow behind that
    soil is filled)."""
    hw = retained_height(soil, wall_x, dx)
    col = np.floor((soil.x - wall_x) / dx).astype(int)
    ok = (col >= 2) & (soil.x < length)
    top = np.full(col[ok].max() + 1 if ok.any() else 0, -np.inf)
    np.maximum.at(top, col[ok], soil.y[ok])
    k = np.nonzero(np.isfinite(top))[0]
    x = np.concatenate(([0.0], (k + 0.5) * dx)) / hw
    y = np.concatenate(([hw], top[k] + 0.5 * dx)) / hw
    return Surface(x, y).seen_from_top(), hw


def deformed_bound(soil, wall_x, dx, length, phi, delta, active=False, n=4,
                   start=None):
    """Kinematic bound of ``P_n`` (N/m) of the deformed backfill ``soil``
    (a particle array of an output; wall face at ``wall_x``): passive, an
    upper bound; ``active``, a lower bound.  The best mechanism under the
    measured surface (found with a uniform unit weight), priced with the
    particles' weights, which carry the dilation.  Returns a dict: ``Pn``
    (the bound), ``wall_height`` (of the soil against the wall),
    ``delta_deg`` and ``Kn`` (the mechanism's coefficient for a uniform
    soil, per ``gamma H_w^2 / 2``) and ``corners`` (the mechanism's, in
    units of ``H_w``).  The search starts from ``start`` (an earlier
    output's ``corners``) or
    refines from one block, and is the quick one (on a measured surface
    a longer one does not narrow the 0.1-0.4 % by which searches from other
    starts differ).  Angles in degrees; the mechanism stays above the
    wall's rigid base."""
    surface, hw = backfill_surface(soil, wall_x, dx, length)
    best = active_lower_bound_on if active else passive_upper_bound_on
    k, params = best(surface, phi, delta, n=n, start=start, quick=True)
    corners = mechanism_corners(params, n, surface)
    pn, _ = mechanism_force(params, n, phi, delta, surface,
                            (soil.x - wall_x) / hw, soil.y / hw, soil.m * G,
                            active=active)
    return dict(Pn=pn, wall_height=hw, delta_deg=delta, Kn=k,
                corners=corners)


def deformed_bound_name(mode):
    """What :func:`deformed_bound` is for the wall ``mode``, in words."""
    return ("lower bound of the subsided backfill" if mode == "active"
            else "upper bound of the heaved backfill")
