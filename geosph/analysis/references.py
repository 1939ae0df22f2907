"""Closed-form references of earth pressure and shear-band angles.

Rankine's coefficients and the three classical inclinations of a shear
band (Coulomb, Roscoe, Arthur), in degrees from the horizontal for a
level surface with vertical and horizontal principal stresses; ``active``
is the extending case (major principal stress vertical).  The kinematic (upper/lower bound) mechanisms live in
:mod:`geosph.analysis.earth_pressure`.
"""
import math

__all__ = ["rankine_ka", "rankine_kp", "coulomb_angle", "roscoe_angle",
           "arthur_angle", "band_angles", "surface_material", "run_layers",
           "layer_materials"]

#: the constants of a layer as :func:`run_layers` gives them
CONSTANTS = ("E", "nu", "rho", "phi", "psi", "c")


def layer_materials(layers):
    """The :class:`~geosph.core.materials.DruckerPrager` of each layer of
    :func:`run_layers`, top first."""
    from geosph.core.materials import DruckerPrager
    return [DruckerPrager(**{k: l[k] for k in CONSTANTS}) for l in layers]


def run_layers(params):
    """The layers a run's ``params.json`` records, top first, as dicts
    with ``name``, ``thickness`` and the constants ``E, nu, rho, phi, psi,
    c`` (a run of one material: one layer, ``name`` None)."""
    if params.get("layers"):
        return [dict(name=l["name"], thickness=l["thickness"], E=l["E"],
                     nu=l["nu"], rho=l["rho"], phi=l["phi"], psi=l["psi"],
                     c=l["cohesion"]) for l in params["layers"]]
    return [dict(params["material"], name=None, thickness=None)]


def surface_material(params):
    """The constants (``E, nu, rho, phi, psi, c``) a run's surface band is
    compared with: its one material, or its top layer's, through which a
    band reaches the surface."""
    top = run_layers(params)[0]
    return {k: top[k] for k in CONSTANTS}


def rankine_ka(phi_deg):
    """Rankine active earth-pressure coefficient ``(1 - sin phi)/(1 + sin phi)``."""
    s = math.sin(math.radians(phi_deg))
    return (1.0 - s) / (1.0 + s)


def rankine_kp(phi_deg):
    """Rankine passive earth-pressure coefficient ``(1 + sin phi)/(1 - sin phi)``."""
    return 1.0 / rankine_ka(phi_deg)


def coulomb_angle(phi_deg, active=True):
    """Coulomb band angle from the horizontal, ``45 +/- phi/2`` degrees."""
    return 45.0 + (0.5 if active else -0.5) * phi_deg


def roscoe_angle(psi_deg, active=True):
    """Roscoe band angle from the horizontal, ``45 +/- psi/2`` degrees."""
    return 45.0 + (0.5 if active else -0.5) * psi_deg


def arthur_angle(phi_deg, psi_deg, active=True):
    """Arthur band angle from the horizontal, ``45 +/- (phi + psi)/4`` degrees."""
    return 45.0 + (0.25 if active else -0.25) * (phi_deg + psi_deg)


def band_angles(phi_deg, psi_deg, active=True):
    """The three references of a band's inclination [deg from the
    horizontal]: ``{"coulomb_angle", "roscoe_angle", "arthur_angle"}``."""
    return dict(coulomb_angle=coulomb_angle(phi_deg, active),
                roscoe_angle=roscoe_angle(psi_deg, active),
                arthur_angle=arthur_angle(phi_deg, psi_deg, active))
