"""The compiled engine: the coupled Drake diagram's equations in numba, on a moving coil window.

The same equations as the 3-DOF coupled diagrams: the rigid vehicle's of
:func:`maglev_drake.dynamics.builders.build_coupled_diagram` (landing wheels fused into the
coils' generalized force, the feed-forward propulsion of a speed profile, a quench source,
skyhook dampers, vertical coil offsets), integrated with Drake's ``runge_kutta5`` tableau and
fixed steps as :mod:`maglev_drake.dynamics.coupled_floor` does (the floor is this engine without
the window and the extra forces). State y = [x, z_d, theta_d, x_dot, z_dot_d, theta_dot_d,
i_1..i_W (kA), f_1..f_m (N)] (Drake axes for the body, paper z = -z_d, pitch = -theta_d): the
body, the currents of the W coils of the window, then with ``[control]`` the m actuator forces
of the skyhook or LQG controller (:mod:`maglev_drake.dynamics.compiled_control`: the SCM
actuators of the rigid body, m = n; the bogie actuators of the suspended one, m = n_bogie).

**The suspended vehicle** (``suspension.enabled``; the Drake diagram of
:func:`maglev_drake.dynamics.suspended_builder.build_suspended_coupled_diagram`): the body
states are the suspended plant's [q, v] (2 nq: body x, z, pitch, per bogie its slider and, with
``suspension.bogie_pitch``, its pitch), the SCMs and the landing wheels ride on the bogies, and
the plant's mechanics (mass matrix, springs, dampers) are
:mod:`maglev_drake.dynamics.compiled_suspended`'s; the coils, quench, profile force, offsets,
window and endless line are the rigid vehicle's (no skyhook dampers: the suspension has its
own), the controller's actuators between bogie and body (-2 clip(u_b) on each slider).

Generalized force on the body (Drake axes, both sides), evaluated at every RK stage:

    tau = tau_coils (:func:`~maglev_drake.em.coupled_kernel.evaluate_3dof`)
        + tau_wheels (:func:`~maglev_drake.dynamics.landing_wheels.wheel_tau3`)
        + tau_skyhook ([0, -2 sum f_k, 2 cos(pitch) sum X_k f_k], f_k = -c z_dot_k)
        + tau_control (the same form, f_k the clipped actuator states: compiled_control)
        + [m a(t), 0, 0] (the profile's first-order-hold force, as the ``TrajectorySource``)

with the SCM currents I_k(t), dI_k/dt of a quench (SCM q decaying as exp(-(t - t_q)/tau_q)
from t_q, as :class:`~maglev_drake.dynamics.systems.quench_source.QuenchSource`).

**The moving coil window** (DESIGN.md §12). Coil j lies at x_first + j p. The kernel couples
SCM k only to the n_slots coils from ceil((x_k - cut - x_first)/p): a coil behind the rear SCM's
cut has zero coupling, so its current obeys di/dt = -i/tau exactly and never acts on the body
again (the vehicle moves forward); a coil ahead of the front SCM's cut carries no current. The
state therefore holds only W = ceil((X_max - X_min)/p) + n_slots + 5 coils from a base index
b = floor((x_rear - cut - x_first)/p) - 1 (x_rear the rear SCM's position), shifted forward
between steps. A retired coil's energy per side (1/2) L i^2 joins a pending energy W_r that
decays exactly, W_r(t + h) = W_r(t) exp(-2h/tau), and is dissipated at the rate 2 W_r / tau:
the Joule loss and magnetic energy of the whole wake stay in the energy balance without being
state. The body states equal the full-line run's to round-off (the same coils, the same
arithmetic); cost per simulated second and memory per step are independent of the distance run.

**The endless line**: ``n_coils = -1``; coil j's offset is ``offsets[j mod len(offsets)]`` (the
configured line's offsets repeated), none when ``offsets`` is empty.

The step log (:class:`EngineRun`) holds, per step, the window's state and derivative at both
ends in the frame of that step's window and the pending retired energy: enough for the record
(:mod:`maglev_drake.studies.engine_run`) to interpolate every coil quantity at any sample, as
the Drake route does from its step log. Drake-free: numpy and numba only.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
from numba import njit

from maglev_drake.config import Config
from maglev_drake.dynamics import compiled_control as cc
from maglev_drake.dynamics import compiled_suspended as cs
from maglev_drake.dynamics.coupled_floor import C, n_steps, rk5_stage, rk5_update
from maglev_drake.dynamics.landing_wheels import wheel_parameters, wheel_tau3
from maglev_drake.dynamics.frames import pitch_paper, z_paper
from maglev_drake.dynamics.planar_body import body_constants, body_rates
from maglev_drake.dynamics.suspension import SuspendedVehicle
from maglev_drake.em.coupled_kernel import evaluate_3dof
from maglev_drake.em.coil_window import stroke
from maglev_drake.em.coupled_model import (CoupledModel, coupled_model, coupling_table,
                                           kernel_args, steady_currents, window_size)

KA = 1e3


class EngineData(NamedTuple):
    """Everything the compiled engine reads, by name (packed once per run).

    ``table``, ``geo``, ``scm_x``, ``inv_tau``, ``inv_L``, ``motional``: the coupled kernel's
    (:class:`~maglev_drake.em.coupled_model.KernelData`; ``geo`` of the full line, the engine
    rewrites its first coil and count for the window); ``offsets``: per-coil vertical offsets of
    the line (m, paper down; empty: none); ``line``: [x_first, pitch, n_coils (-1: endless), W,
    cut, R, L]; ``body``: (m, J, g, c); ``wheels``: landing wheels packed (empty: none);
    ``skyhook``: [c, n, sum X, sum X^2] (c = 0: none); ``knots_t``, ``knots_f``: the profile's
    force knots (empty: none); ``scm0``: the SCM currents (kAt, n); ``quench``: [k (0-based, -1:
    none), t_q, tau_q]; ``limits``: the stroke (lowest, highest SCM height, m, paper z);
    ``susp``: the suspended plant (:class:`~maglev_drake.dynamics.compiled_suspended.SuspensionData`,
    ``nq = 0`` for the rigid body); ``control``: the ``[control]`` actuators packed
    (:func:`~maglev_drake.dynamics.compiled_control.pack`, site 0: none)."""

    table: np.ndarray
    geo: np.ndarray
    scm_x: np.ndarray
    offsets: np.ndarray
    inv_tau: float
    inv_L: float
    motional: float
    line: np.ndarray
    body: np.ndarray
    wheels: np.ndarray
    skyhook: np.ndarray
    knots_t: np.ndarray
    knots_f: np.ndarray
    scm0: np.ndarray
    quench: np.ndarray
    limits: np.ndarray
    susp: cs.SuspensionData
    control: np.ndarray


@njit(cache=True, inline="always")
def n_body(d):
    """Body states ahead of the currents: 6 (rigid), 2 nq (suspended)."""
    return 6 if d.susp.nq == 0 else 2 * d.susp.nq


@njit(cache=True, inline="always")
def _scm_inputs(scm0, quench, t, u):
    """``scm_currents`` at time t: I_k (kAt), then dI_k/dt (kAt/s)."""
    n = scm0.size
    for k in range(n):
        u[k] = scm0[k]
        u[n + k] = 0.0
    q = int(quench[0])
    if q >= 0 and t >= quench[1]:
        i = scm0[q] * math.exp(-(t - quench[1]) / quench[2])
        u[q] = i
        u[n + q] = -i / quench[2]


@njit(cache=True, inline="always")
def force_hold(knots_t, knots_f, t):
    """The first-order hold of the force knots at t (clamped to the ends, as Drake's)."""
    if knots_t.size == 0:
        return 0.0
    if t <= knots_t[0]:
        return knots_f[0]
    last = knots_t.size - 1
    if t >= knots_t[last]:
        return knots_f[last]
    i = np.searchsorted(knots_t, t, side="right") - 1
    w = (t - knots_t[i]) / (knots_t[i + 1] - knots_t[i])
    return knots_f[i] + w * (knots_f[i + 1] - knots_f[i])


@njit(cache=True, inline="always")
def _skyhook(skyhook, y, tau):
    """Add the skyhook dampers' generalized force to ``tau`` (the Drake system's
    :func:`~maglev_drake.dynamics.systems.skyhook_damper_system.skyhook_tau_3dof`, compiled)."""
    c = skyhook[0]
    if c == 0.0:
        return
    n, sx, sxx = skyhook[1], skyhook[2], skyhook[3]
    cp = math.cos(y[2])
    zd, pd = -y[4], -y[5]
    f_sum = -c * (n * zd - cp * pd * sx)     # skyhook_tau_3dof's closed form, same order
    m_sum = -c * (sx * zd - cp * pd * sxx)
    tau[1] += -2.0 * f_sum
    tau[2] += 2.0 * cp * m_sum


@njit(cache=True)
def _derivative(d, wgeo, woff, t, y, yd, f, tau, wtau, u):
    """dy/dt into ``yd`` at time t (state layout of the module docstring; the suspended plant's
    through :func:`~maglev_drake.dynamics.compiled_suspended.derivative`). False when a height
    leaves the coupling table."""
    (table, geo, scm_x, offsets, inv_tau, inv_L, motional, line, body, wheels, skyhook,
     knots_t, knots_f, scm0, quench, _, susp, control) = d
    _scm_inputs(scm0, quench, t, u)
    fp = force_hold(knots_t, knots_f, t)
    e, on = n_body(d) + int(line[3]), cc.n_states(control) > 0   # the actuators from y[e]
    if susp.nq > 0:
        extra = wtau[:susp.nq] if on else wtau[:0]
        if on:
            cc.bogie_force(control, susp, y, e, extra)
            cc.bogie_rates(control, susp, y, e, yd)
        return cs.derivative(susp, table, wgeo, woff, inv_tau, inv_L, motional, wheels, y[:e],
                             u, fp, yd[:e], f, tau, extra)
    if not evaluate_3dof(table, wgeo, scm_x, woff, inv_tau, inv_L, motional, y[:6], y[6:e], u,
                         yd[6:e], f, tau):
        return False
    if wheels.size > 0:
        wheel_tau3(wheels, y[:6], wtau)
        for c in range(3):
            tau[c] += wtau[c]
    _skyhook(skyhook, y, tau)
    if on:
        cc.scm_force(control, scm_x, y, y, e, tau)
        cc.scm_rates(control, scm_x, y, e, yd)
    tau[0] += fp
    body_rates(body, y, 0, tau, yd)
    return True


@njit(cache=True)
def _base(d, y):
    """The window's first coil for the body state y (module docstring; never before coil 0)."""
    line = d.line
    if d.susp.nq > 0:
        x_rear = cs.rear_x(d.susp, y) - 0.05
    else:
        x_rear = y[0] + math.cos(y[2]) * d.scm_x.min() - 0.05
    return max(0, int(math.floor((x_rear - line[4] - line[0]) / line[1])) - 1)


@njit(cache=True)
def place_window(d, base, wgeo, woff):
    """Point the kernel's line at the window from coil ``base``: its first coil and count in
    ``wgeo``, its offsets in ``woff``."""
    line, offsets = d.line, d.offsets
    W = int(line[3])
    wgeo[0] = line[0] + base * line[1]
    n = W if line[2] < 0 else max(0, min(W, int(line[2]) - base))
    wgeo[3] = n
    if offsets.size > 0:
        for m in range(W):
            j = base + m
            woff[m] = offsets[j % offsets.size] if line[2] < 0 else (
                offsets[j] if j < offsets.size else 0.0)


@njit(cache=True)
def _shift(y, nb, base, new, W, half_L):
    """Move the window (currents from y[nb]) forward from coil ``base`` to ``new``: retire the
    coils that leave (return their energy per side, J), zero the entering ones."""
    s = new - base
    gone = 0.0
    for m in range(min(s, W)):
        gone += half_L * (y[nb + m] * KA) ** 2
    for m in range(W):
        y[nb + m] = y[nb + m + s] if m + s < W else 0.0
    return gone


@njit(cache=True)
def _rk_step(d, wgeo, woff, t, y, k, ys, hs, f, tau, wtau, u):
    """One RK5 step of ``hs`` from (t, y) in place; False when a height leaves the table."""
    for s in range(6):
        rk5_stage(y, k, s, hs, ys)
        if not _derivative(d, wgeo, woff, t + C[s] * hs, ys, k[s], f, tau, wtau, u):
            return False
    rk5_update(y, k, hs)
    return True


@njit(cache=True)
def _outside(d, y):
    """Whether an SCM's height (paper z) left the model's stroke ``d.limits`` at state y."""
    if d.susp.nq > 0:
        return cs.outside(d.susp, y, d.limits)
    z, sp = -y[1], math.sin(-y[2])
    for k in range(d.scm_x.size):
        zk = z - d.scm_x[k] * sp
        if zk < d.limits[0] or zk > d.limits[1]:
            return True
    return False


@njit(cache=True)
def _log_end(d, y, yd, s, XB, XDB, q):
    """Row q of the step-end log in the frame of the step's window: the state before the
    shift and its derivative, the retired coils' rate -i/tau (they are out of reach), the
    actuators' rates."""
    W, nb = int(d.line[3]), n_body(d)
    XB[q] = y
    XDB[q, :nb] = yd[:nb]
    for c in range(W):
        XDB[q, nb + c] = yd[nb + c - s] if c >= s else -y[nb + c] * d.inv_tau
    XDB[q, nb + W:] = yd[nb + W:]


@njit(cache=True)
def _integrate(d, y, base, n_steps, h, t_end, k, ys, f, tau, wtau, u, yd, yb, woff, wgeo,
               T, XA, XDA, XB, XDB, BASE, PEND):
    """Fixed-step RK5 from t = 0 (Drake's step times: t + h, the last step to ``t_end``),
    logging per step q the window state and derivative at its start (frame of its window,
    ``BASE[q]``) and at its end (the same frame), the pending retired energy ``PEND[q]``.
    Returns (steps completed, status: 0 ok, 1 left the stroke, 2 left the coupling table,
    derivative evaluations)."""
    W, half_L = int(d.line[3]), 0.5 * d.line[6]
    pend, evals, t = 0.0, 0, 0.0
    place_window(d, base, wgeo, woff)
    ok = _derivative(d, wgeo, woff, t, y, yd, f, tau, wtau, u)
    T[0], XA[0], XDA[0], BASE[0], PEND[0] = t, y, yd, base, pend
    if not ok:
        return 0, 2, evals
    for step in range(n_steps):
        hs = t_end - t if step == n_steps - 1 else h
        if not _rk_step(d, wgeo, woff, t, y, k, ys, hs, f, tau, wtau, u):
            return step, 2, evals + 6
        evals += 6
        t = t + hs if step < n_steps - 1 else t_end
        pend *= math.exp(-2.0 * hs * d.inv_tau)
        yb[:] = y
        new = _base(d, y)
        s = max(0, new - base)
        if s > 0:
            pend += _shift(y, n_body(d), base, new, W, half_L)
            base = new
            place_window(d, base, wgeo, woff)
        ok = _derivative(d, wgeo, woff, t, y, yd, f, tau, wtau, u)
        _log_end(d, yb, yd, s, XB, XDB, step)
        T[step + 1], XA[step + 1], XDA[step + 1] = t, y, yd
        BASE[step + 1], PEND[step + 1] = base, pend
        if not ok:
            return step + 1, 2, evals
        if _outside(d, y):
            return step + 1, 1, evals
    return n_steps, 0, evals


class EngineRun(NamedTuple):
    """Step log of one run, m + 1 step times (``t``): the window state ``x`` and its derivative
    ``xd`` (m + 1, nb + W + nc: the body's nb states (6, or the suspended plant's 2 nq), Drake
    axes, the window's currents in kA, the nc actuator forces in N) at each step's start in
    the frame of its window (first coil ``base``), ``x_end`` / ``xd_end`` (m, nb + W + nc)
    at each step's end in the same frame, the ``pending`` retired energy per side (J) at each
    step time; ``status`` 0 ok, 1 an SCM left the stroke, 2 a height left the coupling table;
    ``steps`` completed of ``n_steps``; derivative evaluations (6 a step, as Drake counts)."""

    t: np.ndarray
    x: np.ndarray
    xd: np.ndarray
    x_end: np.ndarray
    xd_end: np.ndarray
    base: np.ndarray
    pending: np.ndarray
    status: int
    steps: int
    n_steps: int
    evaluations: int
    nb: int
    nc: int = 0

    @property
    def body(self) -> np.ndarray:
        return self.x[:, :self.nb]

    @property
    def body_dot(self) -> np.ndarray:
        return self.xd[:, :self.nb]

    @property
    def control(self) -> np.ndarray:
        """The actuator forces (m + 1, nc; N)."""
        return self.x[:, self.x.shape[1] - self.nc:]

    @property
    def control_dot(self) -> np.ndarray:
        return self.xd[:, self.xd.shape[1] - self.nc:]


def _buffers(d: EngineData, m: int):
    """Work arrays and the step log of a run of m steps."""
    n, W, nq = d.scm_x.size, int(d.line[3]), max(3, d.susp.nq)
    ny = n_body(d) + W + cc.n_states(d.control)
    work = (np.empty((6, ny)), np.empty(ny), np.empty((n, 5)), np.empty(nq), np.empty(nq),
            np.empty(2 * n), np.empty(ny), np.empty(ny),
            np.zeros(W if d.offsets.size else 0), d.geo.copy())
    log = (np.empty(m + 1), np.empty((m + 1, ny)), np.empty((m + 1, ny)), np.empty((m, ny)),
           np.empty((m, ny)), np.empty(m + 1, np.int64), np.empty(m + 1))
    return work, log


def run(d: EngineData, body0, currents0, base0: int, h: float, t_end: float,
        control0=None) -> EngineRun:
    """Integrate one vehicle from ``body0`` (its nb states, Drake axes) and the window's
    currents ``currents0`` (W, kA) from coil ``base0`` to ``t_end`` (s) with fixed steps ``h``,
    the actuator forces (``d.control``) from ``control0`` (nc, N; default zero, the Drake
    diagram's default state)."""
    W, nb, nc = int(d.line[3]), n_body(d), cc.n_states(d.control)
    f0 = np.zeros(nc) if control0 is None else np.asarray(control0, float)
    if f0.shape != (nc,):
        raise ValueError(f"control0 must hold the {nc} actuator states, got {f0.size}")
    y = np.concatenate([np.asarray(body0, float), np.asarray(currents0, float), f0])
    if y.size != nb + W + nc:
        raise ValueError(f"body0 and currents0 must hold {nb} body states and the window's {W} "
                         f"coils, got {y.size - nc}")
    m = int(n_steps(float(t_end), float(h)))
    work, log = _buffers(d, m)
    done, status, evals = _integrate(d, y, int(base0), m, float(h), float(t_end), *work, *log)
    T, XA, XDA, XB, XDB, BASE, PEND = log
    keep = done + 1
    return EngineRun(T[:keep], XA[:keep], XDA[:keep], XB[:done], XDB[:done], BASE[:keep],
                     PEND[:keep], int(status), int(done), m, int(evals), nb, nc)


def pack(cfg: Config, model: CoupledModel, *, profile=None, duration: float = 0.0,
         quench=None, damping: float = 0.0, endless: bool = False,
         schedule=None) -> EngineData:
    """The :class:`EngineData` of the 3-DOF coupled vehicle ``model`` (its line, SCMs, currents
    and offsets), rigid or, with ``suspension.enabled``, on its bogies (the landing wheels then
    under the bogies), with the landing wheels of ``cfg``, a speed ``profile``
    (:class:`~maglev_drake.speed_profile.SpeedProfile`: its force knots on [0, ``duration``]),
    a ``quench`` (:class:`~maglev_drake.studies.scenarios.Quench`-like: ``scm`` 1-based,
    ``t_q``, ``tau``), skyhook ``damping`` (N s/m per SCM position and side), the endless line
    (offsets repeated with the line's period) and the LQG's gain ``schedule`` (``control.kind =
    "lqg"``: :func:`~maglev_drake.dynamics.compiled_control.pack`)."""
    kd = kernel_args(model, coupling_table(model.par, model.cut, model.n_slots))
    X = model.scm_x
    susp = (cs.suspension_data(SuspendedVehicle(cfg), cfg.landing_wheels.x)
            if cfg.suspension.enabled else cs.rigid())
    kt, kf = (np.empty(0), np.empty(0)) if profile is None else (
        np.asarray(a, float) for a in profile.force_knots(cfg.vehicle.mass, duration))
    line = np.array([model.line.x_first, model.par.pitch, -1.0 if endless else model.line.n_coils,
                     window_size(model), model.cut, model.par.R, model.par.L])
    q = (np.array([-1.0, 0.0, 1.0]) if quench is None
         else np.array([quench.scm - 1.0, quench.t_q, quench.tau]))
    return EngineData(
        kd.table, kd.geo, kd.scm_x, kd.offsets, kd.inv_tau, kd.inv_L, kd.motional, line,
        body_constants(cfg.vehicle), wheel_parameters(cfg).packed(),
        np.array([float(damping), X.size, X.sum(), (X * X).sum()]), kt, kf,
        model.scm_inputs[:X.size].copy(), q, np.asarray(stroke(model.par), float), susp,
        cc.pack(cfg, susp, schedule))


def start(cfg: Config, model: CoupledModel, d: EngineData, z0: float, pitch0: float, v: float):
    """(body state, window currents, base coil) of a start at paper height ``z0`` (m), pitch
    ``pitch0`` (rad), speed ``v``, x = 0: the steady currents at that pose (zero at rest), as
    :meth:`~maglev_drake.dynamics.builders.CoupledHandles.initialize` (the suspended vehicle's
    bogies where the rigid body puts them, :func:`~maglev_drake.dynamics.compiled_suspended.start_state`)."""
    body0 = (np.array([0.0, z_paper(z0), pitch_paper(pitch0), v, 0.0, 0.0]) if d.susp.nq == 0
             else cs.start_state(d.susp, z0, pitch0, v))
    base = int(_base(d, body0))
    W = int(d.line[3])
    i = np.zeros(W)
    if v > 0:
        full = steady_currents(model, cfg, v, z0, pitch0)
        n = max(0, min(W, full.size - base))
        i[:n] = full[base:base + n]
    return body0, i, base
