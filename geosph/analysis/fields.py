"""Quantities of a stress field and figure helpers shared by the scene
analyses: the tilt of the principal axes, reference-angle lines.
"""
import numpy as np

__all__ = ["principal_axis_tilt", "reference_angle_lines"]


def principal_axis_tilt(pa, mask):
    """Inclination [deg, counter-clockwise, within +-45] of the in-plane
    principal stress axis nearest the horizontal, averaged over the
    particles of ``pa`` selected by ``mask`` (``None`` if none is).  Each
    particle's axes are a direction modulo 90 deg, averaged on four times
    the angle.  The Coulomb, Arthur and Roscoe expressions give a band's
    angle from these axes, which tilt where the surface or the loading is
    not level (a heaving wedge, a monocline, near a fault's tip)."""
    if not np.any(mask):
        return None
    sxx, syy, sxy = pa.s00[mask], pa.s11[mask], pa.s01[mask]
    four = 2.0 * np.arctan2(2.0 * sxy, sxx - syy)
    return float(np.degrees(0.25 * np.arctan2(np.mean(np.sin(four)),
                                              np.mean(np.cos(four)))))


def reference_angle_lines(ax, ref, digits=2):
    """Horizontal lines at the Roscoe, Arthur and Coulomb angles of
    ``ref`` (keys ``roscoe_angle``, ``arthur_angle``, ``coulomb_angle``)
    on a matplotlib axis, labelled with ``digits`` decimals."""
    for key, style, name in (("roscoe_angle", ":", "Roscoe"),
                             ("arthur_angle", "-.", "Arthur"),
                             ("coulomb_angle", "--", "Coulomb")):
        ax.axhline(ref[key], color="gray", ls=style,
                   label=r"%s %.*f$^\circ$" % (name, digits, ref[key]))
