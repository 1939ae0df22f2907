"""``analyse``: one pass over a run's output files giving the wall force
series, the band's progress, the summary and the figures.
"""
import csv
import json
import os

import numpy as np
from pysph.solver.utils import get_files, load

from geosph.core.materials import DruckerPrager
from geosph.io.files import one_per_step, output_count
from geosph.analysis.retaining_wall.band import (STRAIN_LEVELS, TRACED,
                                                 _chain_share, _ordered,
                                                 band_angle, band_centres,
                                                 band_chain, localised,
                                                 principal_tilt,
                                                 strain_traced, surface_angle)
from geosph.analysis.retaining_wall.forces import (WallForce, deformed_bound,
                                                   force_row, mobilised_delta,
                                                   retained_height)
from geosph.analysis.references import (layer_materials, run_layers,
                                        surface_material)
from geosph.analysis.retaining_wall.limits import (curved_active_kn,
                                                   layered_limit_values,
                                                   limit_values,
                                                   reference_delta)
from geosph.analysis.retaining_wall.plots import (plot_band, plot_band_angle,
                                                  plot_fields, plot_forces)




def output_files(directory, fname="retaining_wall"):
    return one_per_step(get_files(directory, fname))


# -- the whole analysis ---------------------------------------------------------
def analyse(directory, params=None, figures=True, levels=STRAIN_LEVELS):
    """Recompute ``wall_force.csv``, the metrics and the figures of a run
    from its output files; returns the summary dict (also written by the
    scene).  ``levels``: the contour levels of ``eps_acc_p`` for
    ``strain_traced_displacement``."""
    if params is None:
        with open(os.path.join(directory, "params.json")) as f:
            params = json.load(f)
    # one material, or the layers: the band is compared with the top
    # layer's references (where it reaches the surface)
    layers = run_layers(params)
    mat = DruckerPrager(**surface_material(params))
    mode, V = params["mode"], params["wall_velocity"]
    H, L, dx = params["height"], params["length"], params["dx"]
    h = params["hdx"] * dx
    files = output_files(directory)
    if not files:
        raise ValueError("no retaining_wall output files in %s" % directory)
    # one pass over the files, each read once (reading is most of the
    # analysis): the wall force, then the band's progress
    force = WallForce.of_run(params, _stiffest(layers))
    sign = -1.0 if mode == "active" else 1.0
    rows = []
    onset = full = None
    history = []
    prev = None
    heights = []
    # the bound of the deformed backfill at quarters of the movement, each
    # search starting from the mechanism of the one before
    bound_at = (list(np.arange(1, 5) / 4.0 * params["wall_displacement"])
                if mat.c == 0.0 and len(layers) == 1 else [])
    deformed = []
    mechanism = None
    # the band's progress skips a file written a few steps before the next
    # (the last scheduled output lands just short of the end, where the
    # final state is written): an increment over a few steps says little
    close = _just_before_next(files)
    was_traced = False
    # the first displacement at which a contour of the accumulated strain
    # at each level shows the band from the toe to near the surface
    level_at = {"%g" % lev: None for lev in levels}
    for f, skip in zip(files, close):
        data = load(f)
        r = force_row(force, data, V)
        rows.append(r)
        soil = data["arrays"]["soil"]
        heights.append(retained_height(soil, sign * r[1], dx))
        pending = [lev for lev in levels if level_at["%g" % lev] is None]
        if pending:
            for lev, ok in zip(pending, strain_traced(
                    soil, sign * r[1], L, H, dx, h, pending)):
                if ok:
                    level_at["%g" % lev] = r[1]
        # (outputs land on their displacement to about 1e-4 of it)
        due = False
        while bound_at and r[1] >= bound_at[0] * (1.0 - 1e-3):
            bound_at.pop(0)
            due = True
        if due:
            row = _deformed_row(soil, r, sign * r[1], dx, L, mat.phi, mode,
                                mechanism)
            if row is not None:
                mechanism = row.pop("corners")
                deformed.append(row)
        if skip:
            continue
        order = _ordered(soil)
        eps = soil.eps_acc_p[order]
        if prev is None:
            prev = eps
            continue
        inc = np.empty_like(eps)
        inc[order] = eps - prev       # back to this file's order
        prev = eps
        wall_x = sign * r[1]
        pts, _ = band_centres(soil, wall_x, L, H, dx, h, values=inc)
        chain = band_chain(pts, H, dx, h)
        frac = _chain_share(chain, H, dx)
        loc = localised(inc, soil, wall_x, L, dx)
        if onset is None and loc:
            onset = r[1]
        traced = loc and frac >= TRACED
        if full is None and traced:
            full = r[1]
        # the angle where the band was traced over the whole increment (the
        # first traced increment still holds the yielding that formed it)
        row = dict(wall_displacement=r[1], localised=loc,
                   traced_fraction=frac, band_angle_deg=None,
                   principal_tilt_deg=None)
        if traced and was_traced:
            a, line = band_angle(pts[chain], H)
            if a is not None:
                row["band_angle_deg"] = a
                row["principal_tilt_deg"] = principal_tilt(soil, line, H, h)
        history.append(row)
        was_traced = traced
    with open(os.path.join(directory, "wall_force.csv"), "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["time_s", "wall_displacement_m", "Pn_N_per_m",
                    "Pv_N_per_m", "Fx_N_per_m", "Fy_N_per_m",
                    "retained_height_m"])
        for r, hr in zip(rows, heights):
            w.writerow(["%.6g" % v for v in r + (hr,)])
    # the last file's soil is the final state
    wall_x = sign * rows[-1][1]
    angle, line, pts, thr, final_traced = surface_angle(soil, wall_x, L, H,
                                                        dx, h)
    delta = reference_delta(mat, params.get("wall_friction"))
    ref = (limit_values(mat, H, mode, delta) if len(layers) == 1 else
           layered_limit_values(layers, H, mode, delta))
    # the force on the soil against the wall now: the active backfill
    # subsides, so P_n falls with the retained height even at the limit
    # state (the paper: the wedge's height decreases); its coefficient on
    # that height, against the kinematic bound at the inclination of the
    # wall's resultant (the bound needs only that; the no-slip wall
    # mobilises more than the references' delta)
    kn_retained = (rows[-1][2] / (ref["half_gamma_H2"]
                                  * (heights[-1] / H) ** 2)
                   if heights[-1] > 0.0 else None)
    d_mob = mobilised_delta(rows[-1][2], rows[-1][3])
    if "kinematic_Kn" in ref and d_mob is not None:
        # at most phi (the mechanism's range), to 0.01 deg
        ref["kinematic_delta_deg"] = round(min(d_mob, mat.phi), 2)
        ref["kinematic_Kn_mobilised_delta"] = curved_active_kn(
            mat.phi, ref["kinematic_delta_deg"])
        # the same at the friction the cone mobilises in plane-strain flow
        # (below phi for psi < phi), where the mobilised delta allows it
        phi_ps = round(mat.plane_strain_friction, 2)
        if ref["kinematic_delta_deg"] <= phi_ps:
            ref["plane_strain_friction_deg"] = phi_ps
            ref["kinematic_Kn_flow_friction"] = curved_active_kn(
                phi_ps, ref["kinematic_delta_deg"])
    summary = dict(
        scene="retaining_wall", parameters=params,
        metrics=dict(
            localisation_onset_displacement=onset,
            fully_traced_displacement=full,
            strain_traced_displacement=level_at,
            band_angle_surface_deg=angle,
            band_threshold_eps=thr,
            band_traced_fraction_final=final_traced,
            final_wall_displacement=rows[-1][1],
            Pn_initial=rows[0][2], Pv_initial=rows[0][3],
            Pn_final=rows[-1][2], Pv_final=rows[-1][3],
            retained_height_final=heights[-1],
            Kn_retained_final=kn_retained,
            delta_mobilised_final_deg=d_mob),
        references=ref, band_history=history)
    turning = [b for b in history if b["band_angle_deg"] is not None]
    if turning:
        # the last output with a deforming band's angle (it can be some
        # outputs before the end, where the band is not traced)
        last = turning[-1]
        summary["metrics"].update(
            deforming_band_final_displacement=last["wall_displacement"],
            deforming_band_angle_final_deg=last["band_angle_deg"],
            deforming_band_to_principal_final_deg=(
                last["band_angle_deg"] - last["principal_tilt_deg"]
                if last["principal_tilt_deg"] is not None else None))
    if deformed:
        summary["deformed_bound"] = deformed
        summary["metrics"]["Pn_over_deformed_bound_final"] = (
            deformed[-1]["Pn"] / deformed[-1]["bound_Pn"])
    if figures:
        plot_fields(files, rows, H, L, os.path.join(directory, "fields.png"))
        plot_forces(rows, ref, mode, os.path.join(directory, "wall_force.png"),
                    heights=heights, height=H, deformed=deformed)
        plot_band(soil, pts, line, angle, ref, H, L,
                  os.path.join(directory, "band.png"))
        plot_band_angle(history, angle, rows[-1][1], ref, mode,
                        os.path.join(directory, "band_angle.png"))
    return summary


