"""Output files: listing and checking them (:mod:`geosph.io.files`), the
stress invariants read from them (:mod:`geosph.io.fields`), ParaView
export (:mod:`geosph.io.export`) and the ``pysph view`` configuration
(:mod:`geosph.io.viewer`).

``geosph.io`` imports only :mod:`geosph.core`.
"""
