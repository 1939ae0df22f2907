"""Earth-pressure coefficients of a vertical wall behind a level,
cohesionless backfill: the limit states the retaining-wall scene is
compared with.

All coefficients here are of the force's *normal* component where the
wall is rough (``P_n = K_n gamma H^2 / 2``), except :func:`coulomb_k`,
which is Coulomb's coefficient of the whole resultant (``P_n = K
cos(delta) gamma H^2 / 2``).

Passive bounds
    With wall friction Coulomb's plane wedge overestimates the passive
    force; the paper compares with the NAVFAC DM7.02 chart (Caquot and
    Kerisel's curved surface).  Two limit-analysis values for a soil with
    associated flow lie either side of the exact passive force of such a
    soil (as far as the first is a lower bound):

    * :func:`passive_lower_bound`: Lancellotta's closed form (R.
      Lancellotta, "Analytical solution of passive earth pressure",
      Geotechnique 52(8), 2002, 617-619), derived by the lower-bound
      approach: a Rankine zone under the surface, a stress discontinuity
      at the wall and a fan between them.  Exact without wall friction or
      for a weightless soil; for a soil with weight the zones are joined
      at equal depth, so it is an approximate (conservative) lower bound,
      not a proven one.
    * :func:`passive_upper_bound`: the kinematic theorem on ``n`` rigid
      triangular blocks sharing the wall's top as a vertex (a discrete
      version of the wedge-and-fan mechanism; multi-block mechanisms as in
      A.-H. Soubra, Can. Geotech. J. 37(2), 2000, 463-478): each block
      slides on the ground and on its neighbour with the velocity jump
      inclined at ``phi`` to the slip line (dilating), and on the wall at
      ``delta`` (the wall interface treated as associated too), so no
      power is dissipated and the wall's power equals the power against
      gravity; minimised over the blocks' corners.  One block is
      Coulomb's wedge, so ``n = 1`` returns Coulomb's ``K cos(delta)``.

    For ``delta = 0`` both equal Rankine's ``Kp``.  The NAVFAC chart value
    is not read off here; Caquot and Kerisel's values are of the resultant
    (multiply by ``cos(delta)`` to compare).  A soil with ``psi < phi`` is
    no stronger than the associated soil of the bounds: by Radenkovic's
    first theorem (see H.-X. Li, Math. Mech. Solids 18(5), 2012, 524-542)
    the limit load of a perfectly plastic solid with non-associated flow
    is at most that of the associated solid with the same yield surface.
    So its passive force is at most the associated soil's and its active
    force at least it, and the kinematic bounds here bound it too (the
    passive one from above, the active one from below; small
    deformation, quasi-static loading); the stress fields (Lancellotta's,
    Rankine's) are references for it only.

Deformed backfill
    :func:`passive_upper_bound_on` and :func:`active_lower_bound_on`
    take the mechanisms under a :class:`Surface` that is not level -- a
    heaved or subsided backfill, measured -- and :func:`mechanism_force`
    prices a mechanism with point weights (a simulation's particles)
    instead of a uniform unit weight.  One block under a plane sloped
    surface is Coulomb's sloped wedge.

Active bound
    :func:`active_lower_bound`: the same block mechanisms with the blocks
    descending and the wall moving away, maximised: the kinematic theorem
    bounds the active force from *below*, and one block is Coulomb's
    active wedge.  With wall friction the curved mechanism lies a little
    above Coulomb's plane (1.1 % for the paper's backfill).  The wall
    enters only through the inclination of its resultant, so the bound at
    the friction angle a wall force mobilises, ``atan(P_v / P_n)``, holds
    for that force whatever the wall's contact law.  Rankine's stress field is
    statically admissible at a rough wall too (it puts no shear on it), so
    Rankine's ``Ka`` bounds the active force from above.

Why one long module: a kinematic mechanism, its power balance and the
search over its corners are one computation; split, the mechanism would
be read apart from the bound it gives.
"""
import functools
import hashlib
import json
import math
import os
import tempfile

import numpy as np


def coulomb_k(phi, delta, active=True):
    """Coulomb's earth-pressure coefficient of the resultant (inclined at
    ``delta`` to the wall's normal), vertical wall, level backfill;
    angles in degrees."""
    p, d = math.radians(phi), math.radians(delta)
    r = math.sqrt(math.sin(p + d) * math.sin(p) / math.cos(d))
    s = 1.0 + r if active else 1.0 - r
    return math.cos(p) ** 2 / (math.cos(d) * s * s)


