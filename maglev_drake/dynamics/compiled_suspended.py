"""The suspended vehicle's mechanics in numba: the MultibodyPlant of the Drake route, compiled.

The plant is :mod:`maglev_drake.dynamics.suspended_plant`'s (Drake axes: z up, theta_d the
body's pitch, paper z = -z_d, pitch = -theta_d, :mod:`maglev_drake.dynamics.frames`). Its
positions, in Drake's (depth-first) joint order,

    q = [x, z, theta, s_1, (psi_1), s_2, (psi_2), ...]   (psi_b with ``suspension.bogie_pitch``)

and v = q_dot (every joint one-DOF). Bodies: the car body (mass m_B, C.G. at body point
(u_x, u_z) = (x_c, -c_B) Drake, pitch inertia J_B), per bogie b a body at body point (X_b, s_b)
(mass m_b, inertia J_b, its C.G. at the joint; pitch theta, or theta + psi_b). A body point
(u, w) lies at p = (x + u cos(theta) + w sin(theta), z - u sin(theta) + w cos(theta)), so with
A = dp_x/dtheta = -u s + w c, B = dp_z/dtheta = -u c - w s (c, s of theta) the mass matrix
M = sum_i m_i J_i^T J_i + I_i a_i^T a_i has, besides m_i on x and z,

    M_x,th += m A,  M_z,th += m B,  M_th,th += m (u^2 + w^2) + I;
    bogie b (slider index i): M_x,i = m_b s,  M_z,i = m_b c,  M_th,i = -m_b X_b,  M_ii = m_b,
    with a pitch joint (index p): M_th,th, M_th,p, M_p,p += J_b;

the velocity-product terms h = sum m J^T (J_dot v): h_x = sum m (B th'^2 + 2 c w' th'),
h_z = sum m (-A th'^2 - 2 s w' th'), h_th = sum 2 m_b s_b s_b' th', h_i = -m_b s_b th'^2; gravity
G = sum m J^T (0, -g). The joint forces: -k (s_b + d0_b) - c s_b' (``PrismaticSpring`` at
-d0_b, the joint's damping), -k_pitch psi_b (``RevoluteSpring``). Then

    M(q) v_dot = tau - h + G + tau_joints,

solved by Cholesky (M is symmetric positive definite). tau: the generalized force of the SCMs'
and landing wheels' vertical forces (both sides) at their bogie points, as
:meth:`SuspendedKinematics.generalized_force`: per point of upward force f (Drake),
tau_z += f, tau_th += f (-X_b c - s_b s - a cos(phi)), tau_i += f c, tau_p += -f a cos(phi)
(a = X_k - X_b its arm, phi its bogie's pitch), and the profile's m a(t) on x. Tested equal to
the MultibodyPlant's forward dynamics (tests/test_compiled_engine_suspended.py).
Drake-free: numpy and numba only.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
from numba import njit

from maglev_drake.dynamics.frames import pitch_paper, z_paper
from maglev_drake.dynamics.landing_wheels import D_RAMP
from maglev_drake.em.coupled_kernel import evaluate_points


class SuspensionData(NamedTuple):
    """The suspended plant's constants (module docstring; both sides' masses and stiffnesses):
    ``nq`` positions (0: the rigid body, none of the rest read), the body's mass, C.G.
    (Drake body frame), inertia, the bogies' mass and inertia, g, k, c, k_pitch; per bogie its
    X_b, static deflection d0_b, slider and pitch-joint position indices (-1: none); per SCM and
    per landing wheel its bogie and arm (m)."""

    nq: int
    m_body: float
    ux: float
    uz: float
    j_body: float
    m_b: float
    j_b: float
    g: float
    k: float
    c: float
    k_p: float
    xb: np.ndarray
    d0: np.ndarray
    iz: np.ndarray
    ip: np.ndarray
    scm_b: np.ndarray
    scm_a: np.ndarray
    wheel_b: np.ndarray
    wheel_a: np.ndarray


def rigid() -> SuspensionData:
    """The placeholder of the rigid vehicle (nq = 0)."""
    e, ei = np.zeros(0), np.zeros(0, np.int64)
    return SuspensionData(0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, e, e, ei, ei,
                          ei, e, ei, e)


def suspension_data(sv, wheel_x) -> SuspensionData:
    """:class:`SuspensionData` of a :class:`~maglev_drake.dynamics.suspension.SuspendedVehicle`
    and its landing wheels at body abscissas ``wheel_x``, each on the bogie whose centre is
    nearest (as :func:`~maglev_drake.dynamics.systems.bogie_wheel_system.wheel_bogies`)."""
    per = 2 if sv.pitch_free else 1
    iz = 3 + per * np.arange(sv.n_bogie)
    ip = iz + 1 if sv.pitch_free else np.full(sv.n_bogie, -1)
    wx = np.asarray(wheel_x, float)
    wb = np.abs(wx[:, None] - sv.xb[None, :]).argmin(axis=1).astype(np.int64)
    return SuspensionData(
        int(3 + per * sv.n_bogie), float(sv.m_body), float(sv.x_c), float(-sv.c_body),
        float(sv.j_body), float(sv.m_b), float(sv.j_b), float(sv.g), float(sv.k), float(sv.c),
        float(sv.k_p), np.asarray(sv.xb, float), np.asarray(sv.d0, float), iz.astype(np.int64),
        ip.astype(np.int64), sv.bogie_of.astype(np.int64), sv.X - sv.xb[sv.bogie_of], wb,
        wx - sv.xb[wb])


def start_state(s: SuspensionData, z0: float, pitch0: float, v: float) -> np.ndarray:
    """Plant state of the Drake route's start: the body at paper (z0, pitch0) moving at v, each
    bogie where the rigid body puts its centre (s_b ~ 0, psi_b = 0), as
    :meth:`~maglev_drake.dynamics.suspended_plant.SuspendedKinematics.plant_state` of
    ``SuspendedVehicle.from_rigid``."""
    y = np.zeros(2 * s.nq)
    th = pitch_paper(pitch0)
    y[1], y[2], y[s.nq] = z_paper(z0), th, v
    sn, cn = math.sin(th), math.cos(th)
    for b in range(s.xb.size):
        bz = z_paper(z0 - s.xb[b] * math.sin(pitch0))
        y[s.iz[b]] = (bz - y[1] + s.xb[b] * sn) / cn
    return y


@njit(cache=True, inline="always")
def pose(s, y, b, a, out, m):
    """Paper x, z (down), x_dot, z_dot of the point at arm ``a`` on bogie b into out[:, m]."""
    nq = s.nq
    th, thd = y[2], y[nq + 2]
    c, sn = math.cos(th), math.sin(th)
    xb, sb, sbd = s.xb[b], y[s.iz[b]], y[nq + s.iz[b]]
    psi = y[s.ip[b]] if s.ip[b] >= 0 else 0.0
    psid = y[nq + s.ip[b]] if s.ip[b] >= 0 else 0.0
    c2, s2 = math.cos(th + psi), math.sin(th + psi)
    out[0, m] = y[0] + xb * c + sb * sn + a * c2
    out[1, m] = -(y[1] - xb * sn + sb * c - a * s2)
    out[2, m] = y[nq] + (-xb * sn + sb * c) * thd + sbd * sn - a * s2 * (thd + psid)
    out[3, m] = -(y[nq + 1] + (-xb * c - sb * sn) * thd + sbd * c - a * c2 * (thd + psid))


@njit(cache=True)
def points(s, y, bogie, arm, out):
    """:func:`pose` of every point (bogie, arm) into ``out`` (4, n)."""
    for m in range(bogie.size):
        pose(s, y, bogie[m], arm[m], out, m)


@njit(cache=True, inline="always")
def _load(s, y, b, a, f, tau):
    """Add the generalized force of an upward (Drake) vertical force f at arm ``a`` on bogie b."""
    th = y[2]
    c, sn = math.cos(th), math.sin(th)
    sb = y[s.iz[b]]
    c2 = math.cos(th + (y[s.ip[b]] if s.ip[b] >= 0 else 0.0))
    tau[1] += f
    tau[2] += f * (-s.xb[b] * c - sb * sn - a * c2)
    tau[s.iz[b]] += f * c
    if s.ip[b] >= 0:
        tau[s.ip[b]] += f * (-a * c2)


@njit(cache=True)
def scm_tau(s, y, f, tau):
    """tau (nq) of the SCMs' vertical forces f[k, 1] (one side, paper sign), both sides."""
    tau[:] = 0.0
    for k in range(s.scm_b.size):
        _load(s, y, s.scm_b[k], s.scm_a[k], -2.0 * f[k, 1], tau)


