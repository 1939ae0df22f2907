"""geosph: large-deformation elastoplastic SPH for geomaterials on PySPH.

Layers (each uses only those before it): :mod:`geosph.materials`,
:mod:`geosph.equations`, :mod:`geosph.scheme`, :mod:`geosph.geometry`,
:mod:`geosph.settle`, :mod:`geosph.app`, :mod:`geosph.analysis`; the
command line is :mod:`geosph.cli` (``geosph run``).
"""
__version__ = "0.1.0"
