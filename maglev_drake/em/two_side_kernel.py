"""Compiled (numba) float fast path of :func:`maglev_drake.em.two_side_circuit.evaluate`.

The same equations, window, taper and closed form as the numpy reference (its docstring), in one
loop over the SCMs, their window slots and the 32 edge-pair terms of the figure-eight's two loops
(``coil_window.coupling_terms``): per term, with the gap n_k of the SCM,

    horizontal edges: d^2 = n^2 + ez^2, u = cx - dx, r = sqrt(u^2 + d^2), a = asinh(u / d):
        Psi += -(u a - r) w,  Psi_x += a w,  Psi_n += n r / d^2 w,  Psi_z += r ez / d^2 w
    vertical edges:   d^2 = n^2 + ex^2, u = cz - z,  r = sqrt(u^2 + d^2), a = asinh(u / d):
        Psi += -(u a - r) w,  Psi_x += r ex / d^2 w,  Psi_n += n r / d^2 w,  Psi_z += a w

(w = -mu0/4pi N times the term's weight; Psi_8 with the loop sign, Psi_S without). Called by
:class:`~maglev_drake.dynamics.systems.two_side_coil_current_system.TwoSideCoilCurrentSystem`;
``tests/test_two_side.py`` checks it against the reference to 1e-12.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from maglev_drake.em.inductance import MU0

KA = 1e3


@njit(cache=True, inline="always")
def _asinh_ratio(u, r, d):
    """asinh(u / d) from r = sqrt(u^2 + d^2), without cancellation for u < 0."""
    return math.copysign(math.log((abs(u) + r) / d), u)


@njit(cache=True, inline="always")
def _psi(t):
    return math.exp(-1.0 / t) if t > 0 else 0.0


@njit(cache=True)
def _taper(dx, cut, lo, width):
    t = min(cut - dx, dx - lo) / width
    t = min(max(t, 0.0), 1.0)
    a, b = _psi(t), _psi(1.0 - t)
    return a / (a + b)


@njit(cache=True)
def _coupling(terms, dx, gap, z, c):
    """Psi_8, Psi_S and their x, n, z gradients into ``c`` (2, 4)."""
    cx, oz, wx, cz, ox, wz, loop = terms[0], terms[1], terms[2], terms[3], terms[4], terms[5], \
        terms[6]
    g2 = gap * gap
    c[:, :] = 0.0
    for q in range(cx.size):
        ez = z + oz[q]
        d2 = g2 + ez * ez
        u = cx[q] - dx
        r = math.sqrt(u * u + d2)
        a = _asinh_ratio(u, r, math.sqrt(d2))
        m0, m1, m2, m3 = -(u * a - r), a, gap * r / d2, r * ez / d2
        uz = cz[q] - z
        ex = dx + ox[q]
        d2v = g2 + ex * ex
        rv = math.sqrt(uz * uz + d2v)
        av = _asinh_ratio(uz, rv, math.sqrt(d2v))
        v0, v1, v2, v3 = -(uz * av - rv), rv * ex / d2v, gap * rv / d2v, av
        for mesh in range(2):
            s = 1.0 if mesh == 0 else loop[q]
            w, ww = wx[q] * s, wz[q] * s
            c[mesh, 0] += m0 * w + v0 * ww
            c[mesh, 1] += m1 * w + v1 * ww
            c[mesh, 2] += m2 * w + v2 * ww
            c[mesh, 3] += m3 * w + v3 * ww


@njit(cache=True)
def _rotation(pose):
    """Body-to-world rotation R = Rz(yaw) Ry(pitch) Rx(roll) of ``pose`` (x, y, z, roll,
    pitch, yaw), paper axes."""
    cr, sr = math.cos(pose[3]), math.sin(pose[3])
    cp, sp = math.cos(pose[4]), math.sin(pose[4])
    cy, sy = math.cos(pose[5]), math.sin(pose[5])
    return np.array([[cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
                     [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
                     [-sp, cp * sr, cp * cr]])


@njit(cache=True)
def _slots(terms, geo, offsets, lateral, side, scm, i_ka, rate, c, out, p_scm):
    """The window of one SCM: ``scm`` = (x, gap, z, x_dot, n_dot, z_dot, I_k, dI_k/dt) (paper,
    A, A/s; n_dot, z_dot already scaled by the motional flag). Adds its EMFs to ``rate``,
    writes sum_j i_j w_j dPsi/d(x, n, z) (kA H/m) into ``out`` (3) and returns the running
    P_scm (W) ``p_scm`` with its share added (term by term, the order of one loop)."""
    x_first, pitch, cut, nc, n_slots = geo[0], geo[1], geo[2], int(geo[3]), int(geo[4])
    L8, Lg, cross, width = geo[6], geo[7], geo[11] > 0, geo[12]
    px, gap, pz, vx, nd, zd, cur, dcur = (scm[0], scm[1], scm[2], scm[3], scm[4], scm[5],
                                          scm[6], scm[7])
    sgn = 1.0 if side == 0 else -1.0
    lo = cut - n_slots * pitch
    j0 = math.ceil((px - cut - x_first) / pitch)
    delta = px - x_first - pitch * j0
    fx = fn = fz = 0.0
    for m in range(n_slots):
        j = j0 + m
        if j < 0 or j >= nc:
            continue
        dx = delta - m * pitch
        w = _taper(dx, cut, lo, width)
        zz = pz - offsets[side, j] if offsets.size > 0 else pz
        gg = gap - lateral[side, j] if lateral.size > 0 else gap
        _coupling(terms, dx, gg, zz, c)
        for mesh in range(2 if cross else 1):
            s = 1.0 if mesh == 0 else sgn
            idx = side * nc + j if mesh == 0 else 2 * nc + j
            L = L8 if mesh == 0 else Lg
            im = s * i_ka[idx] * w
            fx += im * c[mesh, 1]
            fn += im * c[mesh, 2]
            fz += im * c[mesh, 3]
            e = -(cur * (c[mesh, 1] * vx + c[mesh, 2] * nd + c[mesh, 3] * zd)
                  + c[mesh, 0] * dcur) * s * w
            rate[idx] += e / (KA * L)
            p_scm -= KA * im * c[mesh, 0] * dcur
    out[0], out[1], out[2] = fx, fn, fz
    return p_scm


@njit(cache=True)
def evaluate_fast(terms, geo, points, offsets, lateral, i_ka, pose, twist, u, rate, forces,
                  arms):
    """One evaluation into ``rate`` (kA/s), ``forces`` (2n, 3: F_x, F_y, F_z paper) and
    ``arms`` (2n, 3: R r_k); returns P_scm (W). ``geo``: :func:`pack`; ``offsets``, ``lateral``:
    (2, n_coils) or (0, 0) arrays. The SCMs at body ``points`` of the rigid body at ``pose``
    moving with ``twist``: their world positions p + R r_k and velocities v + w x R r_k into
    :func:`evaluate_points_fast`."""
    n = points.shape[1]
    R = _rotation(pose)
    pos, vel = np.empty((2 * n, 3)), np.empty((2 * n, 3))
    for side in range(2):
        for k in range(n):
            row = side * n + k
            rr = R @ points[side, k]
            arms[row, 0], arms[row, 1], arms[row, 2] = rr[0], rr[1], rr[2]
            pos[row, 0], pos[row, 1], pos[row, 2] = pose[0] + rr[0], pose[1] + rr[1], \
                pose[2] + rr[2]
            vel[row, 0] = twist[0] + twist[4] * rr[2] - twist[5] * rr[1]
            vel[row, 1] = twist[1] + twist[5] * rr[0] - twist[3] * rr[2]
            vel[row, 2] = twist[2] + twist[3] * rr[1] - twist[4] * rr[0]
    return evaluate_points_fast(terms, geo, offsets, lateral, i_ka, pos, vel, u, rate, forces)


@njit(cache=True)
def evaluate_points_fast(terms, geo, offsets, lateral, i_ka, pos, vel, u, rate, forces):
    """One evaluation for SCMs at world positions ``pos`` moving at ``vel`` (2n, 3, paper
    axes, left 1..n then right: SCMs on bogies, or :func:`evaluate_fast`'s rigid body) into
    ``rate`` and ``forces``; returns P_scm (W)."""
    nc, wall, R8, L8, Rg, Lg, mot = int(geo[3]), geo[5], geo[8], geo[6], geo[9], geo[7], geo[10]
    n = pos.shape[0] // 2
    for j in range(rate.size):
        rate[j] = -i_ka[j] * (R8 / L8 if j < 2 * nc else Rg / Lg)
    c = np.empty((2, 4))
    scm, out = np.empty(8), np.empty(3)
    p_scm = 0.0
    for side in range(2):
        sgn = 1.0 if side == 0 else -1.0
        for k in range(n):
            row = side * n + k
            scm[0], scm[2] = pos[row, 0], pos[row, 2]
            scm[1] = wall + sgn * pos[row, 1]                       # gap
            scm[3] = vel[row, 0]                                    # x_dot
            scm[4] = mot * sgn * vel[row, 1]                        # n_dot
            scm[5] = mot * vel[row, 2]                              # z_dot
            scm[6], scm[7] = u[k] * KA, u[n + k] * KA
            p_scm = _slots(terms, geo, offsets, lateral, side, scm, i_ka, rate, c, out, p_scm)
            fs = scm[6] * KA
            forces[row, 0] = out[0] * fs
            forces[row, 1] = sgn * out[1] * fs
            forces[row, 2] = out[2] * fs
    return p_scm


def pack(model) -> np.ndarray:
    """Float vector of the line, circuit and window constants :func:`evaluate_fast` reads
    (``geo``) of a :class:`~maglev_drake.em.two_side_circuit.TwoSideModel`."""
    mesh, line = model.mesh, model.line
    return np.array([line.x_first, line.pitch, model.cut, line.n_coils, model.n_slots,
                     model.par.gap + model.points[1, 0, 1], mesh.L8, mesh.Lg, mesh.R8, mesh.Rg,
                     float(model.motional), float(mesh.cross_connected), model.taper_width])


@njit(cache=True)
def grid_coupling(terms, dx, gap, z, keep, out):
    """:func:`two_side_circuit.loop_coupling` on a grid into ``out`` (n, ns, 2, 4): SCM k at
    ``dx[k]`` (ns), gap ``gap[k]``, height ``z[k]``; zero where ``keep[k]`` is False."""
    c = np.empty((2, 4))
    for k in range(dx.shape[0]):
        for s in range(dx.shape[1]):
            if keep[k, s]:
                _coupling(terms, dx[k, s], gap[k], z[k], c)
                out[k, s] = c
            else:
                out[k, s] = 0.0


def coupling_terms_array(par) -> np.ndarray:
    """The (7, 32) term array of :func:`pack` for ``CoilParameters`` ``par``."""
    from maglev_drake.em.coil_window import coupling_terms

    t = coupling_terms(par)
    k = -(MU0 / (4 * np.pi)) * par.turns
    loop = np.where(np.arange(32) < 16, 1.0, -1.0)
    return np.ascontiguousarray(np.stack([t.cx, t.oz, k * t.wx, t.cz, t.ox, k * t.wz, loop]))