def passive_lower_bound(phi, delta):
    """Lancellotta's passive coefficient of the normal component, ``K_n``
    (``sigma_n = K_n gamma z`` on the wall); angles in degrees,
    ``0 <= delta <= phi``."""
    _check_angles(phi, delta)
    p, d = math.radians(phi), math.radians(delta)
    two_theta = math.asin(math.sin(d) / math.sin(p)) + d
    root = math.sqrt(max(math.sin(p) ** 2 - math.sin(d) ** 2, 0.0))
    return (math.cos(d) / (1.0 - math.sin(p)) * (math.cos(d) + root)
            * math.exp(two_theta * math.tan(p)))


def _solve2(c1, c2, r):
    """``(x, y)`` with ``x c1 + y c2 = r`` for 2-vectors, or None."""
    det = c1[0] * c2[1] - c2[0] * c1[1]
    if abs(det) < 1e-14:
        return None
    return ((r[0] * c2[1] - c2[0] * r[1]) / det,
            (c1[0] * r[1] - r[0] * c1[1]) / det)


def _corners(params, n, depth_limit, fan=0.5 * math.pi):
    """Block corners P_0 (the wall's foot) .. P_n (on the surface) of the
    ``n``-block mechanism, wall top at (0, 1), and their directions
    ``omega`` from the top (0 down the wall, 90 deg along a level
    surface), from unconstrained parameters: ``n`` shares of the fan
    (softmax; ``fan`` is 90 deg, or wider for a surface that rises above
    the top corner: :attr:`Surface.fan`) and ``n`` log-radii (the last is
    the surface corner's distance from the wall; its height is the
    surface's).  None where a corner lies deeper than ``depth_limit``
    below the foot."""
    pts, omega = _corner_lists(params, n, depth_limit, fan)
    return (None if pts is None else np.array(pts)), np.array(omega)


def _corner_lists(params, n, depth_limit, fan=0.5 * math.pi):
    """:func:`_corners` as Python lists (an evaluation of a few blocks is
    quicker without arrays)."""
    p = np.asarray(params, float).tolist()
    top = max(p[:n])
    shares = [math.exp(v - top) for v in p[:n]]
    total = sum(shares)
    omega, acc = [0.0], 0.0
    for s in shares:
        acc += s
        omega.append(fan * acc / total)
    radius = [1.0] + [math.exp(v) for v in p[n:]]
    pts = [[r * math.sin(w), 1.0 - r * math.cos(w)]
           for r, w in zip(radius, omega)]
    pts[-1] = [radius[-1], 1.0]
    if depth_limit is not None and any(y < -depth_limit for _, y in pts):
        return None, omega
    return pts, omega


