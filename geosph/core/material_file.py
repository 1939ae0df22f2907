"""Layered soils: the layers of a scene, from the top of the soil down, and
the TOML material file that describes them.

A material file (read with Python's :mod:`tomllib`) holds one ``[[layer]]``
table per layer, from the top of the soil down::

    [[layer]]
    name = "sand"
    thickness = 2.0        # m; the last layer may omit it: to the base
    E = 26e6               # Young's modulus [Pa]
    nu = 0.3               # Poisson's ratio
    rho = 2000.0           # density [kg/m^3]
    phi = 30.0             # friction angle [deg]
    psi = 0.0              # dilation angle [deg]
    cohesion = 0.0         # [Pa]

    [[layer]]
    name = "clay"
    E = 10e6
    ...

Every key but ``thickness`` (of the last layer) is required; the values
are checked as :class:`~geosph.core.materials.DruckerPrager` checks them.
A layer may add a ``[layer.softening]`` table with ``phi_residual``,
``psi_residual`` [deg], ``cohesion_residual`` [Pa], ``strain_peak``,
``strain_residual`` (accumulated plastic strain at which softening starts
and at which the residual values are reached) and, optionally,
``reference_spacing`` [m] (the particle spacing the two strains were
calibrated at).  Those keys are read and checked here (residual values
at most the peak ones, ``strain_residual > strain_peak``); the solver
applies them (:class:`geosph.core.equations.StrainSoftening`).

A bad file is refused before any step, in one line naming the file, the
layer and the key (:class:`MaterialFileError`): an unknown key, a missing
value, a value out of range, layers thicker in sum than the soil.

:class:`Layers` answers what a scene needs of them: the material of a
particle at a given depth below the top of the soil
(:meth:`Layers.index_at`), the at-rest stress of a K0 start, and the
oedometric references of a layered column.  Six material options of a
scene (``--E`` ... ``--cohesion``) are the one-layer case
(:meth:`Layers.single`).
"""
import math
from dataclasses import dataclass
from typing import Optional

import numpy as np

from geosph.core.constants import GRAVITY
from geosph.core.errors import UserError
from geosph.core.materials import DruckerPrager

__all__ = ["Layer", "Layers", "Softening", "MaterialFileError",
           "read_material_file", "parse_layers", "LAYER_KEYS",
           "SOFTENING_KEYS"]

#: the keys of a ``[[layer]]`` table, in the order a file lists them
LAYER_KEYS = ("name", "thickness", "E", "nu", "rho", "phi", "psi",
              "cohesion", "softening")
#: the keys of a ``[layer.softening]`` table (``reference_spacing`` may be
#: left out)
SOFTENING_KEYS = ("phi_residual", "psi_residual", "cohesion_residual",
                  "strain_peak", "strain_residual", "reference_spacing")
#: the material keys and the :class:`DruckerPrager` field each fills
_MATERIAL = (("E", "E"), ("nu", "nu"), ("rho", "rho"), ("phi", "phi"),
             ("psi", "psi"), ("cohesion", "c"))
#: how DruckerPrager's messages begin for each field
_DP_NAMES = {"E": "E (Young's modulus)", "nu": "nu (Poisson's ratio)",
             "rho": "rho (density)", "phi": "phi (friction angle)",
             "psi": "psi (dilation angle)", "c": "c (cohesion)"}
#: thickness of a layer that reaches the base (tolerance of the sums)
_ROUND = 1e-9


class MaterialFileError(UserError):
    """A material file that cannot be used (one line: file, layer, key)."""


@dataclass(frozen=True)
class Softening:
    """The strain softening of a layer: its residual friction, dilation
    [deg] and cohesion [Pa], reached linearly between the accumulated
    plastic strains ``strain_peak`` and ``strain_residual``, the latter
    holding at the particle spacing ``reference_spacing`` [m] (``None``:
    at every spacing); applied by
    :class:`geosph.core.equations.StrainSoftening`."""
    phi_residual: float
    psi_residual: float
    cohesion_residual: float
    strain_peak: float
    strain_residual: float
    reference_spacing: Optional[float] = None

    def as_dict(self):
        return {k: getattr(self, k) for k in SOFTENING_KEYS
                if getattr(self, k) is not None}

    def residual_strain_at(self, dx):
        """The accumulated plastic strain at which a run at spacing ``dx``
        reaches the residual strength (theory eq. S2):
        ``strain_residual``, or with a ``reference_spacing`` the range
        above ``strain_peak`` scaled by ``reference_spacing / dx`` (the
        band's strain grows as the spacing shrinks; the energy it
        dissipates per unit area stays that of the reference)."""
        if self.reference_spacing is None:
            return float(self.strain_residual)
        return float(self.strain_peak + (self.strain_residual -
                                         self.strain_peak) *
                     self.reference_spacing / dx)


