"""Each particle's material: an index into the run's materials and the
constants the equations read, those of that material.

The equations (:mod:`geosph.core.equations`) read a particle's material
constants from its own properties, so one particle array can hold any
number of soils (layers, lenses): :data:`MATERIAL_PROPS`, set from the
particle's material, whose index in the run's materials
(:attr:`geosph.core.scheme.GeoScheme.materials`) is the integer property
:data:`MATERIAL_INDEX` (written to the output files, so a figure can show
the layers and a state read back gets its constants again).
"""
import numpy as np

__all__ = ["MATERIAL_PROPS", "MATERIAL_INDEX", "as_materials",
           "material_columns", "set_material"]

#: the material constants every soil particle (and every particle of a
#: bonded wall) carries, those of its own material
#: (:class:`~geosph.core.materials.DruckerPrager`'s attributes of the same
#: names; ``cs`` is its ``sound_speed``).  They are constant in a run, so
#: under MPI a ghost gets them with the halo and no refresh carries them
MATERIAL_PROPS = ["K", "G", "alpha_phi", "k_c", "alpha_psi", "cs"]
#: the integer property naming each particle's material: its index in
#: the run's materials
MATERIAL_INDEX = "material"


def as_materials(material, index, n):
    """``(materials, index)``: a tuple of materials and the index of each of
    ``n`` particles in it, from one material (``index`` then ignored) or
    a sequence of them with ``index`` (one number or one per particle)."""
    if hasattr(material, "sound_speed"):
        return (material,), np.zeros(n, dtype=np.int32)
    materials = tuple(material)
    if index is None:
        if len(materials) != 1:
            raise ValueError("%d materials and no index: say which "
                             "material each particle is (index=...)"
                             % len(materials))
        index = 0
    index = np.broadcast_to(np.asarray(index), (n,)).astype(np.int32)
    if n and (index.min() < 0 or index.max() >= len(materials)):
        raise ValueError("material index %d is invalid; valid: 0 .. %d "
                         "(%d materials)" % (
                             index.min() if index.min() < 0 else
                             index.max(), len(materials) - 1,
                             len(materials)))
    return materials, index


def material_columns(materials, index):
    """``{property: array}`` of the material constants
    (:data:`MATERIAL_PROPS`) of particles whose material is
    ``materials[index]`` (``index`` an integer array)."""
    attr = dict(zip(MATERIAL_PROPS, ("K", "G", "alpha_phi", "k_c",
                                     "alpha_psi", "sound_speed")))
    index = np.asarray(index, dtype=np.int64)
    return {p: np.array([getattr(m, attr[p]) for m in materials],
                        dtype=float)[index] for p in MATERIAL_PROPS}


def set_material(pa, material, index=None):
    """Give the particles of ``pa`` their material: the index property
    (:data:`MATERIAL_INDEX`) and the constants the equations read
    (:data:`MATERIAL_PROPS`), added where missing.  ``material``: one
    :class:`~geosph.core.materials.DruckerPrager`, or the run's materials
    with ``index`` (one number, or one per particle) into them.  Density
    and mass are not touched (:func:`geosph.core.geometry.soil_array`
    sets them)."""
    n = pa.get_number_of_particles()
    materials, index = as_materials(material, index, n)
    if MATERIAL_INDEX not in pa.properties:
        pa.add_property(MATERIAL_INDEX, type="int")
    pa.get(MATERIAL_INDEX, only_real_particles=False)[:] = index
    for p, v in material_columns(materials, index).items():
        if p not in pa.properties:
            pa.add_property(p)
        pa.get(p, only_real_particles=False)[:] = v
    return pa
