"""Layered soils: the TOML material file (every refusal, in one line
naming the file, the layer and the key), the layers' depths, weights and
references, and ``--material`` among the material options."""
import argparse
import os

import numpy as np
import pytest

from geosph.core.errors import UserError
from geosph.core.material_file import (Layers, MaterialFileError,
                                       read_material_file)
from geosph.core.materials import DruckerPrager
from geosph.run.material_options import (add_material_options, layers_from,
                                         material_from)

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
EXAMPLES = os.path.join(ROOT, "materials")

SAND = '''[[layer]]
name = "sand"
thickness = 2.0
E = 26e6
nu = 0.3
rho = 1800.0
phi = 30.0
psi = 0.0
cohesion = 0.0
'''
CLAY = '''[[layer]]
name = "clay"
E = 10e6
nu = 0.35
rho = 2000.0
phi = 20.0
psi = 0.0
cohesion = 20e3
'''
SOFTENING = '''[layer.softening]
phi_residual = 25.0
psi_residual = 0.0
cohesion_residual = 0.0
strain_peak = 0.01
strain_residual = 0.1
'''


def softened(old, new=None):
    """Sand with the softening table, ``old`` replaced by ``new`` (or
    ``old`` added), over clay."""
    table = SOFTENING + old if new is None else SOFTENING.replace(old, new)
    return SAND + table + CLAY


def write(tmp_path, text, name="layers.toml"):
    path = tmp_path / name
    path.write_text(text)
    return str(path)


def refusal(tmp_path, text, height=5.0):
    """The one-line message refusing ``text`` as a material file."""
    path = write(tmp_path, text)
    with pytest.raises(MaterialFileError) as e:
        read_material_file(path, height)
    message = str(e.value)
    assert "\n" not in message and message.startswith(path + ": ")
    return message[len(path) + 2:]


def test_two_layers_are_read_from_the_top_down(tmp_path):
    layers = read_material_file(write(tmp_path, SAND + CLAY), 5.0)
    assert layers.names == ("sand", "clay")
    assert layers[0].thickness == 2.0 and layers[1].thickness is None
    assert layers.materials[0] == DruckerPrager(26e6, 0.3, 1800.0, 30.0,
                                                0.0, 0.0)
    assert layers.materials[1].c == 20e3
    # the particle's layer from its depth below the top: an interface
    # belongs to the layer below it; above the top, the first
    assert list(layers.index_at([-0.1, 0.0, 1.99, 2.0, 4.9, 7.0])) == \
        [0, 0, 0, 1, 1, 1]
    assert layers.material_at(3.0) is layers.materials[1]
    assert layers.slowest is layers.materials[1]      # clay: 74.5 m/s


def test_layered_weight_and_at_rest_stress(tmp_path):
    layers = read_material_file(write(tmp_path, SAND + CLAY), 5.0)
    g = 9.81
    sv = layers.vertical_stress(np.array([1.0, 2.0, 3.0]), g)
    assert np.allclose(sv, [-1800 * g, -3600 * g, -(3600 + 2000) * g],
                       rtol=1e-14)
    s00, s11, s22, s01 = layers.at_rest_stress(np.array([1.0, 3.0]),
                                               k0=0.5, g=g)
    assert np.allclose(s11, sv[[0, 2]]) and np.allclose(s00, 0.5 * s11)
    # each layer's own ratio: Jaky's 1 - sin(phi) of sand, then of clay
    s00, s11, _, _ = layers.at_rest_stress(np.array([1.0, 3.0]), "jaky", g)
    assert s00 / s11 == pytest.approx([1 - np.sin(np.radians(30)),
                                       1 - np.sin(np.radians(20))])
    # one layer: exactly the single material's
    one = Layers.single(layers.materials[0])
    from geosph.core.geometry import at_rest_stress
    d = np.linspace(0, 5, 11)
    for a, b in zip(one.at_rest_stress(d), at_rest_stress(
            layers.materials[0], d, "material")):
        assert np.array_equal(a, b)


def test_layered_settlement_sums_the_layers(tmp_path):
    text = SAND.replace("cohesion = 0.0", "cohesion = 1e6") + CLAY.replace(
        "cohesion = 20e3", "cohesion = 1e6")
    layers = read_material_file(write(tmp_path, text), 5.0)
    g = 9.81
    sand, clay = layers.materials
    s1 = 1800 * g * 2.0
    w = (0.5 * s1 * 2.0 / sand.M +
         (s1 * 3.0 + 0.5 * 2000 * g * 3.0 ** 2) / clay.M)
    assert layers.oedometric_settlement(5.0, 0.0, g) == pytest.approx(
        w, rel=1e-12)
    # below the interface only the clay settles
    assert layers.oedometric_settlement(5.0, 2.0, g) == pytest.approx(
        (s1 * 3.0 + 0.5 * 2000 * g * 9.0) / clay.M, rel=1e-12)