def _stiffest(layers):
    """The layer material of the largest sound speed: the wall-force
    evaluation's artificial viscosity and contact take one material, and
    the run's time step was that of this one."""
    return max(layer_materials(layers), key=lambda m: m.sound_speed)


def _just_before_next(files, share=0.01):
    """For each output file, whether the next one was written less than
    ``share`` of the median spacing of steps later (by the step counts in
    the names)."""
    counts = [output_count(f) for f in files]
    if len(files) < 3 or None in counts:
        return [False] * len(files)
    gaps = np.diff(counts)
    return [bool(g < share * np.median(gaps)) for g in gaps] + [False]


def _deformed_row(soil, row, wall_x, dx, length, phi, mode, start=None):
    """:func:`deformed_bound` of one output at the wall friction its force
    mobilises (None where that friction leaves no wedge, or no mechanism
    fits under the surface)."""
    pn, pv = row[2], row[3]
    d_mob = mobilised_delta(pn, pv)
    active = mode == "active"
    if d_mob is None or d_mob > phi or (not active and phi + d_mob >= 90.0):
        return None
    try:
        b = deformed_bound(soil, wall_x, dx, length, phi, round(d_mob, 2),
                           active=active, start=start)
    except ValueError:
        return None
    return dict(wall_displacement=row[1], Pn=pn, delta_deg=b["delta_deg"],
                wall_height=b["wall_height"], bound_Pn=b["Pn"],
                corners=b["corners"])
