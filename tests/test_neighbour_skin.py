"""Neighbour lists with a Verlet skin (``GeoScheme(neighbour_skin=...)``)
give the results of a search every step, to round-off, and are rebuilt
when particles have moved far enough."""
import numpy as np
from pysph.base.nnps import LinkedListNNPS

from geosph.core.geometry import (box_walls, rectangle, soil_array,
                                  wall_array, wall_layers_needed)
from geosph.core.materials import DruckerPrager
from geosph.core.scheme import GeoScheme

MAT = DruckerPrager(E=26e6, nu=0.3, rho=2000, phi=23.1, psi=10.6, c=0)
DX = 0.1
STEPS = 800
RATE = 2.0


def run(skin, never_rebuild=False):
    """800 steps of a 1 m x 1 m block on a free-slip base, squeezed in x
    and stretched in y at 2 /s: particles move up to 0.17 m, so lists
    built once go stale well inside the run."""
    x, y = rectangle(0, 1.0, 0, 1.0, DX)
    sv = -MAT.rho * 9.81 * (1.0 - y)            # lithostatic, K0 = 0.6
    soil = soil_array("soil", x, y, MAT, DX,
                      stress=(0.6 * sv, sv, 0.6 * sv, 0.0))
    soil.u[:] = -RATE * (x - 0.5)
    soil.v[:] = RATE * y
    parts = box_walls(1.0, 1.0, DX, wall_layers_needed(1.5))
    wall = wall_array("wall", {"base": parts["base"]}, MAT.rho, DX,
                      contact={"base": "free"})
    arrays = [soil, wall]
    s = GeoScheme(["soil"], ["wall"], MAT, dx=DX, neighbour_skin=skin)
    s.setup_properties(arrays)
    s.configure_solver(tf=1e9, pfreq=10 ** 9)
    solver = s.get_solver()
    solver.set_max_steps(STEPS)
    solver.set_disable_output(True)
    solver.set_parallel_manager(None)
    nnps = LinkedListNNPS(dim=2, particles=arrays, radius_scale=2.0,
                          cache=True)
    solver.setup(particles=arrays, equations=s.get_equations(), nnps=nnps,
                 kernel=s.kernel())
    if never_rebuild:
        integ = solver.integrator
        integ._lists_stale = lambda: integ.neighbour_builds() is None and \
            type(integ)._lists_stale(integ)
    solver.solve(show_progress=False)
    return soil, solver.integrator.neighbour_builds()


def test_skin_matches_search_every_step_and_rebuilds():
    ref, builds0 = run(0.0)
    assert builds0 is None                       # no skin: PySPH's default
    soil, builds = run(0.1)
    # edge particles move ~0.17 m; rebuilt at 0.5 * 0.1 h = 7.5 mm
    assert 10 <= builds < STEPS // 10
    assert np.hypot(ref.ux, ref.uy).max() > 0.1
    # only the order of the floating-point sums may differ (see
    # test_serial_openmp_mpi_agree for the size of that)
    for p, tol in (("x", 1e-12), ("y", 1e-12), ("u", 1e-12), ("v", 1e-12),
                   ("rho", 1e-9)):
        assert np.abs(soil.get(p) - ref.get(p)).max() < tol, p
    # the comparison can fail: lists built once and kept lose the pairs
    # that come into reach (their weight is small at the kernel's edge)
    stale, _ = run(0.1, never_rebuild=True)
    assert np.abs(stale.u - ref.u).max() > 1e-9
