"""Compiled (numba) float fast path of the coupled model's evaluation.

The same equations as the numpy reference
:func:`maglev_drake.em.coupled_model.evaluate` (which is tested against
``circuit.py``), in one loop over the SCMs and their window slots, with the bicubic lookup of
:class:`maglev_drake.em.coil_window.CouplingTable` inlined (same table, same B-spline weights,
the same sums in the same order; the coefficients stored z-major, so that the samples of one
height band lie together in memory as the SCMs move along x):
for SCM k at x_k = x + X_k cos(pitch), z_k = z - X_k sin(pitch) and coil j of its window,

    g_jk = (dM/dx, dM/dz, M)(x_k - x_j, z_k - delta_j)             (tapered table)
    di_j/dt [kA/s] = -i_j / tau + sum_k g_jk . (-I_k x_dot_k, -I_k z_dot_k [motional], -dI_k/dt) / L
    F_{x,z;k} = I_k sum_j i_j dM_jk/d(x, z),   S_k = sum_j i_j M_jk

(I_k in A, dI_k/dt in A/s, i in A; the state is kA). It returns False, with nothing
meaningful written, when a slot's height leaves the table's z range: the caller then uses the
reference (the table falls back to the exact closed form there). ``tests/test_coupled_fast.py``
checks it against the reference to 1e-12 relative.

:func:`window_forces` is the same force computation for many sampled states at once, with the
window currents interpolated from an integrator's step log (cubic Hermite of state and
derivative): the fast recording of a coupled run. :func:`evaluate_points` and
:func:`window_forces_points` are the same for SCMs given by their own positions and velocities
(SCMs on bogies, :mod:`maglev_drake.dynamics.compiled_suspended`): the rigid body's forms compute
x_k, z_k (and x_dot_k, z_dot_k) and call the same per-SCM terms.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

KA = 1e3


@njit(cache=True, inline="always")
def _bspline(t, w):
    t2 = t * t
    t3 = t2 * t
    u = 1.0 - t
    w[0] = u * u * u / 6.0
    w[1] = (3 * t3 - 6 * t2 + 4) / 6.0
    w[2] = (-3 * t3 + 3 * t2 + 3 * t + 1) / 6.0
    w[3] = t3 / 6.0


@njit(cache=True)
def _window(tab, geo, xk, zk, offsets, wx, wz, j_out, g_out, need_m=True):
    """Slots of the SCM at paper (xk, zk): coil indices (j_out, -1 off the line) and g
    (n_slots, 3). False when a height is outside the table. ``tab``: the table's coefficients
    z-major (:func:`maglev_drake.em.coupled_model.kernel_args`). ``need_m`` False: the
    mutual inductance itself (g[:, 2], which only multiplies the SCM current's rate) is left
    at 0 and not evaluated (a third of the sums of a constant-current SCM)."""
    x_first, pitch_c, cut, n_coils, n_slots = geo[0], geo[1], geo[2], int(geo[3]), int(geo[4])
    tx0, thx, tz0, thz, nz, iz_max, steps = (geo[5], geo[6], geo[7], geo[8], int(geo[9]),
                                             int(geo[10]), int(geo[11]))
    nx = tab.shape[0] // nz
    j0 = math.ceil((xk - cut - x_first) / pitch_c)
    delta = xk - x_first - pitch_c * j0
    ux = (delta - tx0) / thx
    ix = int(ux)
    _bspline(ux - ix, wx)
    have_z = False
    iz = 0
    for m in range(n_slots):
        j = j0 + m
        if j < 0 or j >= n_coils:
            j_out[m] = -1
            continue
        j_out[m] = j
        if offsets.size > 0 or not have_z:
            zz = zk - offsets[j] if offsets.size > 0 else zk
            uz = (zz - tz0) / thz
            iz = int(uz)
            if iz < 1 or iz > iz_max:
                return False
            _bspline(uz - iz, wz)
            have_z = True
        base = (iz - 1) * nx + ix - steps * m - 1     # z-major: coefficient (x, z) at z nx + x
        g0 = g1 = g2 = 0.0
        for a in range(4):
            row = base + a
            for b in range(4):
                w = wx[a] * wz[b]
                g0 += w * tab[row + b * nx, 0]
                g1 += w * tab[row + b * nx, 1]
                if need_m:     # loop-invariant: the compiler takes it out of the loop
                    g2 += w * tab[row + b * nx, 2]
        g_out[m, 0] = g0
        g_out[m, 1] = g1
        g_out[m, 2] = g2
    return True


@njit(cache=True, inline="always")
def _scm_terms(tab, geo, offsets, inv_L, motional, i_ka, xk, zk, xdk, zdk, cur_kat, dcur, k, wx,
               wz, J, g, rate, f):
    """SCM k at paper (xk, zk) moving at (xdk, zdk), current ``cur_kat`` (kAt) changing at
    ``dcur`` (kAt/s): its EMF added to ``rate``, its row of ``f``. False off the table."""
    if not _window(tab, geo, xk, zk, offsets, wx, wz, J, g, dcur != 0.0):
        return False
    cur = cur_kat * KA
    a0 = -cur * inv_L / KA
    a1 = a0 * motional
    a2 = -dcur * inv_L
    sx = sz = sm = 0.0
    for m in range(int(geo[4])):
        j = J[m]
        if j < 0:
            continue
        ij = i_ka[j]
        sx += ij * g[m, 0]
        sz += ij * g[m, 1]
        sm += ij * g[m, 2]
        rate[j] += g[m, 0] * (xdk * a0) + g[m, 1] * (zdk * a1) + g[m, 2] * a2
    fs = cur * KA
    f[k, 0] = sx * fs
    f[k, 1] = sz * fs
    f[k, 2] = sm
    f[k, 3] = xdk
    f[k, 4] = zdk
    return True


@njit(cache=True)
def evaluate_fast(tab, geo, scm_x, offsets, inv_tau, inv_L, motional, i_ka, x, z, pitch, x_dot,
                  z_dot, pitch_dot, u, rate, f):
    """One evaluation into ``rate`` (n_coils, kA/s) and ``f`` (n, 5): F_x, F_z, S_k (A H),
    x_dot_k, z_dot_k. ``geo`` packs the line and table constants (:func:`pack`), ``u`` the
    ``scm_currents`` input (2n). Returns False when a height leaves the table."""
    n = scm_x.size
    n_slots = int(geo[4])
    wx, wz, J, g = np.empty(4), np.empty(4), np.empty(n_slots, np.int64), np.empty((n_slots, 3))
    c, s = math.cos(pitch), math.sin(pitch)
    for j in range(i_ka.size):
        rate[j] = -i_ka[j] * inv_tau
    for k in range(n):
        X = scm_x[k]
        if not _scm_terms(tab, geo, offsets, inv_L, motional, i_ka, x + c * X, z - s * X,
                          x_dot - s * pitch_dot * X, z_dot - c * pitch_dot * X, u[k], u[n + k],
                          k, wx, wz, J, g, rate, f):
            return False
    return True


@njit(cache=True)
def evaluate_points(tab, geo, offsets, inv_tau, inv_L, motional, i_ka, xk, zk, xdk, zdk, u,
                    rate, f):
    """:func:`evaluate_fast` for SCMs at paper positions ``xk``, ``zk`` moving at ``xdk``,
    ``zdk`` (n each), wherever they ride (a bogie: :mod:`maglev_drake.dynamics.compiled_suspended`)."""
    n = xk.size
    n_slots = int(geo[4])
    wx, wz, J, g = np.empty(4), np.empty(4), np.empty(n_slots, np.int64), np.empty((n_slots, 3))
    for j in range(i_ka.size):
        rate[j] = -i_ka[j] * inv_tau
    for k in range(n):
        if not _scm_terms(tab, geo, offsets, inv_L, motional, i_ka, xk[k], zk[k], xdk[k],
                          zdk[k], u[k], u[n + k], k, wx, wz, J, g, rate, f):
            return False
    return True


@njit(cache=True)
def evaluate_3dof(tab, geo, scm_x, offsets, inv_tau, inv_L, motional, plant_state, i_ka, u,
                  rate, f, tau):
    """:func:`evaluate_fast` from a 3-DOF plant state ``[x, z_d, theta_d, x_dot, z_dot_d,
    theta_dot_d]`` (paper z = -z_d, pitch = -theta_d) to ``rate``, ``f`` and the generalized
    force J^T F of both sides into ``tau`` (3): [0, -2 sum_k F_z,k, 2 cos(pitch) sum_k X_k
    F_z,k]. Returns False where a height leaves the table (outputs then not meaningful)."""
    pitch = -plant_state[2]
    if not evaluate_fast(tab, geo, scm_x, offsets, inv_tau, inv_L, motional, i_ka,
                         plant_state[0], -plant_state[1], pitch, plant_state[3],
                         -plant_state[4], -plant_state[5], u, rate, f):
        return False
    ftot = 0.0
    mom = 0.0
    for k in range(scm_x.size):
        ftot += f[k, 1]
        mom += scm_x[k] * f[k, 1]
    tau[0] = 0.0
    tau[1] = -2.0 * ftot
    tau[2] = 2.0 * math.cos(pitch) * mom
    return True


@njit(cache=True)
def evaluate_batch(tab, geo, scm_x, offsets, inv_tau, inv_L, motional, plant_state, index,
                   v_index, i_ka, U, active, rate, f, tau, ok):
    """:func:`evaluate_3dof` for N vehicles on their own coil lines: vehicle v's plant state
    at ``plant_state[index[v]]``, currents ``i_ka`` and ``rate`` (N n_coils, vehicle-major),
    inputs ``U`` (N, 2n), ``f`` (N, n, 5), its generalized force into ``tau`` at
    ``v_index[v]``. An inactive vehicle gets zero rates and force; ``ok[v]`` False where
    vehicle v left the table (its outputs are then not meaningful)."""
    nc = int(geo[3])
    tau_v = np.empty(3)
    for v in range(index.shape[0]):
        rv = rate[v * nc:(v + 1) * nc]
        ok[v] = True
        if not active[v]:
            rv[:] = 0.0
            f[v] = 0.0
            for c in range(3):
                tau[v_index[v, c]] = 0.0
            continue
        ok[v] = evaluate_3dof(tab, geo, scm_x, offsets, inv_tau, inv_L, motional,
                              plant_state[index[v]], i_ka[v * nc:(v + 1) * nc], U[v], rv, f[v],
                              tau_v)
        for c in range(3):
            tau[v_index[v, c]] = tau_v[c]


@njit(cache=True)
def _step_gram(x_log, xd_log, q, h, coil0, n_coils, gram, cj):
    """Gram matrix ``gram`` (4, 4, upper triangle) of the coils' Hermite data
    (x_q, h xd_q, x_q+1, h xd_q+1) on step q: sum_j i_j^2 = w^T G w."""
    gram[:] = 0.0
    for j in range(n_coils):
        c = coil0 + j
        cj[0] = x_log[q, c]
        cj[1] = h * xd_log[q, c]
        cj[2] = x_log[q + 1, c]
        cj[3] = h * xd_log[q + 1, c]
        for a in range(4):
            for b in range(a, 4):
                gram[a, b] += cj[a] * cj[b]


@njit(cache=True)
def _gram_sum(gram, w):
    """w^T G w from the upper triangle of ``gram``."""
    s2 = 0.0
    for a in range(4):
        s2 += w[a] * w[a] * gram[a, a]
        for b in range(a + 1, 4):
            s2 += 2.0 * w[a] * w[b] * gram[a, b]
    return s2


@njit(cache=True)
def window_forces(tab, geo, scm_x, offsets, u, t_log, x_log, xd_log, col, coil0, t, seg, R,
                  fz, fx, scm_power, joule, energy_sum):
    """Per-SCM F_z, F_x (one side), the SCM source power and sum R i^2, sum i^2 (A^2) at sample
    times ``t`` with body poses ``col`` (len(t), 6: x, z, pitch, x_dot, z_dot, pitch_dot, paper)
    and the coil currents (kA, at diagram-state columns coil0 + j) interpolated from the step
    log (cubic Hermite on the step ``seg[i]`` containing ``t[i]``). ``u`` (len(t), 2n): the
    ``scm_currents`` input at the samples. Returns the index of the first sample whose height
    leaves the table (len(t) when none). The SCMs' positions of the rigid body, then
    :func:`window_forces_points`."""
    return window_forces_points(tab, geo, offsets, u, t_log, x_log, xd_log,
                                scm_positions(col, scm_x), coil0, t, seg, R, fz, fx, scm_power,
                                joule, energy_sum)


@njit(cache=True)
def scm_positions(col, scm_x):
    """Paper (x_k, z_k) (N, n, 2) of the rigid body's SCMs at body poses ``col`` (N, >= 3: x,
    z, pitch, paper)."""
    pos = np.empty((col.shape[0], scm_x.size, 2))
    for i in range(col.shape[0]):
        x, z, pitch = col[i, 0], col[i, 1], col[i, 2]
        for k in range(scm_x.size):
            pos[i, k, 0] = x + math.cos(pitch) * scm_x[k]
            pos[i, k, 1] = z - math.sin(pitch) * scm_x[k]
    return pos


@njit(cache=True)
def window_forces_points(tab, geo, offsets, u, t_log, x_log, xd_log, pos, coil0, t, seg, R,
                         fz, fx, scm_power, joule, energy_sum):
    """:func:`window_forces` for SCMs at paper positions ``pos`` (len(t), n, [x, z]), wherever
    they ride.

    sum_j i_j^2 on step q is the quadratic form w^T G_q w of the four Hermite weights w(r) with
    the Gram matrix G_q of the coils' (x_q, h xd_q, x_q+1, h xd_q+1), formed once per step."""
    n = pos.shape[1]
    n_slots = int(geo[4])
    wx, wz, cj, w = np.empty(4), np.empty(4), np.empty(4), np.empty(4)
    J = np.empty(n_slots, np.int64)
    g = np.empty((n_slots, 3))
    gram = np.zeros((4, 4))
    q_gram = -1
    for i in range(t.size):
        q = seg[i]
        h = t_log[q + 1] - t_log[q]
        r = (t[i] - t_log[q]) / h
        r2 = r * r
        r3 = r2 * r
        w[0] = 2 * r3 - 3 * r2 + 1                         # Hermite weights h00, h10 / h,
        w[1] = r3 - 2 * r2 + r                             # h01, h11 / h
        w[2] = -2 * r3 + 3 * r2
        w[3] = r3 - r2
        h10, h11 = w[1] * h, w[3] * h
        if q != q_gram:
            _step_gram(x_log, xd_log, q, h, coil0, int(geo[3]), gram, cj)
            q_gram = q
        s2 = _gram_sum(gram, w)
        joule[i] = R * KA * KA * s2
        energy_sum[i] = KA * KA * s2
        p = 0.0
        for k in range(n):
            if not _window(tab, geo, pos[i, k, 0], pos[i, k, 1], offsets, wx, wz, J, g,
                           u[i, n + k] != 0.0):
                return i
            sx = sz = sm = 0.0
            for m in range(n_slots):
                j = J[m]
                if j < 0:
                    continue
                c = coil0 + j
                ij = (w[0] * x_log[q, c] + h10 * xd_log[q, c] + w[2] * x_log[q + 1, c]
                      + h11 * xd_log[q + 1, c])
                sx += ij * g[m, 0]
                sz += ij * g[m, 1]
                sm += ij * g[m, 2]
            fs = u[i, k] * KA * KA
            fx[i, k] = sx * fs
            fz[i, k] = sz * fs
            p -= KA * KA * u[i, n + k] * sm
        scm_power[i] = p
    return t.size


def pack(line, cut, n_slots, table) -> np.ndarray:
    """Float vector of the line and table constants :func:`evaluate_fast` reads."""
    return np.array([line.x_first, line.pitch, cut, line.n_coils, n_slots, table.x0, table.hx,
                     table.z0, table.hz, table.nz, table.z_max_index, table.step], float)
