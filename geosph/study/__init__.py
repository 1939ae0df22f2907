"""Studies: many runs of one scene as one command (``geosph study``).

A study file (TOML) names a scene, the options every case shares, the
options that vary (the cases are their product) and the quantities to read
from each case's ``summary.json``.  The cases run through automan (PySPH's
automation companion: local cores or remote workers, finished cases
skipped), cut-off cases resume, and the results are one table
(``study.csv``, ``study.json``) and figures.  Kinds: ``sweep`` (a table
and figures against the varied options) and ``convergence`` (a ladder of
``dx``: errors against the reference case, Richardson estimates, cost
against error).  See ``docs/studies.rst``.

Modules: :mod:`~geosph.study.spec` (reading and checking the file),
:mod:`~geosph.study.tasks` (the automan tasks), :mod:`~geosph.study.case`
(the command run for each case), :mod:`~geosph.study.table`,
:mod:`~geosph.study.convergence`, :mod:`~geosph.study.figures`,
:mod:`~geosph.study.cli`.
"""
