"""Analysis of the retaining-wall scene (paper section 4): wall forces,
shear band, limit-equilibrium references and figures, all from output files.

Wall force
    The force the soil exerts on each wall particle is the reaction of the
    soil-wall pair terms of the momentum equation (symmetric SPH: each pair
    force is equal and opposite), evaluated with PySPH from the output
    state: ``F_w = m_w sum_f m_f [(sigma_w + sigma_f)/(rho_w rho_f) +
    Pi_wf] grad_w W_wf`` plus the contact force (the same
    :class:`MomentumEquation`, :class:`MonaghanArtificialViscosity` and
    :class:`WallContact` the run uses, with the wall as destination and no
    gravity; the contact acts only on soil nearer a wall particle than
    0.6 dx, which the retaining wall's soil never comes).  Summed over the mobile wall it gives, per
    metre of wall (plane strain), ``P_n`` (horizontal, positive when the
    soil pushes the wall away from the backfill) and ``P_v`` (vertical,
    positive downwards: the soil dragging the wall down).

Retained height
    Behind a wall moving away the backfill subsides at the wall (13 cm at
    0.16 m of movement at dx = 0.1), so ``P_n`` keeps falling at the limit
    state: ``wall_force.csv`` records the height of soil against the wall
    (:func:`retained_height`) and the summary the normal coefficient on it,
    ``Kn_retained_final = P_n / (gamma H_r^2 / 2)``, with the wall friction
    the force mobilises (``atan(P_v / P_n)``) and, for the active wall, the
    kinematic bound at that friction (``kinematic_Kn_mobilised_delta``).

Deformed backfill
    Pushed in, the wedge heaves (0.5-0.9 m by 0.8 m at dx = 0.1) and
    ``P_n`` rises past the limit-analysis values of the level backfill;
    pulled away, the backfill subsides at the wall.
    :func:`deformed_bound` prices the curved mechanism on the deformed
    state of an output: the kinematic bound
    (:func:`geosph.analysis.earth_pressure.passive_upper_bound_on`, ``..
    active_lower_bound_on``) with the top corner where the surface meets
    the wall, the surface of the particles' columns, and the blocks'
    weights summed from the particles (dilated soil is lighter than
    ``gamma`` times its area), at the wall friction the force mobilises.
    The summary lists it at quarters of the movement (``deformed_bound``).

Shear band (the scene's manual page, ``docs/retaining_wall.rst``)
    Band particles: ``eps_acc_p`` above half the 99th percentile of the
    field, away from the walls (3 dx).  In each horizontal slice (height dx)
    the band centre is the strain-weighted mean x of band particles within
    1.5 h of the slice's strain maximum.  The surface angle is the slope
    of a straight line x(y) fitted to the centres between 10 % and 50 % of
    H below the surface (x is the measured coordinate of each centre), in
    degrees from the horizontal; none is reported unless the field
    concentrates and the centres chain over half the slices
    (``FINAL_TRACED``; ``band_traced_fraction_final``).  Onset and tracing
    are read from the plastic strain gained between two outputs (where the
    soil is yielding now): localisation onset is the first output whose
    increment peaks above five times its mean; the band is fully traced at
    the first output whose increment has a chain of band centres, each
    within 2 h of the one below (:func:`band_chain`), in 90 % of the
    slices from 10 % to 90 % of H.
Contour trace
    A figure of the accumulated plastic strain shows the band later: the
    band deforms along its whole length from the first millimetres, but
    its strain builds up with the slip, fastest at the toe, so a contour
    at a fixed level grows from the toe towards the surface.
    :func:`strain_traced` traces the band on the particles above a level
    (the same chain, the same 90 %), and ``strain_traced_displacement``
    records, per level of ``STRAIN_LEVELS``, the first output at which it
    runs that far (to about 0.82-0.9 H).  Pulled away (Table 1, dx 0.1,
    0.01 m/s) the 0.05, 0.08 and 0.1 contours do so at 0.045, 0.075 and
    0.10 m (the paper's band is fully traced at 0.08 m); pushed in, at
    0.10, 0.15 and 0.20 m, and 0.5 at 0.525 m (the paper: 0.65 m): no
    one level gives both of the paper's displacements
    (``benchmarks/band_contour_trace.py``).
Deforming band
    At every output where the increment is traced so, as it was at the
    output before, the same surface fit on the chain's centres gives
    the angle of the band deforming now
    (``band_history``, ``band_angle.png``; the last in the metrics).
    The accumulated strain keeps the bands of earlier stages, so its angle
    mixes them: pushed in (Table 1, dx 0.1, 0.01 m/s), the deforming band
    turns from 37-38 deg at 0.05-0.1 m through Arthur's 36.6 (at about
    0.16 m) and Coulomb's 33.5 (0.28 m) to 28.6 deg at 0.8 m, where the
    accumulated field gives 31.8; pulled away (to 0.16 m) it stays at
    51.2-52.8 deg.  The expressions of Coulomb, Arthur and Roscoe give
    the band's angle from the principal stress axes, which tilt in a
    heaving wedge: :func:`principal_tilt` measures the axis nearest the
    horizontal in the band (``principal_tilt_deg``).  Measured from it the
    passive band stays at 39.0-40.7 deg while that axis tilts from -1.1 to
    -11.4 deg, the active one at 50.0-52.0 deg: Roscoe's 39.7 and 50.3
    (the medians at dx 0.15-0.25 passive and 0.05-0.2 active lie within
    1 deg of them; single outputs scatter more at the coarser
    settings).  Coaxial plastic flow puts a band along its
    zero-extension direction at that angle: a check of the flow rule.
"""
from geosph.analysis.retaining_wall.band import (STRAIN_LEVELS, band_angle,
                                                 band_centres, band_chain,
                                                 strain_traced,
                                                 surface_angle,
                                                 traced_fraction)
from geosph.analysis.retaining_wall.forces import (G, MOBILE, WallForce,
                                                   backfill_surface,
                                                   deformed_bound,
                                                   deformed_bound_name,
                                                   mobilised_delta,
                                                   retained_height)
from geosph.analysis.retaining_wall.limits import (at_rest_force,
                                                   limit_values,
                                                   reference_delta)
from geosph.analysis.retaining_wall.report import headline, report
from geosph.analysis.retaining_wall.summary import analyse, output_files

__all__ = ["MOBILE", "G", "WallForce", "band_centres", "band_angle",
           "band_chain", "traced_fraction", "surface_angle",
           "strain_traced", "STRAIN_LEVELS", "limit_values",
           "reference_delta", "at_rest_force", "retained_height",
           "mobilised_delta", "backfill_surface", "deformed_bound",
           "deformed_bound_name", "analyse", "output_files", "headline",
           "report"]
