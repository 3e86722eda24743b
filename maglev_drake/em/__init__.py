"""Electromagnetics: coils, inductances, circuits and forces, in numpy.

Mutual and self inductances of the SCMs and figure-eight ground coils (``inductance``), the
dynamic-circuit equations and virtual-work forces (``circuit``), the coil window and its
coupling tables used by the coupled model (``coil_window``), the steady-state force tables and
their Fourier means (``force_tables``) and the paper's theory equilibrium (``equilibrium``).

May import: :mod:`maglev_drake.config` and ``maglev_drake.em``; numpy, scipy, xarray. Never Drake.
"""
