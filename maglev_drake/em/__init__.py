"""Electromagnetics: coils, inductances, circuits and forces, in numpy.

Mutual and self inductances of the SCMs and figure-eight ground coils (``inductance``), the
dynamic-circuit equations and virtual-work forces (``circuit``), the coil window and its
coupling tables used by the coupled model (``coil_window``), the coupled model itself (circuit
equations, SCM kinematics, window, steady state: ``coupled_model``) with its compiled float path
(``coupled_kernel``; its integration outside Drake is ``dynamics.coupled_floor``) and its
start-up currents over an irregular line (``offset_kernel``), the steady-state force tables and
their Fourier means (``force_tables``),
the paper's theory equilibrium (``equilibrium``), the moving-frame stiffness-damping matrix
H(Omega) (``harmonic_response``), coil currents replayed along a trajectory (``coil_replay``)
and guideway irregularity for table lookups (``coil_offsets``).

May import: :mod:`maglev_drake.config`, :mod:`maglev_drake.inputs` and ``maglev_drake.em``;
numpy, scipy, xarray, numba. Never Drake.
"""
