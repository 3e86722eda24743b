"""Compiled first-order relaxation filter: the coil current of one SCM passing, row by row.

:func:`maglev_drake.em.force_tables.relaxation_filter` solves di/ds = -a i + f(s), i = 0 before
the first sample, exactly for f linear between samples spaced h:
i[n] = e i[n-1] + b0 f[n] + b1 f[n-1] (coefficients
:func:`~maglev_drake.em.force_tables.relaxation_coefficients`), with ``scipy.signal.lfilter``
in direct form II transposed: y[n] = z + b0 f[n], z = f[n] b1 - y[n] a1 (a1 = -e, z = 0 at
the start). :func:`relaxation_rows` is that loop compiled, the same operations in the same
order, so its rows equal lfilter's bit for bit (``tests/test_sweep_fast.py``) for a real decay
rate a without importing scipy.signal (~1 s of a core: the steady currents that start a run at
constant speed, in every worker of a sweep).
"""

from __future__ import annotations

import numpy as np
from numba import njit

from maglev_drake.em.force_tables import relaxation_coefficients


@njit(cache=True)
def _filter(b0, b1, a1, f, out):
    """Rows of ``f`` through lfilter's first-order section [b0, b1] / [1, a1] into ``out``."""
    for r in range(f.shape[0]):
        z = 0.0
        for n in range(f.shape[1]):
            x = f[r, n]
            y = z + b0 * x
            z = x * b1 - y * a1
            out[r, n] = y


def relaxation_rows(f: np.ndarray, a: float, h: float) -> np.ndarray:
    """:func:`~maglev_drake.em.force_tables.relaxation_filter` of the real rows ``f`` (nr, ns)
    for a real decay rate ``a`` (1/m) and step ``h`` (m)."""
    b0, b1, e = relaxation_coefficients(a, h)
    f = np.ascontiguousarray(f, dtype=float)
    out = np.empty_like(f)
    _filter(float(b0), float(b1), -float(e), f, out)
    return out
