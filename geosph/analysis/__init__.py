"""What a scene's run means: metrics, summaries and figures computed from
output files, and the closed-form references they are compared with.

* :mod:`~geosph.analysis.references`, :mod:`~geosph.analysis.earth_pressure`:
  Rankine, Coulomb, Arthur and Roscoe; kinematic limit-analysis bounds.
* :mod:`~geosph.analysis.fields`: stress-field quantities shared by scenes.
* :mod:`~geosph.analysis.column`, :mod:`~geosph.analysis.retaining_wall`,
  :mod:`~geosph.analysis.fault`: one scene each.

``geosph.analysis`` reads files and imports :mod:`geosph.io` and
:mod:`geosph.core` (materials; the wall-force analysis evaluates the
solver's own momentum terms on the output state); never :mod:`geosph.run`.
"""
