"""Retaining wall: a backfill failing in the active or passive state.

Section 4 and Table 1 of the paper.  A backfill 5 m high (10 m long when
active, 20 m when passive) rests on a rough base between a mobile wall on
the left and a static wall on the right.  It first settles under gravity
(damped geostatic stage, ended on kinetic energy); then the mobile wall is
pulled away (active) or pushed in (passive) at ``--wall-velocity`` until it
has moved ``--wall-displacement``.  A shear band forms without a seed; its
angle at the surface is compared with the Coulomb, Roscoe and Arthur
angles, and the force on the wall with the Rankine and Coulomb limit
values.  ``--init-from DIR`` reuses a settled backfill; ``--k0-start``
replaces the settling by a K0 stress state.

Outputs: PySPH files, ``wall_force.csv``, ``summary.json`` and figures
(``fields.png``, ``wall_force.png``, ``band.png``).  ``geosph analyse
retaining_wall DIR`` recomputes them from the files.
"""
import argparse
import os
import sys

import numpy as np

from geosph import fidelity
from geosph import retaining as rw
from geosph.app import GeoApplication, UserError
from geosph.geometry import (box_walls, check_fits, rectangle, soil_array,
                             wall_array, wall_layers_needed,
                             friction_coefficient)
from geosph.materials import DruckerPrager
from geosph.scheme import GeoScheme
from geosph.settle import KineticEnergySettling, load_state, save_state

DESCRIPTION = ("backfill behind a moving retaining wall (paper section 4): "
               "active/passive shear band, wall forces, band angle")

#: Table 1 of the paper
TABLE1 = dict(E=26e6, nu=0.3, rho=2000.0, phi=23.1, psi=10.6, c=0.0)
HEIGHT = 5.0
G = 9.81


def scene_options(parser):
    """Options of the scene (shared by both stages)."""
    parser.add_argument("--mode", choices=("active", "passive"),
                        default="active", help="pull (active) or push "
                        "(passive) the wall (default active)")
    parser.add_argument("--dx", type=float, default=0.1,
                        help="particle spacing [m] (paper: 0.1; 0.05, 0.15)")
    parser.add_argument("--wall-velocity", type=float, default=0.01,
                        dest="wall_velocity",
                        help="wall speed [m/s] (default 0.01)")
    parser.add_argument("--wall-displacement", type=float, default=None,
                        dest="wall_displacement",
                        help="final wall movement [m] (default 0.16 active, "
                        "0.8 passive)")
    parser.add_argument("--wall-friction", default="rough",
                        dest="wall_friction",
                        help="'rough' (default), 'free' or a wall friction "
                        "angle delta [deg]")
    parser.add_argument("--length", type=float, default=None,
                        help="backfill length [m] (default 10 active, 20 "
                        "passive)")
    parser.add_argument("--height", type=float, default=HEIGHT,
                        help="backfill height H [m] (default 5)")
    parser.add_argument("--init-from", default=None, dest="init_from",
                        help="folder (or file) of a saved geostatic state to "
                        "start the loading from")
    parser.add_argument("--k0-start", action="store_true", dest="k0_start",
                        default=False, help="start loading from a K0 "
                        "stress state (Jaky) instead of settling")
    parser.add_argument("--outputs", type=int, default=32,
                        help="number of outputs along the wall movement")
    parser.add_argument("--fidelity", choices=fidelity.LEVELS, default=None,
                        help="preset of resolution, wall speed and start "
                        "from the measured speed/accuracy study (%s); "
                        "explicit options override it" % ", ".join(
                            "%s: %.0f s" % (k, fidelity.PRESETS[
                                "retaining_wall"][k]["wall_time_s"])
                            for k in fidelity.LEVELS))
    parser.add_argument("--ke-ratio", type=float, default=1e-5,
                        dest="ke_ratio", help="settling ends when KE < "
                        "ke_ratio * peak KE (default 1e-5)")


