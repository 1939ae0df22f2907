"""Geometry helpers: particle lattices for soil bodies and wall layers.

Scenes build their particles from these instead of writing grids by hand.
Coordinates are cell centres of a square lattice of spacing ``dx``; walls
are ``layers`` rows of particles outside the soil, enough to fill the
kernel support (``2 h = 3 dx`` for ``k_h = 1.5`` needs 2 layers).
"""
import math
import numpy as np
from pysph.base.utils import get_particle_array

from geosph.core.constants import GRAVITY
from geosph.core.particle_materials import (as_materials, material_columns,
                                            set_material)

__all__ = ["rectangle", "box_walls", "fault_basement", "soil_array",
           "set_material", "material_columns", "wall_array",
           "wall_layers_needed",
           "friction_coefficient", "marker_layers", "PART_CODES",
           "at_rest_stress"]


def wall_layers_needed(hdx, radius_scale=2.0):
    """Number of wall layers that fill the kernel support of the soil row
    next to the wall: layer ``k`` lies ``k dx`` from that row, and only
    ``k dx < radius_scale * h`` counts (2 layers for ``k_h = 1.5``)."""
    return int(math.ceil(radius_scale * hdx - 1e-9)) - 1


def base_start(dx, hdx, travel):
    """Left end [m] of a base under a wall whose face is at ``x = 0``: the
    wall's own layers, the ``travel`` [m] the wall will move away from
    the soil, and one particle more."""
    layers = wall_layers_needed(hdx) * dx
    return -layers - (int(math.ceil(travel / dx)) + 1) * dx


def base_travel(base_x, dx, hdx):
    """The travel a base starting at ``base_x`` [m] (its leftmost
    particle) allows a wall behind it (the inverse of
    :func:`base_start`)."""
    start = base_x - 0.5 * dx
    return max(0.0, -start - wall_layers_needed(hdx) * dx - dx), start


def rectangle(x0, x1, y0, y1, dx):
    """Cell centres filling ``[x0, x1] x [y0, y1]`` at spacing ``dx``."""
    nx = int(round((x1 - x0) / dx))
    ny = int(round((y1 - y0) / dx))
    xs = x0 + dx * (np.arange(nx) + 0.5)
    ys = y0 + dx * (np.arange(ny) + 0.5)
    x, y = np.meshgrid(xs, ys, indexing="ij")
    return x.ravel(), y.ravel()


def box_walls(width, height, dx, layers, base=True, left=True, right=True,
              top_extra=0.0):
    """Wall particles around the soil rectangle ``[0, width] x [0, height]``.

    Returns a dict ``{"base": (x, y), "left": (x, y), "right": (x, y)}`` of
    the requested parts.  The base spans the corners; the side walls rise to
    ``height + top_extra``.
    """
    t = layers * dx
    parts = {}
    x_lo = -t if left else 0.0
    x_hi = width + t if right else width
    if base:
        parts["base"] = rectangle(x_lo, x_hi, -t, 0.0, dx)
    top = height + top_extra
    if left:
        parts["left"] = rectangle(-t, 0.0, 0.0, top, dx)
    if right:
        parts["right"] = rectangle(width, width + t, 0.0, top, dx)
    return parts


def soil_array(name, x, y, material, dx, hdx=1.5, stress=None, index=None,
               depth=None):
    """A soil particle array with optional initial stress ``stress =
    (s00, s11, s22, s01)`` (arrays or scalars).

    ``material`` is one :class:`~geosph.core.materials.DruckerPrager`;
    or the run's materials (a sequence; the scheme must have the same,
    :meth:`geosph.core.scheme.GeoScheme.set_materials`) with ``index``,
    each particle's index into them; or the soil's layers
    (:class:`geosph.core.material_file.Layers`) with ``depth``, each
    particle's depth below the top of the soil [m], which gives its layer
    (:meth:`~geosph.core.material_file.Layers.index_at`).  A particle has
    the density of its material and the mass ``rho dx^2``, and carries
    its material's constants (:func:`set_material`)."""
    x = np.asarray(x, dtype=float)
    y = np.asarray(y, dtype=float)
    if hasattr(material, "index_at"):
        if depth is None:
            raise ValueError("soil_array of layers: give each particle's "
                             "depth below the top of the soil (depth=...)")
        material, index = material.materials, material.index_at(depth)
    materials, index = as_materials(material, index, len(x))
    if len(materials) == 1:
        rho = materials[0].rho
    else:
        rho = np.array([m.rho for m in materials])[index]
    pa = get_particle_array(name=name, x=x, y=y, m=rho * dx * dx,
                            rho=rho, h=hdx * dx)
    from geosph.core.scheme import SOIL_PROPS
    for p in SOIL_PROPS:
        if p not in pa.properties:
            pa.add_property(p)
    pa.bl00[:] = 1.0
    pa.bl11[:] = 1.0
    pa.add_property("x0", data=x.copy())
    pa.add_property("y0", data=y.copy())
    set_material(pa, materials, index)
    if stress is not None:
        pa.s00[:], pa.s11[:], pa.s22[:], pa.s01[:] = stress
    return pa