def _wall_power(params, n, phi, delta, depth_limit, active=False,
                velocities=None, surface=None):
    """The objective the bounds optimise, for one mechanism: the normal
    wall force per unit ``gamma H^2 / 2`` (wall speed 1, no power
    dissipated: the wall's power equals the power of gravity), negated for
    the active case (whose kinematic bound is a maximum), and ``inf`` where
    the mechanism is not admissible.  The blocks' velocities are appended
    to ``velocities`` if it is a list.

    Passive: the wall moves into the soil (+x) and the blocks rise; the
    jump on each base is inclined at ``phi`` to it, turned away from the
    ground, and the soil slides up the wall leaving it at ``delta``.
    Active: the wall moves away (-x) and the blocks descend, with the
    jumps turned the other way along the lines, still opening.

    ``surface``: a :class:`Surface` instead of the level one; the last
    corner lies on it, every block inside the soil, and the last block
    takes the soil between the line from the top to its corner and the
    surface."""
    cap = 0.0
    if surface is None:
        pts, omega = _corner_lists(params, n, depth_limit)
        if pts is None:
            return math.inf
    else:
        pts, omega = _corner_lists(params, n, depth_limit, surface.fan)
        if pts is None:
            return math.inf
        pts = np.array(pts)
        pts[-1, 1] = surface.height(pts[-1, 0])
        if not surface.holds(pts):
            return math.inf
        cap = surface.cap(pts[-1])
        pts = pts.tolist()
    tphi = math.tan(phi)
    turn = math.pi - phi if active else phi
    sd, cd = math.sin(delta), math.cos(delta)

    def base(i):
        # velocity direction of block i: along its base (up for passive,
        # down for active), at phi to it and away from the ground
        (ax, ay), (bx, by) = pts[i - 1], pts[i]
        a = math.atan2(by - ay, bx - ax) + turn
        return (math.cos(a), math.sin(a))

    # block 1 slides along the moving wall (up for passive, down for
    # active) and leaves it at delta
    e = base(1)
    if active:
        sol = _solve2(e, (-sd, cd), (-1.0, 0.0))
    else:
        sol = _solve2(e, (-sd, -cd), (1.0, 0.0))
    if sol is None or sol[0] <= 0.0 or sol[1] < 0.0:
        return math.inf
    v = (sol[0] * e[0], sol[0] * e[1])
    power = 0.0
    for i in range(1, n + 1):
        if velocities is not None:
            velocities.append(v)
        (ax, ay), (bx, by) = pts[i - 1], pts[i]
        # block i is the triangle (top, P_i-1, P_i), anticlockwise: omega
        # grows from one corner to the next
        power += 0.5 * (ax * (by - 1.0) - bx * (ay - 1.0)) * v[1]
        if i == n:
            power += cap * v[1]
            break
        # across the line from the top to P_i the jump is at phi to it,
        # opening towards block i+1, either way along the line: the first
        # admissible branch is taken (where both are, either gives a valid
        # bound; the optimiser sees one of them)
        t = (math.sin(omega[i]), -math.cos(omega[i]))
        nrm = (math.cos(omega[i]), math.sin(omega[i]))
        e = base(i + 1)
        speed = None
        for sign in (1.0, -1.0):
            sol = _solve2(e, (-(t[0] + sign * tphi * nrm[0]),
                              -(t[1] + sign * tphi * nrm[1])), v)
            if sol is not None and sol[0] > 0.0 and sol[1] * sign >= 0.0:
                speed = sol[0]
                break
        if speed is None:
            return math.inf
        v = (speed * e[0], speed * e[1])
    # the normal force is the power of gravity, sum W_i v_y (passive) or
    # sum W_i (-v_y) (active): either way the objective is 2 sum W_i v_y
    return 2.0 * power