class RetainingWall(GeoApplication):
    description = DESCRIPTION

    def __init__(self, stage, state=None, **kw):
        self.stage = stage            # "settle" or "load"
        self.state = state            # saved geostatic state for "load"
        super().__init__(**kw)

    def add_user_options(self, group):
        scene_options(group)

    def create_scheme(self):
        return GeoScheme(soils=["soil"], walls=["wall"],
                         material=DruckerPrager(**TABLE1), dx=0.1,
                         damping=0.1 if self.stage == "settle" else 0.0)

    # Material (Table 1) and geometry, checked before anything runs.
    def consume_user_options(self):
        o = self.options
        o.length = o.length or (10.0 if o.mode == "active" else 20.0)
        if o.wall_displacement is None:
            o.wall_displacement = 0.16 if o.mode == "active" else 0.8
        if not o.wall_displacement > 0:
            raise UserError("--wall-displacement %g is invalid; valid: > 0 m"
                            % o.wall_displacement)
        if not o.wall_velocity > 0:
            raise UserError("--wall-velocity %g is invalid; valid: > 0 m/s"
                            % o.wall_velocity)
        if o.outputs < 2:
            raise UserError("--outputs %d is invalid; valid: >= 2" % o.outputs)
        friction_coefficient(o.wall_friction)
        # whole numbers of particles (dx = 0.15 gives 10.05 m x 4.95 m)
        o.length = check_fits("--length", o.length, o.dx, minimum=10) * o.dx
        o.height = check_fits("--height", o.height, o.dx, minimum=5) * o.dx
        if o.init_from and o.k0_start:
            raise UserError("--init-from and --k0-start exclude each other")
        self.scheme.material = DruckerPrager(**TABLE1)
        self.scheme.dx = o.dx

    def configure_scheme(self):
        super().configure_scheme()
        o, s = self.options, self.scheme
        dt = s.get_timestep()
        if self.stage == "settle":
            tf = max(40.0 * o.height / s.material.sound_speed, 1.0)
            self.scheme.configure_solver(tf=tf, pfreq=10 ** 9)
        else:
            tf = o.wall_displacement / o.wall_velocity
            per = o.wall_displacement / o.outputs / o.wall_velocity
            self.scheme.configure_solver(tf=tf, pfreq=max(1, int(round(per / dt))))

    def geometry(self):
        """Soil and walls: the base reaches under the wall's whole travel."""
        o, s = self.options, self.scheme
        mat = s.material
        x, y = rectangle(0.0, o.length, 0.0, o.height, o.dx)
        stress = None
        if o.k0_start:
            k0 = mat.k0_jaky
            sv = -mat.rho * G * (o.height - y)
            stress = (k0 * sv, sv, k0 * sv, 0.0)
        soil = soil_array("soil", x, y, mat, o.dx, s.hdx, stress=stress)
        layers = wall_layers_needed(s.hdx)
        parts = box_walls(o.length, o.height, o.dx, layers,
                          top_extra=0.3 * o.height)
        travel = o.wall_displacement if o.mode == "active" else 0.0
        n_extra = int(np.ceil(travel / o.dx)) + 1
        t = layers * o.dx
        parts["base"] = rectangle(-t - n_extra * o.dx, o.length + t, -t, 0.0,
                                  o.dx)
        wall = wall_array("wall", parts, mat.rho, o.dx, s.hdx,
                          contact={"left": o.wall_friction})
        return soil, wall

    def create_particles(self):
        o = self.options
        if self.stage == "load" and self.state:
            arrays, meta = load_state(self.state)
            check_state(meta, o)
            soil, wall = arrays["soil"], arrays["wall"]
        else:
            soil, wall = self.geometry()
        if self.stage == "load":
            mobile = wall.part == rw.MOBILE
            v = -o.wall_velocity if o.mode == "active" else o.wall_velocity
            wall.uw[mobile] = v
            wall.vw[mobile] = 0.0
        return [soil, wall]

    def create_tools(self):
        if self.stage == "settle":
            self.settling = KineticEnergySettling(
                self, ["soil"], ke_ratio=self.options.ke_ratio)
            self.solver.add_post_step_callback(self.settling)
        return []

    # Results.
    def finish(self):
        stats = self.run_statistics()
        if self.rank != 0:
            return
        o = self.options
        meta = dict(scene="retaining_wall", material=TABLE1,
                    length=o.length, height=o.height, dx=o.dx,
                    hdx=self.scheme.hdx)
        if self.stage == "settle":
            self.settling.write_history(self.output_path("settling.csv"))
            meta["settling"] = self.settling.report()
            meta["settling"].update(stats)
            save_state(self.output_files[-1],
                       self.output_path("geostatic_state.hdf5"), meta)
            return
        params = dict(mode=o.mode, dx=o.dx, hdx=self.scheme.hdx,
                      wall_velocity=o.wall_velocity,
                      wall_displacement=o.wall_displacement,
                      wall_friction=o.wall_friction, length=o.length,
                      height=o.height, material=TABLE1,
                      start="k0" if o.k0_start else "settled",
                      init_from=self.state, cfl=self.scheme.cfl,
                      fidelity=o.fidelity,
                      kernel_correction=self.scheme.kernel_correction)
        rw.write_params(self.output_dir, params)
        summary = rw.analyse(self.output_dir, params)
        summary.update(stats)
        if self.state:
            summary["geostatic_state"] = self.state
        self.write_summary(summary)
        self._message("summary: %s" % self.output_path("summary.json"))