def at_rest_stress(material, depth, k0="material", g=GRAVITY):
    """A K0 start (theory page, "Geostatic stage"): ``sigma_v = -rho g depth`` and
    ``sigma_xx = sigma_zz = K0 sigma_v``, no shear, as the tuple
    ``(s00, s11, s22, s01)`` of :func:`soil_array`.  ``k0``:
    ``"material"`` (the material's own at-rest ratio at each depth,
    :meth:`~geosph.core.materials.DruckerPrager.k0_oedometric`), ``"jaky"``
    (``1 - sin(phi)``) or a number (checked by
    :func:`geosph.run.validate.at_rest_ratio`)."""
    sv = -material.rho * g * np.asarray(depth, dtype=float)
    if k0 == "jaky":
        k = material.k0_jaky
    elif k0 == "material":
        k = material.k0_oedometric(sv)
    else:
        k = float(k0)
    return k * sv, sv, k * sv, 0.0


def fault_basement(length, dx, layers, x_tip, dip_deg, depth, side_height):
    """Rigid basement under the soil ``[0, length] x [0, ...]`` split by a
    blind fault, with a side wall on each block.

    The fault plane passes through the tip ``(x_tip, 0)`` and dips at
    ``dip_deg`` towards ``+x``: the hanging wall is the block above the
    plane (right), the foot wall the block below it (left).  Each block
    keeps the ``layers`` rows under its top surface, the ``layers`` rows
    along its side of the fault plane down to ``depth`` below the soil
    base (the face the soil meets once the blocks have slid past each
    other), and its side wall up to ``side_height``.  Returns
    ``{"footwall": (x, y), "hangingwall": (x, y)}``.
    """
    if not 0.0 < dip_deg < 90.0:
        raise ValueError("fault dip %g deg is invalid; valid: 0 < dip < 90"
                         % dip_deg)
    if not 0.0 < x_tip < length:
        raise ValueError("fault tip x = %g m lies outside the layer [0, %g] m"
                         % (x_tip, length))
    t = layers * dx
    depth = max(depth, t)
    x, y = rectangle(-t, length + t, -depth, side_height, dx)
    a = math.radians(dip_deg)
    # signed distance to the fault plane, positive on the hanging-wall side
    s = (x - x_tip) * math.sin(a) + y * math.cos(a)
    below = y < 0.0
    side = (x < 0.0) | (x > length)
    keep = (below & ((y > -t) | (np.abs(s) < t))) | (~below & side)
    hanging = np.where(side, x > length, s > 0.0)
    return {"footwall": (x[keep & ~hanging], y[keep & ~hanging]),
            "hangingwall": (x[keep & hanging], y[keep & hanging])}


def fault_basement_for(length, height, dx, hdx, x_tip, dip_deg, slip,
                       flat=False):
    """:func:`fault_basement` for a layer ``length`` x ``height`` [m]
    whose hanging wall will slip ``slip`` [m] along the fault: deep enough
    below the layer, and its side walls high enough, for that whole slip
    (``flat``: the basement one wall thick, as for settling, with the
    side walls as high)."""
    layers = wall_layers_needed(hdx)
    t = layers * dx
    rise = slip * math.sin(math.radians(dip_deg))
    depth = t if flat else rise + t + dx
    depth = math.ceil(depth / dx - 1e-9) * dx
    top = math.ceil((height + rise + t) / dx) * dx
    return fault_basement(length, dx, layers, x_tip, dip_deg, depth, top)


def fault_slip_limit(slip, dip_deg, x_tip, height, extension):
    """``(limit, why)``: the largest slip [m] that keeps a fault scene's
    geometry, and what ``slip`` beyond it would do.  The hanging wall
    moves by at most 80 % of its own width ``x_tip`` (contraction: towards
    the foot wall; extension: away from it, opening its side), and in
    extension it drops by at most the layer ``height`` (deeper, the foot
    wall's basement would stand as a cliff over the whole layer)."""
    a = math.radians(dip_deg)
    cos_a, sin_a = math.cos(a), math.sin(a)
    limit = 0.8 * x_tip / cos_a
    why = ("moves the hanging wall %.1f m %s, more than 80 %% of its %.1f m"
           % (slip * cos_a, "away from the foot wall" if extension else
              "towards the foot wall side", x_tip))
    if extension and height / sin_a < limit:
        limit = height / sin_a
        why = ("drops the hanging wall %.1f m, more than the layer height "
               "%.1f m" % (slip * sin_a, height))
    return limit, why