@dataclass(frozen=True)
class Layer:
    """One soil layer: its name, material, thickness [m] (``None``: down
    to the base of the soil) and the softening it asks for (if any)."""
    name: str
    material: DruckerPrager
    thickness: Optional[float] = None
    softening: Optional[Softening] = None

    def as_dict(self):
        """The layer as the keys of its ``[[layer]]`` table (JSON-ready)."""
        m = self.material
        out = dict(name=self.name, thickness=self.thickness, E=m.E,
                   nu=m.nu, rho=m.rho, phi=m.phi, psi=m.psi, cohesion=m.c)
        if self.softening is not None:
            out["softening"] = self.softening.as_dict()
        return out


class Layers:
    """The layers of a soil from its top down (a sequence of
    :class:`Layer`); every layer but the last has a thickness, the last
    reaches the base.

    The index of a layer is the index of its material in
    :attr:`materials`, which the particles' ``material`` property holds
    and the scheme is given
    (:meth:`geosph.core.scheme.GeoScheme.set_materials`).
    """

    def __init__(self, layers):
        layers = tuple(layers)
        if not layers:
            raise ValueError("no layer given")
        names = [l.name for l in layers]
        for i, l in enumerate(layers[:-1]):
            if l.thickness is None:
                raise ValueError("layer %d '%s' has no thickness; only the "
                                 "last layer may omit it" % (i + 1, l.name))
        for i, l in enumerate(layers):
            if names.index(l.name) != i:
                raise ValueError("layer %d: name '%s' is the name of layer "
                                 "%d too; give each layer its own name"
                                 % (i + 1, l.name, names.index(l.name) + 1))
        self.layers = layers

    @classmethod
    def single(cls, material, name="soil"):
        """One layer of ``material`` from the top to the base."""
        return cls([Layer(name, material)])

    def __len__(self):
        return len(self.layers)

    def __getitem__(self, i):
        return self.layers[i]

    def __iter__(self):
        return iter(self.layers)

    @property
    def materials(self):
        """The layers' materials, top first."""
        return tuple(l.material for l in self.layers)

    @property
    def softening(self):
        """The layers' :class:`Softening` (``None`` where a layer has
        none), top first: what
        :meth:`geosph.core.scheme.GeoScheme.set_materials` takes."""
        return tuple(l.softening for l in self.layers)

    @property
    def names(self):
        return tuple(l.name for l in self.layers)

    @property
    def slowest(self):
        """The material of the smallest sound speed (the softest wave:
        what bounds a settling time or a wall's speed; the scheme's time
        step takes the largest,
        :meth:`geosph.core.scheme.GeoScheme.timestep_material`)."""
        return min(self.materials, key=lambda m: m.sound_speed)

    @property
    def interfaces(self):
        """Depths below the top of the soil of the layers' bases but the
        last (the interfaces between layers) [m]."""
        return np.cumsum([l.thickness for l in self.layers[:-1]])

    def tops(self):
        """Depth of the top of each layer [m]."""
        return np.concatenate(([0.0], self.interfaces))

    def index_at(self, depth):
        """The layer (index into :attr:`materials`) of each particle at
        ``depth`` below the top of the soil [m] (a number or an array): a
        particle on an interface belongs to the layer below it, one above
        the top (negative depth) to the first, one below the last
        interface to the last."""
        depth = np.asarray(depth, dtype=float)
        return np.searchsorted(self.interfaces, depth,
                               side="right").astype(np.int32)

    def material_at(self, depth):
        """The material at one ``depth`` below the top [m]."""
        return self.materials[int(self.index_at(float(depth)))]

    def check_height(self, height, source="the material"):
        """Refuse (:class:`MaterialFileError`) layers that do not fit a soil
        ``height`` [m] high: thicker in sum than it, or ending above its
        base (the last layer's thickness given and short of the base)."""
        bottom = 0.0
        tol = _ROUND * max(height, 1.0)
        for i, l in enumerate(self.layers):
            if l.thickness is None:
                if bottom >= height - tol:
                    raise MaterialFileError(
                        "%s: layer %d '%s': the layers above it already "
                        "reach %g m below the top, the base of the %g m "
                        "soil: it has no room" % (source, i + 1, l.name,
                                                  bottom, height))
                return
            bottom += l.thickness
            if bottom > height + tol:
                raise MaterialFileError(
                    "%s: layer %d '%s': thickness %g m takes the layers to "
                    "%g m below the top, thicker in sum than the %g m soil"
                    % (source, i + 1, l.name, l.thickness, bottom, height))
        if bottom < height - tol:
            last = self.layers[-1]
            raise MaterialFileError(
                "%s: layer %d '%s': the layers end %g m below the top, above "
                "the base of the %g m soil; omit the last layer's thickness "
                "to take it to the base" % (source, len(self.layers),
                                            last.name, bottom, height))

    def vertical_stress(self, depth, g=GRAVITY):
        """``sigma_v`` [Pa] (compression negative) of the layers' weight
        above ``depth`` [m]: ``-g sum rho_i h_i``."""
        depth = np.asarray(depth, dtype=float)
        if len(self.layers) == 1:
            return -self.layers[0].material.rho * g * depth
        tops = self.tops()
        bottoms = np.concatenate((self.interfaces, [np.inf]))
        load = np.zeros_like(depth)
        for l, t, b in zip(self.layers, tops, bottoms):
            load = load + l.material.rho * np.clip(depth - t, 0.0, b - t)
        return -g * load

    def at_rest_stress(self, depth, k0="material", g=GRAVITY, surface=0.0):
        """A K0 start of the layered soil, ``(s00, s11, s22, s01)`` as
        :func:`geosph.core.geometry.at_rest_stress` (its ``k0`` choices)
        with each particle's ratio that of its own layer, under the
        vertical stress of all the layers above it
        (:meth:`vertical_stress`).  ``surface``: the depth [m] below the
        top of the soil of the ground surface above each particle (a
        slope's surface falls below its crest, the layers' top): only the
        layers between it and the particle weigh on it."""
        from geosph.core.geometry import at_rest_stress
        depth = np.asarray(depth, dtype=float)
        if len(self.layers) == 1:
            return at_rest_stress(self.layers[0].material, depth - surface,
                                  k0, g)
        sv = self.vertical_stress(depth, g) - self.vertical_stress(surface, g)
        k = np.zeros_like(sv)
        index = self.index_at(depth)
        for i, l in enumerate(self.layers):
            here = index == i
            m = l.material
            if k0 == "jaky":
                k[here] = m.k0_jaky
            elif k0 == "material":
                k[here] = m.k0_oedometric(sv[here])
            else:
                k[here] = float(k0)
        return k * sv, sv, k * sv, 0.0

    def oedometric_settlement(self, height, z=0.0, g=GRAVITY):
        """Settlement [m] of the level at depth ``z`` of a column
        ``height`` high under its own weight, loaded oedometrically: the
        sum over the layers below ``z`` of ``int sigma_v / M_i`` (one
        layer: :meth:`DruckerPrager.oedometric_settlement`, which also
        follows the cone).  Several layers: each must stay elastic
        (``ValueError`` where a layer's vertical stress reaches its
        oedometric yield stress)."""
        if len(self.layers) == 1:
            return self.layers[0].material.oedometric_settlement(height, z, g)
        tops = self.tops()
        bottoms = np.concatenate((self.interfaces, [height]))
        total = 0.0
        for l, t, b in zip(self.layers, tops, bottoms):
            m = l.material
            s_bottom = -float(self.vertical_stress(b, g))
            if s_bottom > m.oedometric_yield_stress:
                raise ValueError(
                    "layer '%s' yields under oedometric loading (|sigma_v| "
                    "%.4g Pa at its base, yield %.4g Pa): the layered "
                    "settlement is elastic only" % (
                        l.name, s_bottom, m.oedometric_yield_stress))
            lo, hi = max(z, t), b
            if hi <= lo:
                continue
            s_lo = -float(self.vertical_stress(lo, g))
            s_hi = -float(self.vertical_stress(hi, g))
            total += 0.5 * (s_lo + s_hi) * (hi - lo) / m.M
        return total

    def as_dict(self):
        """The layers as JSON-ready dicts, top first."""
        return [l.as_dict() for l in self.layers]


