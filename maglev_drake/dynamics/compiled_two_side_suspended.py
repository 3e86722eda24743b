"""The compiled engine of the suspended 6-DOF vehicle between both walls: the MultibodyPlant of
:mod:`maglev_drake.dynamics.suspended_plant_6dof` and the two-wall coils in numba.

State (the plant's own order, Drake axes z up, y left; paper z = -z_d, y = -y_d only through
:mod:`maglev_drake.dynamics.frames` and :func:`compiled_two_side.paper_pose_twist`)

    y = [q (nq), v (nq), window mesh currents (kA)],
    q = [roll_d, pitch_d, yaw_d, x, y_d, z_d, (s_b, (u_b), (r_b), (psi_b)) per bogie b],

the body's RpyFloatingJoint (v[:6] = [w_W, v_WBo], world axes) then, depth first, bogie b's
chain of one-DOF joints: the slider s_b along the body's z from body point (X_b, 0, 0), the sway
u_b along y (``k_y > 0``), the roll r_b about x (``k_roll > 0``), the pitch psi_b about y
(``bogie_pitch``), each joint's axis fixed in its parent and q_dot = v on it (the order is the
plant's: tested). Massless links between; the bogie's C.G. at the chain's end frame, central
inertia J_b 1 (isotropic, as the plant's); the body's C.G. c_B and central inertia I_B (its xz
product) of :func:`~maglev_drake.dynamics.suspension.body_inertia`.

**Kinematics** (world, per frame F: origin o, rotation R, angular velocity w, origin velocity
v_o, Jacobians J_w, J_v = dw/dv, dv_o/dv, and the bias accelerations alpha, a_o at v_dot = 0).
Body: R = Rz Ry Rx, J = [1 0; 0 1], alpha = a_o = 0. A displacement r fixed in F: v_o += w x r,
a_o += alpha x r + w x (w x r), J_v -= [r]x J_w. Prismatic joint (world axis a, q, u): that
displacement with r = a q, then v_o += a u, a_o += 2 w x (a u), J_v[:, j] += a. Revolute
joint: R <- R Rot(a_local, q), w += a u, alpha += w x (a u), J_w[:, j] += a.

**Dynamics.** Per body (m, C.G. arm r_c = R c, I_W = R I R^T): J_c = J_v - [r_c]x J_w,
a_c = a_o + alpha x r_c + w x (w x r_c);

    M = sum m J_c^T J_c + J_w^T I_W J_w,
    M v_dot = Q + sum [m J_c^T (g - a_c) - J_w^T (I_W alpha + w x I_W w)] + tau_joints,

g = (0, 0, -g) Drake; tau_joints = -k (q - q_0) - c u per joint (the plant's PrismaticSpring /
RevoluteSpring at q_0 and joint damping: slider k, c at q_0 = -d0_b, sway 2 k_y, 2 c_y, roll
k_roll, c_roll, pitch k_pitch without damping); solved by Cholesky
(:func:`compiled_suspended._cholesky_solve`); q_dot = N(q) v on the body
(:func:`compiled_two_side.rpy_rates`). Q: the SCM forces F_k (paper) of
:func:`~maglev_drake.em.two_side_kernel.evaluate_points_fast` at the SCM points
(X_k - X_b, +-Y_s, 0) in their bogie's frame (Drake axes; the forces in paper axes) moving with
their bogies, Q = sum J_k^T F_k with F_x left out (the
propulsion balances the drag, as :meth:`SuspendedKinematics6.generalized_force`), plus the guide
wheels on the car body (:func:`compiled_two_side.wheel_tau`). Tested against the plant's
CalcMassMatrix, CalcBiasTerm and forward dynamics at random states for every joint combination.

Window, retired meshes, RK5 steps and stop: :mod:`maglev_drake.dynamics.compiled_two_side`'s,
the SCMs' world x and heights those on the bogies. Drake-free: numpy and numba only.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
from numba import njit

from maglev_drake.dynamics import compiled_two_side as ct
from maglev_drake.dynamics.compiled_engine import EngineRun
from maglev_drake.dynamics.compiled_two_side import _cross
from maglev_drake.dynamics.compiled_suspended import _cholesky_solve
from maglev_drake.dynamics.coupled_floor import rk5_stage, rk5_update
from maglev_drake.em.two_side_kernel import _rotation, evaluate_points_fast

PRISMATIC, REVOLUTE = 0, 1


class TreeData(NamedTuple):
    """The suspended plant's constants (module docstring; Drake axes, both sides' values):
    ``nq``; ``body`` [m_B, m_b, J_b, g]; ``c_body`` the body's C.G. (3, body frame);
    ``i_body`` its central inertia (3, 3, body frame); ``xb`` the bogies' attachment x; per
    chain joint j ``kind`` (PRISMATIC, REVOLUTE) and ``axis`` (0 x, 1 y, 2 z); per bogie and
    joint ``qi`` its position index, ``k``, ``c``, ``rest``; per SCM row (2n: left, then right)
    its ``scm_b`` bogie and bogie-frame point ``scm_p`` (2n, 3)."""

    nq: int
    body: np.ndarray
    c_body: np.ndarray
    i_body: np.ndarray
    xb: np.ndarray
    kind: np.ndarray
    axis: np.ndarray
    qi: np.ndarray
    k: np.ndarray
    c: np.ndarray
    rest: np.ndarray
    scm_b: np.ndarray
    scm_p: np.ndarray


def chain(cfg) -> tuple:
    """Bogie b's joints in the plant's order: ``(name, kind, axis, damping, stiffness)`` (both
    sides; the slider's rest -d0_b apart), those of
    :func:`~maglev_drake.dynamics.suspended_plant.add_bogies`."""
    from maglev_drake.dynamics.suspension import SuspendedVehicle, lateral_joints

    sv = SuspendedVehicle(cfg)
    out = [("z", PRISMATIC, 2, sv.c, sv.k)]
    out += [(name, PRISMATIC, 1, c, k) if name == "y" else (name, REVOLUTE, 0, c, k)
            for name, c, k in lateral_joints(cfg)]
    if sv.pitch_free:
        out.append(("pitch", REVOLUTE, 1, 0.0, sv.k_p))
    return tuple(out)


def tree_data(cfg) -> TreeData:
    """:class:`TreeData` of ``cfg``'s suspended 6-DOF plant."""
    from maglev_drake.dynamics.frames import paper_to_drake
    from maglev_drake.dynamics.suspension import SuspendedVehicle, body_inertia

    sv, joints = SuspendedVehicle(cfg), chain(cfg)
    nb, nj = sv.n_bogie, len(joints)
    flip = np.diag(paper_to_drake(np.ones(3)))
    qi = 6 + nj * np.arange(nb)[:, None] + np.arange(nj)[None, :]
    k = np.array([[j[4] for j in joints]] * nb, float)
    c = np.array([[j[3] for j in joints]] * nb, float)
    rest = np.zeros((nb, nj))
    rest[:, 0] = -np.asarray(sv.d0, float)
    n, y = len(sv.X), cfg.vehicle.scm_y
    scm_b, scm_p = np.empty(2 * n, np.int64), np.zeros((2 * n, 3))
    for b, grp in enumerate(sv.groups):
        for side, ys in enumerate((-y, y)):
            rows = side * n + grp
            scm_b[rows] = b
            scm_p[rows] = np.column_stack([sv.X[grp] - sv.xb[b], np.full(len(grp), -ys),
                                           np.zeros(len(grp))])
    return TreeData(int(6 + nb * nj), np.array([sv.m_body, sv.m_b, sv.j_b, sv.g], float),
                    np.asarray(paper_to_drake([sv.x_c, 0.0, sv.c_body]), float),
                    flip @ body_inertia(cfg, sv) @ flip, np.asarray(sv.xb, float),
                    np.array([j[1] for j in joints], np.int64),
                    np.array([j[2] for j in joints], np.int64), qi.astype(np.int64), k, c, rest,
                    scm_b, scm_p)


@njit(cache=True)
def _rpy(q, R):
    """R = Rz(q[2]) Ry(q[1]) Rx(q[0])."""
    cr, sr, cp, sp = math.cos(q[0]), math.sin(q[0]), math.cos(q[1]), math.sin(q[1])
    cy, sy = math.cos(q[2]), math.sin(q[2])
    R[0, 0], R[0, 1], R[0, 2] = cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr
    R[1, 0], R[1, 1], R[1, 2] = sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr
    R[2, 0], R[2, 1], R[2, 2] = -sp, cp * sr, cp * cr


@njit(cache=True)
def _displace(r, F, J):
    """Move frame F = [o, w, v_o, a_o, alpha] (5, 3) by r (world) fixed in it (module
    docstring); J (6, nv) = [J_w; J_v]."""
    wr, wwr, ar = np.empty(3), np.empty(3), np.empty(3)
    _cross(F[1], r, wr)
    _cross(F[1], wr, wwr)
    _cross(F[4], r, ar)
    for a in range(3):
        F[0, a] += r[a]
        F[2, a] += wr[a]
        F[3, a] += ar[a] + wwr[a]
    for col in range(J.shape[1]):
        jw0, jw1, jw2 = J[0, col], J[1, col], J[2, col]
        J[3, col] -= r[1] * jw2 - r[2] * jw1
        J[4, col] -= r[2] * jw0 - r[0] * jw2
        J[5, col] -= r[0] * jw1 - r[1] * jw0


@njit(cache=True)
def _joint(t, y, b, j, R, F, J):
    """Apply joint j of bogie b (module docstring) to the frame (R, F, J) in place."""
    i, nq = t.qi[b, j], t.nq
    q, u, ax = y[i], y[nq + i], t.axis[j]
    a = np.array([R[0, ax], R[1, ax], R[2, ax]])
    wa = np.empty(3)
    _cross(F[1], a, wa)
    if t.kind[j] == PRISMATIC:
        _displace(a * q, F, J)
        for c in range(3):
            F[2, c] += a[c] * u
            F[3, c] += 2.0 * wa[c] * u
            J[3 + c, i] += a[c]
        return
    cq, sq = math.cos(q), math.sin(q)
    e1, e2 = (ax + 1) % 3, (ax + 2) % 3
    for r in range(3):
        c1, c2 = R[r, e1], R[r, e2]
        R[r, e1], R[r, e2] = c1 * cq + c2 * sq, -c1 * sq + c2 * cq
    for c in range(3):
        F[1, c] += a[c] * u
        F[4, c] += wa[c] * u
        J[c, i] += a[c]


@njit(cache=True)
def frames(t, y, R, F, J):
    """Every body's frame at the plant state y: R (nf, 3, 3), F (nf, 5, 3) = [o, w, v_o, a_o,
    alpha], J (nf, 6, nv); frame 0 the car body, 1 + b bogie b's (its C.G.)."""
    nq = t.nq
    F[:] = 0.0
    J[:] = 0.0
    _rpy(y, R[0])
    for a in range(3):
        F[0, 0, a], F[0, 1, a], F[0, 2, a] = y[3 + a], y[nq + a], y[nq + 3 + a]
        J[0, a, a], J[0, 3 + a, 3 + a] = 1.0, 1.0
    for b in range(t.xb.size):
        f = 1 + b
        R[f][:] = R[0]
        F[f][:] = F[0]
        J[f][:] = J[0]
        _displace(R[0][:, 0] * t.xb[b], F[f], J[f])
        for j in range(t.kind.size):
            _joint(t, y, b, j, R[f], F[f], J[f])


@njit(cache=True)
def _add_body(m, rc, IW, F, J, g, M, r):
    """Add one body's mass matrix and r-terms (module docstring) to M and r: mass m, C.G. arm
    rc, world central inertia IW, frame F, Jacobians J."""
    nv = J.shape[1]
    w, al = F[1], F[4]
    Jc, t, u, ac, Iw, q = np.empty((3, nv)), np.empty(3), np.empty(3), np.empty(3), \
        np.empty(3), np.empty(3)
    for col in range(nv):
        Jc[0, col] = J[3, col] - (rc[1] * J[2, col] - rc[2] * J[1, col])
        Jc[1, col] = J[4, col] - (rc[2] * J[0, col] - rc[0] * J[2, col])
        Jc[2, col] = J[5, col] - (rc[0] * J[1, col] - rc[1] * J[0, col])
    _cross(w, rc, t)
    _cross(w, t, u)
    _cross(al, rc, t)
    for a in range(3):
        ac[a] = g[a] - (F[3, a] + t[a] + u[a])
        Iw[a] = IW[a, 0] * w[0] + IW[a, 1] * w[1] + IW[a, 2] * w[2]
    _cross(w, Iw, t)
    for a in range(3):
        q[a] = -(IW[a, 0] * al[0] + IW[a, 1] * al[1] + IW[a, 2] * al[2] + t[a])
    for i in range(nv):
        r[i] += m * (Jc[0, i] * ac[0] + Jc[1, i] * ac[1] + Jc[2, i] * ac[2]) + (
            J[0, i] * q[0] + J[1, i] * q[1] + J[2, i] * q[2])
        for k in range(i, nv):
            e = m * (Jc[0, i] * Jc[0, k] + Jc[1, i] * Jc[1, k] + Jc[2, i] * Jc[2, k])
            for a in range(3):
                e += J[a, i] * (IW[a, 0] * J[0, k] + IW[a, 1] * J[1, k] + IW[a, 2] * J[2, k])
            M[i, k] += e
            if k != i:
                M[k, i] += e


@njit(cache=True)
def mass_and_rest(t, y, R, F, J, M, r):
    """M (nq, nq) and r = gravity - velocity products + joint forces (nq) at the plant state y,
    the frames (:func:`frames`) into R, F, J."""
    frames(t, y, R, F, J)
    M[:] = 0.0
    r[:] = 0.0
    g = np.array([0.0, 0.0, -t.body[3]])
    rc, IW = R[0] @ t.c_body, R[0] @ t.i_body @ R[0].T
    _add_body(t.body[0], rc, IW, F[0], J[0], g, M, r)
    iso, zero = t.body[2] * np.eye(3), np.zeros(3)
    for b in range(t.xb.size):
        _add_body(t.body[1], zero, iso, F[1 + b], J[1 + b], g, M, r)
        for j in range(t.kind.size):
            i = t.qi[b, j]
            r[i] -= t.k[b, j] * (y[i] - t.rest[b, j]) + t.c[b, j] * y[t.nq + i]


def work(t: TreeData):
    """(R, F, J, M, r) work arrays of :func:`mass_and_rest`."""
    nf = 1 + t.xb.size
    return (np.empty((nf, 3, 3)), np.empty((nf, 5, 3)), np.empty((nf, 6, t.nq)),
            np.empty((t.nq, t.nq)), np.empty(t.nq))


@njit(cache=True)
def forward(t, y, tau, yd, R, F, J, M, r):
    """yd[:2 nq] = [q_dot, v_dot] of the plant state y under the applied generalized force
    ``tau`` (nq, Drake)."""
    nq = t.nq
    mass_and_rest(t, y, R, F, J, M, r)
    for i in range(nq):
        r[i] += tau[i]
        yd[i] = y[nq + i]
    ct.rpy_rates(y, y[nq:nq + 3], yd)
    _cholesky_solve(M, r, yd[nq:2 * nq])


@njit(cache=True)
def scm_motion(t, R, F, pos, vel, arm):
    """World positions and velocities (2n, 3, paper) of the SCMs on their bogies' frames
    (:func:`frames` done) and their arms from the bogie C.G. (Drake) into pos, vel, arm."""
    wr = np.empty(3)
    for row in range(t.scm_b.size):
        f = 1 + t.scm_b[row]
        for a in range(3):
            arm[row, a] = R[f, a, 0] * t.scm_p[row, 0] + R[f, a, 1] * t.scm_p[row, 1] + \
                R[f, a, 2] * t.scm_p[row, 2]
        _cross(F[f, 1], arm[row], wr)
        for a in range(3):
            sign = 1.0 if a == 0 else -1.0
            pos[row, a] = sign * (F[f, 0, a] + arm[row, a])
            vel[row, a] = sign * (F[f, 2, a] + wr[a])


@njit(cache=True)
def scm_tau(t, J, arm, forces, tau):
    """Add Q = sum J_k^T F_k of the SCM forces (2n, 3, paper; F_x left out) to tau."""
    for row in range(t.scm_b.size):
        Jf = J[1 + t.scm_b[row]]
        f = np.array([0.0, -forces[row, 1], -forces[row, 2]])
        m = np.empty(3)
        _cross(arm[row], f, m)
        for i in range(tau.size):
            tau[i] += (Jf[3, i] * f[0] + Jf[4, i] * f[1] + Jf[5, i] * f[2]
                       + Jf[0, i] * m[0] + Jf[1, i] * m[1] + Jf[2, i] * m[2])


class Work(NamedTuple):
    """Per-evaluation work arrays of one vehicle (:func:`work_arrays`)."""

    R: np.ndarray
    F: np.ndarray
    J: np.ndarray
    M: np.ndarray
    r: np.ndarray
    pos: np.ndarray
    vel: np.ndarray
    arm: np.ndarray
    forces: np.ndarray
    tau: np.ndarray
    body: np.ndarray


def work_arrays(t: TreeData) -> Work:
    """:class:`Work` of ``t``."""
    n2 = t.scm_b.size
    return Work(*work(t), np.empty((n2, 3)), np.empty((n2, 3)), np.empty((n2, 3)),
                np.empty((n2, 3)), np.empty(t.nq), np.empty(12))


@njit(cache=True)
def body_twelve(t, y, out):
    """The car body's 12 states [q_body, v_body] of the plant state y into ``out``."""
    for a in range(6):
        out[a], out[6 + a] = y[a], y[t.nq + a]


@njit(cache=True)
def applied(d, t, wgeo, woff, wlat, y, yd, w):
    """The SCM forces (w.forces, paper) at the window currents y[2 nq:] (their rates into
    yd[2 nq:]) and the generalized force of them and the guide wheels (w.tau, Drake), the
    frames in w (:func:`frames`); returns P_scm (W)."""
    nb = 2 * t.nq
    frames(t, y, w.R, w.F, w.J)
    scm_motion(t, w.R, w.F, w.pos, w.vel, w.arm)
    p_scm = evaluate_points_fast(d.terms, wgeo, woff, wlat, y[nb:], w.pos, w.vel, d.scm_in,
                                 yd[nb:], w.forces)
    w.tau[:] = 0.0
    scm_tau(t, w.J, w.arm, w.forces, w.tau)
    if d.wheels.shape[0] > 0:
        body_twelve(t, y, w.body)
        pose, twist, tw = np.empty(6), np.empty(6), np.zeros(6)
        ct.paper_pose_twist(w.body, pose, twist)
        ct.wheel_tau(d, _rotation(pose), pose, twist, tw)
        for a in range(6):   # paper -> Drake: y, z and the moments about them flip
            w.tau[a] += tw[a] if a % 3 == 0 else -tw[a]
    return p_scm


@njit(cache=True)
def derivative(d, t, wgeo, woff, wlat, y, yd, w):
    """dy/dt into ``yd`` (module docstring's layout); returns P_scm (W)."""
    p_scm = applied(d, t, wgeo, woff, wlat, y, yd, w)
    forward(t, y, w.tau, yd, w.R, w.F, w.J, w.M, w.r)
    return p_scm


@njit(cache=True)
def scm_points(t, y, w):
    """The SCMs' world positions (paper) at the plant state y into w.pos."""
    frames(t, y, w.R, w.F, w.J)
    scm_motion(t, w.R, w.F, w.pos, w.vel, w.arm)


@njit(cache=True)
def base_coil(d, t, y, w):
    """The window's first coil at the plant state y (:func:`compiled_two_side.coil_behind` of
    the rearmost SCM on the bogies)."""
    scm_points(t, y, w)
    return ct.coil_behind(d, w.pos[:, 0].min())


@njit(cache=True)
def outside(d, t, y, w):
    """Whether an SCM height on the bogies (paper z) left the stroke or reached touchdown."""
    scm_points(t, y, w)
    return ct.beyond(d, w.pos[:, 2].min(), w.pos[:, 2].max())


@njit(cache=True)
def _integrate(d, t, y, base, m, h, t_end, w, T, XA, XDA, XB, XDB, BASE, PEND):
    """:func:`compiled_two_side._integrate` of the suspended vehicle: fixed-step RK5 from t = 0
    with the step log; returns (steps completed, status, derivative evaluations)."""
    nb, ny = 2 * t.nq, y.size
    k, ys, yd, yb = np.empty((6, ny)), np.empty(ny), np.empty(ny), np.empty(ny)
    W = int(d.line[3])
    woff = np.zeros((2, W) if d.offsets.size else (0, 0))
    wlat = np.zeros((2, W) if d.lateral.size else (0, 0))
    wgeo, pend, time = d.geo.copy(), np.zeros(2), 0.0
    ct.place_window(d, base, wgeo, woff, wlat)
    derivative(d, t, wgeo, woff, wlat, y, yd, w)
    T[0], XA[0], XDA[0], BASE[0], PEND[0] = time, y, yd, base, pend
    if outside(d, t, y, w):
        return 0, 1, 0
    for step in range(m):
        hs = t_end - time if step == m - 1 else h
        for s in range(6):
            rk5_stage(y, k, s, hs, ys)
            derivative(d, t, wgeo, woff, wlat, ys, k[s], w)
        rk5_update(y, k, hs)
        time = time + hs if step < m - 1 else t_end
        s = ct.advance(d, y, yb, base, base_coil(d, t, y, w), hs, pend, wgeo, woff, wlat, nb)
        base += s
        derivative(d, t, wgeo, woff, wlat, y, yd, w)
        ct.log_end(d, yb, yd, s, XB, XDB, step, nb)
        T[step + 1], XA[step + 1], XDA[step + 1] = time, y, yd
        BASE[step + 1], PEND[step + 1] = base, pend
        if outside(d, t, y, w):
            return step + 1, 1, 6 * (step + 1)
    return m, 0, 6 * m


def run(d, t: TreeData, plant0, currents0, base0: int, h: float, t_end: float) -> EngineRun:
    """Integrate from the plant state ``plant0`` (2 nq) and the window's mesh currents
    ``currents0`` (kA) from coil ``base0`` to ``t_end`` with fixed steps ``h``: the step log
    (:func:`compiled_two_side.run`'s, ``nb`` = 2 nq)."""
    y, m, log = ct.new_log(d, plant0, currents0, h, t_end)
    done, status, evals = _integrate(d, t, y, int(base0), m, float(h), float(t_end),
                                     work_arrays(t), *log)
    return ct.logged(log, done, status, evals, m, 2 * t.nq)


def start(d, t: TreeData, coils, z0, pitch0, v, lateral0=(0.0, 0.0, 0.0)):
    """(plant state, window currents, base coil) of the Drake route's start
    (:meth:`~maglev_drake.dynamics.suspended_builder.SuspendedTwoWallHandles.initialize`):
    the body as :func:`compiled_two_side.start` puts it, every bogie joint at 0 (the SCMs
    where the rigid body puts them, so its window and currents)."""
    body0, i0, base = ct.start(d, coils, z0, pitch0, v, lateral0)
    y = np.zeros(2 * t.nq)
    y[:6], y[t.nq:t.nq + 6] = body0[:6], body0[6:]
    return y, i0, base


@njit(cache=True)
def energies(t, y, w):
    """(kinetic, gravitational, joint-spring) energy (J) of the plant state y: 1/2 v^T M v,
    sum m g z_cm (Drake z up), sum 1/2 k (q - q_0)^2."""
    nq = t.nq
    mass_and_rest(t, y, w.R, w.F, w.J, w.M, w.r)
    ke = 0.0
    for a in range(nq):
        for b in range(nq):
            ke += 0.5 * y[nq + a] * w.M[a, b] * y[nq + b]
    rc = w.R[0] @ t.c_body
    pe = t.body[0] * t.body[3] * (w.F[0, 0, 2] + rc[2])
    spring = 0.0
    for b in range(t.xb.size):
        pe += t.body[1] * t.body[3] * w.F[1 + b, 0, 2]
        for j in range(t.kind.size):
            e = y[t.qi[b, j]] - t.rest[b, j]
            spring += 0.5 * t.k[b, j] * e * e
    return ke, pe, spring
