"""Limit-equilibrium and at-rest references of the retaining wall: the
Rankine and Coulomb forces, the at-rest force of the material, the
curved active mechanism and the band angles.
"""
import math


from geosph.analysis.earth_pressure import (active_lower_bound, coulomb_k,
                                            passive_lower_bound, passive_upper_bound)
from geosph.analysis.references import (band_angles, layer_materials,
                                        rankine_ka, rankine_kp)
from geosph.analysis.retaining_wall.forces import G




# -- references --------------------------------------------------------------
def at_rest_force(material, height, n=400):
    """``P_n`` per metre of wall of the material's own at-rest state
    (``k0_oedometric`` at each depth, the default K0 start): the integral
    of ``K(z) rho g z`` over the height (``K rho g H^2 / 2`` where ``K``
    does not vary, as without cohesion); midpoint rule, ``n`` slices."""
    import numpy as np
    z = (np.arange(n) + 0.5) * height / n
    sv = material.rho * G * z
    return float(np.sum(material.k0_oedometric(-sv) * sv) * height / n)


def curved_active_kn(phi, delta):
    """The curved active mechanism's ``K_n`` (geosph.analysis.earth_pressure), as
    the scene's references use it: four blocks on the wall's rigid base
    (16 raise it by 0.02 % for Table 1)."""
    return active_lower_bound(phi, delta, n=4, depth_limit=0.0)


def limit_values(material, height, mode, delta):
    """Limit-equilibrium forces per metre of wall and the band angles."""
    active = mode == "active"
    gam = material.rho * G
    half = 0.5 * gam * height ** 2
    phi, psi = material.phi, material.psi
    k_r = rankine_ka(phi) if active else rankine_kp(phi)
    k_c = coulomb_k(phi, delta, active)
    out = dict(
        delta_deg=delta, half_gamma_H2=half,
        rankine_K=k_r, rankine_Pn=k_r * half,
        coulomb_K=k_c, coulomb_Pn=k_c * half * math.cos(math.radians(delta)),
        coulomb_Pv=k_c * half * math.sin(math.radians(delta)),
        at_rest_jaky_Pn=material.k0_jaky * half,
        at_rest_elastic_Pn=material.k0_elastic * half,
        at_rest_material_Pn=at_rest_force(material, height),
        **band_angles(phi, psi, active))
    tan_d = math.tan(math.radians(delta))
    if active and material.c == 0.0 and 0.0 <= delta <= phi:
        # the curved active mechanism (geosph.analysis.earth_pressure): a kinematic
        # lower bound of the associated soil's active force, at or above
        # Coulomb's plane; Rankine's field, admissible at a rough wall, is
        # a static upper bound
        k = curved_active_kn(phi, delta)
        out.update(kinematic_Kn=k, kinematic_Pn=k * half,
                   kinematic_Pv=k * half * tan_d)
    if (not active and material.c == 0.0 and 0.0 <= delta <= phi
            and phi + delta < 90.0):
        # the passive force of the curved failure surface, bracketed by
        # limit analysis (geosph.analysis.earth_pressure); the wall stands on a
        # rigid base, so the mechanism stays above it.  Four blocks: 16
        # lower the upper bound by 0.13 % for Table 1 and take about 20
        # times as long
        for name, k in (("lower", passive_lower_bound(phi, delta)),
                        ("upper", passive_upper_bound(phi, delta, n=4,
                                                      depth_limit=0.0))):
            out["%s_bound_Kn" % name] = k
            out["%s_bound_Pn" % name] = k * half
            out["%s_bound_Pv" % name] = k * half * tan_d
    return out


def layered_limit_values(layers, height, mode, delta, n=400):
    """The references of a layered backfill (``layers``: dicts of
    :func:`geosph.analysis.references.run_layers`, top first): the band
    angles of the top layer, through which a band reaches the surface;
    Rankine's force and the at-rest forces integrated down the wall, each
    layer's coefficient on the vertical stress of all the layers above
    (Rankine with each layer's cohesion: ``K sigma_v -+ 2 c sqrt(K)``,
    the active pressure not below zero).  Coulomb's wedge and the
    kinematic bounds are of one soil and are left out.  Midpoint rule,
    ``n`` slices."""
    import numpy as np
    active = mode == "active"
    mats = layer_materials(layers)
    bases = np.cumsum([l["thickness"] or np.inf for l in layers[:-1]])
    dz = height / n
    z = (np.arange(n) + 0.5) * dz
    index = np.searchsorted(bases, z, side="right")
    rho = np.array([m.rho for m in mats])[index]
    sv = np.cumsum(rho * G * dz) - 0.5 * rho * G * dz   # at the midpoints
    rankine = jaky = elastic = own = 0.0
    for i, m in enumerate(mats):
        here = index == i
        k = rankine_ka(m.phi) if active else rankine_kp(m.phi)
        c_term = 2.0 * m.c * math.sqrt(k)
        sh = k * sv[here] - c_term if active else k * sv[here] + c_term
        rankine += float(np.sum(np.maximum(sh, 0.0)) * dz)
        jaky += float(np.sum(m.k0_jaky * sv[here]) * dz)
        elastic += float(np.sum(m.k0_elastic * sv[here]) * dz)
        own += float(np.sum(m.k0_oedometric(-sv[here]) * sv[here]) * dz)
    top = mats[0]
    # half the base's vertical stress times H: gamma H^2 / 2 of one soil
    half = 0.5 * float(np.sum(rho * G * dz)) * height
    return dict(delta_deg=delta, half_gamma_H2=half, rankine_Pn=rankine,
                at_rest_jaky_Pn=jaky, at_rest_elastic_Pn=elastic,
                at_rest_material_Pn=own, band_angles_of_layer=layers[0][
                    "name"], **band_angles(top.phi, top.psi, active))


def reference_delta(material, wall_friction):
    """Wall friction angle for the limit-equilibrium lines: the paper
    compares its rough wall with ``delta = 0.79 phi``."""
    if wall_friction in ("rough", None):
        return 0.79 * material.phi
    if wall_friction in ("free", "free-slip", "smooth"):
        return 0.0
    return float(wall_friction)
