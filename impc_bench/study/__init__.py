"""Studies: a configuration composed (``compose``) and resolved into runs (``plan``), one run executed
(``episode``: robot, plant, controller wired), tuning trials (``objectives``, ``tuning``), sweeps in a
subprocess (``multirun``), many runs in one table with statistics (``aggregate``) and the regression check
(``regress``).

Layer: imports config, sim, controllers, qp and util; never results or the entry points.
"""
