"""What a run needs around the solver: the application base
(:class:`~geosph.run.app.GeoApplication`), staged runs (settle, then load),
input checks, the run folder, restart and interruption, the run guard,
progress lines and the fidelity presets.

``geosph.run`` imports :mod:`geosph.core` and :mod:`geosph.io`; never
:mod:`geosph.analysis` (a scene calls its analysis itself).
"""
