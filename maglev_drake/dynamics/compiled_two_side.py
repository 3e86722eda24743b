"""The compiled engine of the rigid 6-DOF vehicle between both walls: the two-wall Drake diagram's
equations in numba, on the moving coil window.

The Drake diagram is :func:`maglev_drake.dynamics.two_side_builder.build_two_side_diagram`: a
MultibodyPlant with the car body on an RpyFloatingJoint, the two walls' mesh currents
(:mod:`maglev_drake.em.two_side_circuit`, cross-connected or not) and, with
``guide_wheels.enabled``, the guide wheels' force system. State (Drake axes, z up, y left; paper
z = -z_d, y = -y_d, pitch = -pitch_d, yaw = -yaw_d, roll = roll_d, ``dynamics/frames.py``)

    y = [roll_d, pitch_d, yaw_d, x, y_d, z_d, w_x, w_y, w_z, v_x, v_y, v_z, a_L(W), a_R(W)(, g(W))]

with v = [w_WB, v_WBo] the RpyFloatingJoint's velocities: the body's angular velocity and its
origin's velocity, both in world axes (Drake's SpaceXYZFloatingMobilizer; tested against the
plant's MapVelocityToQDot and forward dynamics), then the window's mesh currents (kA), one block
of W coils per mesh (left and right figure-eights, the guidance mesh when cross-connected).

**Kinematics.** R = Rz(yaw) Ry(pitch) Rx(roll); q_dot = N(q) v with the translation q_dot = v_WBo
and the angle rates

    roll' = (cos(yaw) w_x + sin(yaw) w_y) / cos(pitch),  pitch' = -sin(yaw) w_x + cos(yaw) w_y,
    yaw' = w_z + sin(pitch) roll'.

**Body** (mass m, central inertia I_B = diag(Jxx, Jyy, Jzz), C.G. at body point c = (0, 0, cg_z)
paper; p = R c in world). Newton-Euler about the C.G. with the generalized force [M, F] of the
applied forces about the body origin (J^T F for these velocities):

    m a_cm = F + m g,   I_W alpha + w x (I_W w) = M - p x F,   I_W = R I_B R^T,
    a_o = a_cm - alpha x p - w x (w x p),

(gravity g = (0, 0, -g) Drake acts at the C.G., so its moment about the C.G. vanishes), solved in
closed form: alpha = R I_B^-1 R^T (M - p x F - w x I_W w). Evaluated in paper axes (a rotation of
Drake's by pi about x: the equations keep their form, g = (0, 0, +g)) and flipped back.

**Forces.** The coils: :func:`maglev_drake.em.two_side_kernel.evaluate_fast` (the Drake system's
compiled kernel, the same arithmetic) gives per SCM F_x, F_y, F_z (paper) at arms R r_k; the
generalized force is [sum r_k x (0, F_y, F_z), sum (0, F_y, F_z)] (the drag balanced by the
propulsion, as the Drake system: an output only). Guide wheel i at body point r_i (paper),
rr_i = R r_i: its sideways offset dy_i = y + rr_i,y - r_i,y and rate dy_i' = y_dot + (w x rr_i)_y,
the force (0, -k dy_i - c dy_i', 0) at rr_i
(:class:`~maglev_drake.dynamics.systems.guide_wheel_system.GuideWheelSystem`).

**Window** (:mod:`maglev_drake.dynamics.compiled_engine`'s, DESIGN.md §12): the kernel's line
starts at the window's first coil b (the rear SCM's first slot, less a coil, over all 2n SCMs'
world x) with W coils, W = ``window_size`` of the one-side model; each mesh block shifts forward
between steps. A retired figure-eight or guidance current decays as exp(-t R_m / L_m) and never
couples again; its energy (1/2) L_m i^2 joins that mesh kind's pending energy, decaying as
exp(-2 h R_m / L_m), dissipated at 2 W_r R_m / L_m. The body states equal the full-line Drake
run's to round-off. **Endless line**: ``n_coils = -1``, coil j's offsets those of coil j mod N.

Integrator: Drake's ``runge_kutta5`` tableau, fixed steps
(:mod:`maglev_drake.dynamics.coupled_floor`'s stages); the run stops, as the Drake route's monitor,
at the first step where an SCM height (paper z - X sin(pitch) + Y cos(pitch) sin(roll),
:func:`~maglev_drake.dynamics.vehicle.scm_heights_lr`) leaves the stroke or reaches touchdown
(this vehicle has no landing wheels). Drake-free: numpy and numba only.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
from numba import njit

from maglev_drake.dynamics.compiled_engine import KA, EngineRun
from maglev_drake.dynamics.coupled_floor import n_steps, rk5_stage, rk5_update
from maglev_drake.em.coil_window import stroke
from maglev_drake.em.two_side_kernel import _rotation, evaluate_fast

NB = 12   # body states ahead of the currents


class TwoSideData(NamedTuple):
    """What the engine reads (packed once per run by :func:`pack`).

    ``terms``, ``geo``, ``points``, ``offsets``, ``lateral``: the two-side kernel's
    (:class:`~maglev_drake.em.two_side_circuit.TwoSideKernelData`; ``geo`` of the line, the
    engine rewrites its first coil and count for the window); ``scm_in``: the SCM currents
    [kAt, kAt/s] (2n); ``line``: [x_first, pitch, n_coils (-1: endless), W, n_mesh, cut];
    ``rl``: R_m / L_m of the figure-eight and guidance meshes; ``half_l``: L_m / 2 (H);
    ``body``: [m, Jxx, Jyy, Jzz, cg_z (paper), g]; ``wheels``: guide-wheel body points (n_w, 3,
    paper; none: (0, 3)); ``wheel_kc``: their lateral k, c; ``limits``: [lowest, highest SCM
    height, touchdown] (m, paper z); ``scm_x``, ``scm_y``: the SCMs' body X and |Y|."""

    terms: np.ndarray
    geo: np.ndarray
    points: np.ndarray
    offsets: np.ndarray
    lateral: np.ndarray
    scm_in: np.ndarray
    line: np.ndarray
    rl: np.ndarray
    half_l: np.ndarray
    body: np.ndarray
    wheels: np.ndarray
    wheel_kc: np.ndarray
    limits: np.ndarray
    scm_x: np.ndarray
    scm_y: float


