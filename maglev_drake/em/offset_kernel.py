"""The single-SCM current kernel at many heights: the start-up currents of an irregular line.

:func:`maglev_drake.em.coupled_model.steady_currents` superposes, per coil j and SCM k, the
single-SCM response kernel at the relative height z_k - delta_j. On a smooth line that is 4
heights (one per SCM, cached); on an irregular line every coil has its own offset delta_j, so
every line has its own ~17 heights and each costs a closed-form coupling evaluation on the
kernel's grid (~30 ms): ~0.5 s per line, most of a Monte Carlo line's wall time.

Here the forcing row f(s; z) = -dM/dx(s, z) / L (1/m per SCM ampere, s = x_scm - x_coil on
the kernel's grid) is interpolated in z from rows at the nodes z_n = n h_z (h_z =
:data:`NODE_STEP`, 1 mm), kept per process, by the 4-point Lagrange (cubic) formula in
u = z / h_z - floor(z / h_z), nodes n - 1 .. n + 2:

    f(s; z) ~ sum_m w_m(u) f(s; z_{n+m}),   w = (-u(u-1)(u-2)/6, (u+1)(u-1)(u-2)/2,
                                               -(u+1)u(u-2)/2, (u+1)u(u-1)/6).

The kernel is then the same relaxation filter of the row (di/ds = -i / (v tau) + f), linear
in f, so the kernel's error is the filtered forcing error. The cubic's error is
h_z^4 max|d^4 f / dz^4| / 24: measured 1.5e-9 of the peak forcing at 1 mm (3.8e-7 at 4 mm,
1.7e-8 at 2 mm) over SCM heights -20..100 mm, and the start-up currents' error is below 1e-8
of their peak (tests/test_montecarlo_startup.py, against the exact per-height kernel). A node
row is exact at its node (the weights are 1, 0, 0, 0 there), and rows are shared by every line
of a process: a Monte Carlo's lines after the first few cost no coupling evaluation at all.
"""

from __future__ import annotations

import functools

import numpy as np

from maglev_drake.em.circuit import CoilParameters, forcing_row

NODE_STEP = 1e-3    # m: the height nodes' spacing (error budget: module docstring)


@functools.lru_cache(maxsize=256)
def _node_row(par: CoilParameters, n: int, grid: tuple) -> np.ndarray:
    """:func:`~maglev_drake.em.circuit.forcing_row` at node height n :data:`NODE_STEP`, kept
    per process (256 nodes cover +-128 mm)."""
    return forcing_row(par, n * NODE_STEP, grid)


def cubic_weights(u: np.ndarray) -> np.ndarray:
    """The 4-point Lagrange weights (len(u), 4) of nodes n - 1 .. n + 2 at fraction u in
    [0, 1) past node n."""
    u = np.asarray(u, float)[:, None]
    return np.hstack([-u * (u - 1) * (u - 2) / 6, (u + 1) * (u - 1) * (u - 2) / 2,
                      -(u + 1) * u * (u - 2) / 2, (u + 1) * u * (u - 1) / 6])


def interpolated_forcing(par: CoilParameters, z: np.ndarray, grid: tuple) -> np.ndarray:
    """Forcing rows (len(z), ns) at heights ``z`` (m, paper down) by the cubic in height
    (module docstring)."""
    z = np.asarray(z, float)
    n = np.floor(z / NODE_STEP).astype(int)
    w = cubic_weights(z / NODE_STEP - n)
    out = np.zeros((z.size, len(np.arange(*grid))))
    for i in range(z.size):
        for m in range(4):
            out[i] += w[i, m] * _node_row(par, int(n[i]) + m - 1, grid)
    return out


def interpolated_kernel(par: CoilParameters, v: float, z: np.ndarray, grid: tuple) -> np.ndarray:
    """The single-SCM current kernel (len(z), ns; A per SCM ampere) at heights ``z``, from the
    interpolated forcing: the drop-in of :func:`maglev_drake.em.coupled_model._kernel` for many
    heights."""
    from maglev_drake.em.relaxation_kernel import relaxation_rows   # numba: when running

    s = np.arange(*grid)
    return relaxation_rows(interpolated_forcing(par, z, grid), 1.0 / (v * par.tau), s[1] - s[0])
