"""The geosph scheme: assembles only the equations a scene needs.

A step is three groups: two neighbour passes over the soil and a short
one over the walls (``benchmarks/README.md`` says where the time goes):

1. kinematics -- the velocity every wall particle shows the soil
   (:class:`~geosph.core.equations.WallVelocity`; for walls declared rough
   their prescribed velocity, with no neighbour loop), then for the soil the
   velocity gradient with the Bonet-Lok matrix summed in the same loop,
   continuity from it, and in ``post_loop`` the Drucker-Prager stress
   update.
2. walls -- walls declared bonded update their stress as the soil does,
   from their own velocity gradient; the other walls' stress is
   extrapolated from the new soil stress, with wall friction (not for
   walls declared rough).
3. momentum -- stress divergence and gravity with artificial viscosity
   (plus artificial stress only when the material has cohesion, plus
   the hourglass viscosity only where there are bonded walls, plus
   damping only in the settling stage), and where there are walls the
   soil's contact with them (:class:`~geosph.core.equations.WallContact`: a
   repulsion that acts only on a soil particle closer to a wall particle
   than ``contact_distance * dx``, which the stress boundary alone does
   not prevent).

Fewer passes would lag something by a step: the wall stress needs the
soil stress of this step, which needs the velocity gradient of this step,
and the momentum needs both.  A one-pass variant with the correction
matrix lagged by a step would be faster, but it would use last step's
matrix, so it is not offered.  The neighbour lists are
cached across the groups and, with a Verlet skin, across steps
(:class:`SymplecticEuler`).

Under MPI the soil's groups run on real particles only and the ghosts
receive what they wrote (:mod:`geosph.core.parallel`); the walls' groups run on
the ghost walls too, so the halo is two kernel radii deep; it is kept
across steps like the neighbour lists.

Time integration is symplectic Euler with one evaluation per step
(``v += dt a; x += dt v``; density and stress advanced with their rates).

Why one long module: the scheme is one PySPH ``Scheme`` (the unit an
application configures) with the integrator steps it uses; its length is
the assembly of the groups each scene needs, with their MPI and GPU
variants, in short methods.
"""
import os

import numpy as np

from compyle.profile import profile_ctx
from pysph.base.kernels import WendlandQuintic
from pysph.sph.equation import Group
from pysph.sph.integrator import EulerIntegrator
from pysph.sph.integrator_step import IntegratorStep
from pysph.sph.scheme import Scheme

from geosph.core import equations as eq
from geosph.core.constants import GRAVITY
from geosph.core.parallel import (GroupSync, ghost_inputs, restrict,
                                  source_props, stepped_props, written_props)
from geosph.core.particle_materials import (MATERIAL_INDEX, MATERIAL_PROPS,
                                            material_columns)

__all__ = ["GeoScheme", "SoilStep", "WallStep", "SymplecticEuler",
           "SOIL_PROPS", "WALL_PROPS", "OUTPUT_PROPS", "MATERIAL_PROPS",
           "SOFTENING_PROPS",
           "MATERIAL_INDEX", "NEIGHBOUR_SKIN", "CONTACT_DISTANCE",
           "HOURGLASS"]

#: ``pfreq`` of a run without periodic outputs (it writes at the times it
#: is given and at its end)
NO_PERIODIC_OUTPUT = 10 ** 9

#: Monaghan artificial viscosity of the soil, ``alpha`` and ``beta``
#: (eqs. 36-37); a run records the values it used in ``params.json``
ALPHA, BETA = 0.2, 0.4

#: default Verlet skin of the neighbour lists, fraction of h (measured in
#: benchmarks/README.md: the fastest of 0.05, 0.1, 0.2 at 5,000 particles)
NEIGHBOUR_SKIN = 0.1

#: range of the soil's contact with wall particles, fraction of dx
#: (:class:`~geosph.core.equations.WallContact`): settling and the walls' push
#: bring a soil particle to 0.983 dx of a wall particle at the closest in
#: the retaining wall (dx = 0.25 m, active), and the reverse fault's
#: hanging wall, pushing soil round its corner, to 0.69 dx (CI size, 10 m
#: of slip; the wall face is 0.5 dx from its particles, so that soil is
#: outside the wall): a range of 0.75 dx moved that run's late band by
#: 1.1 deg.  A soil particle that sinks into a rough floor passes 0.6 dx
#: with its centre at the face, and the contact then stops it (collapse,
#: dx = 4 mm: tests/test_walls.py)
CONTACT_DISTANCE = 0.6

#: ``xi`` of the hourglass viscosity
#: (:class:`~geosph.core.equations.HourglassViscosity`) where a scheme has
#: bonded walls (a clamp, which excites the odd-even mode): at dx = 1 mm
#: the elastic plate's odd-even index
#: (:func:`geosph.analysis.plate.odd_even_index`) a quarter period in
#: was 0.024 with 0.5, 0.086 with 0.2 and 0.14 without
#: (``benchmarks/results/clamp_convergence.json``)
HOURGLASS = 0.5

#: properties a soil array carries (beyond PySPH's defaults and
#: :data:`MATERIAL_INDEX`)
SOIL_PROPS = ["s00", "s01", "s11", "s22", "v00", "v01", "v10", "v11",
              "bl00", "bl01", "bl10", "bl11", "eps_acc_p", "eps_vol",
              "ux", "uy", "arho"] + MATERIAL_PROPS