# -- the material file -----------------------------------------------------
def _is_number(v):
    return isinstance(v, (int, float)) and not isinstance(v, bool)


def _number(where, key, value, ok, valid):
    """``value`` as a float, refused in one line unless a finite number
    for which ``ok`` holds."""
    if not _is_number(value):
        raise MaterialFileError("%s: key '%s' = %r is not a number; valid: "
                                "%s" % (where, key, value, valid))
    value = float(value)
    if not (math.isfinite(value) and ok(value)):
        raise MaterialFileError("%s: key '%s' = %g is invalid; valid: %s"
                                % (where, key, value, valid))
    return value


def _material(where, values, keys=None):
    """The :class:`DruckerPrager` of ``values`` (DruckerPrager's fields),
    its refusal in one line naming the file's key (``keys`` maps a field
    to the key named, the layer's own keys by default)."""
    keys = keys or {field: key for key, field in _MATERIAL}
    for field, value in values.items():
        if not _is_number(value):
            raise MaterialFileError("%s: key '%s' = %r is not a number"
                                    % (where, keys[field], value))
    try:
        return DruckerPrager(**values)
    except ValueError as e:
        text = str(e)
        if text.startswith("phi = 0 and c = 0"):
            raise MaterialFileError(
                "%s: keys '%s' = 0 and '%s' = 0 leave the material no "
                "strength; valid: %s > 0 or %s > 0" % (
                    where, keys["phi"], keys["c"], keys["phi"], keys["c"]))
        for field, name in _DP_NAMES.items():
            if text.startswith(name):
                rest = text[len(name):].replace(
                    "c >= 0", keys["c"] + " >= 0")
                raise MaterialFileError("%s: key '%s'%s"
                                        % (where, keys[field], rest))
        raise MaterialFileError("%s: %s" % (where, text))


