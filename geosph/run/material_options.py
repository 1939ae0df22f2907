"""The material options every scene takes, with the same names and units:
``--E`` [Pa], ``--nu``, ``--rho`` [kg/m^3], ``--phi`` [deg], ``--psi``
[deg], ``--cohesion`` [Pa].  A scene gives its defaults (the paper's
table for that scene); :func:`material_from` builds the
:class:`~geosph.core.materials.DruckerPrager` soil and refuses a bad value
in one line naming the option.
"""
import argparse

from geosph.core.errors import UserError
from geosph.core.materials import DruckerPrager

__all__ = ["add_material_options", "material_from", "retire_option"]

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


def add_material_options(group, defaults, notes=None):
    """Add the six material options to ``group`` with the scene's
    ``defaults`` (keys ``E, nu, rho, phi, psi, c``); ``notes`` adds a few
    words to an option's help (keyed as ``defaults``)."""
    notes = notes or {}
    for option, key, what, unit in OPTIONS:
        help = "%s%s (default %s)%s" % (
            what, " [%s]" % unit if unit else "", _number(defaults[key]),
            "; " + notes[key] if key in notes else "")
        group.add_argument(option, type=float, default=defaults[key],
                           dest=option[2:], metavar="X", help=help)


def material_from(options):
    """The :class:`DruckerPrager` soil of the parsed ``options``."""
    values = {key: getattr(options, option[2:])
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

