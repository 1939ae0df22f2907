"""SPH equations for elastoplastic geomaterials (plane strain).

One physics term per class, each written once.  All classes stay inside the
subset of Python that PySPH transpiles (Cython/OpenMP, OpenCL, CUDA); shared
arithmetic lives in plain helper functions handed to PySPH through
``_get_helpers_`` so it is also callable from Python for unit tests.

Conventions (the manual's theory page, ``docs/theory.rst``, which gives every
term with the paper's equation number): tension positive, 2D plane strain with
``sigma_zz`` (property ``s22``) evolving, ``l_ab = d v_a / d x_b`` stored as
``v00, v01, v10, v11``, stress as ``s00, s01, s11, s22``.

References
----------
.. [Bui2008] H. H. Bui, R. Fukagawa, K. Sako, S. Ohno, "Lagrangian meshfree
   particles method (SPH) for large deformation and failure flows of
   geomaterial using elastic-plastic soil constitutive model", Int. J. Numer.
   Anal. Meth. Geomech. 32 (2008) 1537-1570.
.. [BonetLok1999] J. Bonet, T.-S. L. Lok, "Variational and momentum
   preservation aspects of Smooth Particle Hydrodynamic formulations",
   Comput. Methods Appl. Mech. Engrg. 180 (1999) 97-115.
.. [Adami2012] S. Adami, X. Y. Hu, N. A. Adams, "A generalized wall boundary
   condition for smoothed particle hydrodynamics", J. Comput. Phys. 231
   (2012) 7057-7075.
.. [Peng2019] C. Peng et al., "Unified modelling of granular media with
   smoothed particle hydrodynamics" (simplified artificial stress), as used
   by the paper (eqs. 39-41).
.. [Monaghan1994] J. J. Monaghan, "Simulating free surface flows with
   SPH", J. Comput. Phys. 110 (1994) 399-406 (boundary force, section 4).
.. [Paper] "Fault propagation and surface rupture in geologic materials with
   a meshfree continuum method", eqs. 6-17, 22, 30-46.
.. [Anastasopoulos2007] I. Anastasopoulos, G. Gazetas, M. F. Bransby, M. C.
   R. Davies, A. El Nahas, "Fault rupture propagation through sand:
   finite-element analysis and validation through centrifuge experiments",
   J. Geotech. Geoenviron. Eng. 133(8) (2007) 943-958 (strain softening).

Why one long module: every physics term of the solver is here, one
``Equation`` class each with its helpers, so that a reader finds any term
by its name in one place; the length is the number of terms, not the
length of any one of them.
"""
from math import sqrt, fabs, tan
from compyle.api import declare

from geosph.core.constants import GRAVITY
from pysph.sph.equation import Equation


# ---------------------------------------------------------------------------
# Helpers (transpiled; plain Python when called from Python).
# ---------------------------------------------------------------------------
def corrected_gradient(L=[0.0, 0.0, 0.0, 0.0], dw=[0.0, 0.0, 0.0],
                       g=[0.0, 0.0]):
    """Bonet-Lok corrected kernel gradient ``g = L . dw`` (2D).

    ``L`` holds ``(L00, L01, L10, L11)`` row by row.

    Theory page (``docs/theory.rst``): eq. (K2).
    """
    g[0] = L[0] * dw[0] + L[1] * dw[1]
    g[1] = L[2] * dw[0] + L[3] * dw[1]


def drucker_prager_return(sig=[0.0, 0.0, 0.0, 0.0], K=1.0, G=1.0,
                          alpha_phi=0.0, k_c=0.0, alpha_psi=0.0):
    """Return a plane-strain stress to the Drucker-Prager surface.

    ``sig`` = ``(s00, s11, s22, s01)``, tension positive, modified in place.
    ``F = ||s|| + alpha_phi I1 - k_c``; plastic potential
    ``Q = ||s|| + alpha_psi I1``.  A trial state outside the cone returns
    along the plastic-potential gradient with
    ``dlam = F / (2 G + 9 K alpha_phi alpha_psi)``; when that would cross
    the axis (``||s|| < 2 G dlam``) the state returns to the apex
    ``s = 0, I1 = k_c / alpha_phi``.

    Returns the norm of the plastic strain increment ``||d eps_p||``
    (0 for an elastic step).

    Theory page (``docs/theory.rst``): eq. (R2)-(R5); the apex: (R4).
    """
    I1 = sig[0] + sig[1] + sig[2]
    p = I1 / 3.0
    e0 = sig[0] - p
    e1 = sig[1] - p
    e2 = sig[2] - p
    ns = sqrt(e0 * e0 + e1 * e1 + e2 * e2 + 2.0 * sig[3] * sig[3])
    F = ns + alpha_phi * I1 - k_c
    if F <= 0.0:
        return 0.0
    dlam = F / (2.0 * G + 9.0 * K * alpha_phi * alpha_psi)
    scale = 0.0
    I1new = 0.0
    if ns - 2.0 * G * dlam > 0.0:
        scale = (ns - 2.0 * G * dlam) / ns
        I1new = I1 - 9.0 * K * alpha_psi * dlam
    else:
        scale = 0.0
        I1new = k_c / alpha_phi
    pnew = I1new / 3.0
    sig[0] = pnew + scale * e0
    sig[1] = pnew + scale * e1
    sig[2] = pnew + scale * e2
    sig[3] = scale * sig[3]
    # plastic strain increment = elastic compliance applied to the
    # stress taken off by the return
    dp = p - pnew
    ds = (1.0 - scale) * ns
    return sqrt(ds * ds / (4.0 * G * G) + dp * dp / (3.0 * K * K))