@njit(cache=True, inline="always")
def paper_pose_twist(y, pose, twist):
    """Paper pose (x, y, z, roll, pitch, yaw) and twist (v, w in world) of the Drake state y."""
    pose[0], pose[1], pose[2] = y[3], -y[4], -y[5]
    pose[3], pose[4], pose[5] = y[0], -y[1], -y[2]
    twist[0], twist[1], twist[2] = y[9], -y[10], -y[11]
    twist[3], twist[4], twist[5] = y[6], -y[7], -y[8]


@njit(cache=True, inline="always")
def _cross(a, b, out):
    """out = a x b (3-vectors)."""
    out[0] = a[1] * b[2] - a[2] * b[1]
    out[1] = a[2] * b[0] - a[0] * b[2]
    out[2] = a[0] * b[1] - a[1] * b[0]


@njit(cache=True)
def coil_tau(forces, arms, tau):
    """[M, F] (paper, about the body origin) of the SCMs' lateral and vertical forces into tau."""
    tau[:] = 0.0
    for r in range(forces.shape[0]):
        fy, fz = forces[r, 1], forces[r, 2]
        tau[0] += arms[r, 1] * fz - arms[r, 2] * fy
        tau[1] -= arms[r, 0] * fz
        tau[2] += arms[r, 0] * fy
        tau[4] += fy
        tau[5] += fz


@njit(cache=True)
def wheel_loads(d, R, pose, twist, loads):
    """The guide wheels' lateral loads on the body (N, paper y) into ``loads``; returns their
    spring energy (J)."""
    k, c = d.wheel_kc[0], d.wheel_kc[1]
    rr = np.empty(3)
    energy = 0.0
    for i in range(d.wheels.shape[0]):
        for a in range(3):
            rr[a] = R[a, 0] * d.wheels[i, 0] + R[a, 1] * d.wheels[i, 1] + R[a, 2] * d.wheels[i, 2]
        dy = pose[1] + rr[1] - d.wheels[i, 1]
        dyd = twist[1] + twist[5] * rr[0] - twist[3] * rr[2]
        loads[i] = -k * dy - c * dyd
        energy += 0.5 * k * dy * dy
    return energy