def marker_layers(y0, height, n):
    """Index ``0 .. n-1`` of the horizontal marker layer (``n`` layers of
    equal thickness over ``height``, counted from the base) each particle
    started in.  Markers only colour the plots; they have no mechanical
    role."""
    k = np.floor(np.asarray(y0) / (height / n))
    return np.clip(k, 0, n - 1)


#: codes of the ``part`` property of wall particles
PART_CODES = {"base": 0, "left": 1, "right": 2, "top": 3, "footwall": 4,
              "hangingwall": 5}
#: unit normals into the soil of the parts :func:`box_walls` makes
NORMALS = {"base": (0.0, 1.0), "left": (1.0, 0.0), "right": (-1.0, 0.0),
           "top": (0.0, -1.0)}


def friction_coefficient(contact):
    """``mu`` of a wall contact: ``"rough"`` -> -1 (no slip), ``"free"`` ->
    0 (free slip), a number -> ``tan(delta)`` for the wall friction angle
    ``delta`` in degrees (0 <= delta < 90)."""
    if contact in ("rough", None):
        return -1.0
    if contact in ("free", "free-slip", "smooth"):
        return 0.0
    delta = float(contact)
    if not 0.0 <= delta < 90.0:
        raise ValueError("wall friction angle delta = %g is invalid; valid: "
                         "0 <= delta < 90 degrees, 'rough' or 'free'" % delta)
    return math.tan(math.radians(delta))


#: weight of a wall particle in the MPI partition (a soil particle: 1)
WALL_LB_WEIGHT = 0.25


def wall_array(name, parts, rho, dx, hdx=1.5, contact=None, velocity=None,
               normals=None):
    """One wall particle array from ``parts`` (a dict ``{part: (x, y)}``,
    e.g. from :func:`box_walls`).

    ``contact`` maps a part to ``"rough"`` (the default), ``"free"`` or a
    wall friction angle in degrees (:func:`friction_coefficient`);
    ``velocity`` maps a part to its prescribed ``(uw, vw)``; ``normals``
    adds normals (into the soil) for parts other than base, left, right,
    top.  Property ``part`` holds :data:`PART_CODES` (other parts get 10,
    11, ... in order).
    """
    contact = contact or {}
    velocity = velocity or {}
    nrm = dict(NORMALS)
    nrm.update(normals or {})
    cols = {k: [] for k in ("x", "y", "mu", "nx", "ny", "uw", "vw", "part")}
    extra = 10
    for key, (x, y) in parts.items():
        n = len(x)
        nx, ny = nrm.get(key, (0.0, 0.0))
        uw, vw = velocity.get(key, (0.0, 0.0))
        code = PART_CODES.get(key)
        if code is None:
            code, extra = extra, extra + 1
        mu = friction_coefficient(contact.get(key, "rough"))
        for k, v in (("x", x), ("y", y), ("mu", np.full(n, mu)),
                     ("nx", np.full(n, nx)), ("ny", np.full(n, ny)),
                     ("uw", np.full(n, uw)), ("vw", np.full(n, vw)),
                     ("part", np.full(n, float(code)))):
            cols[k].append(np.asarray(v, dtype=float))
    c = {k: np.concatenate(v) for k, v in cols.items()}
    pa = get_particle_array(name=name, x=c["x"], y=c["y"], m=rho * dx * dx,
                            rho=rho, h=hdx * dx)
    from geosph.core.scheme import WALL_PROPS
    for p in WALL_PROPS:
        if p not in pa.properties:
            pa.add_property(p)
    for k in ("mu", "nx", "ny", "uw", "vw", "part"):
        pa.get(k)[:] = c[k]
    pa.slid[:] = np.where(c["mu"] == 0.0, 1.0, 0.0)   # free slip slides
    pa.u[:] = c["uw"]
    pa.v[:] = c["vw"]
    # MPI partition: a wall particle costs about a quarter of a soil one
    # (two short loops over its soil neighbours), so Zoltan weighs it so
    pa.add_constant("lb_weight", WALL_LB_WEIGHT)
    return pa


def set_wall_part(wall, part, velocity, contact):
    """Give the particles of wall ``part`` (a :data:`PART_CODES` value)
    the ``velocity`` ``(u, v)`` [m/s] and the ``contact`` (as
    :func:`wall_array`'s: ``"rough"``, ``"free"`` or a friction angle)
    of a loading, whatever they had before (a saved state's walls)."""
    mine = wall.part == part
    wall.uw[mine], wall.vw[mine] = velocity
    mu = friction_coefficient(contact)
    wall.mu[mine] = mu
    wall.slid[mine] = 1.0 if mu == 0.0 else 0.0   # free slip slides
