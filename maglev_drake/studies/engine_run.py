"""A single coupled run on the compiled engine, through the run loop's record and judge steps.

:mod:`maglev_drake.dynamics.compiled_engine` integrates the 3-DOF coupled vehicle (rigid or
suspended) with the Drake diagram's equations, tableau and steps on a moving coil window; this
module builds its data from a :class:`~maglev_drake.vehicle_model.VehicleModel`, runs it, and
hands the step log to :mod:`maglev_drake.studies.run_loop` as a Drake run's: the body's
quintic-Hermite resampling, the stroke-crossing search of a stopped run, the record and the
judge are the same code. The record's coil quantities at a sample come from the engine's own
step log: the window currents on the sample's step by the cubic Hermite of their values and
rates at its two ends (the Drake route's interpolation,
:func:`maglev_drake.em.coupled_kernel.window_forces_points`), plus the retired coils' pending
energy W_r(t) = W_r(t_q) exp(-2 (t - t_q)/tau) (magnetic energy) and its loss 2 W_r / tau
(Joule), per side (:mod:`.engine_samples`). The suspended vehicle's record
(:class:`~maglev_drake.studies.engine_suspended_record.SuspendedEngineRecord`) has the Drake
route's keys and assembly (:class:`~maglev_drake.studies.suspended_run.SuspendedRecorder`: bogie
heave and pitch, spring deflection, damper force and power, wheel loads, kinetic, potential and
spring energy), its values from the same coil samples at the SCMs' bogie poses and the compiled
plant's accelerations and energies. With ``[control]`` the actuators' states (the step log's
columns after the body's) are recorded as the Drake route's
(:mod:`maglev_drake.studies.control_run`: ``control_power``, ``control_force_max`` and the
run's ``control`` report), the rigid vehicle's outputs compiled
(:func:`~maglev_drake.dynamics.compiled_control.scm_outputs`). Which vehicles the engine serves
is declared in
:data:`maglev_drake.vehicle_model.RULES` (route feature ``engine``).
"""

from __future__ import annotations

import time

import numpy as np

from maglev_drake.dynamics import compiled_control as cc
from maglev_drake.dynamics import compiled_engine as ce
from maglev_drake.dynamics.vehicle import paper_kinematics
from maglev_drake.em.coupled_kernel import scm_positions
from maglev_drake.em.coupled_model import coils_reached, coupled_model
from maglev_drake.studies import run_loop
from maglev_drake.studies.engine_samples import coil_samples
from maglev_drake.vehicle_model import VehicleModel

PAIRS = [(0, 3), (1, 4), (2, 5)]   # (position, velocity) columns of the 3-DOF body


def recorder(d: ce.EngineData, er: ce.EngineRun, damping: float, cfg):
    """``record(t, ps, *steps) -> (fz (N, 2n), tau (N, 3), extra)`` of a rigid engine run
    (module docstring), the shape of :func:`maglev_drake.studies.run_loop.coupled_recorder`'s."""

    def record(t, ps, *_):
        kin = paper_kinematics(ps, 3)
        col = np.column_stack([np.asarray(getattr(kin, k), float)
                               for k in ("x", "z", "pitch", "x_dot", "z_dot", "pitch_dot")])
        fz, fx, joule, energy = coil_samples(d, er, t, scm_positions(col, d.scm_x))
        mx = 2.0 * np.cos(col[:, 2]) * (fz @ d.scm_x)
        tau = np.column_stack([np.zeros(len(t)), -2.0 * fz.sum(axis=1), mx])
        extra = {"drag": 2.0 * fx.sum(axis=1), "joule_power": joule, "magnetic_energy": energy}
        if damping > 0:
            from maglev_drake.dynamics.systems.skyhook_damper_system import skyhook_forces

            _, tau_d, extra["damper_power"] = skyhook_forces(ps, cfg.vehicle, damping, 3)
            tau = tau + tau_d
        return np.concatenate([fz, fz], axis=1), tau, extra

    return record


