"""Ground-coil currents along a recorded vehicle trajectory (for the animation's coil colours).

The circuit of :mod:`maglev_drake.em.circuit` in flux-linkage form, for coil j of one side,

    L di_j/dt + R i_j = -dPhi_j/dt,    Phi_j(t) = sum_k M(x_k(t) - x_j, z_k(t)) I_k,

(x_k = x + X_k cos(gamma), z_k = z - X_k sin(gamma)) contains both the paper's v G I and the
motional EMF of heave and pitch. With Phi linear between two samples (step h) it integrates
exactly: i(t + h) = a i(t) - (1 - a) (Phi(t + h) - Phi(t)) / (R h), a = exp(-h / tau).
Coils sit at ``x_first + j pitch`` for every integer j (an unbounded line); M is kept where
|dx| < cut (the coupled model's window, where M is ~7e-5 of its peak: its cut-off leaves
current steps of that relative size). The record is preceded by ``pre_tau`` time constants of
the vehicle at its initial pose and speed, so t = 0 starts from the periodic steady state to
exp(-pre_tau), as the coupled model's ``initialize`` does.
"""

from __future__ import annotations

import math

import numpy as np

from maglev_drake.em.circuit import CoilParameters, coupling
from maglev_drake.em.coil_window import window_slots


def replay_currents(par: CoilParameters, x_first: float, cut: float, scm_x, scm_current, t, x,
                    z, pitch, v: float, pre_tau: float = 12.0):
    """Currents (A) of the coils near a trajectory, one side of the guideway.

    Parameters
    ----------
    par : CoilParameters
    x_first, cut : float
        Position of coil 0 (m) and coupling cut |dx| < cut (m).
    scm_x, scm_current : array_like (n,)
        SCM body X (m) and current I_k = polarity_k MMF (A).
    t, x, z, pitch : array_like (n_t,)
        Uniform sample times (s), body x (m), height (m, paper z down) and pitch (rad, nose up).
    v : float
        Speed before t[0] (m/s), for the steady start.

    Returns
    -------
    coil_x : ndarray (n_c,)
        Positions of the coils met (m).
    current : ndarray (n_t, n_c)
        Their currents at the samples (A).
    """
    t, x, z, pitch = (np.asarray(a, float) for a in (t, x, z, pitch))
    scm_x, scm_current = np.asarray(scm_x, float), np.asarray(scm_current, float)
    h = float(t[1] - t[0])
    n_pre = max(1, int(math.ceil(pre_tau * par.tau / h)))
    back = h * np.arange(n_pre, 0, -1)
    xx = np.concatenate([x[0] - v * back, x])
    zz = np.concatenate([np.full(n_pre, z[0]), z])
    pp = np.concatenate([np.full(n_pre, pitch[0]), pitch])
    xk = xx[:, None] + scm_x * np.cos(pp)[:, None]        # (T, n)
    zk = zz[:, None] - scm_x * np.sin(pp)[:, None]
    slots = np.arange(window_slots(par, cut - par.reach) + 1)
    jj = np.ceil((xk - cut - x_first) / par.pitch).astype(int)[..., None] + slots  # (T, n, S)
    j_lo = int(jj.min())
    coil_x = x_first + par.pitch * np.arange(j_lo, int(jj.max()) + 1)
    dx = xk[..., None] - (x_first + par.pitch * jj)
    m = coupling(par, dx, np.broadcast_to(zk[..., None], dx.shape), grad=False)
    m = np.where(np.abs(dx) < cut, m, 0.0) * scm_current[:, None]
    flux = np.zeros((len(xx), len(coil_x)))
    rows = np.broadcast_to(np.arange(len(xx))[:, None, None], jj.shape)
    np.add.at(flux, (rows, jj - j_lo), m)
    a = math.exp(-h / par.tau)
    gain = (1 - a) / (par.R * h)
    dflux = np.diff(flux, axis=0)
    i = np.zeros(len(coil_x))
    out = np.empty((len(t), len(coil_x)))
    for n in range(len(xx) - 1):
        i = a * i - gain * dflux[n]
        if n + 1 >= n_pre:
            out[n + 1 - n_pre] = i
    return coil_x, out