def jaumann_elastic_trial(sig=[0.0, 0.0, 0.0, 0.0], l=[0.0, 0.0, 0.0, 0.0],
                          dt=0.0, K=1.0, G=1.0):
    """Explicit Jaumann-rate elastic trial stress (eqs. 8, 16, 17).

    ``sig`` = ``(s00, s11, s22, s01)`` is advanced in place by
    ``dt * (C:d + w.sig - sig.w)`` with ``d``, ``w`` the symmetric and
    skew parts of the in-plane velocity gradient ``l = (l00, l01, l10, l11)``
    (``d_zz = 0``: plane strain).  Returns ``tr(d)``.

    Theory page (``docs/theory.rst``): eq. (16)-(17), (R1).
    """
    d00 = l[0]
    d11 = l[3]
    d01 = 0.5 * (l[1] + l[2])
    w01 = 0.5 * (l[1] - l[2])
    trd = d00 + d11
    lam = K - 2.0 * G / 3.0
    r00 = 2.0 * w01 * sig[3]
    r01 = w01 * (sig[1] - sig[0])
    sig[0] = sig[0] + dt * (lam * trd + 2.0 * G * d00 + r00)
    sig[1] = sig[1] + dt * (lam * trd + 2.0 * G * d11 - r00)
    sig[2] = sig[2] + dt * (lam * trd)
    sig[3] = sig[3] + dt * (2.0 * G * d01 + r01)
    return trd


def invert_correction(M=[0.0, 0.0, 0.0, 0.0]):
    """``M <- M^{-1}`` in place (2x2, row by row); the identity (no
    correction) where ``M`` cannot be trusted: ``det M <= 1e-6`` (too few
    neighbours) or a condition number above about 100 (neighbours nearly
    on one line: the inverse would multiply the gradient across that line
    by up to the condition number).

    ``M`` is a weighted sum of ``x_ji x_ji^T`` (the kernel gradient points
    along ``x_j - x_i``), symmetric and positive semi-definite, so
    ``2 det M / |M|_F^2 = 2 k / (1 + k^2)`` for its condition number ``k``
    (1 for an isotropic neighbourhood; 0.02 is ``k`` = 100).  In the
    paper's scenes it stays above 0.78 for every particle, free surface,
    walls' corners and rupture included (measured on their outputs).

    Theory page (``docs/theory.rst``): eq. (K3)."""
    a = M[0]
    b = M[1]
    c = M[2]
    d = M[3]
    det = a * d - b * c
    fro2 = a * a + b * b + c * c + d * d
    if det > 1e-6 and 2.0 * det > 0.02 * fro2:
        M[0] = d / det
        M[1] = -b / det
        M[2] = -c / det
        M[3] = a / det
    else:
        M[0] = 1.0
        M[1] = 0.0
        M[2] = 0.0
        M[3] = 1.0


# ---------------------------------------------------------------------------
# Kinematics
# ---------------------------------------------------------------------------
class VelocityGradient(Equation):
    r"""Velocity gradient (eq. 30) with the Bonet-Lok corrected kernel
    gradient.

    The correction matrix (first-order consistency) is
    :math:`L_i = M_i^{-1}`, :math:`M_{ab} = \sum_j V_j \partial_a W_{ij}
    (x_j - x_i)_b` over soil and wall neighbours, so that
    :math:`\sum_j V_j (f_j - f_i) L_i \nabla W_{ij}` is exact for linear
    ``f`` (:func:`invert_correction`: the identity where ``M`` is nearly
    singular).  Since ``L_i`` is constant over the sum,
    :math:`l_{ab} = \sum_j V_j (v_j - v_i)_a (L_i \nabla W_{ij})_b =
    (\tilde l L_i^T)_{ab}` with the plain sum :math:`\tilde l`, so ``M`` and
    :math:`\tilde l` are summed in the same neighbour loop (sharing
    :math:`V_j` and :math:`\nabla W_{ij}`) and ``L`` is formed and applied in
    ``post_loop``.  ``L`` is kept in ``bl00, bl01, bl10, bl11`` for
    :class:`MomentumEquation` (``correct=True``): PySPH recomputes ``DWIJ``
    in every group, so the correction is applied explicitly where wanted.

    With ``correct=False`` ``L`` is neither formed nor applied (``bl*`` are
    not read, so a state file from a corrected run cannot leak its ``L``
    in) and this is the paper's plain eq. 30.  Wall particles enter with the
    velocity :class:`WallVelocity` gave them.  With a rough wall as
    destination (sources: soil and walls) it is the wall particle's
    velocity gradient, from which :class:`DruckerPragerStress` integrates
    the bonded wall's stress.  The rate of deformation and
    the spin (eqs. 33, 34) are the symmetric and skew parts of ``l``, formed
    where they are used (:func:`jaumann_elastic_trial`).

    Theory page (``docs/theory.rst``): eq. (30), (K1)-(K2).
    """

    def __init__(self, dest, sources, correct=True):
        self.correct = correct
        super().__init__(dest, sources)

    def _get_helpers_(self):
        return [invert_correction]

    def initialize(self, d_idx, d_v00, d_v01, d_v10, d_v11, d_bl00, d_bl01,
                   d_bl10, d_bl11):
        d_v00[d_idx] = 0.0
        d_v01[d_idx] = 0.0
        d_v10[d_idx] = 0.0
        d_v11[d_idx] = 0.0
        if self.correct:
            d_bl00[d_idx] = 0.0
            d_bl01[d_idx] = 0.0
            d_bl10[d_idx] = 0.0
            d_bl11[d_idx] = 0.0

    def loop(self, d_idx, s_idx, s_m, s_rho, d_u, d_v, s_u, s_v, d_v00,
             d_v01, d_v10, d_v11, d_bl00, d_bl01, d_bl10, d_bl11, DWIJ,
             XIJ):
        vj = s_m[s_idx] / s_rho[s_idx]
        du = vj * (s_u[s_idx] - d_u[d_idx])
        dv = vj * (s_v[s_idx] - d_v[d_idx])
        d_v00[d_idx] += du * DWIJ[0]
        d_v01[d_idx] += du * DWIJ[1]
        d_v10[d_idx] += dv * DWIJ[0]
        d_v11[d_idx] += dv * DWIJ[1]
        if self.correct:
            # (x_j - x_i) = -XIJ
            d_bl00[d_idx] -= vj * DWIJ[0] * XIJ[0]
            d_bl01[d_idx] -= vj * DWIJ[0] * XIJ[1]
            d_bl10[d_idx] -= vj * DWIJ[1] * XIJ[0]
            d_bl11[d_idx] -= vj * DWIJ[1] * XIJ[1]

    def post_loop(self, d_idx, d_v00, d_v01, d_v10, d_v11, d_bl00, d_bl01,
                  d_bl10, d_bl11):
        L = declare('matrix(4)')
        if self.correct:
            L[0] = d_bl00[d_idx]
            L[1] = d_bl01[d_idx]
            L[2] = d_bl10[d_idx]
            L[3] = d_bl11[d_idx]
            invert_correction(L)
            d_bl00[d_idx] = L[0]
            d_bl01[d_idx] = L[1]
            d_bl10[d_idx] = L[2]
            d_bl11[d_idx] = L[3]
            r00 = d_v00[d_idx]
            r01 = d_v01[d_idx]
            r10 = d_v10[d_idx]
            r11 = d_v11[d_idx]
            d_v00[d_idx] = r00 * L[0] + r01 * L[1]
            d_v01[d_idx] = r00 * L[2] + r01 * L[3]
            d_v10[d_idx] = r10 * L[0] + r11 * L[1]
            d_v11[d_idx] = r10 * L[2] + r11 * L[3]