#: what a softening soil carries besides (:meth:`GeoScheme.set_materials`
#: with ``softening``): each particle's strain range of the softening
#: (``sp_e0`` to ``sp_e1``, regularised by the spacing), its peak and
#: residual friction, dilation [deg] and cohesion [Pa], and its current
#: friction and dilation angles (``phi``, ``psi``, in the output files)
SOFTENING_PROPS = ["sp_e0", "sp_e1", "sp_phi0", "sp_phi1", "sp_psi0",
                   "sp_psi1", "sp_c0", "sp_c1", "phi", "psi"]
#: properties a wall array carries
WALL_PROPS = ["s00", "s01", "s11", "s22", "wsum", "wsumv", "uw", "vw",
              "mu", "nx", "ny", "part", "slid"]
#: what a bonded wall carries besides: the soil's kinematics and
#: stress-update properties (:meth:`GeoScheme.setup_properties`)
BONDED_WALL_PROPS = ["v00", "v01", "v10", "v11", "bl00", "bl01", "bl10",
                     "bl11", "eps_acc_p", "eps_vol"] + MATERIAL_PROPS
#: what goes into the output files: every field a user looks at, and
#: everything a run needs to continue from the file (the rest is
#: recomputed in the first pass of a step)
_BASE = ["x", "y", "u", "v", "m", "rho", "h", "pid", "gid", "tag", "s00",
         "s01", "s11", "s22"]
OUTPUT_PROPS = {
    "soil": _BASE + ["eps_acc_p", "eps_vol", "ux", "uy", "x0", "y0",
                     MATERIAL_INDEX],
    "wall": _BASE + ["uw", "vw", "au", "av", "mu", "nx", "ny", "part",
                     "slid", MATERIAL_INDEX],
}


def extrapolated_wall_stress(wall, soils, h, gravity=(0.0, -GRAVITY)):
    """The soil's stress extrapolated to the particles of ``wall`` as
    :class:`~geosph.core.equations.WallStressExtrapolation` does (Shepard
    average with the Wendland quintic kernel of ``h``, plus the weight of
    the soil between, a wall at rest), from the arrays' current values:
    ``(s00, s01, s11, s22)``."""
    from scipy.spatial import cKDTree
    n = len(wall.x)
    acc = np.zeros((4, n))
    wsum = np.zeros(n)
    xw = np.column_stack([wall.x, wall.y])
    gx, gy = gravity
    for soil in soils:
        if not len(soil.x):
            continue
        xs = np.column_stack([soil.x, soil.y])
        tree = cKDTree(xs)
        for i, near in enumerate(tree.query_ball_point(xw, 2.0 * h)):
            if not near:
                continue
            near = np.asarray(near)
            r = xw[i] - xs[near]
            q = np.hypot(r[:, 0], r[:, 1]) / h
            w = np.where(q < 2.0, (1.0 - 0.5 * q) ** 4 * (2.0 * q + 1.0),
                         0.0)
            gr = (gx * r[:, 0] + gy * r[:, 1]) * soil.rho[near]
            acc[0, i] += np.sum((soil.s00[near] - gr) * w)
            acc[1, i] += np.sum(soil.s01[near] * w)
            acc[2, i] += np.sum((soil.s11[near] - gr) * w)
            acc[3, i] += np.sum((soil.s22[near] - gr) * w)
            wsum[i] += np.sum(w)
    out = np.where(wsum > 1e-12, acc / np.where(wsum > 1e-12, wsum, 1.0),
                   0.0)
    return out[0], out[1], out[2], out[3]


def _mpi_size():
    """Number of MPI ranks of this run (1 without mpi4py or MPI)."""
    try:
        from mpi4py import MPI
    except ImportError:
        return 1
    if MPI.Is_initialized() and not MPI.Is_finalized():
        return MPI.COMM_WORLD.Get_size()
    # not initialised (PySPH initialises MPI only for parallel runs)
    return int(os.environ.get("OMPI_COMM_WORLD_SIZE",
                              os.environ.get("PMI_SIZE", "1")))


class SoilStep(IntegratorStep):
    """Symplectic Euler for soil: velocity, then position with the new
    velocity; density with its rate; displacement accumulated.

    Theory page (``docs/theory.rst``): eq. (T1)."""

    def stage1(self, d_idx, d_u, d_v, d_au, d_av, d_x, d_y, d_rho, d_arho,
               d_ux, d_uy, dt):
        d_u[d_idx] += dt * d_au[d_idx]
        d_v[d_idx] += dt * d_av[d_idx]
        d_x[d_idx] += dt * d_u[d_idx]
        d_y[d_idx] += dt * d_v[d_idx]
        d_ux[d_idx] += dt * d_u[d_idx]
        d_uy[d_idx] += dt * d_v[d_idx]
        d_rho[d_idx] += dt * d_arho[d_idx]


