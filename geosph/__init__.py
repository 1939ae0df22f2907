"""geosph: large-deformation elastoplastic SPH for soils and weak rock, on
PySPH.

Plane-strain Drucker-Prager soil with non-associated flow, Bonet-Lok
kernel correction, wall boundaries that carry stress, and a damped
geostatic stage -- the method of *Fault propagation and surface rupture in
geologic materials with a meshfree continuum method*, written out in the
manual's theory page (``docs/theory.rst``).

Command line (``geosph``, module :mod:`geosph.cli`)::

    geosph list                       the scenes
    geosph run NAME [-h] [options]    run one (also under mpirun, --openmp)
    geosph analyse NAME DIR           redo a scene's metrics and figures
    geosph export DIR --format vtk|xdmf   write the output for ParaView
    pysph view DIR                    look at it in Mayavi (geosph[viewer])

Sub-packages (imports point down this list; ``docs/architecture.rst``):

:mod:`geosph.core`
    materials, constants, equations, integrator, scheme, geometry.
:mod:`geosph.io`
    output files, ParaView export, viewer configuration.
:mod:`geosph.analysis`
    metrics, summaries and figures from output files; references.
:mod:`geosph.run`
    the application base of scenes and what a run needs.

Scenes live in ``applications/``; ``docs/write_your_own_scene.rst`` shows
how to write one.
"""
__version__ = "0.1.0"