class Continuity(Equation):
    r"""Continuity (eq. 31) from the velocity gradient of the same pass:
    :math:`\dot\rho_i = -\rho_i\, \mathrm{tr}(l_i)`.

    With the corrected gradient this is the paper's eq. 31 with the
    first-order-consistent divergence; it needs no neighbour loop of its own.
    Boundary particle densities are not evolved.

    Theory page (``docs/theory.rst``): eq. (31).
    """

    def post_loop(self, d_idx, d_arho, d_rho, d_v00, d_v11):
        d_arho[d_idx] = -d_rho[d_idx] * (d_v00[d_idx] + d_v11[d_idx])


# ---------------------------------------------------------------------------
# Constitutive update
# ---------------------------------------------------------------------------
def softening_weight(eps=0.0, e_peak=0.0, e_res=1.0):
    """How far a particle has softened, from 0 (peak strength, up to
    ``e_peak`` of accumulated plastic strain) to 1 (residual, from
    ``e_res`` on), linear between (theory page, "Strain softening")."""
    w = 0.0
    if eps > e_peak:
        w = (eps - e_peak) / (e_res - e_peak)
        if w > 1.0:
            w = 1.0
    return w


def plane_strain_cone(angle_deg=0.0):
    """``sqrt(2) tan(a) / sqrt(9 + 12 tan^2 a)`` of an angle ``a`` [deg]:
    the plane-strain cone's ``alpha_phi`` (of the friction angle) or
    ``alpha_psi`` (of the dilation angle), eq. (10)."""
    t = tan(angle_deg * 0.017453292519943295)
    return sqrt(2.0) * t / sqrt(9.0 + 12.0 * t * t)


class StrainSoftening(Equation):
    r"""Strain softening of the Drucker-Prager soil (Anastasopoulos et
    al. 2007): the friction angle, the dilation angle and the cohesion
    fall linearly from their peak to their residual values as the
    accumulated plastic strain ``eps_acc_p`` goes from ``sp_e0`` to
    ``sp_e1`` (:func:`softening_weight`), and the particle's cone
    constants ``alpha_phi``, ``k_c``, ``alpha_psi`` follow (eq. 10, the
    plane-strain match to Mohr-Coulomb).  Writes the current ``phi`` and
    ``psi`` [deg] for the output files.

    It runs in ``post_loop`` of the kinematics pass before
    :class:`DruckerPragerStress`, so the return of a step uses the
    strength of the plastic strain at its start (a run resumed from a
    file, which stores ``eps_acc_p``, takes the same strength).  A
    particle whose ``sp_e1 <= sp_e0`` does not soften (a layer without
    softening) and keeps its constants.

    Theory page (``docs/theory.rst``): "Strain softening".
    """

    def _get_helpers_(self):
        return [softening_weight, plane_strain_cone]

    def post_loop(self, d_idx, d_eps_acc_p, d_sp_e0, d_sp_e1, d_sp_phi0,
                  d_sp_phi1, d_sp_psi0, d_sp_psi1, d_sp_c0, d_sp_c1, d_phi,
                  d_psi, d_alpha_phi, d_k_c, d_alpha_psi):
        if d_sp_e1[d_idx] > d_sp_e0[d_idx]:
            w = softening_weight(d_eps_acc_p[d_idx], d_sp_e0[d_idx],
                                 d_sp_e1[d_idx])
            phi = d_sp_phi0[d_idx] + w * (d_sp_phi1[d_idx] - d_sp_phi0[d_idx])
            psi = d_sp_psi0[d_idx] + w * (d_sp_psi1[d_idx] - d_sp_psi0[d_idx])
            c = d_sp_c0[d_idx] + w * (d_sp_c1[d_idx] - d_sp_c0[d_idx])
            t = tan(phi * 0.017453292519943295)
            d_alpha_phi[d_idx] = plane_strain_cone(phi)
            d_k_c[d_idx] = 3.0 * sqrt(2.0) * c / sqrt(9.0 + 12.0 * t * t)
            d_alpha_psi[d_idx] = plane_strain_cone(psi)
            d_phi[d_idx] = phi
            d_psi[d_idx] = psi


