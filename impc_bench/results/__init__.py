"""Results: a run's files (``run_files``: timeseries.csv, summary.json), every figure (``plots``,
``figures``, ``robots_figures``, ``robustness_figures``) and the report (``report``), from recorded data only.

Layer: imports study, sim, config and util; never the entry points.
"""
