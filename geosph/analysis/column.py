"""The geostatic column's checks and figure, from an output file: vertical
stress against the overburden, the lateral ratio against ``nu/(1-nu)``,
settlement against the oedometric value.
"""
import numpy as np

from geosph.core.constants import GRAVITY
from geosph.io.fields import load_arrays

__all__ = ["geostatic_checks", "layered_checks", "plot_geostatic",
           "GEOSTATIC_MARGIN"]


#: rows (of dx) between the free surface or the base and the particles the
#: oedometer check reads: the kernel support 2 h = 3 dx
GEOSTATIC_MARGIN = 3


def geostatic_checks(fname, height, dx, material, g=GRAVITY,
                     margin=GEOSTATIC_MARGIN):
    """Compare a settled column with the oedometric solution.

    *Interior* particles lie at least ``margin`` spacings (the kernel
    support, ``2 h = 3 dx``) below the free surface and above the base,
    where the SPH sums are complete.  Depth is measured from the initial
    surface with the particle's initial (reference) position, so that
    ``rho g depth`` is exactly the weight of the soil above it.

    Returns a dict with the measured and reference values and the
    ``relative_errors``:

    * ``vertical_stress``: max over interior particles of
      ``|sigma_yy + rho g d| / (rho g d)``;
    * ``lateral_ratio``: ``|K - K_ref| / K_ref`` with ``K`` the mean of
      ``sigma_xx/sigma_yy`` over interior particles and ``K_ref`` the mean
      of the material's own at-rest ratio at their depths
      (:meth:`~geosph.core.materials.DruckerPrager.k0_oedometric`: the elastic
      ``nu/(1-nu)``, or the ratio on the yield cone where the elastic
      state would lie outside it -- a cohesionless Table 1 column yields
      under its own weight and rests at 0.540, not 0.429);
    * ``settlement``: ``|w - w_ref| / w_ref`` with ``w`` the mean
      settlement of the top row and ``w_ref`` the oedometric settlement at
      that row's depth ``z`` (``= dx/2``):
      ``rho g (H^2 - z^2) / (2 M)`` while the column stays elastic, with
      the cone's oedometric tangent below the depth where it yields
      (:meth:`~geosph.core.materials.DruckerPrager.oedometric_settlement`).
    """
    soil = load_arrays(fname)["soil"]
    rho = material.rho
    depth = height - soil.y0
    interior = (depth > margin * dx) & (depth < height - margin * dx)
    sv_ref = -rho * g * depth
    sv_err = np.abs(soil.s11[interior] - sv_ref[interior]) / \
        np.abs(sv_ref[interior])
    ratio = soil.s00[interior] / soil.s11[interior]
    ratio_z = soil.s22[interior] / soil.s11[interior]
    k_ref = material.k0_oedometric(sv_ref[interior])
    k0 = float(np.mean(k_ref))
    top = depth < dx
    z = float(np.mean(depth[top]))
    w = -float(np.mean(soil.uy[top]))
    w_ref = material.oedometric_settlement(height, z, g)
    w_surface = material.oedometric_settlement(height, 0.0, g)
    return dict(
        interior_particles=int(np.count_nonzero(interior)),
        vertical_stress=dict(max_relative_error=float(sv_err.max()),
                             mean_relative_error=float(sv_err.mean()),
                             base_value=float(np.mean(
                                 soil.s11[depth > height - dx])),
                             base_reference=float(-rho * g * (height -
                                                              dx / 2))),
        lateral_ratio=dict(measured=float(ratio.mean()),
                           std=float(ratio.std()),
                           szz_over_syy=float(ratio_z.mean()),
                           reference=k0,
                           reference_kind="elastic" if np.allclose(
                               k_ref, material.k0_elastic) else
                           "yield cone"),
        settlement=dict(measured=w, reference=w_ref,
                        reference_surface=w_surface, row_depth=z),
        relative_errors=dict(
            vertical_stress=float(sv_err.max()),
            lateral_ratio=float(abs(ratio.mean() - k0) / k0),
            settlement=float(abs(w - w_ref) / w_ref)),
    )


