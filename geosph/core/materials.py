"""Materials: elastic-perfectly-plastic Drucker-Prager soil.

The constants follow the paper (eqs. 11-15, 38, 44) with the plane-strain
match of Drucker-Prager to Mohr-Coulomb::

    alpha_phi = sqrt(2) tan(phi) / sqrt(9 + 12 tan^2 phi)
    k_c       = 3 sqrt(2) c      / sqrt(9 + 12 tan^2 phi)
    alpha_psi = sqrt(2) tan(psi) / sqrt(9 + 12 tan^2 psi)

so that the yield function is ``F = ||s|| + alpha_phi I1 - k_c`` with
``||s|| = sqrt(2 J2)``, tension positive.  This layer knows nothing of
particles or PySPH.
"""
import math
from dataclasses import dataclass, field

from geosph.core.constants import GRAVITY

__all__ = ["DruckerPrager", "plane_strain_alpha"]


def plane_strain_alpha(angle_deg):
    """``sqrt(2) tan(a) / sqrt(9 + 12 tan^2 a)`` for an angle in degrees."""
    t = math.tan(math.radians(angle_deg))
    return math.sqrt(2.0) * t / math.sqrt(9.0 + 12.0 * t * t)


def _check(name, value, ok, valid):
    try:
        value = float(value)
    except (TypeError, ValueError):
        raise ValueError("%s = %r is not a number; valid: %s" % (name, value, valid))
    if not (math.isfinite(value) and ok(value)):
        raise ValueError("%s = %g is invalid; valid range: %s" % (name, value, valid))
    return value


#: the smallest Young's modulus accepted [Pa]: below it no soil or rock
#: (soft clay is a few MPa), and a value in MPa lands there
E_MIN = 1e5


