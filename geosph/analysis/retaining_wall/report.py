"""What a retaining-wall run prints of its summary: the headline (band
angle and final wall force) and the lines of a re-analysis."""
from geosph.analysis.retaining_wall.forces import deformed_bound_name

__all__ = ["headline", "report"]


def headline(summary):
    """The run's result in one line: the band's surface angle and the
    final wall force."""
    m, ref = summary["metrics"], summary["references"]
    angle = m["band_angle_surface_deg"]
    return ("band angle at the surface: %s (Arthur %.2f deg); P_n final "
            "%.4g N/m at %.3f m" % (
                "%.1f deg" % angle if angle is not None else
                "no band yet (its centres chain over %.0f %% of the height)"
                % (100 * m["band_traced_fraction_final"]),
                ref["arthur_angle"], m["Pn_final"],
                m["final_wall_displacement"]))


def report(summary):
    """The lines ``geosph analyse retaining_wall DIR`` prints after the
    headline: when the band was traced, how it turned, the retained
    height's K_n and the bounds on the deformed backfill."""
    m = summary["metrics"]
    ref = summary["references"]
    lines = []
    add = lines.append
    full = m["fully_traced_displacement"]
    add("band deforming from the toe to the surface from %s; contours "
          "of the accumulated plastic strain carry it to near the surface "
          "(level: from) %s" % (
              "%.3f m" % full if full is not None else "- (never)",
              ", ".join("%s: %s" % (k, "%.3f m" % v if v is not None
                                    else "never")
                        for k, v in m["strain_traced_displacement"].items())))
    turning = [(b["wall_displacement"], b["band_angle_deg"])
               for b in summary["band_history"]
               if b.get("band_angle_deg") is not None]
    if turning:
        add("band deforming now, angle at the surface: %.1f deg at %.3f m"
              " to %.1f deg at %.3f m (band_angle.png)"
              % (turning[0][1], turning[0][0], turning[-1][1],
                 turning[-1][0]))
    if m.get("deforming_band_to_principal_final_deg") is not None:
        add("  at %.3f m %.1f deg from the principal stress axis nearest "
              "the horizontal (Roscoe %.2f, Arthur %.2f, Coulomb %.2f)"
              % (m["deforming_band_final_displacement"],
                 m["deforming_band_to_principal_final_deg"],
                 ref["roscoe_angle"], ref["arthur_angle"],
                 ref["coulomb_angle"]))
    if "kinematic_Kn_mobilised_delta" in ref:
        add("K_n on the retained height %.3f m: %.4f (curved mechanism at "
              "the mobilised delta %.1f deg: %.4f)" % (
                  m["retained_height_final"], m["Kn_retained_final"],
                  ref["kinematic_delta_deg"],
                  ref["kinematic_Kn_mobilised_delta"]))
    if "kinematic_Kn_flow_friction" in ref:
        add("  (%.4f at the cone's plane-strain flow friction %.2f deg)"
              % (ref["kinematic_Kn_flow_friction"],
                 ref["plane_strain_friction_deg"]))
    kind = deformed_bound_name(summary["parameters"]["mode"])
    for b in summary.get("deformed_bound", []):
        add("at %.3f m: P_n %.4g N/m, %s (%.3f m at the wall, "
              "delta %.1f deg) %.4g N/m, ratio %.3f"
              % (b["wall_displacement"], b["Pn"], kind, b["wall_height"],
                 b["delta_deg"], b["bound_Pn"], b["Pn"] / b["bound_Pn"]))
    return lines