def test_softening_is_read_and_checked(tmp_path):
    layers = read_material_file(write(tmp_path, SAND + SOFTENING + CLAY),
                                5.0)
    s = layers[0].softening
    assert (s.phi_residual, s.strain_peak, s.strain_residual,
            s.reference_spacing) == (25.0, 0.01, 0.1, None)
    assert layers[1].softening is None


@pytest.mark.parametrize("text, message", [
    # unknown keys
    (SAND.replace("cohesion = 0.0", "cohesion_kpa = 0.0"),
     "layer 1 'sand': unknown key 'cohesion_kpa'; valid keys of [[layer]]: "
     "name, thickness, E, nu, rho, phi, psi, cohesion, softening"),
    ("title = 'x'\n" + SAND,
     "unknown key 'title' at the top; valid: [[layer]] tables"),
    (softened("strain_peak", "peak_strain"),
     "layer 1 'sand' [softening]: unknown key 'peak_strain'; valid keys of "
     "[layer.softening]: phi_residual, psi_residual, cohesion_residual, "
     "strain_peak, strain_residual, reference_spacing"),
    # missing values
    (SAND.replace("nu = 0.3\n", "") + CLAY,
     "layer 1 'sand': key 'nu' is missing"),
    (SAND.replace("name = \"sand\"\n", "") + CLAY,
     "layer 1: key 'name' is missing"),
    (SAND.replace("thickness = 2.0\n", "") + CLAY,
     "layer 1 'sand': key 'thickness' is missing (only the last layer may "
     "omit it)"),
    (softened("strain_residual = 0.1\n", ""),
     "layer 1 'sand' [softening]: key 'strain_residual' is missing "
     "(required: phi_residual, psi_residual, cohesion_residual, "
     "strain_peak, strain_residual)"),
    ("", "no [[layer]] table; give one per layer, from the top of the soil "
     "down"),
    ("[layer]\nname = 'a'\n",
     "'layer' must be an array of tables: write [[layer]], one per layer"),
    # values out of range (DruckerPrager's own checks)
    (SAND.replace("phi = 30.0", "phi = 95.0") + CLAY,
     "layer 1 'sand': key 'phi' = 95 is invalid; valid range: 0 <= phi < "
     "90 degrees"),
    (SAND + CLAY.replace("E = 10e6", "E = 10.0"),
     "layer 2 'clay': key 'E' = 10 Pa is below 100000 Pa (0.1 MPa), softer "
     "than any soil; E is in Pa (e.g. 26 MPa is 2.6e7)"),
    (SAND + CLAY.replace("nu = 0.35", "nu = 0.5"),
     "layer 2 'clay': key 'nu' = 0.5 is invalid; valid range: 0 <= nu < "
     "0.5"),
    (SAND.replace("rho = 1800.0", "rho = -1.0") + CLAY,
     "layer 1 'sand': key 'rho' = -1 is invalid; valid range: rho > 0 "
     "kg/m^3"),
    (SAND.replace("psi = 0.0", "psi = 31.0") + CLAY,
     "layer 1 'sand': key 'psi' = 31 is invalid; valid range: 0 <= psi <= "
     "phi = 30 degrees"),
    (SAND + CLAY.replace("cohesion = 20e3", "cohesion = -5.0"),
     "layer 2 'clay': key 'cohesion' = -5 is invalid; valid range: "
     "cohesion >= 0 Pa"),
    (SAND.replace("phi = 30.0", "phi = 0.0") + CLAY,
     "layer 1 'sand': keys 'phi' = 0 and 'cohesion' = 0 leave the material "
     "no strength; valid: phi > 0 or cohesion > 0"),
    (SAND.replace("E = 26e6", "E = \"26e6\"") + CLAY,
     "layer 1 'sand': key 'E' = '26e6' is not a number"),
    (SAND.replace("thickness = 2.0", "thickness = 0.0") + CLAY,
     "layer 1 'sand': key 'thickness' = 0 is invalid; valid: thickness > "
     "0 m"),
    (SAND.replace("name = \"sand\"", "name = \"\"") + CLAY,
     "layer 1: key 'name' = '' is invalid; valid: a non-empty string"),
    (SAND + SAND.replace("thickness = 2.0\n", ""),
     "layer 2 'sand': key 'name': layer 1 has that name too; give each "
     "layer its own name"),
    (softened("phi_residual = 25.0", "phi_residual = 35.0"),
     "layer 1 'sand' [softening]: key 'phi_residual' = 35 is "
     "invalid; valid: 0 <= phi_residual <= phi = 30 degrees"),
    (softened("psi_residual = 0.0", "psi_residual = 1.0"),
     "layer 1 'sand' [softening]: key 'psi_residual' = 1 is "
     "invalid; valid: 0 <= psi_residual <= min(psi, phi_residual) = 0 "
     "degrees"),
    (softened("cohesion_residual = 0.0", "cohesion_residual = 10.0"),
     "layer 1 'sand' [softening]: key 'cohesion_residual' = 10 is invalid; "
     "valid: 0 <= cohesion_residual <= cohesion = 0 Pa"),
    (softened("phi_residual = 25.0", "phi_residual = 0.0"),
     "layer 1 'sand' [softening]: keys 'phi_residual' = 0 and "
     "'cohesion_residual' = 0 leave the material no strength; valid: "
     "phi_residual > 0 or cohesion_residual > 0"),
    (softened("strain_peak = 0.01", "strain_peak = -0.01"),
     "layer 1 'sand' [softening]: key 'strain_peak' = -0.01 is "
     "invalid; valid: strain_peak >= 0"),
    (softened("strain_residual = 0.1", "strain_residual = 0.01"),
     "layer 1 'sand' [softening]: key 'strain_residual' = 0.01 is invalid; "
     "valid: strain_residual > strain_peak = 0.01"),
    (softened("reference_spacing = 0.0\n"),
     "layer 1 'sand' [softening]: key 'reference_spacing' = 0 is invalid; "
     "valid: reference_spacing > 0 m"),
    # the layers and the soil's height (5 m)
    (SAND.replace("thickness = 2.0", "thickness = 6.0") + CLAY,
     "layer 1 'sand': thickness 6 m takes the layers to 6 m below the top, "
     "thicker in sum than the 5 m soil"),
    (SAND + SAND.replace("sand", "silt").replace("2.0", "3.0") + CLAY,
     "layer 3 'clay': the layers above it already reach 5 m below the top, "
     "the base of the 5 m soil: it has no room"),
    (SAND + CLAY.replace("E = 10e6", "thickness = 1.0\nE = 10e6"),
     "layer 2 'clay': the layers end 3 m below the top, above the base of "
     "the 5 m soil; omit the last layer's thickness to take it to the "
     "base"),
    # not TOML
    ("[[layer]\nname = 1", "not valid TOML: "),
])
def test_bad_files_are_refused_naming_layer_and_key(tmp_path, text,
                                                    message):
    got = refusal(tmp_path, text)
    if message.endswith(": "):
        assert got.startswith(message), got
    else:
        assert got == message