def _unknown(where, table, allowed, what):
    for key in table:
        if key not in allowed:
            raise MaterialFileError(
                "%s: unknown key '%s'; valid keys of %s: %s"
                % (where, key, what, ", ".join(allowed)))


def _softening(where, table, material):
    """The checked :class:`Softening` of a ``[layer.softening]`` table."""
    where = where + " [softening]"
    if not isinstance(table, dict):
        raise MaterialFileError("%s: must be a table ([layer.softening])"
                                % where)
    _unknown(where, table, SOFTENING_KEYS, "[layer.softening]")
    for key in SOFTENING_KEYS[:-1]:
        if key not in table:
            raise MaterialFileError("%s: key '%s' is missing (required: %s)"
                                    % (where, key,
                                       ", ".join(SOFTENING_KEYS[:-1])))
    m = material
    phi_r = _number(where, "phi_residual", table["phi_residual"],
                    lambda v: 0.0 <= v <= m.phi,
                    "0 <= phi_residual <= phi = %g degrees" % m.phi)
    psi_top = min(m.psi, phi_r)
    psi_r = _number(where, "psi_residual", table["psi_residual"],
                    lambda v: 0.0 <= v <= psi_top,
                    "0 <= psi_residual <= min(psi, phi_residual) = %g "
                    "degrees" % psi_top)
    c_r = _number(where, "cohesion_residual", table["cohesion_residual"],
                  lambda v: 0.0 <= v <= m.c,
                  "0 <= cohesion_residual <= cohesion = %g Pa" % m.c)
    # the residual material must itself be one (strength left)
    _material(where, dict(E=m.E, nu=m.nu, rho=m.rho, phi=phi_r, psi=psi_r,
                          c=c_r),
              keys=dict(E="E", nu="nu", rho="rho", phi="phi_residual",
                        psi="psi_residual", c="cohesion_residual"))
    peak = _number(where, "strain_peak", table["strain_peak"],
                   lambda v: v >= 0.0, "strain_peak >= 0")
    residual = _number(where, "strain_residual", table["strain_residual"],
                       lambda v: v > peak,
                       "strain_residual > strain_peak = %g" % peak)
    spacing = None
    if "reference_spacing" in table:
        spacing = _number(where, "reference_spacing",
                          table["reference_spacing"], lambda v: v > 0.0,
                          "reference_spacing > 0 m")
    return Softening(phi_r, psi_r, c_r, peak, residual, spacing)