class Surface:
    """A backfill surface that is not level, for the bounds of a deformed
    backfill: heights ``y`` at distances ``x`` from the wall, both in units
    of the height of soil against the wall (so ``x[0] = 0`` and ``y[0] =
    1``: the mechanisms' top corner is where the surface meets the wall),
    piecewise linear between the points; the mechanisms end on it, not
    beyond its last point (a far wall, or the end of what was measured).
    The base of the wall is at ``y = 0``.  A mechanism fits under it where
    every block lies in the soil (:meth:`holds`); the blocks' areas are
    then exact.  A measured surface may hide parts of itself from the top
    corner (it drops from soil dragged up the wall), which shuts out
    mechanisms whose lines from the top would cross the air:
    :meth:`seen_from_top` fills those shadows."""

    def __init__(self, x, y):
        x, y = np.asarray(x, float), np.asarray(y, float)
        if x.ndim != 1 or x.shape != y.shape or len(x) < 2:
            raise ValueError("a surface needs matching 1-D x and y arrays "
                             "of at least two points")
        if x[0] != 0.0 or abs(y[0] - 1.0) > 1e-12:
            raise ValueError("the surface must start at the wall's top "
                             "corner, (x, y) = (0, 1); got (%g, %g)"
                             % (x[0], y[0]))
        if (np.diff(x) <= 0.0).any() or (y <= 0.0).any():
            raise ValueError("the surface's x must increase and its heights "
                             "lie above the base (y > 0)")
        self.x, self.y = x, y
        # the integral of the height from the wall to each point
        self._area = np.concatenate(
            ([0.0], np.cumsum(0.5 * (y[1:] + y[:-1]) * np.diff(x))))
        #: the mechanisms' fan: 90 deg, or up to the highest direction in
        #: which the top corner sees the surface where it rises above it
        self.fan = max(0.5 * math.pi, float(self._angles().max()))

    def _angles(self):
        # direction of each point (past the wall) from the top corner, as
        # omega of _corners: 0 down the wall, 90 deg level, more upwards
        return np.arctan2(self.x[1:], 1.0 - self.y[1:])

    def seen_from_top(self):
        """The surface with what the top corner cannot see filled: each
        point raised to the line of sight over the surface beyond it
        (where a nearer point hides farther ones, the direction from the
        top to it is raised to the highest direction of the points beyond,
        which makes the directions fall steadily with the distance).  The
        filling is air: where the blocks are priced with the soil's own
        weights (:func:`mechanism_force`) it carries none, so a mechanism
        that fits under the filled surface is a bound for the real one."""
        seen = np.maximum.accumulate(self._angles()[::-1])[::-1]
        y = 1.0 - self.x[1:] / np.tan(seen)
        # tan is negative beyond 90 deg (the surface above the top): the
        # same line of sight
        return Surface(self.x, np.concatenate(([1.0], np.maximum(y,
                                                                 self.y[1:]))))

    def height(self, x):
        return float(np.interp(x, self.x, self.y))

    def area_to(self, x):
        """Area under the surface from the wall to ``x``."""
        k = int(np.searchsorted(self.x, x)) - 1
        if k < 0:
            return 0.0
        k = min(k, len(self.x) - 1)
        return float(self._area[k] + 0.5 * (self.y[k] + self.height(x))
                     * (x - self.x[k]))

    def cap(self, corner):
        """Area between the surface and the straight line from the top
        corner (0, 1) to ``corner`` on the surface (negative where the
        surface dips under that line)."""
        x, y = corner
        return self.area_to(x) - 0.5 * (1.0 + y) * x

    def holds(self, pts):
        """Whether the blocks with corners ``pts`` (foot .. the corner on
        the surface) lie in the soil: the surface corner on the measured
        surface, seen from the top corner beyond the last inner corner
        (the last block turns the same way as the others), the inner
        corners under the surface and nearer the wall than the surface
        corner, and the lines from the top corner to them and the blocks'
        bases nowhere above it.  Then each block but the last is its
        triangle, and the last its triangle and the cap (:meth:`cap`)
        over it."""
        inner = pts[1:-1]
        last, before = pts[-1], pts[-2]
        if last[0] > self.x[-1] or (before[0] * (last[1] - 1.0)
                                    - (before[1] - 1.0) * last[0]) <= 0.0:
            return False
        if len(inner) and ((inner[:, 0] <= 0.0).any()
                           or (inner[:, 0] >= pts[-1, 0]).any() or (
                inner[:, 1] >= np.interp(inner[:, 0], self.x, self.y)).any()):
            return False
        # the segments: lines from the top to the inner corners, bases
        m = len(inner)
        a = np.empty((2 * m + 1, 2))
        b = np.empty((2 * m + 1, 2))
        a[:m], a[m:] = (0.0, 1.0), pts[:-1]
        b[:m], b[m:] = inner, pts[1:]
        # (a segment may run back towards the wall where the fan opens
        # above the level)
        xs, ys = self.x[None, :], self.y[None, :]
        ax, ay, bx = a[:, 0:1], a[:, 1:2], b[:, 0:1]
        run = bx - ax
        inside = (xs > np.minimum(ax, bx)) & (xs < np.maximum(ax, bx))
        line = ay + (b[:, 1:2] - ay) * (xs - ax) / np.where(run != 0.0, run,
                                                             1.0)
        return not (inside & (line > ys + 1e-12)).any()


def _fan(surface):
    return 0.5 * math.pi if surface is None else surface.fan


def passive_upper_bound_on(surface, phi, delta, n=4, depth_limit=0.0,
                           start=None, quick=False):
    """Kinematic upper bound of the passive ``K_n`` behind a wall whose
    backfill surface is ``surface`` (a :class:`Surface`): the mechanisms of
    :func:`passive_upper_bound` with their top corner where the surface
    meets the wall, the last corner on the surface, each block's weight
    the soil above its base.  ``K_n`` is per ``gamma H_w^2 / 2`` with
    ``H_w`` the height of soil against the wall (the surface's unit).
    Returns ``K_n`` and the mechanism's parameters (for
    :func:`mechanism_force`).  The soil's unit weight is taken uniform;
    :func:`mechanism_force` prices the same mechanism with any weights.
    ``start``: the corners (foot .. surface corner, as
    :func:`mechanism_corners` gives them) of an ``n``-block mechanism to
    search from (the best one of an earlier output of the same run)
    instead of refining from one block; where it does not fit
    under this surface the search refines from one block.  ``quick``: a
    shorter search (500 evaluations per block, no restart; on a measured
    surface searches from other starts differ by 0.1-0.4 % whatever
    their length)."""
    return _best_mechanism(phi, delta, n, depth_limit, False, surface,
                           start, quick)


