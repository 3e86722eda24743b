"""The coil quantities of a compiled-engine run at record samples, from its step log.

Per sample t on step q (times T_q, T_q+1): the window's coil currents by the cubic Hermite of
their values and rates at the step's two ends (the Drake route's interpolation,
:func:`maglev_drake.em.coupled_kernel.window_forces_points`), the SCM forces fz, fx at the SCMs'
paper positions, and per side the Joule power and magnetic energy of the window's coils plus the
retired coils' pending energy W_r(t) = W_r(t_q) exp(-2 (t - t_q)/tau) and its loss 2 W_r / tau.
No pydrake: the rigid vehicle's compiled route imports none.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from maglev_drake.dynamics import compiled_engine as ce
from maglev_drake.em.coupled_kernel import window_forces_points


@njit(cache=True)
def _window_record(d, T, XA, XDA, XB, XDB, BASE, t, seg, pos, u, fz, fx, p_scm, joule, i2):
    """The coil quantities at the samples ``t`` (step ``seg[i]``, SCMs at paper ``pos`` (N, n,
    [x, z])), one side: per step, the window's log pair in its frame through
    :func:`window_forces_points`. Returns the samples done."""
    wgeo = d.geo.copy()
    W = int(d.line[3])
    woff = np.zeros(W if d.offsets.size else 0)
    xs, xds, ts = np.empty((2, XA.shape[1])), np.empty((2, XA.shape[1])), np.empty(2)
    i0 = 0
    while i0 < t.size:
        q = seg[i0]
        i1 = i0
        while i1 < t.size and seg[i1] == q:
            i1 += 1
        ce.place_window(d, BASE[q], wgeo, woff)
        xs[0], xs[1], xds[0], xds[1] = XA[q], XB[q], XDA[q], XDB[q]
        ts[0], ts[1] = T[q], T[q + 1]
        done = window_forces_points(d.table, wgeo, woff, u[i0:i1], ts, xs, xds, pos[i0:i1],
                                    ce.n_body(d), t[i0:i1], np.zeros(i1 - i0, np.int64),
                                    d.line[5], fz[i0:i1], fx[i0:i1], p_scm[i0:i1],
                                    joule[i0:i1], i2[i0:i1])
        if done < i1 - i0:
            return i0 + done
        i0 = i1
    return t.size


def _inputs(d: ce.EngineData, t) -> np.ndarray:
    """The ``scm_currents`` input (N, 2n) at times t: the quench programme of ``d.quench``
    (none, ``d.quench[0] < 0``: the constant currents, zero rates, without importing pydrake's
    QuenchSource module)."""
    if d.quench[0] < 0:
        return np.tile(np.concatenate([d.scm0, np.zeros_like(d.scm0)]), (len(t), 1))
    from maglev_drake.dynamics.systems.quench_source import quench_inputs

    return quench_inputs(d.scm0, int(d.quench[0]) + 1, d.quench[1], d.quench[2], t)


def coil_samples(d: ce.EngineData, er: ce.EngineRun, t, pos):
    """Per sample t (SCMs at paper ``pos`` (N, n, [x, z])): fz, fx (N, n, one side), and of
    both sides the Joule power and magnetic energy of the window's and the retired coils
    (module docstring)."""
    n, N = d.scm_x.size, len(t)
    seg = np.clip(np.searchsorted(er.t, t, side="right") - 1, 0, max(er.steps - 1, 0))
    fz, fx = np.zeros((N, n)), np.zeros((N, n))
    p_scm, joule, i2 = np.zeros(N), np.zeros(N), np.zeros(N)
    if er.steps > 0:
        _window_record(d, er.t, er.x, er.xd, er.x_end, er.xd_end, er.base, t, seg,
                       np.ascontiguousarray(pos), _inputs(d, t), fz, fx, p_scm, joule, i2)
    pend = er.pending[seg] * np.exp(-2.0 * (t - er.t[seg]) * d.inv_tau)
    return fz, fx, 2.0 * (joule + 2.0 * pend * d.inv_tau), d.line[6] * i2 + 2.0 * pend
