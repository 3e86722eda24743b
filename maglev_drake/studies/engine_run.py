"""A single coupled run on the compiled engine, through the run loop's record and judge steps.

:mod:`maglev_drake.dynamics.compiled_engine` integrates the rigid 3-DOF coupled vehicle with the
Drake diagram's equations, tableau and steps on a moving coil window; this module builds its
data from a :class:`~maglev_drake.vehicle_model.VehicleModel`, runs it, and hands the step log
to :mod:`maglev_drake.studies.run_loop` as a Drake run's: the body's quintic-Hermite resampling,
the stroke-crossing search of a stopped run, the record and the judge are the same code. The
record's coil quantities at a sample come from the engine's own step log: the window currents
on the sample's step by the cubic Hermite of their values and rates at its two ends (the
Drake route's interpolation, :func:`maglev_drake.em.coupled_kernel.window_forces`), plus the
retired coils' pending energy W_r(t) = W_r(t_q) exp(-2 (t - t_q)/tau) (magnetic energy) and its
loss 2 W_r / tau (Joule), per side. Which vehicles the engine serves is declared in
:data:`maglev_drake.vehicle_model.RULES` (route feature ``engine``).
"""

from __future__ import annotations

import time

import numpy as np
from numba import njit

from maglev_drake.dynamics import compiled_engine as ce
from maglev_drake.dynamics.vehicle import paper_kinematics
from maglev_drake.em.coupled_kernel import window_forces
from maglev_drake.em.coupled_model import coils_reached, coupled_model
from maglev_drake.studies import run_loop
from maglev_drake.vehicle_model import VehicleModel

PAIRS = [(0, 3), (1, 4), (2, 5)]   # (position, velocity) columns of the 3-DOF body


@njit(cache=True)
def _window_record(d, T, XA, XDA, XB, XDB, BASE, t, seg, col, u, fz, fx, p_scm, joule, i2):
    """The coil quantities at the samples ``t`` (step ``seg[i]``), one side: per step, the
    window's log pair in its frame through :func:`window_forces`. Returns the samples done."""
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
        done = window_forces(d.table, wgeo, d.scm_x, woff, u[i0:i1], ts, xs, xds, col[i0:i1],
                             6, t[i0:i1], np.zeros(i1 - i0, np.int64), d.line[5], fz[i0:i1],
                             fx[i0:i1], p_scm[i0:i1], joule[i0:i1], i2[i0:i1])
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


def recorder(d: ce.EngineData, er: ce.EngineRun, damping: float, cfg):
    """``record(t, ps, *steps) -> (fz (N, 2n), tau (N, 3), extra)`` of an engine run (module
    docstring), the shape of :func:`maglev_drake.studies.run_loop.coupled_recorder`'s."""
    n, inv_tau, L = d.scm_x.size, d.inv_tau, d.line[6]

    def record(t, ps, *_):
        kin = paper_kinematics(ps, 3)
        col = np.column_stack([np.asarray(getattr(kin, k), float)
                               for k in ("x", "z", "pitch", "x_dot", "z_dot", "pitch_dot")])
        seg = np.clip(np.searchsorted(er.t, t, side="right") - 1, 0, max(er.steps - 1, 0))
        fz, fx = np.zeros((len(t), n)), np.zeros((len(t), n))
        p_scm, joule, i2 = np.zeros(len(t)), np.zeros(len(t)), np.zeros(len(t))
        if er.steps > 0:
            _window_record(d, er.t, er.x, er.xd, er.x_end, er.xd_end, er.base, t, seg,
                           np.ascontiguousarray(col), _inputs(d, t), fz, fx, p_scm, joule, i2)
        pend = er.pending[seg] * np.exp(-2.0 * (t - er.t[seg]) * inv_tau)
        mx = 2.0 * np.cos(col[:, 2]) * (fz @ d.scm_x)
        tau = np.column_stack([np.zeros(len(t)), -2.0 * fz.sum(axis=1), mx])
        extra = {"drag": 2.0 * fx.sum(axis=1),
                 "joule_power": 2.0 * (joule + 2.0 * pend * inv_tau),
                 "magnetic_energy": L * i2 + 2.0 * pend}
        if damping > 0:
            from maglev_drake.dynamics.systems.skyhook_damper_system import skyhook_forces

            _, tau_d, extra["damper_power"] = skyhook_forces(ps, cfg.vehicle, damping, 3)
            tau = tau + tau_d
        return np.concatenate([fz, fz], axis=1), tau, extra

    return record


def prepare(vehicle: VehicleModel, mmf_kat: float, duration: float):
    """(coupled model, engine data) of ``vehicle``'s run of ``duration`` s: the line the Drake
    route builds (its first coil and the coils the run reaches; the whole pattern repeated on
    an endless line, ``ground.endless``)."""
    cfg, profile = vehicle.cfg, vehicle.profile
    x_first = run_loop.line_start(cfg, profile)
    endless = bool(cfg.ground.endless)
    n_coils = None if endless else coils_reached(
        cfg, run_loop.run_distance(vehicle.v, duration, profile) / duration, duration,
        x_first=x_first)
    model = coupled_model(cfg, mmf_kat, x_first=x_first, coil_offsets=vehicle.offsets,
                          n_coils=n_coils)
    d = ce.pack(cfg, model, profile=profile, duration=duration, quench=vehicle.quench,
                damping=vehicle.damping, endless=endless)
    return model, d


def run(vehicle: VehicleModel, mmf_kat: float, z0: float, pitch0: float, v0: float,
        duration: float, integrator) -> tuple[run_loop.Model, run_loop.Run]:
    """Step 2 on the engine: ``(model, run)`` for :func:`run_loop.resample` (plant index
    ``range(6)``, pairs :data:`PAIRS`); ``z0`` (m), ``pitch0`` (rad), ``v0`` the start speed;
    ``integrator`` the Drake route's (fixed step: its max step)."""
    cfg = vehicle.cfg
    model, d = prepare(vehicle, mmf_kat, duration)
    body0, i0, base = ce.start(cfg, model, d, z0, pitch0, v0)
    t_wall = time.perf_counter()
    er = ce.run(d, body0, i0, base, integrator[1], duration)
    wall = time.perf_counter() - t_wall
    status, message = "ok", ""
    if er.status == 2:
        status = "out_of_range"
        message = f"a height left the coupling table (stopped at t = {er.t[-1]:.6f} s)"
    stats = {"integrator": integrator[0], "error_control": 0, "accuracy": float(integrator[2]),
             "max_step_s": float(integrator[1]), "integration_s": float(wall),
             "steps": er.steps, "derivative_evaluations": er.evaluations, "step_shrinkages": 0,
             "engine": "compiled", "window_coils": int(d.line[3])}
    ran = run_loop.Run(er.t, er.body.copy(), er.body_dot.copy(), status, message,
                       er.status == 1, stats)
    rec = recorder(d, er, vehicle.damping, cfg)
    from maglev_drake.studies.whole_run import with_wheels_and_profile

    m = run_loop.Model(None, None, record=with_wheels_and_profile(rec, cfg, 3, vehicle.profile),
                       wheels=True)
    return m, ran