def active_lower_bound_on(surface, phi, delta, n=4, depth_limit=0.0,
                          start=None, quick=False):
    """The active counterpart of :func:`passive_upper_bound_on`: the
    kinematic lower bound of the active ``K_n`` under ``surface`` (a
    backfill that has subsided at the wall rises away from it)."""
    return _best_mechanism(phi, delta, n, depth_limit, True, surface,
                           start, quick)


def mechanism_force(params, n, phi, delta, surface, x, y, weight,
                    active=False):
    """The normal wall force of one mechanism (parameters from
    :func:`passive_upper_bound_on`, or :func:`active_lower_bound_on` with
    ``active``) with the soil's weight given as point weights ``weight``
    at ``(x, y)`` (in the surface's unit; e.g. the particles of a
    simulation, weights in N/m): the sum over the blocks of their weight
    times their rise (passive) or fall (active) per unit wall movement.
    Points outside every block carry no weight.  Returns the force (in
    the weights' unit) and the weight of each block."""
    p, d = math.radians(phi), math.radians(delta)
    velocities = []
    if _wall_power(params, n, p, d, None, active, velocities=velocities,
                   surface=surface) == math.inf:
        raise ValueError("the mechanism is not admissible under this "
                         "surface")
    pts = mechanism_corners(params, n, surface)
    omega = np.arctan2(pts[:, 0], 1.0 - pts[:, 1])
    x, y, weight = (np.asarray(a, float) for a in (x, y, weight))
    # blocks are the fans between the lines from the top corner, each cut
    # off by its base; the last one reaches up to the surface
    angle = np.arctan2(x, 1.0 - y)
    block = np.searchsorted(omega[1:-1], angle, side="right")
    a, b = pts[block], pts[block + 1]
    # on the top corner's side of the base (the bases run anticlockwise
    # about it)
    cross = ((b[:, 0] - a[:, 0]) * (y - a[:, 1])
             - (b[:, 1] - a[:, 1]) * (x - a[:, 0]))
    # (the last block ends where its corner meets the surface)
    inside = (cross >= 0.0) & (x >= 0.0) & (
        (block < n - 1) | (x <= pts[-1, 0]))
    w = np.bincount(block[inside], weights=weight[inside], minlength=n)
    rise = np.array([v[1] for v in velocities])
    return float(np.dot(w, -rise if active else rise)), w


def mechanism_corners(params, n, surface=None):
    """The corners (foot .. surface corner) of the ``n``-block mechanism
    with parameters ``params`` (from the bounds' ``*_on`` functions),
    the surface corner on ``surface``."""
    pts = _corners(params, n, None, _fan(surface))[0]
    if surface is not None:
        pts[-1, 1] = surface.height(pts[-1, 0])
    return pts


def _parameters(pts, fan=0.5 * math.pi):
    """Inverse of :func:`_corners` for corners P_1..P_n."""
    vec = pts - np.array([0.0, 1.0])
    omega = np.arctan2(vec[:, 0], -vec[:, 1])
    radius = np.hypot(vec[:, 0], vec[:, 1])
    # the last corner is placed by its distance from the wall alone (on a
    # level surface that is its distance from the top; on a curved one
    # :class:`Surface` sets its height)
    omega[-1], radius[-1] = fan, vec[-1, 0]
    shares = np.diff(np.concatenate(([0.0], omega)))
    return np.concatenate((np.log(np.maximum(shares, 1e-9)),
                           np.log(radius)))


def _split(pts, t=0.5):
    """Each block cut in two at a point of its base (``t`` of the way from
    its first corner): the same mechanism (both halves keep the block's
    velocity) with twice the blocks, the start of the next refinement."""
    mid = (1.0 - t) * pts[:-1] + t * pts[1:]
    out = np.empty((2 * len(pts) - 1, 2))
    out[0::2], out[1::2] = pts, mid
    return out


