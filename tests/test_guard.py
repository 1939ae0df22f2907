"""The run guard's checks on one particle array, each problem planted in a
clean lattice (no run needed): the guard must name the array, the
particle, the quantity and its value, and pass a clean state."""
import math

import numpy as np
import pytest
from pysph.base.utils import get_particle_array

from geosph.run.guard import RunGuard, Unstable


class _App:
    num_procs = 1
    mpi_comm = None

    def __init__(self, particles):
        self.particles = particles


class _Solver:
    t, dt, count = 0.5, 1e-4, 41


def _soil(n=50):
    x, y = np.meshgrid(np.arange(10) * 0.1, np.arange(n // 10) * 0.1)
    pa = get_particle_array(name="soil", x=x.ravel(), y=y.ravel())
    for p in ("s00", "s01", "s11", "s22"):
        pa.add_property(p)
    pa.u[:] = 0.3
    pa.v[:] = -0.2
    pa.s11[:] = -1e4
    return pa


def _guard(pa, vmax=100.0, box=(-1.0, 2.0, -1.0, 2.0)):
    return RunGuard(_App([pa]), ["soil"], vmax=vmax, box=box)


def _stop(pa):
    with pytest.raises(Unstable) as e:
        _guard(pa)(_Solver())
    return e.value.info


def test_clean_state_passes():
    _guard(_soil())(_Solver())      # raises on any problem


@pytest.mark.parametrize("prop,value", [
    ("s01", math.nan), ("s22", math.inf), ("x", -math.inf), ("v", math.nan),
])
def test_nan_or_inf_is_named(prop, value):
    pa = _soil()
    pa.get(prop, only_real_particles=False)
    pa.properties[prop].get_npy_array()[17] = value
    info = _stop(pa)
    assert info["array"] == "soil" and info["index"] == 17
    assert info["quantity"] == prop and info["value"] == repr(value)
    # the step that failed is the one after the solver's count
    assert info["step"] == 42 and info["t"] == pytest.approx(0.5001)


def test_speed_above_the_limit():
    pa = _soil()
    pa.u[23], pa.v[23] = 80.0, -70.0      # 106 m/s > 100 m/s, each below
    info = _stop(pa)
    assert info["index"] == 23 and info["quantity"].startswith("speed")
    assert info["value"] == "%.4g m/s" % math.hypot(80.0, 70.0)
    pa = _soil()
    pa.u[23], pa.v[23] = 70.0, -70.0      # 99 m/s: allowed
    _guard(pa)(_Solver())


def test_particle_leaving_the_box():
    pa = _soil()
    pa.y[31] = 2.5
    info = _stop(pa)
    assert info["index"] == 31 and info["quantity"].startswith("position")
    assert (info["x"], info["y"]) == (pytest.approx(pa.x[31]), 2.5)


def test_ghosts_are_not_checked():
    pa = _soil()
    pa.tag[-5:] = 1                       # the last five are ghosts
    pa.align_particles()
    n = pa.get_number_of_particles(real=True)
    pa.s00[n:] = math.nan
    pa.y[n:] = 99.0
    _guard(pa)(_Solver())


def test_ranks_report_what_a_serial_run_would():
    """Under MPI each rank finds its own first problem; the one reported
    is the one a serial run would name (rank 0's used to win): the first
    array, then a non-finite value before the speed before the box, the
    fastest particle for the speed, the lowest global index otherwise."""
    wall = get_particle_array(name="wall", x=[0.0], y=[0.0])
    g = RunGuard(_App([_soil(), wall]), ["soil", "wall"], vmax=100.0)
    fast = lambda i, v: ("soil", i, 0.0, 0.0, "speed (limit 100 m/s)",
                         "%.4g m/s" % v)
    nan = lambda a, i, p: (a, i, 0.0, 0.0, p, "nan")
    box = ("soil", 3, 0.0, 9.0, "position (outside ...)", "(0, 9) m")
    assert g.first_problem([fast(5, 120.0), None, fast(9, 300.0)]) == \
        fast(9, 300.0)
    assert g.first_problem([box, fast(9, 300.0)]) == fast(9, 300.0)
    assert g.first_problem([nan("wall", 0, "x"), box]) == box
    assert g.first_problem([nan("soil", 40, "v"), nan("soil", 7, "s00"),
                            nan("soil", 12, "v")]) == nan("soil", 12, "v")
    assert g.first_problem([None, None]) is None