@njit(cache=True)
def wheel_loads(s, wheels, y, pts, loads):
    """Upward loads (one side) of the landing wheels on the bogies into ``loads`` (the contact
    law of :func:`~maglev_drake.dynamics.landing_wheels.point_loads`; ``wheels`` packed as
    :meth:`~maglev_drake.dynamics.landing_wheels.WheelParameters.packed`), their poses in
    ``pts`` (4, n_w)."""
    td, k, c = wheels[0], wheels[1], wheels[2]
    points(s, y, s.wheel_b, s.wheel_a, pts)
    for w in range(s.wheel_b.size):
        d = pts[1, w] - td
        loads[w] = max(k * d + c * min(1.0, d / D_RAMP) * pts[3, w], 0.0) if d > 0 else 0.0


@njit(cache=True)
def wheel_tau(s, wheels, y, tau, pts, loads):
    """Add the landing wheels' generalized force (both sides) to ``tau``."""
    wheel_loads(s, wheels, y, pts, loads)
    for w in range(s.wheel_b.size):
        _load(s, y, s.wheel_b[w], s.wheel_a[w], 2.0 * loads[w], tau)


@njit(cache=True)
def mass_and_rest(s, y, M, r):
    """The mass matrix M (nq, nq) and r = -h + G + tau_joints (nq) at the plant state y
    (module docstring)."""
    nq = s.nq
    th, thd = y[2], y[nq + 2]
    c, sn = math.cos(th), math.sin(th)
    w2, g = thd * thd, s.g
    M[:] = 0.0
    A, B = -s.ux * sn + s.uz * c, -s.ux * c - s.uz * sn
    m = s.m_body
    M[0, 0], M[1, 1], M[0, 2], M[1, 2] = m, m, m * A, m * B
    M[2, 2] = m * (s.ux * s.ux + s.uz * s.uz) + s.j_body
    r[:] = 0.0
    r[0], r[1], r[2] = -m * B * w2, m * A * w2 - m * g, -g * m * B
    m = s.m_b
    for b in range(s.xb.size):
        i, X = s.iz[b], s.xb[b]
        sb, sbd = y[i], y[nq + i]
        A, B = -X * sn + sb * c, -X * c - sb * sn
        M[0, 0] += m
        M[1, 1] += m
        M[0, 2] += m * A
        M[1, 2] += m * B
        M[2, 2] += m * (X * X + sb * sb) + s.j_b
        M[0, i], M[1, i], M[2, i], M[i, i] = m * sn, m * c, -m * X, m
        r[0] -= m * (B * w2 + 2.0 * c * sbd * thd)
        r[1] -= m * (-A * w2 - 2.0 * sn * sbd * thd) + m * g
        r[2] -= 2.0 * m * sb * sbd * thd + g * m * B
        r[i] = m * sb * w2 - g * m * c - s.k * (sb + s.d0[b]) - s.c * sbd
        p = s.ip[b]
        if p >= 0:
            M[2, p], M[p, p] = s.j_b, s.j_b
            r[p] = -s.k_p * y[p]
    for a in range(nq):
        for b in range(a + 1, nq):
            M[b, a] = M[a, b]


