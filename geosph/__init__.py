"""geosph: large-deformation elastoplastic SPH for soils and weak rock, on
PySPH.

Plane-strain Drucker-Prager soil with non-associated flow, Bonet-Lok
kernel correction, wall boundaries that carry stress, and a damped
geostatic stage -- the method of *Fault propagation and surface rupture in
geologic materials with a meshfree continuum method* (``shared/SPEC.md``
is the formulation contract).

Command line (``geosph``, module :mod:`geosph.cli`)::

    geosph run                        list the scenes
    geosph run NAME [-h] [options]    run one (also under mpirun, --openmp)
    geosph analyse NAME DIR           redo a scene's metrics and figures
    geosph export DIR --format vtk|xdmf   write the output for ParaView
    pysph view DIR                    look at it in Mayavi (geosph[viewer])

Modules, each using only those before it:

:mod:`geosph.materials`
    ``DruckerPrager`` material constants and checks; earth-pressure and
    band-angle references.
:mod:`geosph.equations`
    one PySPH ``Equation`` per physics term (velocity gradient, stress
    update, momentum, wall extrapolation and friction, damping).
:mod:`geosph.parallel`, :mod:`geosph.gpu`
    the thin MPI halo and the OpenCL/CUDA path.
:mod:`geosph.scheme`
    ``GeoScheme``: assembles only the terms a scene needs; symplectic
    Euler, CFL time step.
:mod:`geosph.geometry`
    particle lattices for soil bodies and wall layers.
:mod:`geosph.settle`
    the geostatic stage (``KineticEnergySettling``) and saved states.
:mod:`geosph.restart`, :mod:`geosph.validate`
    safe output, interruption and resume; checks of user input (one-line
    refusals).
:mod:`geosph.guard`, :mod:`geosph.progress`
    run guard (stops unstable runs) and progress lines (stage, time left,
    live quantity).
:mod:`geosph.analysis`, :mod:`geosph.retaining`, :mod:`geosph.fault`,
:mod:`geosph.fault_plots`
    post-processing from output files.
:mod:`geosph.export`, :mod:`geosph.viewer`
    ParaView export and the ``pysph view`` configuration.
:mod:`geosph.app`, :mod:`geosph.fidelity`, :mod:`geosph.stages`
    ``GeoApplication``, the base class of scenes; the ``--fidelity``
    presets from the measured trade-off studies; the two-stage (settle,
    then load) driver.

Scenes live in ``applications/`` (``geostatic_column``,
``retaining_wall``, ``slope_self_weight``, ``fault_propagation``);
``docs/write_your_own_scene.rst`` shows how to write one.
"""
__version__ = "0.1.0"
