"""The solver's physics: materials (and soil layers), constants,
equations, integrator, scheme and particle geometry.

``geosph.core`` imports nothing else of geosph: a new physics term is an
``Equation`` in :mod:`geosph.core.equations` and is assembled by
:class:`geosph.core.scheme.GeoScheme` only for the scenes that need it.
The MPI halo of the equation groups (:mod:`geosph.core.parallel`) and the
GPU helpers (:mod:`geosph.core.gpu`) live here because the scheme builds
them into every step.
"""
