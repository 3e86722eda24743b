"""Outputs: figures (one module per figure family), the report, pages and diagram renderings.

``plots_forces`` (force tables, Figs. 5 and 7), ``plots_run`` (time series and spectra of runs,
Figs. 9-11), ``plots_sweep`` (Figs. 12-14), ``plots_stability`` (damping against speed, root
locus), ``plots_scenarios`` (quench, irregularity), ``report`` (the reproduction and
``report.md``) with its sections ``report_stability``, ``report_coupled_sweep`` and
``report_scenarios`` (which share ``claims``: the paper's claims, the headline case; no section
imports ``report``), ``animation`` (a run as one Meshcat page), ``graphviz`` (Drake diagrams
as DOT/SVG).

May import: everything in the package except :mod:`maglev_drake.cli`.
"""