@njit(cache=True)
def wheel_tau(d, R, pose, twist, tau):
    """Add the guide wheels' [M, F] (paper) to tau."""
    loads = np.empty(d.wheels.shape[0])
    wheel_loads(d, R, pose, twist, loads)
    for i in range(loads.size):
        rx = R[0, 0] * d.wheels[i, 0] + R[0, 1] * d.wheels[i, 1] + R[0, 2] * d.wheels[i, 2]
        rz = R[2, 0] * d.wheels[i, 0] + R[2, 1] * d.wheels[i, 1] + R[2, 2] * d.wheels[i, 2]
        tau[0] -= rz * loads[i]
        tau[2] += rx * loads[i]
        tau[4] += loads[i]


@njit(cache=True)
def _inertia_apply(d, R, vec, inverse, out):
    """out = R diag(J)^(+-1) R^T vec (the world inertia, or its inverse, applied to vec)."""
    b = np.empty(3)
    for a in range(3):
        j = d.body[1 + a]
        b[a] = (R[0, a] * vec[0] + R[1, a] * vec[1] + R[2, a] * vec[2]) * (1.0 / j if inverse
                                                                           else j)
    for a in range(3):
        out[a] = R[a, 0] * b[0] + R[a, 1] * b[1] + R[a, 2] * b[2]


@njit(cache=True)
def _body_frame(d, y):
    """(paper pose, twist, R, C.G. arm p = R c, angular velocity w) of the Drake state y."""
    pose, twist = np.empty(6), np.empty(6)
    paper_pose_twist(y, pose, twist)
    R = _rotation(pose)
    p = np.array([R[0, 2], R[1, 2], R[2, 2]]) * d.body[4]
    return pose, twist, R, p, twist[3:].copy()


@njit(cache=True, inline="always")
def rpy_rates(q, w, out):
    """out[:3] = the RPY angle rates of angles q[:3] = (roll_d, pitch_d, yaw_d) at the world
    angular velocity w (module docstring's kinematics)."""
    cp, sp = math.cos(q[1]), math.sin(q[1])
    cy, sy = math.cos(q[2]), math.sin(q[2])
    rd = (cy * w[0] + sy * w[1]) / cp
    out[0], out[1], out[2] = rd, -sy * w[0] + cy * w[1], w[2] + sp * rd


@njit(cache=True)
def body_rates(d, y, tau, yd):
    """yd[:12] = [q_dot, v_dot] of the Drake state y[:12] under the applied generalized force
    ``tau`` (6, Drake axes: [M, F] about the body origin), module docstring."""
    pose, twist, R, p, w = _body_frame(d, y)
    m, g = d.body[0], d.body[5]
    M = np.array([tau[0], -tau[1], -tau[2]])          # paper
    F = np.array([tau[3], -tau[4], -tau[5]])
    t1, t2, iw = np.empty(3), np.empty(3), np.empty(3)
    _cross(p, F, t1)
    _inertia_apply(d, R, w, False, iw)
    _cross(w, iw, t2)
    alpha = np.empty(3)
    _inertia_apply(d, R, M - t1 - t2, True, alpha)
    _cross(alpha, p, t1)
    _cross(w, p, t2)
    wwp = np.empty(3)
    _cross(w, t2, wwp)
    a = F / m - t1 - wwp
    a[2] += g
    rpy_rates(y, y[6:9], yd)
    yd[3], yd[4], yd[5] = y[9], y[10], y[11]
    yd[6], yd[7], yd[8] = alpha[0], -alpha[1], -alpha[2]
    yd[9], yd[10], yd[11] = a[0], -a[1], -a[2]


@njit(cache=True)
def energies(d, y):
    """(kinetic, gravitational, guide-wheel spring) energy (J) of the Drake state y[:12]:
    1/2 m |v_o + w x p|^2 + 1/2 w . I_W w, m g z_cm (Drake z up), sum 1/2 k dy_i^2."""
    pose, twist, R, p, w = _body_frame(d, y)
    m, g = d.body[0], d.body[5]
    wp, iw = np.empty(3), np.empty(3)
    _cross(w, p, wp)
    _inertia_apply(d, R, w, False, iw)
    v = twist[:3] + wp
    ke = 0.5 * m * (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]) + 0.5 * (w[0] * iw[0] + w[1] * iw[1]
                                                                       + w[2] * iw[2])
    spring = wheel_loads(d, R, pose, twist, np.empty(d.wheels.shape[0]))
    return ke, -m * g * (pose[2] + p[2]), spring