@njit(cache=True)
def _cholesky_solve(M, rhs, out):
    """Solve M out = rhs for a symmetric positive definite M (overwritten by its factor)."""
    n = rhs.size
    for j in range(n):
        d = M[j, j]
        for k in range(j):
            d -= M[j, k] * M[j, k]
        M[j, j] = math.sqrt(d)
        for i in range(j + 1, n):
            e = M[i, j]
            for k in range(j):
                e -= M[i, k] * M[j, k]
            M[i, j] = e / M[j, j]
    for i in range(n):
        e = rhs[i]
        for k in range(i):
            e -= M[i, k] * out[k]
        out[i] = e / M[i, i]
    for i in range(n - 1, -1, -1):
        e = out[i]
        for k in range(i + 1, n):
            e -= M[k, i] * out[k]
        out[i] = e / M[i, i]


@njit(cache=True)
def forward(s, y, tau, yd):
    """Plant state rates yd[:2 nq] = [v, v_dot] under the applied generalized force tau (nq)."""
    nq = s.nq
    M, r = np.empty((nq, nq)), np.empty(nq)
    mass_and_rest(s, y, M, r)
    for i in range(nq):
        r[i] += tau[i]
        yd[i] = y[nq + i]
    _cholesky_solve(M, r, yd[nq:2 * nq])