def plot_geostatic(fname, checks, png, height, material, g=GRAVITY):
    """Stress and settlement profiles of a settled column against the
    oedometric solution."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    soil = load_arrays(fname)["soil"]
    rho = material.rho
    depth = height - soil.y0
    d = np.linspace(0, height, 100)
    fig, ax = plt.subplots(1, 2, figsize=(9, 4.5))
    ax[0].plot(-soil.s11 / 1e3, depth, ".", ms=2, label=r"$-\sigma_{yy}$ SPH")
    ax[0].plot(-soil.s00 / 1e3, depth, ".", ms=2, label=r"$-\sigma_{xx}$ SPH")
    ax[0].plot(rho * g * d / 1e3, d, "k-", lw=1, label=r"$\rho g d$")
    k0 = material.k0_oedometric(-rho * g * np.maximum(d, 1e-9))
    ax[0].plot(k0 * rho * g * d / 1e3, d, "k--", lw=1,
               label=r"$K_0 \rho g d$, $K_0$ at rest (%s)"
               % checks["lateral_ratio"].get("reference_kind", "elastic"))
    ax[0].invert_yaxis()
    ax[0].set_xlabel("stress [kPa] (compression positive)")
    ax[0].set_ylabel("depth [m]")
    ax[0].legend(fontsize=8)
    e = checks["relative_errors"]
    ax[0].set_title("vertical err %.2g%%, K0 err %.2g%%"
                    % (100 * e["vertical_stress"], 100 * e["lateral_ratio"]),
                    fontsize=9)
    y = np.linspace(0, height, 100)
    ax[1].plot(-soil.uy * 1e3, soil.y0, ".", ms=2, label="SPH")
    ax[1].plot([1e3 * material.oedometric_settlement(height, height - v, g)
                for v in y], y, "k-", lw=1,
               label="oedometer (%s)" % checks["lateral_ratio"].get(
                   "reference_kind", "elastic"))
    ax[1].set_xlabel("settlement [mm]")
    ax[1].set_ylabel("height above base [m]")
    ax[1].legend(fontsize=8)
    ax[1].set_title("surface settlement err %.2g%%" % (100 * e["settlement"]),
                    fontsize=9)
    fig.tight_layout()
    fig.savefig(png, dpi=120)
    plt.close(fig)
    return png


def layered_checks(fname, layers, height, dx, margin=GEOSTATIC_MARGIN):
    """The oedometer checks of a settled layered column, per layer."""
    soil = load_arrays(fname)["soil"]
    depth = height - soil.y0
    index = soil.material
    sv_ref = layers.vertical_stress(depth)
    tops = layers.tops()
    bottoms = np.concatenate((layers.interfaces, [height]))
    out = []
    for i, layer in enumerate(layers):
        inside = ((index == i) & (depth > tops[i] + margin * dx) &
                  (depth < bottoms[i] - margin * dx))
        sv = soil.s11[inside]
        k_ref = layer.material.k0_elastic
        k = float(np.mean(soil.s00[inside] / sv))
        out.append(dict(
            name=layer.name, particles=int(np.count_nonzero(index == i)),
            interior=int(np.count_nonzero(inside)),
            vertical_stress=float(np.max(np.abs(sv - sv_ref[inside]) /
                                         np.abs(sv_ref[inside]))),
            lateral_ratio=k, lateral_ratio_ref=k_ref,
            lateral_ratio_error=abs(k - k_ref) / k_ref))
    top = depth < dx
    z = float(np.mean(depth[top]))
    w = -float(np.mean(soil.uy[top]))
    try:
        w_ref = layers.oedometric_settlement(height, z)
    except ValueError:          # a layer yields: no layered reference
        return dict(layers=out, settlement=w)
    return dict(layers=out, settlement=w, settlement_ref=w_ref,
                settlement_error=abs(w - w_ref) / w_ref)