@njit(cache=True)
def derivative(d, wgeo, woff, wlat, y, yd, forces, arms, tau):
    """dy/dt into ``yd`` (module docstring's layout); the SCM forces and arms (2n, 3, paper)
    into ``forces``, ``arms``, the generalized force (Drake) into ``tau``; returns P_scm (W)."""
    pose, twist = np.empty(6), np.empty(6)
    paper_pose_twist(y, pose, twist)
    p_scm = evaluate_fast(d.terms, wgeo, d.points, woff, wlat, y[NB:], pose, twist, d.scm_in,
                          yd[NB:], forces, arms)
    coil_tau(forces, arms, tau)
    if d.wheels.shape[0] > 0:
        wheel_tau(d, _rotation(pose), pose, twist, tau)
    for a in (1, 2, 4, 5):   # paper -> Drake
        tau[a] = -tau[a]
    body_rates(d, y, tau, yd)
    return p_scm


@njit(cache=True)
def scm_x_world(d, y):
    """The rearmost SCM's world x (m) at the Drake state y."""
    pose, twist = np.empty(6), np.empty(6)
    paper_pose_twist(y, pose, twist)
    R = _rotation(pose)
    lo = np.inf
    for s in range(2):
        for k in range(d.points.shape[1]):
            pt = d.points[s, k]
            lo = min(lo, pose[0] + R[0, 0] * pt[0] + R[0, 1] * pt[1] + R[0, 2] * pt[2])
    return lo


@njit(cache=True)
def base_coil(d, y):
    """The window's first coil for the Drake state y (never before coil 0)."""
    return coil_behind(d, scm_x_world(d, y))


@njit(cache=True)
def coil_behind(d, x_scm):
    """The window's first coil for the rearmost SCM at world x ``x_scm`` (never before coil 0)."""
    line = d.line
    x_rear = x_scm - 0.05
    return max(0, int(math.floor((x_rear - line[5] - line[0]) / line[1])) - 1)


@njit(cache=True)
def place_window(d, base, wgeo, woff, wlat):
    """Point the kernel's line at the window from coil ``base`` (first coil, W coils in
    ``wgeo``) and its vertical and lateral offsets (both walls) in ``woff``, ``wlat``."""
    line = d.line
    W, N = int(line[3]), int(line[2])
    wgeo[0] = line[0] + base * line[1]
    wgeo[3] = W
    for src, dst in ((d.offsets, woff), (d.lateral, wlat)):
        if src.size == 0:
            continue
        n = src.shape[1]
        for m in range(W):
            j = base + m
            for s in range(2):
                dst[s, m] = src[s, j % n] if N < 0 else (src[s, j] if j < n else 0.0)


@njit(cache=True)
def shift(d, y, s, pend, nb):
    """Move every mesh block of the window (currents from y[nb]) forward by ``s`` coils: retire
    the coils that leave (their energy into ``pend``: figure-eight, guidance), zero the
    entering ones."""
    W, n_mesh = int(d.line[3]), int(d.line[4])
    for b in range(n_mesh):
        o = nb + b * W
        kind = 0 if b < 2 else 1
        for m in range(min(s, W)):
            pend[kind] += d.half_l[kind] * (y[o + m] * KA) ** 2
        for m in range(W):
            y[o + m] = y[o + m + s] if m + s < W else 0.0


@njit(cache=True)
def outside(d, y):
    """Whether an SCM height (paper z) left the stroke or reached touchdown at state y (the
    Drake route's monitor, :func:`maglev_drake.studies.run_loop.height_limit`)."""
    z, pitch, roll = -y[5], -y[1], y[0]
    sp, lat = math.sin(pitch), math.cos(pitch) * math.sin(roll)
    lo, hi = np.inf, -np.inf
    for k in range(d.scm_x.size):
        for side in (-1.0, 1.0):
            h = z - d.scm_x[k] * sp + side * d.scm_y * lat
            lo, hi = min(lo, h), max(hi, h)
    return beyond(d, lo, hi)


@njit(cache=True, inline="always")
def beyond(d, lo, hi):
    """Whether the lowest and highest SCM heights ``lo``, ``hi`` (paper z) leave the stroke or
    reach touchdown."""
    return lo < d.limits[0] or hi > d.limits[1] or hi >= d.limits[2]


