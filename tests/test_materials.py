"""Material constants against hand-computed values, and input validation."""
import math

import pytest

from geosph.core.materials import DruckerPrager
from geosph.analysis.references import (arthur_angle, coulomb_angle,
                                        rankine_ka, roscoe_angle)

TABLE1 = dict(E=26e6, nu=0.3, rho=2000.0, phi=23.1, psi=10.6, c=0.0)


def test_table1_constants():
    m = DruckerPrager(**TABLE1)
    assert m.K == pytest.approx(26e6 / (3 * 0.4))
    assert m.G == pytest.approx(1e7)
    assert m.M == pytest.approx(26e6 * 0.7 / (1.3 * 0.4))
    t = math.tan(math.radians(23.1))
    assert m.alpha_phi == pytest.approx(math.sqrt(2) * t / math.sqrt(9 + 12 * t * t))
    t = math.tan(math.radians(10.6))
    assert m.alpha_psi == pytest.approx(math.sqrt(2) * t / math.sqrt(9 + 12 * t * t))
    assert m.k_c == 0.0
    # eq. 38: E/rho > K/rho for nu < 1/3
    assert m.sound_speed == pytest.approx(math.sqrt(26e6 / 2000))
    h = 0.15
    assert m.critical_dt(h) == pytest.approx(0.1 * h / m.sound_speed)


def test_cohesion_constant_and_sound_speed_for_high_poisson():
    m = DruckerPrager(E=20.16e6, nu=0.45, rho=1800, phi=30, psi=0, c=100e3)
    t = math.tan(math.radians(30))
    assert m.k_c == pytest.approx(3 * math.sqrt(2) * 100e3 / math.sqrt(9 + 12 * t * t))
    assert m.sound_speed == pytest.approx(math.sqrt(m.K / 1800))  # K > E here
    assert m.apex_I1 == pytest.approx(m.k_c / m.alpha_phi)


def test_reference_angles_table1():
    # Table 1: Arthur 53.43 / 36.58 (45 +- (phi + psi)/4)
    assert arthur_angle(23.1, 10.6, True) == pytest.approx(53.425)
    assert arthur_angle(23.1, 10.6, False) == pytest.approx(36.575)
    assert coulomb_angle(23.1) == pytest.approx(56.55)
    assert roscoe_angle(10.6, False) == pytest.approx(39.7)
    assert rankine_ka(30.0) == pytest.approx(1.0 / 3.0)


@pytest.mark.parametrize("field,value,needle", [
    ("E", 0.0, "E (Young's modulus) = 0"),
    ("E", -1e6, "E > 0"),
    ("nu", 0.5, "0 <= nu < 0.5"),
    ("nu", -0.1, "nu (Poisson's ratio) = -0.1"),
    ("phi", 90.0, "0 <= phi < 90"),
    ("phi", -1.0, "phi (friction angle) = -1"),
    ("psi", -1.0, "psi (dilation angle) = -1"),
    ("psi", 30.0, "0 <= psi <= phi = 23.1"),
    ("c", -5.0, "c (cohesion) = -5"),
    ("rho", 0.0, "rho (density) = 0"),
    ("E", float("nan"), "E (Young's modulus)"),
    # a modulus in MPa (Table 1's 26) is taken for one in Pa: refused,
    # with the unit named
    ("E", 26.0, "E is in Pa (e.g. 26 MPa is 2.6e7)"),
])
def test_invalid_parameters_name_value_and_range(field, value, needle):
    args = dict(TABLE1)
    args[field] = value
    with pytest.raises(ValueError) as e:
        DruckerPrager(**args)
    assert needle in str(e.value)


def test_time_step_above_cfl_is_refused_with_bound():
    m = DruckerPrager(**TABLE1)
    bound = m.critical_dt(0.15)
    assert m.check_dt(0.5 * bound, 0.15) == 0.5 * bound
    with pytest.raises(ValueError) as e:
        m.check_dt(2 * bound, 0.15)
    assert ("%.4g" % bound) in str(e.value)
    # a deliberate override passes
    assert m.check_dt(2 * bound, 0.15, override=True) == 2 * bound