def _check_angles(phi, delta, active=False):
    if not 0.0 < phi < 90.0:
        raise ValueError("phi must lie in (0, 90) degrees, got %r" % (phi,))
    if not 0.0 <= delta <= phi:
        raise ValueError("the wall friction angle delta must lie in "
                         "[0, phi] = [0, %g] degrees, got %r" % (phi, delta))
    if not active and phi + delta >= 90.0:
        raise ValueError("phi + delta = %g degrees: no passive wedge exists "
                         "for phi + delta >= 90" % (phi + delta))


@functools.lru_cache(maxsize=64)
def passive_upper_bound(phi, delta, n=8, depth_limit=None):
    """Kinematic upper bound of the passive ``K_n`` (normal component)
    with ``n`` blocks (a power of two); angles in degrees.  The minimum
    with ``n`` blocks starts from the one with ``n/2``, each block cut in
    two, so the bound cannot rise with ``n``.  ``depth_limit``: how far
    below the wall's foot (in wall heights) the mechanism may reach (``0``
    for a wall standing on a rigid base, ``None`` for no limit)."""
    return passive_mechanism(phi, delta, n, depth_limit)[0]


@functools.lru_cache(maxsize=64)
def active_lower_bound(phi, delta, n=8, depth_limit=None):
    """Kinematic lower bound of the active ``K_n`` (normal component) with
    ``n`` blocks (a power of two): the same mechanisms as
    :func:`passive_upper_bound` with the blocks descending, maximised (the
    kinematic theorem bounds the active force from below).  One block is
    Coulomb's active wedge; the bound cannot fall with ``n``.  Angles in
    degrees; ``depth_limit`` as for :func:`passive_upper_bound`."""
    return active_mechanism(phi, delta, n, depth_limit)[0]


def passive_mechanism(phi, delta, n=8, depth_limit=None):
    """:func:`passive_upper_bound` and the best mechanism's parameters
    (for :func:`_corners` and :func:`_wall_power`)."""
    return _level_mechanism(phi, delta, n, depth_limit, False)


def active_mechanism(phi, delta, n=8, depth_limit=None):
    """:func:`active_lower_bound` and the best mechanism's parameters."""
    return _level_mechanism(phi, delta, n, depth_limit, True)


def _store_path():
    """The file that keeps the level backfill's mechanisms between runs
    (a parameter study asks for the same few again and again, and each
    search takes a second or more): in ``$GEOSPH_CACHE_DIR`` (empty: none
    kept), else ``$XDG_CACHE_HOME/geosph`` or ``~/.cache/geosph``; named
    by a digest of this module, so a changed search starts afresh."""
    where = os.environ.get("GEOSPH_CACHE_DIR")
    if where is None:
        where = os.path.join(os.environ.get("XDG_CACHE_HOME") or
                             os.path.join(os.path.expanduser("~"), ".cache"),
                             "geosph")
    if not where:
        return None
    with open(__file__, "rb") as f:
        digest = hashlib.sha1(f.read()).hexdigest()[:12]
    return os.path.join(where, "mechanisms-%s.json" % digest)


def _level_mechanism(phi, delta, n, depth_limit, active):
    """:func:`_best_mechanism` of the level backfill, read from the store
    of :func:`_store_path` where an earlier run found it (an unreadable
    store is ignored; one that cannot be written is not an error)."""
    path = _store_path()
    key = json.dumps([float(phi), float(delta), int(n),
                      None if depth_limit is None else float(depth_limit),
                      bool(active)])
    store = {}
    if path is not None:
        try:
            with open(path) as f:
                store = json.load(f)
            k, x = store[key]
            return float(k), np.array(x, float)
        except (OSError, ValueError, KeyError, TypeError):
            pass
    k, x = _best_mechanism(phi, delta, n, depth_limit, active)
    if path is not None:
        store = store if isinstance(store, dict) else {}
        store[key] = [k, x.tolist()]
        try:
            os.makedirs(os.path.dirname(path), exist_ok=True)
            fd, tmp = tempfile.mkstemp(dir=os.path.dirname(path))
            with os.fdopen(fd, "w") as f:
                json.dump(store, f)
            os.replace(tmp, path)       # whole, even with runs side by side
        except OSError:
            pass
    return k, x