@njit(cache=True)
def log_end(d, y, yd, s, XB, XDB, q, nb):
    """Row q of the step-end log in the frame of the step's window: the state before the shift
    and its derivative (the retired coils' rate -i R_m / L_m: out of reach); the currents from
    y[nb]."""
    W, n_mesh = int(d.line[3]), int(d.line[4])
    XB[q] = y
    XDB[q, :nb] = yd[:nb]
    for b in range(n_mesh):
        o, rl = nb + b * W, d.rl[0 if b < 2 else 1]
        for c in range(W):
            XDB[q, o + c] = yd[o + c - s] if c >= s else -y[o + c] * rl


@njit(cache=True)
def advance(d, y, yb, base, new_base, hs, pend, wgeo, woff, wlat, nb):
    """After a step of ``hs``: decay the retired energies ``pend``, keep the step's end state in
    ``yb`` and move the window (currents from y[nb]) from coil ``base`` to ``new_base``;
    returns the shift (coils)."""
    pend[0] *= math.exp(-2.0 * hs * d.rl[0])
    pend[1] *= math.exp(-2.0 * hs * d.rl[1])
    yb[:] = y
    s = max(0, new_base - base)
    if s > 0:
        shift(d, y, s, pend, nb)
        place_window(d, base + s, wgeo, woff, wlat)
    return s


@njit(cache=True)
def _rk_step(d, wgeo, woff, wlat, y, k, ys, hs, forces, arms, tau):
    """One RK5 step of ``hs`` from y in place (the SCM currents are constant: no time)."""
    for s in range(6):
        rk5_stage(y, k, s, hs, ys)
        derivative(d, wgeo, woff, wlat, ys, k[s], forces, arms, tau)
    rk5_update(y, k, hs)


@njit(cache=True)
def _integrate(d, y, base, m, h, t_end, work, T, XA, XDA, XB, XDB, BASE, PEND):
    """Fixed-step RK5 from t = 0 (Drake's step times), logging per step q the window state and
    derivative at its start and end (frame of its window ``BASE[q]``) and the pending retired
    energies ``PEND[q]``. Returns (steps completed, status: 0 ok, 1 an SCM left the stroke or
    touched down, derivative evaluations)."""
    k, ys, yd, yb, woff, wlat, wgeo, forces, arms, tau = work
    pend, t = np.zeros(2), 0.0
    place_window(d, base, wgeo, woff, wlat)
    derivative(d, wgeo, woff, wlat, y, yd, forces, arms, tau)
    T[0], XA[0], XDA[0], BASE[0], PEND[0] = t, y, yd, base, pend
    if outside(d, y):
        return 0, 1, 0
    for step in range(m):
        hs = t_end - t if step == m - 1 else h
        _rk_step(d, wgeo, woff, wlat, y, k, ys, hs, forces, arms, tau)
        t = t + hs if step < m - 1 else t_end
        s = advance(d, y, yb, base, base_coil(d, y), hs, pend, wgeo, woff, wlat, NB)
        base += s
        derivative(d, wgeo, woff, wlat, y, yd, forces, arms, tau)
        log_end(d, yb, yd, s, XB, XDB, step, NB)
        T[step + 1], XA[step + 1], XDA[step + 1] = t, y, yd
        BASE[step + 1], PEND[step + 1] = base, pend
        if outside(d, y):
            return step + 1, 1, 6 * (step + 1)
    return m, 0, 6 * m


def work_arrays(d: TwoSideData):
    """(stage rates, stage state, derivative, step-end state, window offsets (vertical,
    lateral), window geo, SCM forces, arms, generalized force) of one vehicle."""
    W, n = int(d.line[3]), d.points.shape[1]
    ny = NB + int(d.line[4]) * W
    return (np.empty((6, ny)), np.empty(ny), np.empty(ny), np.empty(ny),
            np.zeros((2, W) if d.offsets.size else (0, 0)),
            np.zeros((2, W) if d.lateral.size else (0, 0)), d.geo.copy(),
            np.empty((2 * n, 3)), np.empty((2 * n, 3)), np.empty(6))


def run(d: TwoSideData, body0, currents0, base0: int, h: float, t_end: float) -> EngineRun:
    """Integrate from ``body0`` (12, Drake axes) and the window's mesh currents ``currents0``
    (n_mesh W, kA) from coil ``base0`` to ``t_end`` with fixed steps ``h``: the step log as
    :class:`~maglev_drake.dynamics.compiled_engine.EngineRun` (``pending``: (m + 1, 2), the
    figure-eight and guidance meshes' retired energy, J, both walls)."""
    y, m, log = new_log(d, body0, currents0, h, t_end)
    done, status, evals = _integrate(d, y, int(base0), m, float(h), float(t_end),
                                     work_arrays(d), *log)
    return logged(log, done, status, evals, m, NB)