def test_a_missing_file_is_refused(tmp_path):
    path = str(tmp_path / "none.toml")
    with pytest.raises(MaterialFileError, match="none.toml: no such file$"):
        read_material_file(path)
    with pytest.raises(MaterialFileError, match="is a folder"):
        read_material_file(str(tmp_path))


def test_the_example_files_fit_their_scenes():
    """materials/: the column's two elastic layers (5 m column) and the
    fault scene's sand over clay (40 m layer)."""
    column = read_material_file(os.path.join(EXAMPLES, "two_layers.toml"),
                                5.0)
    assert column.names == ("upper", "lower")
    for m in column.materials:
        # elastic under the column's weight: the yield stress lies deeper
        assert m.oedometric_yield_stress > 2200 * 9.81 * 5.0
    fault = read_material_file(os.path.join(EXAMPLES, "sand_over_clay.toml"),
                               40.0)
    assert fault.names == ("sand", "clay")
    assert fault.materials[0].as_dict() == dict(
        E=20.16e6, nu=0.3, rho=1800.0, phi=30.0, psi=0.0, c=0.0)


def parse(argv):
    parser = argparse.ArgumentParser()
    add_material_options(parser, dict(E=26e6, nu=0.3, rho=2000.0, phi=23.1,
                                      psi=10.6, c=1e6))
    return parser.parse_args(argv)


def test_the_six_options_are_the_one_layer_case():
    o = parse(["--phi", "25"])
    layers = layers_from(o, 5.0)
    assert len(layers) == 1 and layers[0].thickness is None
    assert layers.materials[0] == material_from(o)
    assert layers.materials[0].phi == 25.0 and layers.materials[0].E == 26e6


def test_material_file_option(tmp_path):
    path = write(tmp_path, SAND + CLAY)
    layers = layers_from(parse(["--material", path]), 5.0)
    assert layers.names == ("sand", "clay")
    # with any of the six options: refused, naming them
    with pytest.raises(UserError) as e:
        layers_from(parse(["--material", path, "--E", "3e7", "--nu",
                           "0.2"]), 5.0)
    assert str(e.value) == (
        "--material %s and --E --nu: the file gives every layer's material; "
        "leave out --E --nu, or --material" % path)
    # the soil's height is checked
    with pytest.raises(MaterialFileError, match="thicker in sum than the "
                       "1.5 m soil"):
        layers_from(parse(["--material", path]), 1.5)
    # a scene of one material refuses a file
    with pytest.raises(UserError, match="this scene takes one material"):
        material_from(parse(["--material", path]))


def test_a_run_takes_the_layers_softening(tmp_path):
    """A file's softening reaches the run's layers, layer by layer (the
    scheme takes them: tests/test_softening.py)."""
    path = write(tmp_path, SAND + SOFTENING + CLAY)
    layers = layers_from(parse(["--material", path]), 5.0)
    sand, clay = layers.softening
    assert clay is None and sand is not None
    assert sand.phi_residual < layers.materials[0].phi