class WallStep(IntegratorStep):
    """Walls follow their prescribed motion ``(uw, vw)``, accelerated by
    ``(au, av)``: ``uw += dt a_w; x += dt uw``."""

    def stage1(self, d_idx, d_uw, d_vw, d_au, d_av, d_x, d_y, dt):
        d_uw[d_idx] += dt * d_au[d_idx]
        d_vw[d_idx] += dt * d_av[d_idx]
        d_x[d_idx] += dt * d_uw[d_idx]
        d_y[d_idx] += dt * d_vw[d_idx]


class SymplecticEuler(EulerIntegrator):
    """One evaluation per step.  The stress update lives inside the
    evaluation, so no extra evaluation may run before the first step.

    Neighbour lists with a skin (Verlet lists): with ``skin > 0`` the
    neighbour search looks ``skin * h`` beyond the kernel support and the
    cached lists are kept over steps until some particle has moved
    ``skin * h / 2`` since they were built (two particles closing in on each
    other can then have closed the skin, not more).  Every pair inside the
    support is therefore in the lists; the pairs in the skin contribute
    exactly zero (the Wendland kernel and its gradient vanish beyond
    ``2 h``), so the results are those of a rebuild every step up to the
    order of the floating-point sums.  Building the lists is a third of a
    step at 5,000 particles (``benchmarks/README.md``).  Under MPI the same
    skin decides when PySPH's parallel manager rebuilds the halo; between
    rebuilds the ghosts' values are refreshed by message
    (:mod:`geosph.core.parallel`).  A GPU search keeps its own lists.

    Theory page (``docs/theory.rst``): eq. (T1).
    """

    #: skin as a fraction of h (0: search every step, PySPH's default)
    skin = 0.0
    #: the groups' ghost refreshes and the start-of-step one (set by the
    #: scheme; used under MPI)
    ghost_syncs = ()
    ghost_step_props = None

    def initial_acceleration(self, t, dt):
        pass

    def set_nnps(self, nnps):
        """Keep PySPH's neighbour search (CPU: with the skin bookkeeping)."""
        from pysph.base.nnps_base import NNPS
        if not isinstance(nnps, NNPS):
            # a GPU backend (--opencl, --cuda): see geosph.core.gpu
            from geosph.core.gpu import enable_gpu_workarounds
            enable_gpu_workarounds()
        super().set_nnps(nnps)

    def compute_accelerations(self, index=0, update_nnps=True):
        """One evaluation; the neighbour lists are rebuilt only when stale."""
        if update_nnps and self.parallel_manager is not None:
            self._update_halo()
            update_nnps = False
        elif update_nnps and self.skin > 0.0:
            update_nnps = self._lists_stale()
        super().compute_accelerations(index, update_nnps)

    def _skin_check(self, comm=None):
        """The skin bookkeeping (made on first use): the search, and under
        MPI the halo, reach ``skin * h`` further; the lists are stale once a
        particle has moved half of that (:class:`geosph.core.parallel.SkinCheck`,
        collective under MPI)."""
        from geosph.core.parallel import SkinCheck
        check = getattr(self, "_check", None)
        if check is None:
            nnps = self.nnps
            hmin = min([float(pa.h[:pa.get_number_of_particles(real=True)]
                              .min()) for pa in nnps.particles
                        if pa.get_number_of_particles(real=True)] + [1e300])
            if comm is not None:
                from mpi4py import MPI
                hmin = comm.allreduce(hmin, op=MPI.MIN)
            nnps.radius_scale += self.skin
            if self.parallel_manager is not None:
                self.parallel_manager.radius_scale += self.skin
            check = self._check = SkinCheck(comm, self.skin * hmin)
        return check

    def _update_halo(self):
        """MPI: rebuild the halo and the lists when the skin is used up
        (with the real particles put back in cell order), otherwise refresh
        the ghosts' values (:mod:`geosph.core.parallel`)."""
        from geosph.core.parallel import GhostExchange, order_real_particles
        pm, nnps = self.parallel_manager, self.nnps
        check = self._skin_check(pm.comm)
        exchange = getattr(self, "_exchange", None)
        if exchange is None:
            exchange = self._exchange = GhostExchange(
                pm, self.ghost_step_props or None)
            for sync in self.ghost_syncs:
                sync.exchange = exchange
        if self.skin <= 0.0 or check.stale(nnps.particles):
            pm.update()
            # a rank's real particles are its own: their owner id says so
            # after every migration (output files were seen with owner ids
            # like 637127456 on some particles; the cause is not found,
            # and a serial run showed them too)
            rank = pm.comm.Get_rank()
            for pa in nnps.particles:
                pa.pid[:pa.get_number_of_particles(real=True)] = rank
            # cell order for the loops' cache (the ghosts stay behind)
            hmax = max(float(pa.h.max()) for pa in nnps.particles
                       if pa.get_number_of_particles())
            renumber = order_real_particles(nnps.particles, 2.0 * hmax)
            with profile_ctx("nnps.update"):
                nnps.update()
            exchange.rebuild(renumber)
            check.remember(nnps.particles)
        else:
            with profile_ctx("GhostExchange.refresh_all"):
                exchange.refresh_all()

    def _lists_stale(self):
        """One process: True when the neighbour lists must be rebuilt this
        step (and then remember the positions they are built from)."""
        from pysph.base.nnps_base import NNPS
        if not isinstance(self.nnps, NNPS):
            return True
        check = self._skin_check()
        if check.stale(self.nnps.particles):
            check.remember(self.nnps.particles)
            return True
        return False

    def neighbour_builds(self):
        """How often the lists were built so far (``None`` without skin)."""
        check = getattr(self, "_check", None)
        return None if check is None else check.builds