def new_log(d: TwoSideData, body0, currents0, h: float, t_end: float):
    """(start state, steps m, empty step log) of a run from ``body0`` (the body's or plant's
    states) and the window currents ``currents0``."""
    y = np.concatenate([np.asarray(body0, float), np.asarray(currents0, float)])
    ny = len(body0) + int(d.line[4]) * int(d.line[3])
    if y.size != ny:
        raise ValueError(f"body0 and currents0 must hold {ny} states, got {y.size}")
    m = int(n_steps(float(t_end), float(h)))
    return y, m, (np.empty(m + 1), np.empty((m + 1, ny)), np.empty((m + 1, ny)),
                  np.empty((m, ny)), np.empty((m, ny)), np.empty(m + 1, np.int64),
                  np.empty((m + 1, 2)))


def logged(log, done: int, status: int, evals: int, m: int, nb: int) -> EngineRun:
    """The :class:`EngineRun` of the filled step log ``log`` (``done`` of ``m`` steps)."""
    T, XA, XDA, XB, XDB, BASE, PEND = log
    keep = done + 1
    return EngineRun(T[:keep], XA[:keep], XDA[:keep], XB[:done], XDB[:done], BASE[:keep],
                     PEND[:keep], int(status), int(done), m, int(evals), nb)


def pack(cfg, coils, window: int, endless: bool = False) -> TwoSideData:
    """The :class:`TwoSideData` of the two-wall coil system ``coils`` (a
    :class:`~maglev_drake.dynamics.systems.two_side_coil_current_system.TwoSideCoilCurrentSystem`:
    its model and kernel data, the Drake route's) with a window of ``window`` coils, the body and
    guide wheels of ``cfg``; ``endless``: the line's offsets repeated without end."""
    model, kd = coils.model, coils.kernel_args
    mesh, veh, gw = model.mesh, cfg.vehicle, cfg.guide_wheels
    line = np.array([model.line.x_first, model.par.pitch, -1.0 if endless else model.line.n_coils,
                     window, mesh.n_mesh, model.cut])
    wheels = (np.column_stack([gw.x, gw.y, gw.z]).astype(float) if gw.enabled
              else np.zeros((0, 3)))
    lo, hi = stroke(model.par)
    return TwoSideData(
        kd.terms, kd.geo, kd.points, kd.offsets, kd.lateral, np.asarray(model.scm_inputs, float),
        line, np.array([mesh.R8 / mesh.L8, mesh.Rg / mesh.Lg]), 0.5 * np.array([mesh.L8, mesh.Lg]),
        np.array([veh.mass, *veh.inertia, veh.cg_z, veh.gravity], float), wheels,
        np.array([gw.lateral_stiffness, gw.lateral_damping], float),
        np.array([lo, hi, veh.touchdown_z]), np.asarray(veh.scm_x, float), float(veh.scm_y))


def start(d: TwoSideData, coils, z0, pitch0, v, lateral0=(0.0, 0.0, 0.0)):
    """(body state, window currents, base coil) of the Drake route's start
    (:meth:`~maglev_drake.dynamics.two_side_builder.TwoSideHandles.initialize`): paper height
    ``z0``, pitch ``pitch0``, lateral pose ``lateral0`` = (y0 m, roll0, yaw0 rad), speed ``v``;
    the centred vehicle's steady mesh currents at (z0, pitch0) (zero at rest)."""
    y0, roll0, yaw0 = (float(a) for a in lateral0)
    body0 = np.zeros(NB)
    body0[0], body0[1], body0[2] = roll0, -pitch0, -yaw0
    body0[4], body0[5], body0[9] = -y0, -z0, v
    base = int(base_coil(d, body0))
    W, n_mesh, nc = int(d.line[3]), int(d.line[4]), coils.model.line.n_coils
    i = np.zeros(n_mesh * W)
    if v > 0:
        full = coils.steady_state(z0, v, pitch0)
        n = max(0, min(W, nc - base))
        for b in range(n_mesh):
            i[b * W:b * W + n] = full[b * nc + base:b * nc + base + n]
    return body0, i, base