def prepare(vehicle: VehicleModel, mmf_kat: float, duration: float):
    """(coupled model, engine data) of ``vehicle``'s run of ``duration`` s: the line the Drake
    route builds (its first coil and the coils the run reaches; the whole pattern repeated on
    an endless line, ``ground.endless``) and, with the LQG, the Drake route's gain schedule
    (:func:`~maglev_drake.studies.control_run.control_schedule`, the same gains)."""
    from maglev_drake.studies.control_run import control_schedule

    cfg, profile = vehicle.cfg, vehicle.profile
    x_first = run_loop.line_start(cfg, profile)
    endless = bool(cfg.ground.endless)
    n_coils = None if endless else coils_reached(
        cfg, run_loop.run_distance(vehicle.v, duration, profile) / duration, duration,
        x_first=x_first)
    model = coupled_model(cfg, mmf_kat, x_first=x_first, coil_offsets=vehicle.offsets,
                          n_coils=n_coils)
    d = ce.pack(cfg, model, profile=profile, duration=duration, quench=vehicle.quench,
                damping=vehicle.damping, endless=endless,
                schedule=control_schedule(cfg, mmf_kat))
    return model, d


def run(vehicle: VehicleModel, mmf_kat: float, z0: float, pitch0: float, v0: float,
        duration: float, integrator) -> tuple[run_loop.Model, run_loop.Run]:
    """Step 2 on the engine: ``(model, run)`` for :func:`run_loop.resample` (plant columns
    and pairs :func:`columns`); ``z0`` (m), ``pitch0`` (rad), ``v0`` the start speed;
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
    ran = run_loop.Run(er.t, np.hstack([er.body, er.control]),
                       np.hstack([er.body_dot, er.control_dot]), status, message,
                       er.status == 1, stats)
    return _model(vehicle, d, er), ran


def _model(vehicle: VehicleModel, d: ce.EngineData, er: ce.EngineRun) -> run_loop.Model:
    """The run loop's model of an engine run: its record (the suspended vehicle's own
    dataset); with ``[control]`` the Drake route's record of the actuators
    (:mod:`maglev_drake.studies.control_run`), their states the run log's columns after the
    body's (:func:`run`)."""
    cfg = vehicle.cfg
    if vehicle.suspended:   # its record imports the Drake route's recorder (and pydrake)
        from maglev_drake.studies.engine_suspended_record import SuspendedEngineRecord

        rec = SuspendedEngineRecord(cfg, d, er, vehicle.profile)
        dataset = rec
        if er.nc:
            from maglev_drake.studies.control_run import bogie_control_record

            dataset = bogie_control_record(rec, cfg, er.nb + np.arange(er.nc), rec.kin)
        return run_loop.Model(None, None, wheels=True, dataset=dataset, heights=rec.heights)
    from maglev_drake.studies.whole_run import with_wheels_and_profile

    rec = recorder(d, er, vehicle.damping, cfg)
    if er.nc:   # the actuators' record compiled: no Drake import (dynamics/compiled_control.py)
        from maglev_drake.studies.control_run import control_recorder

        rec = control_recorder(rec, cfg, er.nb,
                               lambda force, ps: cc.scm_outputs(d.control, d.scm_x, ps, force))
    rec = with_wheels_and_profile(rec, cfg, 3, vehicle.profile)
    return run_loop.Model(None, None, record=rec, wheels=True)


def columns(vehicle: VehicleModel):
    """(plant columns of the step log, (position, velocity) pairs) for
    :func:`run_loop.resample`: the rigid body's 6 (:data:`PAIRS`) or the suspended plant's
    2 nq states (6 DOF: :func:`~maglev_drake.studies.engine_two_side.columns`, suspended
    :func:`~maglev_drake.studies.engine_two_side_suspended.columns`)."""
    if vehicle.dof == 6 and vehicle.suspended:
        from maglev_drake.studies.engine_two_side_suspended import columns as on_bogies

        return on_bogies(vehicle.cfg)
    if vehicle.dof == 6:
        from maglev_drake.studies.engine_two_side import columns as two_wall

        return two_wall()
    if not vehicle.suspended:
        return np.arange(6), PAIRS
    from maglev_drake.dynamics.suspended_plant import SuspendedKinematics

    nq = SuspendedKinematics(vehicle.cfg).nq
    return np.arange(2 * nq), [(i, nq + i) for i in range(nq)]