class GeoScheme(Scheme):
    """Elastoplastic SPH for geomaterials (plane strain).

    Parameters
    ----------
    soils, walls : lists of particle array names
    material : :class:`geosph.core.materials.DruckerPrager`; a scene
        whose material comes from its options sets it (and ``dx``) in its
        ``consume_user_options``.  With several materials
        (:meth:`set_materials`) it is the stiffest of them, the one whose
        sound speed bounds the run (time step, run guard)
    materials : the materials the particles' ``material`` index refers to
        (:attr:`materials`; default: ``material`` alone)
    dx : initial particle spacing [m]
    hdx : smoothing-length factor ``k_h`` (``h = hdx * dx``)
    gravity : ``(gx, gy)`` [m/s^2]
    kernel_correction : use the Bonet-Lok corrected gradient
    correct_momentum : also correct the momentum gradient (not conserving)
    artificial_stress : ``None`` (on when ``material.c > 0``), True, False
    alpha, beta : artificial viscosity
    eps_as, n_as : artificial stress
    cfl : CFL factor ``a`` of eq. 44
    damping : ``xi`` of eq. 46 while settling (0 = no damping term)
    neighbour_skin : Verlet skin of the neighbour lists as a fraction of
        ``h`` (0 = search every step; see :class:`SymplecticEuler`)
    contact_distance : range ``r0`` of the soil's contact with wall
        particles as a fraction of ``dx``
        (:class:`~geosph.core.equations.WallContact`; below 1, so that the
        lattice at rest, a wall particle ``dx`` from the soil, is outside
        it)
    rough_walls : names of wall arrays all of whose particles are rough
        (no slip, ``mu < 0``): they show the soil their prescribed
        velocity (:class:`~geosph.core.equations.RoughWallVelocity`, no
        neighbour loop) and need no friction check; checked against the
        particles in :meth:`setup_properties`
    hourglass : ``xi`` of the soils' hourglass viscosity
        (:class:`~geosph.core.equations.HourglassViscosity`); ``None``:
        :data:`HOURGLASS` where the scheme has bonded walls (a clamp
        excites the odd-even mode the term damps), else 0 (not assembled:
        the paper's scenes run without it)
    bonded_walls : names of rough walls (also in ``rough_walls``) bonded to
        the soil: their particles' stress follows their own velocity
        gradient with the soil's constitutive law (the soil moving past a
        wall particle strains it), so the wall resists every motion of the
        soil relative to it, where a stress extrapolated from the soil
        does not resist the odd-even motion of the columns next to the
        wall (:class:`~geosph.core.equations.WallStressExtrapolation`): a clamp
        (``applications/oscillating_plate.py``).  Their initial stress,
        where a scene gives them none, is the soil's extrapolated to them
        (:func:`extrapolated_wall_stress`).  Not for walls whose stress
        must be the soil's: a bonded wall's stress is that of its own
        strain, which at a wall moving away from a cohesionless backfill
        is an extension (the retaining wall's active P_n fell 4.6 % with
        its walls bonded)
    """

    def __init__(self, soils, walls, material=None, dx=None, hdx=1.5,
                 gravity=(0.0, -GRAVITY), kernel_correction=True,
                 correct_momentum=False, artificial_stress=None, alpha=ALPHA,
                 beta=BETA, eps_as=0.2, n_as=4, cfl=0.1, damping=0.0,
                 neighbour_skin=NEIGHBOUR_SKIN, rough_walls=(),
                 contact_distance=CONTACT_DISTANCE, bonded_walls=(),
                 materials=None, hourglass=None):
        self.soils = list(soils)
        self.walls = list(walls)
        self.material = material
        self._materials = ()
        self._softening = ()
        if materials:
            self.set_materials(materials)
        self.dx = dx
        self.hdx = hdx
        self.gravity = tuple(gravity)
        self.kernel_correction = kernel_correction
        self.correct_momentum = correct_momentum
        self.artificial_stress = artificial_stress
        self.alpha = alpha
        self.beta = beta
        self.eps_as = eps_as
        self.n_as = n_as
        self.cfl = cfl
        self.damping = damping
        self.neighbour_skin = neighbour_skin
        self.rough_walls = list(rough_walls)
        self.contact_distance = contact_distance
        self.bonded_walls = list(bonded_walls)
        self.hourglass = hourglass
        #: the ``post`` callables of the groups under MPI, and what the
        #: ghosts receive at the start of a step (geosph.core.parallel)
        self.ghost_syncs = []
        self.ghost_step_props = {}
        self.solver = None
        super().__init__(fluids=[], solids=self.soils + self.walls, dim=2)

    # -- command line ----------------------------------------------------
    def add_user_options(self, group):
        """Scheme options on the command line (correction, CFL, k_h)."""
        on = "on" if self.kernel_correction else "off"
        group.add_argument("--kernel-correction", action="store_true",
                           dest="kernel_correction",
                           default=self.kernel_correction,
                           help="Bonet-Lok kernel gradient correction on "
                           "(default %s)" % on)
        group.add_argument("--no-kernel-correction", action="store_false",
                           dest="kernel_correction",
                           help="Bonet-Lok kernel gradient correction off")
        group.add_argument("--cfl", action="store", type=float, dest="cfl",
                           default=None,
                           help="CFL factor a in dt = a h / c (default %g)"
                           % self.cfl)
        group.add_argument("--hdx", action="store", type=float, dest="hdx",
                           default=None,
                           help="smoothing length factor k_h (default %g)"
                           % self.hdx)
        group.add_argument("--neighbour-skin", action="store", type=float,
                           dest="neighbour_skin", default=None,
                           help="neighbour lists searched this fraction of h "
                           "beyond the kernel and kept until a particle has "
                           "moved half of it; 0 searches every step; the "
                           "results agree to round-off (default %g)"
                           % self.neighbour_skin)

        group.add_argument("--artificial-stress", action="store",
                           type=float, dest="artificial_stress_eps",
                           metavar="EPS", default=None,
                           help="epsilon of the artificial stress (eq. 39), "
                           "assembled where a material has cohesion; 0 "
                           "leaves it out (default %g)" % self.eps_as)
        group.add_argument("--hourglass", action="store", type=float,
                           dest="hourglass_xi", metavar="XI", default=None,
                           help="xi of the hourglass viscosity (eq. H1); 0 "
                           "leaves it out (default %g where the scene has "
                           "bonded walls, else 0)" % HOURGLASS)

    def consume_user_options(self, options):
        """Take the scheme options, refusing invalid values."""
        self.kernel_correction = options.kernel_correction
        eps = getattr(options, "artificial_stress_eps", None)
        if eps is not None:
            if not 0.0 <= eps <= 2.0:
                raise ValueError("--artificial-stress %g is invalid; valid: "
                                 "0 <= EPS <= 2 (0: none)" % eps)
            if eps == 0.0:
                self.artificial_stress = False
            else:
                self.eps_as = eps
        xi = getattr(options, "hourglass_xi", None)
        if xi is not None:
            if not 0.0 <= xi <= 2.0:
                raise ValueError("--hourglass %g is invalid; valid: "
                                 "0 <= XI <= 2 (0: none)" % xi)
            self.hourglass = xi
        if options.neighbour_skin is not None:
            if not 0.0 <= options.neighbour_skin <= 1.0:
                raise ValueError("--neighbour-skin %g is invalid; valid: "
                                 "0 <= skin <= 1 (fraction of h)"
                                 % options.neighbour_skin)
            self.neighbour_skin = options.neighbour_skin
        if options.cfl is not None:
            if not 0 < options.cfl <= 1.0:
                raise ValueError("--cfl %g is invalid; valid: 0 < cfl <= 1"
                                 % options.cfl)
            self.cfl = options.cfl
        if options.hdx is not None:
            if not 1.0 <= options.hdx <= 2.0:
                raise ValueError("--hdx %g is invalid; valid: 1 <= hdx <= 2"
                                 % options.hdx)
            self.hdx = options.hdx

    # -- derived quantities ----------------------------------------------
    @property
    def h(self):
        return self.hdx * self.dx

    @property
    def materials(self):
        """The materials of the run, in the order of the particles'
        ``material`` index (:data:`MATERIAL_INDEX`): those given to
        :meth:`set_materials`, else :attr:`material` alone."""
        if self._materials:
            return self._materials
        return () if self.material is None else (self.material,)

    def set_materials(self, materials, softening=None):
        """Give the scheme the run's materials (a sequence of
        :class:`~geosph.core.materials.DruckerPrager`, index = the
        particles' ``material``); :attr:`material` becomes the stiffest
        (:meth:`timestep_material`).  ``softening``: for each material its
        :class:`~geosph.core.material_file.Softening` or ``None`` (no
        softening); where any has one the soils soften
        (:class:`~geosph.core.equations.StrainSoftening`)."""
        materials = tuple(materials)
        if not materials:
            raise ValueError("set_materials: no material given")
        softening = tuple(softening or (None,) * len(materials))
        if len(softening) != len(materials):
            raise ValueError("set_materials: %d materials, %d softening "
                             "entries" % (len(materials), len(softening)))
        self._materials = materials
        self._softening = softening if any(softening) else ()
        self.material = materials[self.timestep_material()]

    @property
    def softens(self):
        """Whether some material of the run softens."""
        return bool(self._softening)

    def timestep_material(self):
        """Index of the material that sets the time step: the one with the
        largest sound speed (the first of equals)."""
        speeds = [m.sound_speed for m in self.materials]
        return speeds.index(max(speeds))

    def hourglass_xi(self):
        """``xi`` of the hourglass viscosity this scheme assembles (0:
        none): :attr:`hourglass`, or where that is ``None``
        :data:`HOURGLASS` with bonded walls and 0 without."""
        if self.hourglass is None:
            return HOURGLASS if self.bonded_walls else 0.0
        return float(self.hourglass)

    def uses_artificial_stress(self):
        """Whether the artificial stress term is assembled (by default only
        where some material is cohesive, where tension can arise)."""
        if self.artificial_stress is None:
            return any(m.c > 0.0 for m in self.materials)
        return bool(self.artificial_stress)

    def get_timestep(self):
        """The CFL step ``a h / c`` (eq. 44) of the stiffest material
        (:meth:`timestep_material`)."""
        return self.materials[self.timestep_material()].critical_dt(
            self.h, self.cfl)

    def kernel(self):
        """The smoothing kernel (Wendland quintic, 2D)."""
        return WendlandQuintic(dim=2)

    # -- assembly --------------------------------------------------------
    def get_equations(self):
        """The groups of one step, with only the terms this scene needs.

        Under MPI (more than one rank) the soil's groups run on real
        particles and the ghosts get what they wrote by message
        (:mod:`geosph.core.parallel`); the walls' velocity then has a group of
        its own, and the walls' groups run on the ghost walls too.

        Every group is named (``wall_velocity``, ``kinematics``,
        ``bonded_walls``, ``wall_stress``, ``momentum``): the names label
        the ``--profile`` table, and the generated code, which holds them,
        is then the same however many groups the process built before
        (PySPH numbers unnamed groups from a counter), so one compiled
        module serves every run of the same terms."""
        gx, gy = self.gravity
        all_ = self.soils + self.walls
        mpi = _mpi_size() > 1
        groups = []
        # pass 1: what the walls show the soil, then the soil kinematics and
        # the stress update (one group on one process)
        if self.correct_momentum and not self.kernel_correction:
            raise ValueError("correct_momentum needs kernel_correction: the "
                             "momentum is corrected with the matrix the "
                             "kinematics pass forms only when the kernel "
                             "correction is on")
        unknown = sorted(set(self.rough_walls) - set(self.walls))
        if unknown:
            raise ValueError("rough_walls %s are not wall arrays of this "
                             "scheme (walls: %s)" % (unknown, self.walls))
        loose = sorted(set(self.bonded_walls) - set(self.rough_walls))
        if loose:
            raise ValueError("bonded_walls %s are not declared rough "
                             "(rough_walls: %s): only a wall that sticks "
                             "can be bonded" % (loose, self.rough_walls))
        wall_velocity = [
            eq.RoughWallVelocity(dest=w, sources=None)
            if w in self.rough_walls else
            eq.WallVelocity(dest=w, sources=self.soils) for w in self.walls]
        kin = [] if mpi else list(wall_velocity)
        if mpi and wall_velocity:
            # on the ghost walls too (see below)
            groups.append(Group(equations=wall_velocity, real=False,
                                name="wall_velocity"))
        for s in self.soils:
            kin.append(eq.VelocityGradient(
                dest=s, sources=all_, correct=self.kernel_correction))
            kin.append(eq.Continuity(dest=s, sources=None))
            if self.softens:
                kin.append(eq.StrainSoftening(dest=s, sources=None))
            kin.append(eq.DruckerPragerStress(dest=s, sources=None))
        groups.append(Group(equations=kin, real=mpi, name="kinematics"))
        # bonded walls: their stress from their own velocity gradient (the
        # soil's motion past them), as the soil's; a group of their own,
        # after the velocity they show is complete
        bonded = []
        for w in self.bonded_walls:
            bonded.append(eq.VelocityGradient(
                dest=w, sources=all_, correct=self.kernel_correction))
            bonded.append(eq.DruckerPragerStress(dest=w, sources=None))
        if bonded:
            groups.append(Group(equations=bonded, real=False,
                                name="bonded_walls"))
        # pass 2a: the other walls' stress from the new soil stress, and
        # their friction (walls only)
        wall = []
        for w in self.walls:
            if w in self.bonded_walls:
                continue
            wall.append(eq.WallStressExtrapolation(
                dest=w, sources=self.soils, gx=gx, gy=gy))
            if w not in self.rough_walls:
                wall.append(eq.WallFriction(dest=w, sources=None))
        if wall:
            groups.append(Group(equations=wall, real=False,
                                name="wall_stress"))
        # pass 2b: momentum with the new stress; the viscosity of a pair
        # with the mean of the two sound speeds, against a wall of no
        # material with the soil particle's own (one equation after the
        # other: every pair adds its terms in the order of one material)
        mom = []
        with_material = self.soils + self.bonded_walls
        without = [w for w in self.walls if w not in self.bonded_walls]
        one = len(self.materials) == 1
        for s in self.soils:
            mom.append(eq.MomentumEquation(dest=s, sources=all_, gx=gx,
                                           gy=gy,
                                           correct=self.correct_momentum))
            if one:
                # one material: its sound speed is a constant of the term
                # (the same numbers as the pairs' mean, without reading
                # it from every neighbour)
                mom.append(eq.MonaghanArtificialViscosity(
                    dest=s, sources=all_, c0=self.material.sound_speed,
                    alpha=self.alpha, beta=self.beta))
            else:
                mom.append(eq.PairArtificialViscosity(
                    dest=s, sources=with_material, alpha=self.alpha,
                    beta=self.beta))
            if without and not one:
                mom.append(eq.WallArtificialViscosity(
                    dest=s, sources=without, alpha=self.alpha,
                    beta=self.beta))
            if self.hourglass_xi() > 0.0:
                mom.append(eq.HourglassViscosity(
                    dest=s, sources=self.soils, xi=self.hourglass_xi(),
                    h=self.h))
            if self.uses_artificial_stress():
                mom.append(eq.PengArtificialStress(
                    dest=s, sources=all_, wdeltap=self.kernel_at_dx(),
                    eps=self.eps_as, n=self.n_as))
            if self.walls:
                mom.append(eq.MaterialWallContact(
                    dest=s, sources=self.walls, r0=self.contact_range(),
                    dx=self.dx))
            if self.damping > 0.0:
                mom.append(eq.VelocityDamping(
                    dest=s, sources=None, xi=self.damping, h=self.h))
        groups.append(Group(equations=mom, name="momentum"))
        # under MPI: after the soil kinematics, send the ghosts what it wrote
        # and a later loop reads from a neighbour (the stress); at the start
        # of a step, what the integrator advanced and a loop reads.  The
        # walls' groups run on the ghost walls too: with a halo two kernel
        # radii deep every ghost wall a real particle reads has all its soil
        # neighbours here, so its values need no message and the ranks do
        # not meet after those groups; what they read on their own
        # particles and do not compute (the walls' prescribed motion,
        # normals, friction) goes with the start-of-step refresh
        del self.ghost_syncs[:]
        self.ghost_step_props.clear()
        if mpi:
            read = source_props(groups)
            step = restrict(stepped_props(self._steppers()), read)
            for dest, props in ghost_inputs(groups).items():
                # the material constants came with the halo
                props = set(props) - set(MATERIAL_PROPS)
                if props:
                    step[dest] = sorted(set(step.get(dest, ())) | props)
            self.ghost_step_props.update(step)
            for g in groups[:-1]:
                if g.real:
                    sync = GroupSync(restrict(written_props(g), read))
                    g.post = sync
                    self.ghost_syncs.append(sync)
        return groups

    def contact_range(self):
        """``r0`` of :class:`~geosph.core.equations.WallContact` [m]."""
        return self.contact_distance * self.dx

    def contact_strength(self, material=None):
        """``D`` of :class:`~geosph.core.equations.WallContact` [m^2/s^2]
        for the soil of ``material`` (default :attr:`material`; the run's
        :class:`~geosph.core.equations.MaterialWallContact` gives every
        soil particle that of its own material): its stiffness at ``r0``,
        ``8 D / r0^2``, is the soil lattice's
        ``c^2 / dx^2`` (a particle pressed by ``delta`` against a neighbour
        ``dx`` away carries the stress ``M delta / dx`` and, of mass
        ``rho dx^2``, is pushed back by ``c^2 delta / dx^2``).  With the
        CFL step ``a k_h dx / c`` that is ``omega dt = a k_h``, 0.15 at the
        default CFL factor and 0.75 at the largest accepted (stable below
        2)."""
        r0 = self.contact_range()
        c = (material or self.material).sound_speed
        return (c * r0 / self.dx) ** 2 / 8.0

    def _setup_materials(self, pa):
        """The material constants of the particles of ``pa`` (a soil or a
        bonded wall) from their ``material`` index and :attr:`materials`:
        written where a particle has none (an array read from an output
        file, which stores the index only; a bonded wall the scene gave
        no material: the one material, refused where there are several),
        checked where it has some (made by
        :func:`~geosph.core.geometry.soil_array` for other materials than
        the scheme's: ``ValueError``)."""
        n = pa.get_number_of_particles()
        if MATERIAL_INDEX not in pa.properties:
            if n and pa.name in self.bonded_walls and \
                    len(self.materials) > 1:
                raise ValueError(
                    "bonded wall '%s' has no material and the scheme has "
                    "%d: give its particles theirs "
                    "(geosph.core.geometry.set_material)"
                    % (pa.name, len(self.materials)))
            pa.add_property(MATERIAL_INDEX, type="int")
        if not n:
            return
        index = pa.get(MATERIAL_INDEX, only_real_particles=False)
        count = len(self.materials)
        if index.min() < 0 or index.max() >= count:
            raise ValueError(
                "particle array '%s' has particles of material %d; the "
                "scheme has %d material(s), 0 .. %d (give it the run's "
                "materials: GeoScheme.set_materials)" % (
                    pa.name, index.max() if index.max() >= count else
                    index.min(), count, count - 1))
        want = material_columns(self.materials, index)
        unset = pa.get("K", only_real_particles=False) == 0.0
        for p, v in want.items():
            have = pa.get(p, only_real_particles=False)
            wrong = ~unset & (have != v)
            if np.any(wrong):
                i = int(np.argmax(wrong))
                raise ValueError(
                    "particle array '%s': a particle of material %d has "
                    "%s = %.6g, the scheme's material %d has %.6g: the "
                    "particles were made with other materials than the "
                    "scheme's (GeoScheme.set_materials)" % (
                        pa.name, index[i], p, have[i], index[i], v[i]))
            have[unset] = v[unset]

    def softening_columns(self, index, eps):
        """``{property: array}`` of :data:`SOFTENING_PROPS` for particles
        of material ``index`` with accumulated plastic strain ``eps``: the
        softening's range and values, the residual strain at this spacing
        (:meth:`~geosph.core.material_file.Softening.residual_strain_at`),
        and the current angles.  A material without softening gets an
        empty range (it keeps its strength)."""
        index = np.asarray(index, dtype=np.int64)
        rows = []
        for m, sp in zip(self.materials, self._softening):
            if sp is None:
                rows.append((0.0, 0.0, m.phi, m.phi, m.psi, m.psi, m.c, m.c))
                continue
            rows.append((sp.strain_peak, sp.residual_strain_at(self.dx), m.phi, sp.phi_residual, m.psi,
                         sp.psi_residual, m.c, sp.cohesion_residual))
        table = np.array(rows, dtype=float)[index]
        out = dict(zip(SOFTENING_PROPS[:8], table.T))
        e0, e1 = out["sp_e0"], out["sp_e1"]
        soft = e1 > e0
        w = np.zeros(len(index))
        w[soft] = np.clip((np.asarray(eps)[soft] - e0[soft]) /
                          (e1[soft] - e0[soft]), 0.0, 1.0)
        out["phi"] = out["sp_phi0"] + w * (out["sp_phi1"] - out["sp_phi0"])
        out["psi"] = out["sp_psi0"] + w * (out["sp_psi1"] - out["sp_psi0"])
        return out

    def _setup_softening(self, pa):
        """The softening properties of a soil's particles (constant in a
        run; the current angles from the particles' plastic strain)."""
        for p in SOFTENING_PROPS:
            if p not in pa.properties:
                pa.add_property(p)
        if not pa.get_number_of_particles():
            return
        cols = self.softening_columns(
            pa.get(MATERIAL_INDEX, only_real_particles=False),
            pa.get("eps_acc_p", only_real_particles=False))
        for p, v in cols.items():
            pa.get(p, only_real_particles=False)[:] = v

    def _start_bonded_walls(self, particles):
        """A bonded wall that starts with no stress while the soil has some
        (a K0 start) takes the soil's stress extrapolated to it: its stress
        then evolves from there, as the soil's does.  A wall with a stress
        (a resumed run, a settled state) keeps it."""
        soils = [pa for pa in particles if pa.name in self.soils]
        for pa in particles:
            if pa.name not in self.bonded_walls or not len(pa.x):
                continue
            if any(np.any(pa.get(p)) for p in ("s00", "s01", "s11", "s22")):
                continue
            if not any(np.any(s.get(p)) for s in soils
                       for p in ("s00", "s01", "s11", "s22")):
                continue
            stress = extrapolated_wall_stress(pa, soils, self.h,
                                              self.gravity)
            for p, v in zip(("s00", "s01", "s11", "s22"), stress):
                pa.get(p)[:] = v

    def kernel_at_dx(self):
        """``W(dx, h)``, the reference value of the artificial stress."""
        k = self.kernel()
        return k.kernel([self.dx, 0.0, 0.0], self.dx, self.h)

    def configure_solver(self, kernel=None, integrator_cls=None,
                         extra_steppers=None, **kw):
        from pysph.solver.solver import Solver
        integrator = SymplecticEuler(**self._steppers())
        integrator.skin = self.neighbour_skin
        integrator.ghost_syncs = self.ghost_syncs
        integrator.ghost_step_props = self.ghost_step_props
        kw.setdefault("dt", self.get_timestep())
        self.solver = Solver(dim=2, integrator=integrator,
                             kernel=kernel or self.kernel(), **kw)

    def _steppers(self):
        """``{array name: IntegratorStep}`` of a step."""
        steppers = {s: SoilStep() for s in self.soils}
        steppers.update({w: WallStep() for w in self.walls})
        return steppers

    def get_solver(self):
        """The solver made by :meth:`configure_solver`."""
        return self.solver

    def setup_properties(self, particles, clean=True):
        for pa in particles:
            if pa.name in self.soils:
                props, kind = SOIL_PROPS, "soil"
            elif pa.name in self.walls:
                props, kind = WALL_PROPS, "wall"
            else:
                continue
            for p in props:
                if p not in pa.properties:
                    pa.add_property(p)
            if pa.name in self.soils:
                # L = identity until (unless) the correction computes it
                pa.bl00[:] = 1.0
                pa.bl11[:] = 1.0
            if pa.name in self.bonded_walls:
                for p in BONDED_WALL_PROPS:
                    if p not in pa.properties:
                        pa.add_property(p)
                pa.bl00[:] = 1.0
                pa.bl11[:] = 1.0
            if pa.name in self.soils or pa.name in self.bonded_walls:
                self._setup_materials(pa)
            if pa.name in self.rough_walls:
                sliding = int(np.count_nonzero(pa.mu >= 0.0))
                if sliding:
                    raise ValueError(
                        "wall array '%s' is declared rough (rough_walls) but "
                        "%d of its particles are free-slip or frictional "
                        "(mu >= 0); leave it out of rough_walls"
                        % (pa.name, sliding))
                pa.slid[:] = 0.0
            out = list(OUTPUT_PROPS[kind])
            if pa.name in self.soils and self.softens:
                self._setup_softening(pa)
                out += ["phi", "psi"]
            pa.set_output_arrays([p for p in out if p in pa.properties])
        self._start_bonded_walls(particles)
        # on a GPU backend the device copies are made before the scene sets
        # its initial values on the host: send them (geosph.core.gpu)
        from geosph.core.gpu import push_initial_state
        push_initial_state(particles)
