"""Geostatic initialisation (theory page, ``docs/theory.rst``: eqs.
(45)-(46) and the settling criterion (S1)).

Gravity and the damping ``D = -zeta v`` (assembled by the scheme only for
this stage) bring the soil to rest.  :class:`KineticEnergySettling` watches
the total kinetic energy of the soil and ends the stage when it has fallen
to ``ke_ratio`` of its peak and stayed there for ``patience`` checks: a
measured criterion, not a fixed time.  :func:`save_state` then writes the
settled state with plastic strain, displacement and the strain
accumulators reset, so a loading stage -- or any later run -- starts from it
(:func:`load_state`).
"""
import json
import os

import numpy as np
from compyle.api import annotate
from pysph.solver.utils import dump, load

from geosph.core.gpu import device_reduction, on_device

__all__ = ["KineticEnergySettling", "add_settling_option", "KE_RATIO",
           "save_state", "load_state",
           "reset_accumulators", "check_state"]


@annotate(i="int", tag="intp", doublep="m, u, v", return_="double")
def _device_ke(i, tag, m, u, v):
    """Kinetic energy of real particle ``i`` (device side)."""
    if tag[i] != 0:
        return 0.0
    return 0.5 * m[i] * (u[i] * u[i] + v[i] * v[i])



#: the settling stages' ``--ke-ratio``: the kinetic energy falls five
#: decades from its peak
KE_RATIO = 1e-5


def add_settling_option(group, default=KE_RATIO, why=""):
    """``--ke-ratio``, the end of a settling stage, with a scene's default
    (and, where it is not :data:`KE_RATIO`, the reason)."""
    group.add_argument("--ke-ratio", type=float, default=default,
                       dest="ke_ratio", help="settling ends when KE < "
                       "ke_ratio * peak KE (default %g%s)"
                       % (default, "; " + why if why else ""))

class KineticEnergySettling:
    """Post-step callback ending a damped settling stage.

    Parameters
    ----------
    app : the running :class:`geosph.run.app.GeoApplication`
    arrays : names of the soil arrays whose kinetic energy is measured
    ke_ratio : the stage ends when ``KE < ke_ratio * max(KE)``
    check_every : steps between measurements
    patience : consecutive measurements below the threshold required
    """

    def __init__(self, app, arrays, ke_ratio=1e-6, check_every=20,
                 patience=3):
        if not 0 < ke_ratio < 1:
            raise ValueError("ke_ratio = %g is invalid; valid: 0 < ke_ratio < 1"
                             % ke_ratio)
        self.app = app
        self.arrays = list(arrays)
        self.ke_ratio = ke_ratio
        self.check_every = int(check_every)
        self.patience = int(patience)
        self.history = []
        self.peak = 0.0
        self.below = 0
        self.settled = False
        self.settled_time = None

    def kinetic_energy(self):
        """Total kinetic energy of the watched soil arrays (all ranks)."""
        ke = 0.0
        for pa in self.app.particles:
            if pa.name not in self.arrays:
                continue
            if on_device(pa):
                # GPU backend: summed on the device (the host copy is stale
                # between outputs)
                g = pa.gpu
                red = device_reduction(_device_ke, "a + b", pa.backend)
                ke += float(red(g.tag, g.m, g.u, g.v))
            else:
                real = pa.tag == 0
                ke += 0.5 * float(np.sum(pa.m[real] * (pa.u[real] ** 2 +
                                                       pa.v[real] ** 2)))
        return self.app.allreduce_sum(ke)

    def __call__(self, solver):
        if self.settled or (solver.count + 1) % self.check_every:
            return
        t = solver.t + solver.dt
        ke = self.kinetic_energy()
        self.history.append((solver.count + 1, t, ke))
        self.peak = max(self.peak, ke)
        if self.peak > 0 and ke < self.ke_ratio * self.peak:
            self.below += 1
        else:
            self.below = 0
        if self.below >= self.patience:
            self.settled = True
            self.settled_time = t
            solver.tf = t  # the solver stops after this step

    # what a restarted run needs to continue the same criterion
    def get_state(self):
        """The criterion's memory, stored in output files for a restart."""
        return dict(history=self.history, peak=self.peak, below=self.below,
                    settled=self.settled, settled_time=self.settled_time)

    def set_state(self, state):
        """Restore the memory saved by :meth:`get_state`."""
        self.history = [tuple(h) for h in state["history"]]
        self.peak = state["peak"]
        self.below = state["below"]
        self.settled = state["settled"]
        self.settled_time = state["settled_time"]
        solver = getattr(self.app, "solver", None)
        if self.settled and self.settled_time is not None and solver:
            # the stage ended there: a resumed run does not go on to the
            # stage's longest time
            solver.tf = min(solver.tf, self.settled_time)

    def write_history(self, path):
        """Write the measured (step, time, KE) history as CSV."""
        with open(path, "w") as f:
            f.write("step,time,kinetic_energy\n")
            for n, t, ke in self.history:
                f.write("%d,%.9g,%.9g\n" % (n, t, ke))

    def report(self):
        """How the stage ended, for the state's metadata."""
        return dict(settled=self.settled, settled_time_s=self.settled_time,
                    ke_ratio=self.ke_ratio, ke_peak=self.peak,
                    ke_final=self.history[-1][2] if self.history else None,
                    checks=len(self.history))