def _best_mechanism(phi, delta, n, depth_limit, active, surface=None,
                    start=None, quick=False):
    _check_angles(phi, delta, active)
    if n < 1 or n & (n - 1):
        raise ValueError("n must be a power of two, got %r" % (n,))
    p, d = math.radians(phi), math.radians(delta)
    f = lambda y: _wall_power(y, n, p, d, depth_limit, active,
                              surface=surface)
    budget, restarts = (500, 1) if quick else (3000, 4)
    if start is not None and len(start) == n + 1:
        # corners carry over between surfaces whose fans differ; the
        # surface corner moves onto this surface
        x = _parameters(np.asarray(start, float)[1:], _fan(surface))
        value = f(x)
        if value < math.inf:
            x, value = _descend(f, x, value, n, budget, restarts)
            return float(-value if active else value), x
    rho = _coulomb_plane(p, d, depth_limit, active, surface)
    pts = np.array([[0.0, 0.0], [1.0 / math.tan(rho), 1.0]])
    if surface is not None:
        pts[-1, 1] = surface.height(pts[-1, 0])
    blocks = 1
    fan = _fan(surface)
    x = _parameters(pts[1:], fan)
    value = _wall_power(x, 1, p, d, depth_limit, active, surface=surface)
    if value == math.inf:
        raise ValueError("no one-block mechanism fits under this surface")
    while blocks < n:
        coarse = pts
        pts, blocks = _split(pts), 2 * blocks
        if surface is not None:
            pts[-1, 1] = surface.height(pts[-1, 0])
        f = lambda y, m=blocks: _wall_power(y, m, p, d, depth_limit, active,
                                            surface=surface)
        start = _parameters(pts[1:], fan)
        # the split mechanism is the last one (the same value) unless the
        # surface shuts it out; the value kept always belongs to x
        split = f(start)
        t = 0.5
        while split == math.inf and t > 1e-3:
            # the line from the top to the middle of the last base crosses
            # air where the surface dips under the last block's top line:
            # cut nearer the line before it (every cut along a base is the
            # same mechanism)
            t *= 0.5
            trial = _parameters(_split(coarse, t)[1:], fan)
            split = f(trial)
            start = trial
        if split == math.inf:
            raise ValueError("the %d-block mechanism cannot be refined "
                             "under this surface" % (blocks // 2))
        x, value = _descend(f, start, split, blocks, budget, restarts)
        pts = _corners(x, blocks, None, fan)[0]
        if surface is not None:
            pts[-1, 1] = surface.height(pts[-1, 0])
    return float(-value if active else value), x


def _descend(f, x, value, blocks, budget=3000, restarts=4):
    """Nelder-Mead from ``x`` (objective ``value``), restarted while it
    improves (at most ``restarts`` runs of ``budget`` evaluations per
    block): the best
    parameters and their objective.  (Blocks that move together leave
    directions the objective does not see, so the search mostly ends on
    its budget; on measured surfaces searches from other starts differ
    by 0.1-0.4 %.)"""
    from scipy.optimize import minimize
    for _ in range(restarts):
        res = minimize(f, x, method="Nelder-Mead",
                       options=dict(maxiter=budget * blocks,
                                    maxfev=budget * blocks, xatol=1e-10,
                                    fatol=1e-13, adaptive=True))
        if res.fun >= value - 1e-10:
            break
        x, value = res.x, res.fun
    return x, value


def _coulomb_plane(p, d, depth_limit=None, active=False, surface=None):
    """Inclination (radians from the horizontal) of the best one-block
    mechanism, Coulomb's critical plane through the wall's foot: the
    one-block objective minimised over where the plane meets the
    surface."""
    from scipy.optimize import minimize_scalar
    # outside these the block cannot move (infinite objective): passive,
    # a plane steeper than 90 - phi - delta; active, one flatter than phi.
    # The search starts inside the admissible range
    if active:
        bounds = (-12.0, math.log(1.0 / math.tan(p) / 1.0001))
    else:
        steep = math.log(math.tan(0.5 * math.pi - p - d) * 1.0001)
        bounds = (-steep, 12.0)
    if surface is not None:
        # the wedge ends on the measured surface
        end = math.log(surface.x[-1])
        bounds = (min(bounds[0], end - 1.0), min(bounds[1], end))
    res = minimize_scalar(
        lambda s: _wall_power(np.array([0.0, s]), 1, p, d, depth_limit,
                              active, surface=surface),
        bounds=bounds, method="bounded", options=dict(xatol=1e-12))
    return math.atan(math.exp(-res.x))
