"""A 6-DOF two-wall run on the compiled engine, through the run loop's record and judge steps.

:mod:`maglev_drake.dynamics.compiled_two_side` integrates the rigid 6-DOF vehicle between both
walls (cross-connected or not, guide wheels per ``guide_wheels.enabled``) with the two-wall Drake
diagram's equations, tableau and steps on a moving coil window. This module builds its data from
a :class:`~maglev_drake.vehicle_model.VehicleModel` (the coil system the Drake route builds:
the same line, offsets and steady start), runs it and hands the step log to
:mod:`maglev_drake.studies.run_loop` as a Drake run's: the quintic-Hermite resampling of the
body, the stroke and touchdown search of a stopped run, the record's assembly and the judge are
the same code. The record has the Drake route's keys
(:func:`~maglev_drake.studies.run_loop.two_wall_recorder`: ``fz_scm``, ``y``, ``roll``, ``yaw``,
``drag``, ``joule_power``, ``fy_total``, ``wheel_load_i``); per sample t on step q the window's
mesh currents are the cubic Hermite of their values and rates at the step's two ends (the Drake
route's interpolation), the forces the compiled kernel's at the sampled body state, the Joule
power the window's plus the retired meshes' 2 W_r(t) R_m / L_m, W_r(t) = W_r(t_q)
exp(-2 (t - t_q) R_m / L_m); the accelerations the compiled body's under the coils' generalized
and guide wheels' generalized force (:func:`maglev_drake.dynamics.compiled_two_side.body_rates`).
"""

from __future__ import annotations

import time

import numpy as np
from numba import njit

from maglev_drake.dynamics import compiled_two_side as ct
from maglev_drake.dynamics.compiled_engine import KA
from maglev_drake.em.two_side_kernel import _rotation, evaluate_fast
from maglev_drake.studies import run_loop
from maglev_drake.vehicle_model import VehicleModel

PAIRS = [(3, 9), (4, 10), (5, 11)]   # (position, velocity) columns: the translation


@njit(cache=True)
def _hermite(a0, d0, a1, d1, h, r, out):
    """Cubic Hermite of values a0, a1 and rates d0, d1 over a step of h at fraction r."""
    r2 = r * r
    r3 = r2 * r
    w0, w1, w2, w3 = 2 * r3 - 3 * r2 + 1, (r3 - 2 * r2 + r) * h, -2 * r3 + 3 * r2, (r3 - r2) * h
    for c in range(out.size):
        out[c] = w0 * a0[c] + w1 * d0[c] + w2 * a1[c] + w3 * d1[c]


@njit(cache=True)
def _joule(d, cur, pend, dt):
    """Joule power (W, both walls) of the window's mesh currents ``cur`` (kA) and of the
    retired meshes' pending energy ``pend`` (J at the step start) ``dt`` s into the step."""
    W, rl = int(d.line[3]), d.rl
    out = 0.0
    for c in range(cur.size):
        kind = 0 if c < 2 * W else 1
        out += 2.0 * d.half_l[kind] * rl[kind] * (KA * cur[c]) ** 2
    for kind in range(2):
        out += 2.0 * rl[kind] * pend[kind] * np.exp(-2.0 * dt * rl[kind])
    return out


@njit(cache=True)
def samples(d, T, XA, XDA, XB, XDB, BASE, PEND, t, seg, ps, fz, tau, drag, fy, joule, loads):
    """Per sample t[i] on step seg[i] at the body state ps[i] (12, Drake): the SCM forces F_z
    (2n, paper), the generalized force of the coils and guide wheels (6, Drake), drag, total
    F_y, Joule power and the guide wheels' loads (module docstring)."""
    W, n = int(d.line[3]), d.points.shape[1]
    ncur = XA.shape[1] - ct.NB
    cur, rate = np.empty(ncur), np.empty(ncur)
    forces, arms = np.empty((2 * n, 3)), np.empty((2 * n, 3))
    woff = np.zeros((2, W) if d.offsets.size else (0, 0))
    wlat = np.zeros((2, W) if d.lateral.size else (0, 0))
    wgeo, pose, twist = d.geo.copy(), np.empty(6), np.empty(6)
    placed = -1
    for i in range(t.size):
        q = seg[i]
        if BASE[q] != placed:
            ct.place_window(d, BASE[q], wgeo, woff, wlat)
            placed = BASE[q]
        h = T[q + 1] - T[q] if q + 1 < T.size else 1.0
        r = (t[i] - T[q]) / h
        _hermite(XA[q, ct.NB:], XDA[q, ct.NB:], XB[q, ct.NB:], XDB[q, ct.NB:], h, r, cur)
        ct.paper_pose_twist(ps[i], pose, twist)
        evaluate_fast(d.terms, wgeo, d.points, woff, wlat, cur, pose, twist, d.scm_in, rate,
                      forces, arms)
        ct.coil_tau(forces, arms, tau[i])
        if d.wheels.shape[0] > 0:
            R = _rotation(pose)
            ct.wheel_loads(d, R, pose, twist, loads[i])
            ct.wheel_tau(d, R, pose, twist, tau[i])
        for a in (1, 2, 4, 5):   # paper -> Drake
            tau[i, a] = -tau[i, a]
        drag[i], fy[i] = forces[:, 0].sum(), forces[:, 1].sum()
        fz[i] = forces[:, 2]
        joule[i] = _joule(d, cur, PEND[q], t[i] - T[q])