class DruckerPragerStress(Equation):
    r"""Jaumann-rate elastic-perfectly-plastic Drucker-Prager update.

    Explicit stress-point integration (eqs. 16-17) of the plane-strain
    Jaumann rate with the velocity gradient of this step, followed by the
    return to the cone, or to the apex beyond the tension cut-off
    ``I1 = k_c/alpha_phi`` (:func:`drucker_prager_return`).  After the
    update ``F <= 0`` up to round-off.  Accumulates
    ``eps_acc_p += ||d eps_p||`` and ``eps_vol += dt tr(d)``.

    The material constants are the particle's own (properties ``K``,
    ``G``, ``alpha_phi``, ``k_c``, ``alpha_psi``:
    :data:`geosph.core.particle_materials.MATERIAL_PROPS`,
    set from its material by :func:`geosph.core.geometry.soil_array`), so
    one array can hold several soils (layers, lenses).

    The update runs in ``post_loop`` of the kinematics pass, before the
    momentum pass reads the stress: stress first with the current velocity,
    then velocity with the new stress -- the symplectic order.  (Advancing
    both from the same old state is forward Euler, which amplifies every
    elastic wave and blows up an undamped run.)

    Theory page (``docs/theory.rst``): eq. (16)-(17), (R1)-(R5).
    """

    def _get_helpers_(self):
        return [jaumann_elastic_trial, drucker_prager_return]

    def post_loop(self, d_idx, d_s00, d_s01, d_s11, d_s22, d_v00, d_v01,
                  d_v10, d_v11, d_eps_acc_p, d_eps_vol, d_K, d_G,
                  d_alpha_phi, d_k_c, d_alpha_psi, dt):
        sig = declare('matrix(4)')
        lv = declare('matrix(4)')
        sig[0] = d_s00[d_idx]
        sig[1] = d_s11[d_idx]
        sig[2] = d_s22[d_idx]
        sig[3] = d_s01[d_idx]
        lv[0] = d_v00[d_idx]
        lv[1] = d_v01[d_idx]
        lv[2] = d_v10[d_idx]
        lv[3] = d_v11[d_idx]
        K = d_K[d_idx]
        G = d_G[d_idx]
        trd = jaumann_elastic_trial(sig, lv, dt, K, G)
        deps = drucker_prager_return(sig, K, G, d_alpha_phi[d_idx],
                                     d_k_c[d_idx], d_alpha_psi[d_idx])
        d_s00[d_idx] = sig[0]
        d_s11[d_idx] = sig[1]
        d_s22[d_idx] = sig[2]
        d_s01[d_idx] = sig[3]
        d_eps_acc_p[d_idx] += deps
        d_eps_vol[d_idx] += dt * trd


# ---------------------------------------------------------------------------
# Momentum and its stabilisation
# ---------------------------------------------------------------------------
class MomentumEquation(Equation):
    r"""Stress divergence plus gravity (eq. 32):
    :math:`\dot v_i = \sum_j m_j (\sigma_i + \sigma_j)/(\rho_i\rho_j)
    \cdot\nabla W_{ij} + g`.

    Gravity enters here and nowhere else.  With ``correct`` the
    corrected gradient is used (not momentum-conserving; off by default).

    Theory page (``docs/theory.rst``): eq. (42).
    """

    def __init__(self, dest, sources, gx=0.0, gy=-GRAVITY, correct=False):
        self.gx = gx
        self.gy = gy
        self.correct = correct
        super().__init__(dest, sources)

    def _get_helpers_(self):
        return [corrected_gradient]

    def initialize(self, d_idx, d_au, d_av, d_aw):
        d_au[d_idx] = self.gx
        d_av[d_idx] = self.gy
        d_aw[d_idx] = 0.0

    def loop(self, d_idx, s_idx, d_rho, s_rho, s_m, d_s00, d_s01, d_s11,
             s_s00, s_s01, s_s11, d_bl00, d_bl01, d_bl10, d_bl11, d_au,
             d_av, DWIJ):
        L = declare('matrix(4)')
        g = declare('matrix(2)')
        if self.correct:
            L[0] = d_bl00[d_idx]
            L[1] = d_bl01[d_idx]
            L[2] = d_bl10[d_idx]
            L[3] = d_bl11[d_idx]
            corrected_gradient(L, DWIJ, g)
        else:
            g[0] = DWIJ[0]
            g[1] = DWIJ[1]
        f = s_m[s_idx] / (d_rho[d_idx] * s_rho[s_idx])
        a00 = d_s00[d_idx] + s_s00[s_idx]
        a01 = d_s01[d_idx] + s_s01[s_idx]
        a11 = d_s11[d_idx] + s_s11[s_idx]
        d_au[d_idx] += f * (a00 * g[0] + a01 * g[1])
        d_av[d_idx] += f * (a01 * g[0] + a11 * g[1])