def reset_accumulators(pa):
    """Zero plastic strain, volumetric strain and displacement; the current
    positions become the reference positions.  An array on a GPU backend
    (a file read in a ``--opencl`` run is) gets the values on its device
    too: writing it pulls the device copy over the host's."""
    changed = [p for p in ("eps_acc_p", "eps_vol", "ux", "uy")
               if p in pa.properties]
    for p in changed:
        pa.get(p, only_real_particles=False)[:] = 0.0
    if "x0" in pa.properties:
        pa.x0[:] = pa.x
        pa.y0[:] = pa.y
        changed += ["x0", "y0"]
    if on_device(pa) and changed:
        pa.gpu.push(*changed)


def save_state(output_file, state_path, metadata):
    """Write the settled state from ``output_file`` (a PySPH output file)
    to ``state_path`` with the accumulators reset, and ``metadata``
    (material, geometry, stage report) beside it as JSON."""
    data = load(output_file)
    arrays = data["arrays"]
    for pa in arrays.values():
        reset_accumulators(pa)
    solver_data = dict(data["solver_data"])
    # both files appear whole or not at all: written aside, then moved in
    # (the old metadata goes first, so a state cut off between the moves
    # has none and is refused rather than read with the old one)
    stem, ext = os.path.splitext(state_path)
    meta_path = stem + ".json"
    tmp_state = stem + ".partial" + ext
    dump(tmp_state, list(arrays.values()), solver_data,
         detailed_output=True, only_real=True)
    with open(meta_path + ".partial", "w") as f:
        json.dump(metadata, f, indent=2)
    if os.path.exists(meta_path):
        os.remove(meta_path)
    os.replace(tmp_state, state_path)
    os.replace(meta_path + ".partial", meta_path)
    return state_path


def load_state(state_path):
    """Particle arrays and metadata of a saved geostatic state."""
    if not os.path.exists(state_path):
        raise ValueError("geostatic state %s does not exist" % state_path)
    data = load(state_path)
    meta_path = os.path.splitext(state_path)[0] + ".json"
    meta = {}
    if os.path.exists(meta_path):
        with open(meta_path) as f:
            meta = json.load(f)
    return data["arrays"], meta


def check_state(meta, want):
    """Refuse (``ValueError``) a saved state whose metadata differ from
    ``want`` (scene, material, geometry of this run) in any key both have."""
    if not meta:
        return
    for k, v in want.items():
        if k in meta and meta[k] != v:
            if k == "scene":
                raise ValueError("the geostatic state is of a %s run, not "
                                 "of %s" % (meta[k], v))
            if isinstance(v, dict) and isinstance(meta[k], dict):
                # name what differs, not two whole dicts
                diff = ", ".join("%s %r then, %r now" % (
                    j, meta[k].get(j), v.get(j)) for j in sorted(
                        set(v) | set(meta[k])) if meta[k].get(j) != v.get(j))
                raise ValueError("the geostatic state was made with another "
                                 "%s (%s)" % (k, diff))
            raise ValueError("the geostatic state was made with %s = %r, this "
                             "run has %s = %r" % (k, meta[k], k, v))