@dataclass(frozen=True)
class DruckerPrager:
    """Elastic-perfectly-plastic Drucker-Prager material (plane strain).

    Derived (attributes): ``K`` bulk and ``G`` shear modulus, ``M``
    oedometric (constrained) modulus, ``lame`` (Lame's first parameter),
    ``alpha_phi``, ``k_c``, ``alpha_psi``, ``sound_speed`` (eq. 38).

    >>> soil = DruckerPrager(E=26e6, nu=0.3, rho=2000, phi=23.1, psi=10.6, c=0)
    >>> round(soil.K / 1e6, 3), round(soil.G / 1e6, 3)
    (21.667, 10.0)

    Parameters
    ----------
    E : Young's modulus [Pa], >= ``E_MIN`` (0.1 MPa)
    nu : Poisson's ratio, in [0, 0.5)
    rho : density [kg/m^3], > 0
    phi : friction angle [deg], in [0, 90)
    psi : dilation angle [deg], in [0, phi]
    c : cohesion [Pa], >= 0
    """
    E: float
    nu: float
    rho: float
    phi: float = 0.0
    psi: float = 0.0
    c: float = 0.0
    K: float = field(init=False)
    G: float = field(init=False)
    M: float = field(init=False)
    lame: float = field(init=False)
    alpha_phi: float = field(init=False)
    k_c: float = field(init=False)
    alpha_psi: float = field(init=False)
    sound_speed: float = field(init=False)

    def __post_init__(self):
        E = _check("E (Young's modulus)", self.E, lambda v: v > 0, "E > 0 Pa")
        if E < E_MIN:
            # softer than any soil: most likely a modulus given in MPa
            raise ValueError(
                "E (Young's modulus) = %g Pa is below %g Pa (0.1 MPa), "
                "softer than any soil; E is in Pa (e.g. 26 MPa is 2.6e7)"
                % (E, E_MIN))
        nu = _check("nu (Poisson's ratio)", self.nu, lambda v: 0.0 <= v < 0.5,
                    "0 <= nu < 0.5")
        rho = _check("rho (density)", self.rho, lambda v: v > 0, "rho > 0 kg/m^3")
        phi = _check("phi (friction angle)", self.phi, lambda v: 0.0 <= v < 90.0,
                     "0 <= phi < 90 degrees")
        psi = _check("psi (dilation angle)", self.psi,
                     lambda v: 0.0 <= v <= phi,
                     "0 <= psi <= phi = %g degrees" % phi)
        c = _check("c (cohesion)", self.c, lambda v: v >= 0.0, "c >= 0 Pa")
        if phi == 0.0 and c == 0.0:
            raise ValueError("phi = 0 and c = 0 leave the material no strength; "
                             "valid: phi > 0 or c > 0")
        t = math.tan(math.radians(phi))
        s = object.__setattr__
        for k, v in dict(E=E, nu=nu, rho=rho, phi=phi, psi=psi, c=c).items():
            s(self, k, v)
        K = E / (3.0 * (1.0 - 2.0 * nu))
        G = E / (2.0 * (1.0 + nu))
        s(self, "K", K)
        s(self, "G", G)
        s(self, "M", K + 4.0 * G / 3.0)
        s(self, "lame", K - 2.0 * G / 3.0)
        s(self, "alpha_phi", plane_strain_alpha(phi))
        s(self, "k_c", 3.0 * math.sqrt(2.0) * c / math.sqrt(9.0 + 12.0 * t * t))
        s(self, "alpha_psi", plane_strain_alpha(psi))
        s(self, "sound_speed", max(math.sqrt(E / rho), math.sqrt(K / rho)))

    def critical_dt(self, h, cfl=0.1):
        """CFL time step ``cfl * h / c`` (eq. 44)."""
        return cfl * h / self.sound_speed

    def check_dt(self, dt, h, cfl=0.1, override=False):
        """Return ``dt`` if it satisfies eq. 44, else raise ``ValueError``.

        ``override=True`` lets a deliberate larger step through.
        """
        bound = self.critical_dt(h, cfl)
        if not (dt > 0):
            raise ValueError("time step dt = %g must be > 0 (CFL bound %.4g s)"
                             % (dt, bound))
        if dt > bound * (1 + 1e-12) and not override:
            raise ValueError(
                "time step dt = %.4g s exceeds the CFL bound a*h/c = %.4g s "
                "(a = %g, h = %g m, c = %.4g m/s); use dt <= %.4g s, or override "
                "deliberately (geosph run: --allow-large-dt)" % (dt, bound, cfl, h, self.sound_speed, bound))
        return dt

    @property
    def plane_strain_friction(self):
        """Friction angle (degrees) the cone mobilises in plane-strain
        plastic flow: with ``a = alpha_phi / sqrt(2)`` and ``b = alpha_psi
        / sqrt(2)``, ``sin(phi_ps) = 3 a sqrt(1 - 3 b^2) / (1 - 3 a b)``.
        Steady flow with ``d eps_zz = 0`` fixes ``sigma_zz`` where the
        plastic potential's ``zz`` derivative vanishes; the in-plane
        Mohr-Coulomb angle of the yield cone at that ``sigma_zz`` is
        ``phi_ps``.  It equals ``phi`` for associated flow (the match
        above) and lies below it for ``psi < phi`` (Table 1: 22.93 deg,
        22.50 with ``psi = 0``), where ``phi`` stays the largest in-plane
        angle the cone allows at any ``sigma_zz``.  Cohesion moves the
        intercept, not the angle."""
        a = self.alpha_phi / math.sqrt(2.0)
        b = self.alpha_psi / math.sqrt(2.0)
        return math.degrees(math.asin(3.0 * a * math.sqrt(1.0 - 3.0 * b * b)
                                      / (1.0 - 3.0 * a * b)))

    @property
    def k0_elastic(self):
        """Elastic at-rest coefficient ``nu/(1 - nu)``."""
        return self.nu / (1.0 - self.nu)

    def k0_oedometric(self, sigma_v):
        """The lateral ratio ``sigma_h/sigma_v`` this material takes at rest
        under a vertical stress ``sigma_v`` (< 0, compression), loaded
        oedometrically from zero (``sigma_xx = sigma_zz`` by symmetry):
        the elastic ``nu/(1 - nu)`` while that state lies inside the cone,
        else the ratio on the cone, ``(sqrt(2/3) |sigma_v| - alpha_phi
        |sigma_v| - k_c) / ((sqrt(2/3) + 2 alpha_phi) |sigma_v|)`` (0.540
        for Table 1's cohesionless soil, whose elastic 0.429 lies outside).
        Works on arrays."""
        import numpy as np
        sv = np.abs(np.asarray(sigma_v, dtype=float))
        with np.errstate(divide="ignore", invalid="ignore"):
            cone = self._active_cone_ratio(sv)
        return np.where(sv > self.oedometric_yield_stress, cone,
                        self.k0_elastic)

    def _active_cone_ratio(self, sv):
        """``K`` of the state ``(K, 1, K) sigma_v`` on the cone's active
        side, for ``sv = |sigma_v|`` (a number or an array)."""
        r, a = math.sqrt(2.0 / 3.0), self.alpha_phi
        return (r * sv - a * sv - self.k_c) / ((r + 2.0 * a) * sv)

    @property
    def oedometric_yield_stress(self):
        """``|sigma_v|`` at which oedometric loading from zero reaches the
        cone (the elastic state ``sigma_h = nu/(1-nu) sigma_v`` meets
        ``F = 0``); 0 when the elastic state lies outside the cone at any
        depth (no cohesion), ``inf`` when it never reaches it."""
        r, k = math.sqrt(2.0 / 3.0), self.k0_elastic
        slope = r * (1.0 - k) - self.alpha_phi * (1.0 + 2.0 * k)
        if slope <= 0.0:
            return math.inf
        return self.k_c / slope

    @property
    def oedometric_tangent(self):
        """Constrained modulus ``d sigma_v / d eps_v`` of oedometric loading
        on the cone: ``M - (2 G s + 3 K alpha_psi)(2 G s + 3 K alpha_phi) /
        (2 G + 9 K alpha_phi alpha_psi)`` with ``s = -sqrt(2/3)`` the
        vertical component of the unit deviator (the elastic-plastic
        tangent of the non-associated cone; 32.9 MPa for Table 1 against
        M = 35 MPa)."""
        sh = -math.sqrt(2.0 / 3.0)
        a = 2.0 * self.G * sh + 3.0 * self.K * self.alpha_psi
        b = 2.0 * self.G * sh + 3.0 * self.K * self.alpha_phi
        return self.M - a * b / (2.0 * self.G + 9.0 * self.K *
                                 self.alpha_phi * self.alpha_psi)

    def oedometric_settlement(self, height, z, g=GRAVITY):
        """Settlement of the level at depth ``z`` of a column of
        ``height`` under its own weight, loaded oedometrically: the
        vertical strain is ``sigma_v/M`` up to the yield stress and grows
        with the tangent on the cone beyond it, integrated from ``z`` to
        the base (``rho g (H^2 - z^2) / (2 M)`` while all of it is
        elastic)."""
        w, H, M = self.rho * g, height, self.M
        sy = self.oedometric_yield_stress
        d1 = min(H, max(z, sy / w))         # depth where the cone is met
        elastic = w * (d1 ** 2 - z ** 2) / (2.0 * M)
        if d1 >= H:
            return elastic
        Mt = self.oedometric_tangent
        return elastic + (sy / M - sy / Mt) * (H - d1) + \
            w * (H ** 2 - d1 ** 2) / (2.0 * Mt)

    @property
    def k0_jaky(self):
        """Jaky's at-rest coefficient ``1 - sin(phi)``."""
        return 1.0 - math.sin(math.radians(self.phi))

    def lateral_ratio_range(self, sigma_v):
        """The ratios ``K = sigma_h/sigma_v`` (``sigma_xx = sigma_zz``, no
        shear) for which the state under vertical stress ``sigma_v`` (< 0)
        lies on or inside the cone: ``(K_low, K_high)``, the active and the
        passive limit; ``K_high`` is ``inf`` when the cone never closes on
        that side (``sqrt(2/3) <= 2 alpha_phi``).  Cohesion widens the range
        at shallow depth, so the deepest ``sigma_v`` gives the narrowest."""
        sv = abs(float(sigma_v))
        r, a = math.sqrt(2.0 / 3.0), self.alpha_phi
        if sv == 0.0:
            return 0.0, math.inf
        low = max(0.0, self._active_cone_ratio(sv))
        if r - 2.0 * a <= 0.0:
            return low, math.inf
        return low, (r * sv + a * sv + self.k_c) / ((r - 2.0 * a) * sv)

    @property
    def apex_I1(self):
        """First invariant at the apex of the cone, ``k_c/alpha_phi`` (inf if phi = 0)."""
        return self.k_c / self.alpha_phi if self.alpha_phi > 0 else math.inf

    def yield_function(self, sxx, syy, szz, sxy):
        """``F = ||s|| + alpha_phi I1 - k_c`` for a plane-strain stress state."""
        I1 = sxx + syy + szz
        p = I1 / 3.0
        ns = math.sqrt((sxx - p) ** 2 + (syy - p) ** 2 + (szz - p) ** 2
                       + 2.0 * sxy * sxy)
        return ns + self.alpha_phi * I1 - self.k_c

    def as_dict(self):
        """The constants the material was made with (JSON-ready)."""
        return dict(E=self.E, nu=self.nu, rho=self.rho, phi=self.phi,
                    psi=self.psi, c=self.c)