def monaghan_pi(vij=[0.0, 0.0, 0.0], xij=[0.0, 0.0, 0.0], r2ij=0.0,
                hij=1.0, c=0.0, rho_bar=1.0, alpha=0.0, beta=0.0):
    """Monaghan's :math:`\\Pi_{ij}`: for an approaching pair (``v_ij .
    x_ij < 0``) :math:`(\\alpha c \\phi - \\beta \\phi^2)/\\bar\\rho`
    with :math:`\\phi = h v_{ij}\\cdot x_{ij}/(r^2 + \\eta^2)`,
    :math:`\\eta = 0.01 h`, ``c`` the pair's sound speed; 0 for a pair
    moving apart.

    Theory page (``docs/theory.rst``): eq. (36)-(37)."""
    vx = vij[0] * xij[0] + vij[1] * xij[1]
    if vx >= 0.0:
        return 0.0
    phi = hij * vx / (r2ij + 1e-4 * hij * hij)
    return (alpha * c * phi - beta * phi * phi) / rho_bar


class MonaghanArtificialViscosity(Equation):
    r"""Monaghan artificial viscosity (eqs. 36-37), paper's sign:
    :math:`\dot v_i \mathrel{+}= \sum_j m_j \Pi_{ij} \nabla W_{ij}`,
    :math:`\Pi_{ij} = (\alpha \bar c \phi_{ij} - \beta\phi_{ij}^2)/\bar\rho`
    for approaching pairs, :math:`\phi_{ij} = h v_{ij}\cdot x_{ij}/(r^2 +
    \eta^2)`, :math:`\eta = 0.01 h` (:func:`monaghan_pi`).  ``c0`` is one
    sound speed for every pair (eq. 38); the scheme's own terms use the
    particles' sound speeds (:class:`PairArtificialViscosity`,
    :class:`WallArtificialViscosity`).

    Theory page (``docs/theory.rst``): eq. (36)-(38).
    """

    def __init__(self, dest, sources, c0=0.0, alpha=0.2, beta=0.4):
        self.c0 = c0
        self.alpha = alpha
        self.beta = beta
        super().__init__(dest, sources)

    def _get_helpers_(self):
        return [monaghan_pi]

    def loop(self, d_idx, s_idx, d_rho, s_rho, s_m, d_au, d_av, VIJ, XIJ,
             R2IJ, HIJ, DWIJ):
        f = s_m[s_idx] * monaghan_pi(VIJ, XIJ, R2IJ, HIJ, self.c0, 0.5 * (
            d_rho[d_idx] + s_rho[s_idx]), self.alpha, self.beta)
        if f != 0.0:
            d_au[d_idx] += f * DWIJ[0]
            d_av[d_idx] += f * DWIJ[1]


class PairArtificialViscosity(MonaghanArtificialViscosity):
    r"""Monaghan artificial viscosity between particles that each have a
    material: :math:`\bar c = (c_i + c_j)/2` from their sound speeds
    (property ``cs``), so a pair across the interface of two soils uses
    the mean of theirs, a pair inside one soil that soil's (exactly: the
    mean of two equal numbers is the number).  Sources: the soil arrays
    and the bonded walls (which have a material).

    Theory page (``docs/theory.rst``): eq. (36)-(38).
    """

    def __init__(self, dest, sources, alpha=0.2, beta=0.4):
        super().__init__(dest, sources, 0.0, alpha, beta)

    def loop(self, d_idx, s_idx, d_rho, s_rho, s_m, d_cs, s_cs, d_au, d_av,
             VIJ, XIJ, R2IJ, HIJ, DWIJ):
        c = 0.5 * (d_cs[d_idx] + s_cs[s_idx])
        f = s_m[s_idx] * monaghan_pi(VIJ, XIJ, R2IJ, HIJ, c, 0.5 * (
            d_rho[d_idx] + s_rho[s_idx]), self.alpha, self.beta)
        if f != 0.0:
            d_au[d_idx] += f * DWIJ[0]
            d_av[d_idx] += f * DWIJ[1]


class WallArtificialViscosity(MonaghanArtificialViscosity):
    r"""Monaghan artificial viscosity of a soil particle against wall
    particles that have no material of their own (the walls whose stress
    is the soil's, extrapolated): the pair's sound speed is the soil
    particle's own (property ``cs``), as the wall stands for the soil
    beyond it.

    Theory page (``docs/theory.rst``): eq. (36)-(38).
    """

    def __init__(self, dest, sources, alpha=0.2, beta=0.4):
        super().__init__(dest, sources, 0.0, alpha, beta)

    def loop(self, d_idx, s_idx, d_rho, s_rho, s_m, d_cs, d_au, d_av, VIJ,
             XIJ, R2IJ, HIJ, DWIJ):
        f = s_m[s_idx] * monaghan_pi(VIJ, XIJ, R2IJ, HIJ, d_cs[d_idx], 0.5 * (
            d_rho[d_idx] + s_rho[s_idx]), self.alpha, self.beta)
        if f != 0.0:
            d_au[d_idx] += f * DWIJ[0]
            d_av[d_idx] += f * DWIJ[1]


