"""Analysis of the fault-propagation scene (paper section 5), from the
output files of a run.

Geometry (``applications/fault_propagation.py``): the layer spans
``[0, L] x [0, H]``; the blind fault's tip is at ``(x_tip, 0)`` and the
fault dips at ``theta`` towards ``+x`` (hanging wall on the right).  The
straight upward projection of the fault reaches the surface a distance
``p = H / tan(theta)`` to the left of the fault axis ``x = x_tip``.

Band (the scene's manual page, ``docs/fault_propagation.rst``)
    The band is read from the plastic strain gained over the last
    ``WINDOW_SLIP`` x H of slip (the zone deforming plastically now; the
    accumulated strain keeps bands that have stopped, and the shallow
    zone that yields diffusely at low confinement early in the loading):
    particles whose increment exceeds ``BAND_FRACTION`` of the 99th
    percentile of the increment field, farther than 3 dx from the side
    walls.  Only band particles joined to
    the fault tip (through neighbours closer than 1.5 dx) count.  The tip
    is the corner of the block that protrudes into the layer: the foot
    wall corner ``(x_tip, 0)`` in extension, the hanging wall corner
    ``(x_tip - d cos(theta), d sin(theta))`` in contraction.
Band origin
    At the critical slip, the particle of largest accumulated plastic
    strain in the lower half of the layer; its distance to the tip is
    reported (small when the band grew from the tip).
``d_cr``
    The first output slip at which the band joined to the tip contains a
    particle of the top row (the row that started at the surface).
    Its resolution is the output spacing, recorded in the summary.
    Before it, ``band_climb_over_H`` (per output) says how far that band
    has climbed: the starting height of its highest particle over the top
    row's (1 at the surface).
    ``d_cr_contour`` gives, per level of ``CONTOUR_LEVELS``, the first
    output slip at which the particles whose accumulated plastic strain
    is at least that level join the tip to the top row: the band reaching
    the surface in a contour plot of ``eps_acc_p``.  The 30-degree reverse
    fault at dx 1 m reaches d_cr at 1.9-2.0 m, its 0.001 contour at
    1.6-1.7 m, 0.01 at 2.1 m, 0.05 at 3.0-3.5 m: no level gives the
    paper's 1.0 m, so that is not a matter of reading such a figure.
Surface angle ``Theta`` and rupture position ``s``
    In each horizontal slice (height dx) between 5 % and 35 % of H below
    the surface, the centre of the synthetic band is the increment-weighted
    mean x of the leftmost run of band particles (runs are split by gaps
    wider than 2 dx; the antithetic band of extension lies to the right).
    A straight line through these centres gives ``Theta`` (degrees from
    the horizontal, measured on the foot-wall side; 90 is vertical) and,
    extended to the surface, the rupture point ``x_s``; ``s = x_tip - x_s``
    and ``s / p``.  The ``*_final`` metrics are those of the latest output
    that has a band at the surface (``band_final_slip``).  The expressions
    of Coulomb, Arthur and Roscoe give the angle from the principal stress
    axes, which tilt over a fold and near the fault's tip: each output
    also records
    the inclination of the axis nearest the horizontal in the band
    (``principal_tilt_deg``) and the band's angle from it
    (``theta_to_principal_deg``).  ``theta_accumulated_deg`` and
    ``x_surface_accumulated`` are the same angle and outcrop of the band
    read from the accumulated plastic strain instead of its increment (as
    a figure of ``eps_acc_p`` shows it; one contour, at a level that
    rises with the strain): in contraction the two readings differ by
    several degrees (docs/validation.rst).
Surface profile
    The top row of particles is followed (Lagrangian): ``dy / H`` against
    ``x / H`` at every output slip.
"""
from geosph.analysis.fault.band import (BAND_FRACTION, band_increment,
                                        joined_to_tip, marker_continuity,
                                        surface_band, tip_position)
from geosph.analysis.fault.report import headline, report
from geosph.analysis.fault.metrics import (analyse, load_series,
                                           read_params, references,
                                           surface_profile)

__all__ = ["load_series", "read_params", "references", "tip_position",
           "band_increment", "joined_to_tip", "surface_band",
           "surface_profile", "marker_continuity", "analyse",
           "BAND_FRACTION", "headline", "report"]