def _layer(source, i, table, last):
    """The checked :class:`Layer` of the ``i``-th ``[[layer]]`` table."""
    where = "%s: layer %d" % (source, i + 1)
    if not isinstance(table, dict):
        raise MaterialFileError("%s: must be a table ([[layer]])" % where)
    name = table.get("name")
    if name is not None:
        if not isinstance(name, str) or not name.strip():
            raise MaterialFileError("%s: key 'name' = %r is invalid; valid: "
                                    "a non-empty string" % (where, name))
        where = "%s '%s'" % (where, name)
    _unknown(where, table, LAYER_KEYS, "[[layer]]")
    required = ["name"] + ([] if last else ["thickness"]) + \
        [key for key, _ in _MATERIAL]
    for key in required:
        if key not in table:
            why = " (only the last layer may omit it)" \
                if key == "thickness" else ""
            raise MaterialFileError("%s: key '%s' is missing%s"
                                    % (where, key, why))
    thickness = None
    if "thickness" in table:
        thickness = _number(where, "thickness", table["thickness"],
                            lambda v: v > 0.0, "thickness > 0 m")
    material = _material(where, {field: table[key]
                                 for key, field in _MATERIAL})
    softening = None
    if "softening" in table:
        softening = _softening(where, table["softening"], material)
    return Layer(name, material, thickness, softening)


def parse_layers(data, source="the material file", soil_height=None):
    """The :class:`Layers` of a material file's parsed TOML ``data`` (a
    dict), refused in one line (:class:`MaterialFileError`, naming
    ``source``, the layer and the key); ``soil_height`` [m] also checks
    that they fit the soil (:meth:`Layers.check_height`)."""
    for key in data:
        if key != "layer":
            raise MaterialFileError(
                "%s: unknown key '%s' at the top; valid: [[layer]] tables"
                % (source, key))
    tables = data.get("layer")
    if tables is None:
        raise MaterialFileError("%s: no [[layer]] table; give one per layer, "
                                "from the top of the soil down" % source)
    if not isinstance(tables, list):
        raise MaterialFileError("%s: 'layer' must be an array of tables: "
                                "write [[layer]], one per layer" % source)
    if not tables:
        raise MaterialFileError("%s: no [[layer]] table" % source)
    layers = [_layer(source, i, t, i == len(tables) - 1)
              for i, t in enumerate(tables)]
    names = [l.name for l in layers]
    for i, name in enumerate(names):
        if names.index(name) != i:
            raise MaterialFileError(
                "%s: layer %d '%s': key 'name': layer %d has that name too; "
                "give each layer its own name" % (source, i + 1, name,
                                                  names.index(name) + 1))
    out = Layers(layers)
    if soil_height is not None:
        out.check_height(soil_height, source)
    return out


def read_material_file(path, soil_height=None):
    """The :class:`Layers` of the TOML material file ``path`` (module
    docstring), refused in one line (:class:`MaterialFileError`) when it
    cannot be read or is not a valid one; ``soil_height`` [m]: the
    soil's height, which the layers must fit."""
    import tomllib
    try:
        with open(path, "rb") as f:
            data = tomllib.load(f)
    except FileNotFoundError:
        raise MaterialFileError("%s: no such file" % path)
    except IsADirectoryError:
        raise MaterialFileError("%s: is a folder, not a material file"
                                % path)
    except OSError as e:
        raise MaterialFileError("%s: cannot be read (%s)"
                                % (path, e.strerror or e))
    except tomllib.TOMLDecodeError as e:
        raise MaterialFileError("%s: not valid TOML: %s" % (path, e))
    except UnicodeDecodeError:
        raise MaterialFileError("%s: not valid TOML: not UTF-8 text" % path)
    return parse_layers(data, path, soil_height)
