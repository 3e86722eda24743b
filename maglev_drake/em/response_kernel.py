"""Compiled (numba) fast path of the moving-frame response H(Omega).

:meth:`maglev_drake.em.harmonic_response.SideResponse.response` (the numpy reference) builds
every SCM's first-order coil current G_k(s) on the s grid with ``force_tables.relaxation_filter``
(scipy's ``lfilter``) and then takes its products with M_z of every SCM. This kernel does the
same recursion, exact for forcing linear between the nodes,

    G[n] = e G[n-1] + b0 f[n] + b1 f[n-1],   e = exp(-r h), b0 = phi2, b1 = phi1 - phi2,
    phi1 = -expm1(-r h) / r,  phi2 = (h - phi1) / (r h),  r = 1/(v tau) + i Omega / v,
    f_k[n] = -(I_k / L) (dM_q/ds + m (i Omega / v) M_q)(s_n + X_k),

and accumulates sum_n G_k[n] M_z(s_n + X_l) as it goes, so no (n, ns) complex array is built:
~10x faster per Omega on this machine (bench/bench_design.py's profile), equal to the
reference to rounding (tests/test_harmonic_response.py: 1e-12 of the largest entry).
"""

from __future__ import annotations

import numpy as np
from numba import njit


def filter_coefficients(r: complex, h: float):
    """(e, b0, b1) of the recursion for rate ``r`` and step ``h``, computed as
    ``force_tables.relaxation_filter`` does (numpy's complex expm1)."""
    e = np.exp(-r * h)
    phi1 = -np.expm1(-r * h) / r
    phi2 = (h - phi1) / (r * h)
    return complex(e), complex(phi2), complex(phi1 - phi2)


@njit(cache=True)
def wake_products(ds, phi_q, phi_z, polarity, inv_l, emf, e, b0, b1):
    """sum_n G_k[n] M_z,l[n] (n_scm x n_scm complex; rows l, columns k) of the docstring.

    ``ds`` (n, ns): d/ds of M_q(s + X_k); ``phi_q`` (n, ns): M_q; ``phi_z`` (n, ns): M_z;
    ``inv_l`` = 1 / L; ``emf`` = m i Omega / v; ``e``, ``b0``, ``b1`` from
    :func:`filter_coefficients`.
    """
    n, ns = ds.shape
    out = np.zeros((n, n), np.complex128)
    for k in range(n):
        scale = -polarity[k] * inv_l
        g = 0.0 + 0.0j
        f_prev = 0.0 + 0.0j
        for m in range(ns):
            f = scale * (ds[k, m] + emf * phi_q[k, m])
            g = e * g + b0 * f + b1 * f_prev
            f_prev = f
            for l in range(n):
                out[l, k] += g * phi_z[l, m]
    return out