@njit(cache=True)
def energies(s, y):
    """(kinetic, gravitational potential) energy (J) of the plant state y (Drake's
    ``CalcKineticEnergy`` and the gravity part of ``CalcPotentialEnergy``)."""
    nq = s.nq
    M, r = np.empty((nq, nq)), np.empty(nq)
    mass_and_rest(s, y, M, r)
    ke = 0.0
    for a in range(nq):
        for b in range(nq):
            ke += 0.5 * y[nq + a] * M[a, b] * y[nq + b]
    c, sn = math.cos(y[2]), math.sin(y[2])
    pe = s.m_body * s.g * (y[1] - s.ux * sn + s.uz * c)
    for b in range(s.xb.size):
        pe += s.m_b * s.g * (y[1] - s.xb[b] * sn + y[s.iz[b]] * c)
    return ke, pe


@njit(cache=True)
def rear_x(s, y):
    """The rear SCM's x (m)."""
    pts = np.empty((4, s.scm_b.size))
    points(s, y, s.scm_b, s.scm_a, pts)
    return pts[0].min()


@njit(cache=True)
def outside(s, y, limits):
    """Whether an SCM's height (paper z) left the stroke ``limits`` at state y."""
    pts = np.empty((4, s.scm_b.size))
    points(s, y, s.scm_b, s.scm_a, pts)
    return pts[1].min() < limits[0] or pts[1].max() > limits[1]


@njit(cache=True)
def derivative(s, table, wgeo, woff, inv_tau, inv_L, motional, wheels, y, u, fp, yd, f, tau,
               extra):
    """dy/dt of [plant state (2 nq), window currents (kA)]: the SCMs on their bogies through
    :func:`~maglev_drake.em.coupled_kernel.evaluate_points`, their and the wheels' generalized
    force, the propulsion force ``fp`` on x, the ``extra`` generalized force (nq, the
    actuators'; empty: none), :func:`forward`. False off the coupling table."""
    nb = 2 * s.nq
    pts = np.empty((4, s.scm_b.size))
    points(s, y, s.scm_b, s.scm_a, pts)
    if not evaluate_points(table, wgeo, woff, inv_tau, inv_L, motional, y[nb:], pts[0], pts[1],
                           pts[2], pts[3], u, yd[nb:], f):
        return False
    scm_tau(s, y, f, tau)
    if wheels.size > 0:
        wheel_tau(s, wheels, y, tau, np.empty((4, s.wheel_b.size)), np.empty(s.wheel_b.size))
    tau[0] += fp
    for i in range(extra.size):
        tau[i] += extra[i]
    forward(s, y, tau, yd)
    return True


@njit(cache=True)
def sample_points(s, ps, bogie, arm, out):
    """:func:`points` at every plant state of ``ps`` (N, 2 nq) into ``out`` (N, 4, n)."""
    for i in range(ps.shape[0]):
        points(s, ps[i], bogie, arm, out[i])


@njit(cache=True)
def sample_rates(s, wheels, ps, fz, gf, xdot, loads, ke, pe):
    """Per plant state ps[i] with the SCM forces fz[i] (one side, paper sign) and the other
    generalized forces gf[i] (nq: the propulsion on x, the actuators): the state rates
    ``xdot[i]`` (:func:`forward` under the SCMs', wheels' and those forces), the wheels' loads
    ``loads[i]`` (one side), the kinetic and gravitational energies (:func:`energies`)."""
    nq, n, nw = s.nq, fz.shape[1], s.wheel_b.size
    f, tau = np.zeros((n, 5)), np.empty(nq)
    pts, y = np.empty((4, nw)), np.empty(2 * nq)
    for i in range(ps.shape[0]):
        y[:] = ps[i]
        f[:, 1] = fz[i]
        scm_tau(s, y, f, tau)
        if wheels.size > 0:
            wheel_tau(s, wheels, y, tau, pts, loads[i])
        tau[0] += gf[i, 0]
        for j in range(1, nq):
            tau[j] += gf[i, j]
        forward(s, y, tau, xdot[i])
        ke[i], pe[i] = energies(s, y)