class HourglassViscosity(Equation):
    r"""Viscosity of the part of a pair's relative velocity that the two
    particles' velocity gradients do not explain:

    .. math::
        \dot v_i \mathrel{+}= \sum_j \frac{m_j}{\rho_j}\,
        \xi\,\frac{c_i + c_j}{2 h}\, W_{ij}\,
        \Big[v_j - v_i - \tfrac12 (l_i + l_j)(x_j - x_i)\Big].

    The collocated velocity gradient of a particle does not see the motion
    of its neighbours at ``+-dx`` against it (the odd-even, or hourglass,
    mode: every second column rotating against the others), so neither
    does the stress, and nothing resists that motion.  The bracket is
    exactly zero for every linear velocity field and of order ``h^2``
    for a smooth one, so the term leaves the resolved motion alone and
    damps the odd-even mode at a rate of about ``xi c / h``.  The pair
    terms are equal and opposite (momentum is conserved).  ``c`` is each
    particle's sound speed (property ``cs``); sources: the soils, whose
    velocity gradient of this step :class:`VelocityGradient` wrote.

    A clamp excites the mode: an elastic plate held by a bonded wall
    grew it from its root (an odd-even index of its columns' rotations,
    :func:`geosph.analysis.plate.odd_even_index`, of 0.14 a quarter
    period in at dx = 1 mm, against 0.001 in the same plate free at both
    ends), and its period did not converge with dx
    (``docs/oscillating_plate.rst``).

    Theory page (``docs/theory.rst``): eq. (H1).
    """

    def __init__(self, dest, sources, xi, h):
        self.xi = xi
        self.h = h
        super().__init__(dest, sources)

    def loop(self, d_idx, s_idx, d_u, d_v, s_u, s_v, d_v00, d_v01, d_v10,
             d_v11, s_v00, s_v01, s_v10, s_v11, s_m, s_rho, d_cs, s_cs,
             d_au, d_av, XIJ, WIJ):
        # x_j - x_i = -XIJ, with the pair's mean velocity gradient
        rx = -XIJ[0]
        ry = -XIJ[1]
        du = s_u[s_idx] - d_u[d_idx] - 0.5 * (
            (d_v00[d_idx] + s_v00[s_idx]) * rx +
            (d_v01[d_idx] + s_v01[s_idx]) * ry)
        dv = s_v[s_idx] - d_v[d_idx] - 0.5 * (
            (d_v10[d_idx] + s_v10[s_idx]) * rx +
            (d_v11[d_idx] + s_v11[s_idx]) * ry)
        k = self.xi * 0.5 * (d_cs[d_idx] + s_cs[s_idx]) / self.h * \
            s_m[s_idx] / s_rho[s_idx] * WIJ
        d_au[d_idx] += k * du
        d_av[d_idx] += k * dv


class PengArtificialStress(Equation):
    r"""Artificial stress after Peng (eqs. 39-41): a short-range repulsion
    where the mean stress is tensile,
    :math:`\dot v_i \mathrel{-}= \sum_j m_j f_{ij}^n (R_i + R_j)\nabla W_{ij}`,
    :math:`R = \epsilon\, p/\rho^2` for :math:`p = \mathrm{tr}\,\sigma/3 > 0`,
    :math:`f_{ij} = W_{ij}/W(\Delta x)`.  Only assembled when the material
    has cohesion (without it the soil carries no tension).

    Theory page (``docs/theory.rst``): eq. (39)-(41).
    """

    def __init__(self, dest, sources, wdeltap, eps=0.2, n=4):
        self.wdeltap = wdeltap
        self.eps = eps
        self.n = n
        super().__init__(dest, sources)

    def loop(self, d_idx, s_idx, d_rho, s_rho, s_m, d_s00, d_s11, d_s22,
             s_s00, s_s11, s_s22, d_au, d_av, WIJ, DWIJ):
        pi = (d_s00[d_idx] + d_s11[d_idx] + d_s22[d_idx]) / 3.0
        pj = (s_s00[s_idx] + s_s11[s_idx] + s_s22[s_idx]) / 3.0
        r = 0.0
        if pi > 0.0:
            r += self.eps * pi / (d_rho[d_idx] * d_rho[d_idx])
        if pj > 0.0:
            r += self.eps * pj / (s_rho[s_idx] * s_rho[s_idx])
        if r > 0.0:
            f = pow(WIJ / self.wdeltap, self.n)
            d_au[d_idx] -= s_m[s_idx] * f * r * DWIJ[0]
            d_av[d_idx] -= s_m[s_idx] * f * r * DWIJ[1]


class VelocityDamping(Equation):
    r"""Damping of the geostatic stage (eqs. 45-46): :math:`D_i = -\zeta v_i`
    with :math:`\zeta = \xi c/h`, ``c`` the particle's own sound speed
    (property ``cs``).  Assembled only while settling.

    Theory page (``docs/theory.rst``): eq. (45)-(46)."""

    def __init__(self, dest, sources, xi, h):
        self.xi = xi
        self.h = h
        super().__init__(dest, sources)

    def post_loop(self, d_idx, d_u, d_v, d_cs, d_au, d_av):
        zeta = self.xi * d_cs[d_idx] / self.h
        d_au[d_idx] -= zeta * d_u[d_idx]
        d_av[d_idx] -= zeta * d_v[d_idx]


