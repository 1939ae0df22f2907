"""The material options every scene takes, with the same names and units:
``--E`` [Pa], ``--nu``, ``--rho`` [kg/m^3], ``--phi`` [deg], ``--psi``
[deg], ``--cohesion`` [Pa], or instead of them ``--material FILE``, a
TOML file of soil layers (:mod:`geosph.core.material_file`).  A scene
gives its defaults (the paper's table for that scene).

:func:`layers_from` gives the soil's layers
(:class:`~geosph.core.material_file.Layers`, one layer of the six
options' material without ``--material``), from which a scene takes the
material of each particle from its depth below the top of the soil
(:meth:`~geosph.core.material_file.Layers.index_at`);
:func:`material_from` gives the one material of a scene that takes one.
Both refuse a bad value in one line naming the option (or the file, the
layer and the key).
"""
import argparse

from geosph.core.errors import UserError
from geosph.core.material_file import Layers, read_material_file
from geosph.core.materials import DruckerPrager

__all__ = ["add_material_options", "material_from", "layers_from",
           "material_record", "timestep_note", "retire_option"]

#: option, DruckerPrager field, what it is, unit
OPTIONS = (("--E", "E", "Young's modulus", "Pa"),
           ("--nu", "nu", "Poisson's ratio", ""),
           ("--rho", "rho", "density", "kg/m^3"),
           ("--phi", "phi", "friction angle", "deg"),
           ("--psi", "psi", "dilation angle", "deg"),
           ("--cohesion", "c", "cohesion", "Pa"))

#: how DruckerPrager's own messages name each value
_NAMES = {"E (Young's modulus)": "--E", "nu (Poisson's ratio)": "--nu",
          "rho (density)": "--rho", "phi (friction angle)": "--phi",
          "psi (dilation angle)": "--psi", "c (cohesion)": "--cohesion",
          "phi = 0 and c = 0": "--phi 0 and --cohesion 0"}


def _number(v):
    """``26e6`` rather than ``2.6e+07`` in a help line."""
    text = "%g" % v
    if "e+" in text:
        mantissa, exponent = text.split("e+")
        text = "%se%d" % (mantissa, int(exponent))
    return text


class _Default(float):
    """A scene's default value of a material option: a float that says
    the option was not given (``--material`` refuses the options given,
    not their defaults)."""


def add_material_options(group, defaults, notes=None):
    """Add the six material options to ``group`` with the scene's
    ``defaults`` (keys ``E, nu, rho, phi, psi, c``), and ``--material
    FILE``; ``notes`` adds a few words to an option's help (keyed as
    ``defaults``)."""
    notes = notes or {}
    for option, key, what, unit in OPTIONS:
        help = "%s%s (default %s)%s" % (
            what, " [%s]" % unit if unit else "", _number(defaults[key]),
            "; " + notes[key] if key in notes else "")
        group.add_argument(option, type=float,
                           default=_Default(defaults[key]),
                           dest=option[2:], metavar="X", help=help)
    group.add_argument("--material", default=None, dest="material",
                       metavar="FILE",
                       help="TOML file of soil layers, from the top down "
                       "([[layer]] tables: name, thickness [m], E, nu, rho, "
                       "phi, psi, cohesion); instead of the six options "
                       "above")


def _given(options):
    """The material options given on the command line (not defaults)."""
    return [option for option, _, _, _ in OPTIONS
            if not isinstance(getattr(options, option[2:]), _Default)]


def layers_from(options, soil_height):
    """The soil's :class:`~geosph.core.material_file.Layers`: those of
    ``--material FILE`` (checked against the soil's height
    ``soil_height`` [m]), or one layer of the six options' material.
    ``--material`` with any of the six options is refused."""
    path = getattr(options, "material", None)
    if path is None:
        return Layers.single(material_from(options))
    given = _given(options)
    if given:
        raise UserError("--material %s and %s: the file gives every "
                        "layer's material; leave out %s, or --material"
                        % (path, " ".join(given), " ".join(given)))
    return read_material_file(path, soil_height)


def material_record(layers):
    """The material as ``params.json`` and a saved state record it: one
    material's constants (``material``), or the layers (``layers``, top
    first, each with its name, thickness and constants)."""
    if len(layers) == 1:
        return dict(material=layers.materials[0].as_dict())
    return dict(layers=layers.as_dict())


def timestep_note(layers, scheme):
    """The line saying which layer sets the time step (the stiffest), or
    ``None`` for one material."""
    if len(layers) < 2:
        return None
    return ("time step set by layer %s (the stiffest)"
            % layers[scheme.timestep_material()].name)


def material_from(options):
    """The :class:`DruckerPrager` soil of the parsed ``options`` (a scene
    of one material; :func:`layers_from` gives the layers)."""
    path = getattr(options, "material", None)
    if path is not None:
        raise UserError("--material %s: this scene takes one material; give "
                        "it with --E, --nu, --rho, --phi, --psi, --cohesion"
                        % path)
    values = {key: float(getattr(options, option[2:]))
              for option, key, _, _ in OPTIONS}
    if values["psi"] > values["phi"] >= 0.0:
        raise UserError("--psi %g exceeds --phi %g: the dilation angle is at "
                        "most the friction angle; give --psi <= %g"
                        % (values["psi"], values["phi"], values["phi"]))
    try:
        return DruckerPrager(**values)
    except ValueError as e:
        text = str(e)
        for name, option in _NAMES.items():
            if text.startswith(name):
                text = option + text[len(name):]
                break
        raise UserError(text)


class _Retired(argparse.Action):
    def __call__(self, parser, namespace, values, option_string=None):
        raise UserError("%s is no longer an option; %s"
                        % (option_string, self.help_text))


def retire_option(group, old, instead):
    """``old`` stops the run before it starts, saying what to give
    ``instead`` (hidden from ``--help``)."""
    action = group.add_argument(old, action=_Retired, help=argparse.SUPPRESS,
                                metavar="X")
    action.help_text = instead

