"""Outputs: figures (one module per figure family), the report, diagram renderings.

``plots_forces`` (force tables, Figs. 5 and 7), ``plots_run`` (time series and spectra of runs,
Figs. 9-11), ``plots_sweep`` (Figs. 12-14), ``report`` (the reproduction and ``report.md``),
``graphviz`` (Drake diagrams as DOT/SVG).

May import: everything in the package except :mod:`maglev_drake.cli`.
"""