# ---------------------------------------------------------------------------
# Boundary
# ---------------------------------------------------------------------------
class WallStressExtrapolation(Equation):
    r"""Stress of wall particles extrapolated from the soil (Adami et al.
    2012, extended to the stress tensor):

    .. math::
        \sigma_w = \frac{\sum_f \sigma_f W_{wf}
        - \big((g - a_w)\cdot\sum_f \rho_f r_{wf} W_{wf}\big)\,1}
        {\sum_f W_{wf}},\quad r_{wf} = x_w - x_f.

    ``a_w`` is the wall's prescribed acceleration (properties ``au, av``).
    Walls with no soil in reach get zero stress.  Wall density is fixed.

    An average of the soil's stress does not respond to the soil's motion
    relative to the wall, which a clamp must resist.  The soil particles
    next to a wall have a motion the soil's own velocity gradient does not
    see (the first column moving against the second, which its
    neighbours at ``+-dx`` hide from it: the odd-even mode of the
    collocated gradient), so neither the soil's stress nor this average
    of it resists it, and the wall's reaction, concentrated on that
    column, drives it: an elastic plate clamped by such a wall had its
    root columns slide by 0.2-0.3 ``dx`` along the wall in an alternating
    pattern and oscillated 21 % slower than a cantilever (dx = 2 mm,
    ``applications/oscillating_plate.py``), the slip growing, in units of
    ``dx``, as ``dx`` fell.  The particles of a bonded wall see that
    motion in their own velocity gradient (the soil moves, they do not),
    so their stress, integrated from it with the soil's constitutive law,
    resists it (:class:`GeoScheme`, ``bonded_walls``).  The paper's walls
    keep this stress: theirs must be the soil's (a bonded wall's is that
    of its own strain).

    Theory page (``docs/theory.rst``): eq. (W1).
    """

    def __init__(self, dest, sources, gx=0.0, gy=-GRAVITY):
        self.gx = gx
        self.gy = gy
        super().__init__(dest, sources)

    def initialize(self, d_idx, d_s00, d_s01, d_s11, d_s22, d_wsum):
        d_s00[d_idx] = 0.0
        d_s01[d_idx] = 0.0
        d_s11[d_idx] = 0.0
        d_s22[d_idx] = 0.0
        d_wsum[d_idx] = 0.0

    def loop(self, d_idx, s_idx, d_s00, d_s01, d_s11, d_s22, d_wsum, d_au,
             d_av, s_s00, s_s01, s_s11, s_s22, s_rho, WIJ, XIJ):
        gr = ((self.gx - d_au[d_idx]) * XIJ[0] +
              (self.gy - d_av[d_idx]) * XIJ[1]) * s_rho[s_idx]
        d_s00[d_idx] += (s_s00[s_idx] - gr) * WIJ
        d_s11[d_idx] += (s_s11[s_idx] - gr) * WIJ
        d_s22[d_idx] += (s_s22[s_idx] - gr) * WIJ
        d_s01[d_idx] += s_s01[s_idx] * WIJ
        d_wsum[d_idx] += WIJ

    def post_loop(self, d_idx, d_s00, d_s01, d_s11, d_s22, d_wsum):
        if d_wsum[d_idx] > 1e-12:
            w = 1.0 / d_wsum[d_idx]
            d_s00[d_idx] *= w
            d_s01[d_idx] *= w
            d_s11[d_idx] *= w
            d_s22[d_idx] *= w


class WallVelocity(Equation):
    r"""The velocity a wall particle shows the soil (properties ``u, v``).

    A wall that sticks (``slid = 0``: rough walls always, frictional walls
    while the friction holds) shows its prescribed velocity ``(uw, vw)``: no
    slip.  A wall that slides (``slid = 1``: free-slip walls always) shows its
    own normal velocity and the tangential part of the soil velocity
    extrapolated to it, :math:`\tilde v = \sum_f v_f W_{wf}/\sum_f W_{wf}`,
    so the soil can slide along it without shearing.  ``slid`` is set by
    :class:`WallFriction` in the previous step.  The wall itself moves with
    ``(uw, vw)``.

    Theory page (``docs/theory.rst``): eq. (W2).
    """

    def initialize(self, d_idx, d_u, d_v, d_wsumv):
        d_u[d_idx] = 0.0
        d_v[d_idx] = 0.0
        d_wsumv[d_idx] = 0.0

    def loop(self, d_idx, s_idx, d_u, d_v, d_wsumv, s_u, s_v, WIJ):
        d_u[d_idx] += s_u[s_idx] * WIJ
        d_v[d_idx] += s_v[s_idx] * WIJ
        d_wsumv[d_idx] += WIJ

    def post_loop(self, d_idx, d_u, d_v, d_uw, d_vw, d_wsumv, d_slid, d_nx,
                  d_ny):
        if d_slid[d_idx] > 0.5 and d_wsumv[d_idx] > 1e-12:
            nx = d_nx[d_idx]
            ny = d_ny[d_idx]
            ut = d_u[d_idx] / d_wsumv[d_idx]
            vt = d_v[d_idx] / d_wsumv[d_idx]
            vn = ut * nx + vt * ny
            wn = d_uw[d_idx] * nx + d_vw[d_idx] * ny
            d_u[d_idx] = ut + (wn - vn) * nx
            d_v[d_idx] = vt + (wn - vn) * ny
        else:
            d_u[d_idx] = d_uw[d_idx]
            d_v[d_idx] = d_vw[d_idx]


class RoughWallVelocity(Equation):
    r"""The velocity a rough wall shows the soil: its prescribed
    ``(uw, vw)`` (no slip).

    For wall arrays whose every particle is rough (``mu < 0``, declared to
    the scheme as ``rough_walls``) this replaces :class:`WallVelocity`,
    whose soil sum such a wall would throw away, and needs no neighbour
    loop.  A rough wall declared bonded (``bonded_walls``) does not take
    the soil's stress either: its particles' stress follows their own
    velocity gradient (:class:`VelocityGradient` and
    :class:`DruckerPragerStress` with the wall as destination; see
    :class:`WallStressExtrapolation` for why).

    Theory page (``docs/theory.rst``): eq. (W2).
    """

    def post_loop(self, d_idx, d_u, d_v, d_uw, d_vw):
        d_u[d_idx] = d_uw[d_idx]
        d_v[d_idx] = d_vw[d_idx]


def lennard_jones(r=1.0, r0=1.0, D=0.0, mass_factor=1.0):
    """Monaghan's boundary force per unit ``x_iw`` at the distance ``r <
    r0``: ``mass_factor D [(r0/r)^12 - (r0/r)^4] / r^2``
    (:class:`WallContact`).

    Theory page (``docs/theory.rst``): eq. (W4)."""
    q = r0 / r
    q4 = q * q * q * q
    return mass_factor * D * (q4 * q4 * q4 - q4) / (r * r)