@njit(cache=True)
def _rates(d, ps, tau, out):
    """:func:`~maglev_drake.dynamics.compiled_two_side.body_rates` of every state ps[i]."""
    for i in range(ps.shape[0]):
        ct.body_rates(d, ps[i], tau[i], out[i])


def segments(er, t):
    """(step of each sample time t, step-end states, their rates) of an engine run's log for
    the Hermite of its currents (a run stopped at the start: the initial state, constant)."""
    seg = np.clip(np.searchsorted(er.t, t, side="right") - 1, 0, max(er.steps, 1) - 1)
    if er.steps == 0:
        return seg, er.x[:1], np.zeros_like(er.x[:1])
    return seg, er.x_end, er.xd_end


def recorder(d: ct.TwoSideData, er):
    """``record(t, ps, *steps) -> (fz (N, 2n), tau (N, 6), extra)`` of an engine run, the shape
    and keys of :func:`maglev_drake.studies.run_loop.two_wall_recorder`'s."""
    from maglev_drake.dynamics.vehicle import paper_kinematics

    def record(t, ps, *_):
        N, n = len(t), d.points.shape[1]
        seg, xb, xdb = segments(er, t)
        fz, tau = np.empty((N, 2 * n)), np.empty((N, 6))
        drag, fy, joule = np.empty(N), np.empty(N), np.empty(N)
        loads = np.zeros((N, d.wheels.shape[0]))
        samples(d, er.t, er.x, er.xd, xb, xdb, er.base, er.pending, np.asarray(t, float), seg,
                np.ascontiguousarray(ps), fz, tau, drag, fy, joule, loads)
        kin = paper_kinematics(ps, 6)
        extra = {"y": -np.asarray(ps[:, 4], float), "roll": np.asarray(kin.roll, float),
                 "yaw": np.asarray(kin.yaw, float), "drag": drag, "joule_power": joule,
                 "fy_total": fy}
        for k in range(loads.shape[1]):
            extra[f"wheel_load_{k + 1}"] = loads[:, k]
        return fz, tau, extra

    return record


def rates(d: ct.TwoSideData):
    """``rates(ps, tau) -> xdot`` (N, 12): the compiled body's state rates under ``tau``."""
    def xdot(ps, tau):
        out = np.empty_like(ps, dtype=float)
        _rates(d, np.ascontiguousarray(ps, float), np.ascontiguousarray(tau, float), out)
        return out

    return xdot


def prepare(vehicle: VehicleModel, mmf_kat: float, duration: float):
    """(coil system, engine data) of ``vehicle``'s run of ``duration`` s: the coil system the
    Drake route builds (:func:`maglev_drake.studies.run_loop.build_two_wall`: its line cut
    after the coils the run reaches; the whole line, repeated, on an endless line)."""
    from maglev_drake.dynamics.systems.two_side_coil_current_system import (
        TwoSideCoilCurrentSystem)
    from maglev_drake.em.coupled_model import coils_reached, window_size

    cfg = vehicle.cfg
    endless = bool(cfg.ground.endless)
    n_coils = None if endless else coils_reached(cfg, vehicle.v, duration)
    coils = TwoSideCoilCurrentSystem(cfg, mmf_kat, coil_offsets=vehicle.offsets,
                                     lateral_offsets=vehicle.lateral_offsets, n_coils=n_coils)
    return coils, ct.pack(cfg, coils, window_size(coils.one_side), endless)


def run(vehicle: VehicleModel, mmf_kat: float, z0: float, pitch0: float, v0: float,
        duration: float, integrator, lateral0=(0.0, 0.0, 0.0)):
    """Step 2 on the engine: ``(model, run)`` for :func:`run_loop.resample` (columns and
    pairs :func:`columns`); ``z0`` (m), ``pitch0`` (rad), ``v0`` the speed, ``lateral0`` (y0
    m, roll0, yaw0 rad); ``integrator`` the Drake route's (fixed step: its max step)."""
    coils, d = prepare(vehicle, mmf_kat, duration)
    body0, i0, base = ct.start(d, coils, z0, pitch0, v0, lateral0)
    t_wall = time.perf_counter()
    er = ct.run(d, body0, i0, base, integrator[1], duration)
    ran = finished(d, er, integrator, time.perf_counter() - t_wall)
    return run_loop.Model(None, None, record=recorder(d, er), rates=rates(d)), ran


def finished(d: ct.TwoSideData, er, integrator, wall: float):
    """The :class:`run_loop.Run` of an engine run ``er`` (its body states, a stroke or
    touchdown stop) taking ``wall`` s with the Drake route's ``integrator``."""
    stats = {"integrator": integrator[0], "error_control": 0, "accuracy": float(integrator[2]),
             "max_step_s": float(integrator[1]), "integration_s": float(wall),
             "steps": er.steps, "derivative_evaluations": er.evaluations, "step_shrinkages": 0,
             "engine": "compiled", "window_coils": int(d.line[3])}
    return run_loop.Run(er.t, er.body.copy(), er.body_dot.copy(), "ok", "", er.status == 1,
                        stats)


def columns():
    """(plant columns of the step log, (position, velocity) pairs) for
    :func:`run_loop.resample`: the body's 12 states, the translation's pairs."""
    return np.arange(ct.NB), PAIRS