def analyse(directory):
    """``geosph analyse retaining_wall DIR``: metrics, ``wall_force.csv``
    and figures again from the output files, ``summary.json`` updated."""
    import json
    summary = rw.analyse(directory)
    path = os.path.join(directory, "summary.json")
    if os.path.exists(path):
        with open(path) as f:
            old = json.load(f)
        old.update(summary)
        summary = old
    with open(path, "w") as f:
        json.dump(summary, f, indent=2)
    m = summary["metrics"]
    print("band angle at the surface: %s deg (Arthur %.2f); P_n final %.4g "
          "N/m" % (m["band_angle_surface_deg"],
                   summary["references"]["arthur_angle"], m["Pn_final"]))
    return summary


def check_state(meta, o):
    """Refuse a saved state made for another scene or geometry."""
    if not meta:
        return
    want = dict(scene="retaining_wall", length=o.length, height=o.height,
                dx=o.dx)
    for k, v in want.items():
        if k in meta and meta[k] != v:
            raise UserError("the geostatic state was made with %s = %r, this "
                            "run has %s = %r" % (k, meta[k], k, v))
    if meta.get("material") not in (None, TABLE1):
        raise UserError("the geostatic state was made with material %r, this "
                        "run uses %r" % (meta.get("material"), TABLE1))


def _output_dir(argv):
    p = argparse.ArgumentParser(add_help=False)
    p.add_argument("-d", "--directory", dest="output_dir", default=None)
    p.add_argument("--init-from", dest="init_from", default=None)
    p.add_argument("--k0-start", dest="k0_start", action="store_true")
    known, _ = p.parse_known_args(argv)
    return known


def _strip(argv, names):
    """``argv`` without the options in ``names`` and their values."""
    out, skip = [], False
    for a in argv:
        if skip:
            skip = False
            continue
        key = a.split("=")[0]
        if key in names:
            skip = "=" not in a
            continue
        out.append(a)
    return out


def main(argv=None):
    argv = list(sys.argv[1:] if argv is None else argv)
    if "-h" in argv or "--help" in argv:
        RetainingWall("load", fname="retaining_wall").run(argv)
        return
    rank0 = os.environ.get("OMPI_COMM_WORLD_RANK", "0") == "0"
    try:
        argv = fidelity.expand_argv("retaining_wall", argv,
                                    out=sys.stdout if rank0 else None)
    except UserError as e:
        sys.stderr.write("geosph: error: %s\n" % e)
        sys.exit(2)
    known = _output_dir(argv)
    out = os.path.abspath(known.output_dir or "retaining_wall_output")
    state = None
    if known.init_from:
        state = known.init_from
        if os.path.isdir(state):
            state = os.path.join(state, "geostatic_state.hdf5")
        if not os.path.exists(state):
            sys.stderr.write("geosph: error: no geostatic state at %s\n"
                             % state)
            sys.exit(2)
    elif not known.k0_start:
        settle_dir = os.path.join(out, "geostatic")
        settle_argv = _strip(argv, ("--tf", "--pfreq", "--max-steps", "-d",
                                    "--directory")) + ["-d", settle_dir]
        RetainingWall("settle", fname="geostatic").run(settle_argv)
        state = os.path.join(settle_dir, "geostatic_state.hdf5")
    app = RetainingWall("load", state=state, fname="retaining_wall")
    app.run(_strip(argv, ("-d", "--directory")) + ["-d", out])


if __name__ == "__main__":
    main(sys.argv[1:])
