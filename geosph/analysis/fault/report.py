"""What a fault run prints of its summary: the headline (critical slip and
the band's surface angle) and the lines of a re-analysis."""

__all__ = ["headline", "report"]


def headline(summary):
    """The run's result in one line: the critical slip and the band's
    final surface angle."""
    m = summary["metrics"]
    last = summary["per_output"][-1]["slip"] if summary["per_output"] \
        else 0.0
    if m["d_cr"] is None:
        return ("the band has not reached the surface by %.2f m of slip "
                "(d_cr > %.2f m)" % (last, last))
    angle = m["theta_final_deg"]
    return ("critical slip d_cr = %.2f m (d_cr/H = %.4f); surface band "
            "angle %s at %.2f m" % (
                m["d_cr"], m["d_cr_over_H"],
                "%.1f deg" % angle if angle is not None else "-",
                m["band_final_slip"] or last))


def report(summary):
    """The lines ``geosph analyse fault_propagation DIR`` prints after the
    headline: the slip at which each contour of the accumulated plastic
    strain joins the tip to the surface."""
    m = summary["metrics"]
    return ["contours of the accumulated plastic strain join the tip to the "
            "surface (level: slip) %s" % ", ".join(
                "%s: %s" % (k, "%.2f m" % v if v is not None else "never")
                for k, v in m["d_cr_contour"].items())]