class WallContact(Equation):
    r"""No-penetration contact of soil with wall particles: the
    Lennard-Jones boundary force of Monaghan (1994),

    .. math::
        \dot v_i \mathrel{+}= \sum_w \frac{2 m_w}{m_i + m_w}\, D
        \Big[\Big(\frac{r_0}{r}\Big)^{12} - \Big(\frac{r_0}{r}\Big)^4\Big]
        \frac{x_{iw}}{r^2}\quad (r = |x_{iw}| < r_0),

    zero for ``r >= r_0``.  The mass factor makes the pair force
    symmetric, so the wall feels the opposite force (``geosph.analysis.retaining_wall``'s
    wall force includes it); for equal masses it is Monaghan's force.

    The stress boundary (:class:`WallStressExtrapolation` in the momentum
    equation) does not keep soil out of a wall: the kernel gradient
    vanishes as two particles close in, and a soil particle pressed into
    the wall on the yield cone flows into it plastically instead of
    building the stress that would push it back.  This term is the
    kinematic condition the stress boundary lacks.

    ``r0`` is below ``dx``: in a lattice at rest the nearest wall particle
    is ``dx`` away, and settling under self-weight or a wall's push moves
    a soil particle in by its strain (0.995 dx at the least in the
    retaining wall's settling, 0.983 dx in its loading, measured on the
    outputs; the reverse fault's hanging wall pushes soil round its corner
    to 0.69 dx, outside the wall's face, which lies 0.5 dx from its
    particles), so the term does not act in the retaining wall and barely
    in the fault (``scheme.CONTACT_DISTANCE``); a soil 260 times softer
    (E = 0.1 MPa, 15 % self-weight strain) settles into its range.  ``D`` sets the stiffness at ``r0``, ``8 D / r0^2`` per metre
    of approach; the scheme gives it the soil's own lattice stiffness,
    ``c^2 / dx^2`` (:meth:`geosph.core.scheme.GeoScheme.contact_strength`).

    Theory page (``docs/theory.rst``): eq. (W4).
    """

    def __init__(self, dest, sources, r0, D=0.0):
        self.r0 = r0
        self.D = D
        super().__init__(dest, sources)

    def _get_helpers_(self):
        return [lennard_jones]

    def loop(self, d_idx, s_idx, d_m, s_m, d_au, d_av, XIJ, RIJ):
        if RIJ < self.r0 and RIJ > 1e-12 * self.r0:
            f = lennard_jones(RIJ, self.r0, self.D,
                              2.0 * s_m[s_idx] / (d_m[d_idx] + s_m[s_idx]))
            d_au[d_idx] += f * XIJ[0]
            d_av[d_idx] += f * XIJ[1]


class MaterialWallContact(WallContact):
    r""":class:`WallContact` of soil particles each with the strength of
    its own material: ``D = (c r0 / dx)^2 / 8`` from the particle's sound
    speed ``c`` (property ``cs``), the lattice stiffness ``c^2 / dx^2`` of
    its soil at ``r0``
    (:meth:`geosph.core.scheme.GeoScheme.contact_strength`).  The
    destination is the soil.

    Theory page (``docs/theory.rst``): eq. (W4).
    """

    def __init__(self, dest, sources, r0, dx):
        self.dx = dx
        super().__init__(dest, sources, r0)

    def loop(self, d_idx, s_idx, d_m, s_m, d_cs, d_au, d_av, XIJ, RIJ):
        if RIJ < self.r0 and RIJ > 1e-12 * self.r0:
            t = d_cs[d_idx] * self.r0 / self.dx
            f = lennard_jones(RIJ, self.r0, t * t / 8.0,
                              2.0 * s_m[s_idx] / (d_m[d_idx] + s_m[s_idx]))
            d_au[d_idx] += f * XIJ[0]
            d_av[d_idx] += f * XIJ[1]


class WallFriction(Equation):
    r"""Coulomb friction of a wall: stick or slide, and cap the shear.

    Property ``mu`` of the wall: ``mu < 0`` rough (always sticks),
    ``mu = 0`` free slip (always slides, no shear stress), ``mu > 0``
    friction ``tan(delta)``.  With ``n`` the wall normal into the soil and
    ``t`` the tangent, the extrapolated wall stress has normal part
    ``s_nn`` and shear ``s_nt``; the wall slides when
    ``|s_nt| > mu max(-s_nn, 0)`` and its shear stress is then cut to that
    limit, keeping its sign.  Sets ``slid`` for :class:`WallVelocity`.
    Must follow :class:`WallStressExtrapolation` in the same group.

    Theory page (``docs/theory.rst``): eq. (W3).
    """

    def post_loop(self, d_idx, d_mu, d_nx, d_ny, d_s00, d_s01, d_s11,
                  d_slid):
        mu = d_mu[d_idx]
        d_slid[d_idx] = 0.0
        if mu >= 0.0:
            nx = d_nx[d_idx]
            ny = d_ny[d_idx]
            snn = (d_s00[d_idx] * nx * nx + 2.0 * d_s01[d_idx] * nx * ny +
                   d_s11[d_idx] * ny * ny)
            snt = (d_s01[d_idx] * (nx * nx - ny * ny) +
                   (d_s11[d_idx] - d_s00[d_idx]) * nx * ny)
            limit = mu * max(-snn, 0.0)
            if fabs(snt) > limit or mu == 0.0:
                d_slid[d_idx] = 1.0
                cap = limit
                if snt < 0.0:
                    cap = -limit
                dsn = cap - snt
                d_s00[d_idx] -= 2.0 * dsn * nx * ny
                d_s11[d_idx] += 2.0 * dsn * nx * ny
                d_s01[d_idx] += dsn * (nx * nx - ny * ny)
