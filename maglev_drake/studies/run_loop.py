"""The one run loop of the time-domain runs: **build -> run -> record -> judge**.

A single case (:func:`maglev_drake.studies.simulate.simulate`) and a batch
(:mod:`maglev_drake.studies.batch_simulate`, N vehicles stacked in one diagram) go through the
same four steps:

1. :func:`build`: the Drake diagram of a :class:`~maglev_drake.vehicle_model.VehicleModel` as a
   :class:`Model` (the one dispatch point "which diagram for this vehicle": table, mean,
   coupled one-wall 3-DOF, coupled two-wall 6-DOF, each coupled one rigid or on bogies); the
   coupled model's coil line is cut after the coils a run of the given duration can reach.
2. :func:`run`: Drake's Simulator from an initial state, every accepted step logged by a
   monitor (:class:`StepLog`: time, the diagram's continuous state and its time derivative, so
   logging never shortens a step), stopped when a ``limit`` of the logged state holds (an SCM
   height outside the force model's range, or touchdown for a model without landing wheels:
   :func:`height_limit`), or when the integrator throws (status ``"solver_failure"``, or
   ``"out_of_range"`` for the mean model's own grid error).
3. :func:`resample` and :func:`record`: the step log resampled at ``cfg.numerics.sample_rate``
   by piecewise Hermite interpolation with the exact derivatives: quintic for the positions
   whose rate is a plant velocity (q, q_dot = v, q_ddot = v_dot at both step ends), cubic for
   the other states; a stopped run's crossing time is located on the last step's interpolant
   (:func:`stopped_at`). The accelerations and forces are the model's own at each resampled
   state, all samples at once (the coupled model's from the step log's currents,
   :func:`coupled_recorder`); for dof = 3 the generalized accelerations from the closed-form
   rigid-body equations (:func:`maglev_drake.dynamics.planar_body.planar_accelerations`), for
   dof = 6 from the plant per sample.
4. :func:`judge`: the whole-run report of a record with wheels (contact, lift-off, landing,
   energy balance: :mod:`maglev_drake.studies.whole_run`), and whether the fixed step held the
   run (:func:`numerical_failure`: an energy residual over 5 %, a heave over 50 g or a state
   not finite; a single case then ends with status ``"numerical"``).

Sign conventions: the diagram's states are Drake's (z up); the record is in the paper's axes
(z down, pitch nose up), converted by :mod:`maglev_drake.dynamics.frames` and
:func:`maglev_drake.dynamics.vehicle.paper_kinematics` only.
"""

from __future__ import annotations

import math
import time as _time
from dataclasses import dataclass

import numpy as np
import xarray as xr

from maglev_drake.config import Config
from maglev_drake.em.force_tables import table_for
from maglev_drake.dynamics.frames import pitch_paper, z_paper
from maglev_drake.dynamics.planar_body import planar_accelerations
from maglev_drake.dynamics.vehicle import (N_STATE, paper_kinematics, scm_heights_lr,
                                           set_initial_state)
from maglev_drake.studies.step_log import cubic_hermite, hermite_step
from maglev_drake.studies.control_run import UNITS as CONTROL_UNITS
from maglev_drake.studies.whole_run import UNITS as WHOLE_RUN_UNITS
from maglev_drake.vehicle_model import VehicleModel


@dataclass
class Model:
    """A built diagram and what the run loop needs to know about it."""

    diagram: object
    plant: object
    levitation: object = None   # batch state -> (scm forces, generalized force), or None
    margin_port: object = None  # diagram output reporting the force model's own range check
    record: object = None       # coupled: (t, plant states, step log) -> (f, tau, {name: values})
    initialize: object = None   # (root context, z0, pitch0) -> None, for states beyond the plant
    wheels: bool = False        # landing wheels as a contact (coupled, dof=3): no touchdown stop
    dataset: object = None      # (t, plant states, step log) -> the whole record (suspended)
    heights: object = None      # plant state -> SCM heights (2n), SCMs not on the body (bogies)
    rates: object = None        # (plant states, tau) -> their rates, dof=6 without a plant


@dataclass
class Run:
    """What the integration left: the step log, how it ended and the integrator's figures."""

    t_log: np.ndarray
    x_log: np.ndarray
    xd_log: np.ndarray
    status: str
    message: str
    stopped: bool
    stats: dict


# ------------------------------------------------------------------------------- 1. build

def build(vehicle: VehicleModel, mmf_kat: float, duration=None, tables=None,
          lateral0=(0.0, 0.0, 0.0)) -> Model:
    """Step 1: the diagram of ``vehicle`` at SCM MMF ``mmf_kat`` (kAt): the one place that
    chooses which diagram a vehicle description gets. ``duration`` (s) cuts the coupled
    model's line after the coils the run can reach (None: the whole line); ``tables`` replace
    ``table_for(cfg, v, mmf_kat)`` (table and mean models); ``lateral0`` = (y0 m, roll0 rad,
    yaw0 rad), the two-wall model's initial lateral pose."""
    if vehicle.force == "coupled" and vehicle.dof == 6:
        return build_two_wall(vehicle, mmf_kat, duration, lateral0)
    if vehicle.force == "coupled":
        return build_coupled(vehicle, mmf_kat, duration)
    ds = table_for(vehicle.cfg, vehicle.v, mmf_kat) if tables is None else tables
    if vehicle.force == "table":
        return build_table(vehicle, mmf_kat, ds)
    return build_mean(vehicle, mmf_kat, ds)


def state_start(diagram, system) -> int:
    """Index of ``system``'s first continuous state in ``diagram``'s state vector (its states
    are contiguous there)."""
    ctx = diagram.CreateDefaultContext()
    ctx.SetContinuousState(np.arange(ctx.num_continuous_states(), dtype=float))
    idx = system.GetMyContextFromRoot(ctx).get_continuous_state_vector().CopyToVector()
    assert np.array_equal(idx, idx[0] + np.arange(len(idx)))
    return int(idx[0])


def build_coupled(vehicle: VehicleModel, mmf_kat: float, duration=None) -> Model:
    """The one-wall coupled diagram (coil currents as state) with its landing wheels, a quench's
    SCM current source, skyhook dampers and, given a profile, the feed-forward propulsion
    (:func:`maglev_drake.dynamics.builders.build_coupled_diagram`)."""
    from maglev_drake.dynamics import builders
    from maglev_drake.em.coupled_model import coils_reached
    from maglev_drake.studies.control_run import control_schedule
    from maglev_drake.studies.whole_run import with_wheels_and_profile

    cfg, v, dof, profile, c = vehicle.cfg, vehicle.v, vehicle.dof, vehicle.profile, vehicle.damping
    source = None
    if vehicle.quench is not None:  # studies/scenarios.py
        from maglev_drake.dynamics.systems.quench_source import QuenchSource

        q = vehicle.quench
        source = QuenchSource(np.asarray(cfg.vehicle.polarity, float) * mmf_kat, q.scm, q.t_q,
                              q.tau)
    n_coils, x_first = None, line_start(cfg, profile)
    if duration is not None:
        n_coils = coils_reached(cfg, run_distance(v, duration, profile) / duration, duration,
                                x_first=x_first)
    if vehicle.suspended:   # bogies under the body (studies/suspended_run.py)
        from maglev_drake.studies.suspended_run import build_model as suspended_model

        m = suspended_model(cfg, v, mmf_kat, source, vehicle.offsets, n_coils, x_first,
                            profile, duration, Model, control_schedule(cfg, mmf_kat))
        if cfg.control.enabled:   # the bogie actuators (studies/control_run.py)
            from maglev_drake.studies.control_run import bogie_control_dataset

            m.dataset = bogie_control_dataset(m.dataset, cfg, m.diagram)
        return m
    diagram, handles = builders.build_coupled_diagram(
        cfg, v, mmf_kat, dof, coil_offsets=vehicle.offsets, scm_current_source=source,
        damping=c, n_coils=n_coils, profile=profile, duration=duration, x_first=x_first,
        schedule=control_schedule(cfg, mmf_kat))
    coils = handles.coils
    rec = coupled_recorder(coils.model, coils.table, coils.kernel_args,
                           state_start(diagram, coils), dof,
                           (cfg.vehicle, c) if c > 0 else None,
                           None if source is None else source.inputs)
    if cfg.control.enabled:   # studies/control_run.py
        from maglev_drake.studies.control_run import control_recorder

        rec = control_recorder(rec, cfg,
                               state_start(diagram, diagram.GetSubsystemByName("control")))
    return Model(diagram, handles.plant, record=with_wheels_and_profile(rec, cfg, dof, profile),
                 initialize=handles.initialize, wheels=vehicle.landing_wheels)


def mean_curves(vehicle: VehicleModel, mmf_kat: float, ds):
    """The Fourier-mean force curves of the tables ``ds``; in 6 DOF with the two walls' lateral
    spring at the mean model's trim (:func:`maglev_drake.studies.lateral_stability.two_wall_curves`:
    both walls, cross-connected or not, as configured)."""
    from maglev_drake.dynamics.mean_levitation import MeanForceCurves

    curves = MeanForceCurves(ds.z.values, ds.fz_mean.transpose("scm", "z").values)
    if vehicle.dof == 6:
        from maglev_drake.studies.lateral_stability import two_wall_curves

        curves = two_wall_curves(vehicle.cfg, vehicle.v, mmf_kat, curves)
    return curves


def build_table(vehicle: VehicleModel, mmf_kat: float, ds) -> Model:
    """The force-table diagram (tables ``ds``), its range margin as the run's limit; in 6 DOF
    with the two walls' lateral spring (:func:`mean_curves`)."""
    from maglev_drake.dynamics import builders
    from maglev_drake.dynamics.table_levitation import both_sides

    lateral = mean_curves(vehicle, mmf_kat, ds).lateral if vehicle.dof == 6 else None
    diagram, handles = builders.build_table_diagram(vehicle.cfg, vehicle.v, mmf_kat,
                                                    vehicle.dof, tables=ds,
                                                    coil_offsets=vehicle.offsets,
                                                    lateral=lateral)
    lev = handles.force.levitation

    def forces(states):
        r = lev(states)
        return both_sides(r.f), r.tau

    return Model(diagram, handles.plant, forces, diagram.GetOutputPort("range_margin"))


def build_mean(vehicle: VehicleModel, mmf_kat: float, ds) -> Model:
    """The mean-force diagram: the Fourier means of the tables ``ds`` as nonlinear springs (in 6
    DOF with the walls' lateral spring, :func:`mean_curves`)."""
    from maglev_drake.dynamics import builders
    from maglev_drake.dynamics.mean_levitation import mean_force_model

    cfg, dof = vehicle.cfg, vehicle.dof
    curves = mean_curves(vehicle, mmf_kat, ds)
    diagram, handles = builders.build_mean_force_diagram(cfg, curves, dof)
    return Model(diagram, handles.plant, lambda s: mean_force_model(s, cfg.vehicle, curves, dof))


def build_two_wall(vehicle: VehicleModel, mmf_kat: float, duration, lateral0) -> Model:
    """The 6-DOF coupled diagram with both walls (:mod:`maglev_drake.dynamics.two_side_builder`),
    its record :func:`two_wall_recorder`; the suspended vehicle's on its bogies
    (:func:`maglev_drake.studies.suspended_run.build_two_wall_model`)."""
    from maglev_drake.em.coupled_model import coils_reached
    from maglev_drake.dynamics.two_side_builder import build_two_side_diagram

    cfg, v = vehicle.cfg, vehicle.v
    n_coils = None if duration is None else coils_reached(cfg, v, duration)
    if vehicle.suspended:   # bogies under the body (studies/suspended_run.py)
        from maglev_drake.studies.suspended_run import build_two_wall_model

        return build_two_wall_model(cfg, v, mmf_kat, vehicle.offsets, vehicle.lateral_offsets,
                                    n_coils, lateral0, Model, _paper_accelerations)
    diagram, handles = build_two_side_diagram(cfg, v, mmf_kat, coil_offsets=vehicle.offsets,
                                              lateral_offsets=vehicle.lateral_offsets,
                                              n_coils=n_coils)

    def initialize(context, z0, pitch0):
        handles.initialize(context, z0, pitch0, *lateral0)

    return Model(diagram, handles.plant,
                 record=two_wall_recorder(cfg, handles.coils,
                                          state_start(diagram, handles.coils)),
                 initialize=initialize)


def two_wall_recorder(cfg: Config, coils, coil0: int):
    """Record of a two-wall run, ``record(t, plant states, t_log, x_log, xd_log) -> (fz (N, 2n),
    tau (N, 6): the coils' and guide wheels', extra)``: forces from the numpy model
    (:func:`maglev_drake.em.two_side_circuit.evaluate`) with the mesh currents interpolated from
    the step log by the cubic Hermite of the other states; ``extra`` adds ``y`` (m, to the
    right), ``roll``, ``yaw`` (rad, paper axes), ``drag``, ``joule_power``, ``fy_total`` (N) and
    the guide wheels' ``wheel_load_i`` (N, paper y)."""
    from maglev_drake.dynamics.two_side_builder import wheel_loads
    from maglev_drake.dynamics.systems.guide_wheel_system import wheel_forces
    from maglev_drake.dynamics.systems.two_side_coil_current_system import generalized_force
    from maglev_drake.em.two_side_circuit import joule_power

    model = coils.model
    ns = model.n_state

    def record(t, ps, t_log, x_log, xd_log):
        if len(t_log) < 2:
            t_log, x_log, xd_log = (np.concatenate([a, a]) for a in (t_log, x_log, xd_log))
            t_log = t_log + np.array([0.0, 1.0])
        seg = np.clip(np.searchsorted(t_log, t, side="right") - 1, 0, len(t_log) - 2)
        fz = np.empty((len(t), 2 * model.n_scm))
        tau = np.empty((len(t), 6))
        drag, joule, fy = (np.empty(len(t)) for _ in range(3))
        for i in range(len(t)):
            q = seg[i]
            r = (t[i] - t_log[q]) / (t_log[q + 1] - t_log[q])
            i_ka = hermite_step(x_log, xd_log, t_log, q, r)[coil0:coil0 + ns]
            e = coils.evaluate(ps[i], i_ka)
            fz[i] = e.forces[..., 2].ravel()
            tau[i] = generalized_force(e)
            drag[i], fy[i] = e.forces[..., 0].sum(), e.forces[..., 1].sum()
            joule[i] = joule_power(model, i_ka)
        if cfg.guide_wheels.enabled:   # their force too, as the diagram's Adder sums it
            tau += np.array([wheel_forces(cfg, s)[1] for s in ps])
        kin = paper_kinematics(ps, 6)
        y = -np.asarray(ps[:, 4], float)
        extra = {"y": y, "roll": np.asarray(kin.roll, float), "yaw": np.asarray(kin.yaw, float),
                 "drag": drag, "joule_power": joule, "fy_total": fy}
        loads = wheel_loads(cfg, ps)
        for k in range(loads.shape[1]):
            extra[f"wheel_load_{k + 1}"] = loads[:, k]
        return fz, tau, extra

    return record


def coupled_recorder(model, table, args, coil0, dof, damper=None, scm_inputs=None):
    """Recording of a coupled run: per-SCM forces, drag and Joule power at all samples in one
    call of :func:`maglev_drake.em.coupled_kernel.window_forces` (the window currents
    interpolated from the step log, diagram-state columns ``coil0 + j``, by the cubic Hermite
    of the other states); the generalized force from them as the system computes it.
    ``model``, ``table``, ``args``: the coil system's ``model``, ``table``, ``kernel_args``;
    ``damper``: (VehicleConfig, c) of skyhook dampers in the diagram, whose generalized force
    (``skyhook_damper_system.skyhook_forces``, vectorised) is added and whose absorbed power is
    recorded as ``damper_power``;
    ``scm_inputs``: times (N,) -> the ``scm_currents`` input (N, 2n) of a time-dependent source
    (a quench), None for the constant currents."""
    from maglev_drake.em.coupled_model import KA, evaluate
    from maglev_drake.dynamics.systems.coil_current_system import fast_generalized_force
    from maglev_drake.em.coupled_kernel import window_forces

    n = model.n_scm

    def record(t, ps, t_log, x_log, xd_log):
        kin = paper_kinematics(ps, dof)
        col = np.column_stack([np.asarray(getattr(kin, k), float)
                               for k in ("x", "z", "pitch", "x_dot", "z_dot", "pitch_dot")])
        seg = np.clip(np.searchsorted(t_log, t, side="right") - 1, 0, max(len(t_log) - 2, 0))
        u = (np.broadcast_to(model.scm_inputs, (len(t), 2 * n)) if scm_inputs is None
             else scm_inputs(t))
        fz, fx = np.empty((len(t), n)), np.empty((len(t), n))
        p_scm, joule, i2 = (np.empty(len(t)) for _ in range(3))
        if len(t_log) < 2:   # a run stopped before its first step: the initial state
            t_log, x_log, xd_log = (np.concatenate([a, a]) for a in (t_log, x_log, xd_log))
            t_log = t_log + np.array([0.0, 1.0])
        done = window_forces(args.table, args.geo, args.scm_x, args.offsets, np.ascontiguousarray(u),
                             t_log, x_log, xd_log, np.ascontiguousarray(col), coil0, t, seg,
                             model.par.R, fz, fx, p_scm, joule, i2)
        for i in range(done, len(t)):   # a height outside the coupling table: the reference
            h = (t[i] - t_log[seg[i]]) / (t_log[seg[i] + 1] - t_log[seg[i]])
            i_ka = hermite_step(x_log, xd_log, t_log, seg[i], h)[coil0:coil0 + model.line.n_coils]
            e = evaluate(model, table, i_ka, *col[i], scm_inputs=u[i])
            fz[i], fx[i] = e.fz, e.fx
            i2[i] = KA * KA * np.sum(i_ka * i_ka)
            joule[i] = model.par.R * i2[i]
        if dof == 3:
            mx = 2.0 * np.cos(col[:, 2]) * (fz @ model.scm_x)
            tau = np.column_stack([np.zeros(len(t)), -2.0 * fz.sum(axis=1), mx])
        else:
            yaw = np.asarray(kin.yaw, float)
            tau = np.array([fast_generalized_force(fz[i], model.scm_x_list, col[i, 2], dof,
                                                   yaw[i]) for i in range(len(t))])
        extra = {"drag": 2.0 * fx.sum(axis=1), "joule_power": 2.0 * joule,
                 "magnetic_energy": model.par.L * i2}   # 2 sides x 1/2 L sum i^2
        if damper is not None:
            from maglev_drake.dynamics.systems.skyhook_damper_system import skyhook_forces

            _, tau_d, extra["damper_power"] = skyhook_forces(ps, damper[0], damper[1], dof)
            tau = tau + tau_d
        return np.concatenate([fz, fz], axis=1), tau, extra

    return record


def line_start(cfg, profile):
    """Coil 0 of the coupled model's line: near the vehicle for a profile run from rest
    (``coil_current_system.start_on_line``), else the default (the steady start's wake)."""
    if profile is None or profile.v[0] > 0:
        return None
    from maglev_drake.em.coupled_model import start_on_line

    return start_on_line(cfg)


def run_distance(v, duration, profile):
    """Distance (m) the body's x covers in ``duration`` s at ``v`` or on ``profile``."""
    return v * duration if profile is None else float(profile.distance(duration))


# --------------------------------------------------------------------------------- 2. run

class StepLog:
    """Time, continuous state and its derivative at every accepted step (a Simulator monitor's
    record: logging this way never shortens a step)."""

    def __init__(self, diagram):
        self.diagram, self.t, self.x, self.xd = diagram, [], [], []

    def record(self, ctx):
        """Log the step at ``ctx``; returns its state, or None when the time was logged already."""
        t = ctx.get_time()
        if self.t and t <= self.t[-1]:
            return None
        x = ctx.get_continuous_state_vector().CopyToVector()
        self.t.append(t)
        self.x.append(x)
        self.xd.append(self.diagram.EvalTimeDerivatives(ctx).CopyToVector())
        return x

    def arrays(self):
        return np.asarray(self.t), np.asarray(self.x), np.asarray(self.xd)


def start_at(m: Model, dof: int, z0_mm: float, pitch0_mrad: float, v0: float):
    """``initialize(root context)`` of a single case: the body at rest in heave and pitch at
    (z0, pitch0) moving at ``v0`` (the coupled model: its periodic steady currents too)."""
    def initialize(context):
        if m.initialize is not None:
            m.initialize(context, 1e-3 * z0_mm, 1e-3 * pitch0_mrad)
        else:
            set_initial_state(m.plant, m.plant.GetMyMutableContextFromRoot(context), dof,
                              1e-3 * z0_mm, 1e-3 * pitch0_mrad, v0)
    return initialize


def height_limit(m: Model, cfg: Config, dof: int, pidx, z_range):
    """``limit(ctx, state, k)`` of a single case: an SCM outside the force model's height range
    (the table's own ``range_margin``, else ``z_range``), or at touchdown for a model without
    landing wheels."""
    extremes = _height_extremes(cfg, dof, m.heights)
    touchdown = math.inf if m.wheels else cfg.vehicle.touchdown_z

    def limit(ctx, x, k):
        h_lo, h_hi = extremes(x[pidx])
        if m.margin_port is not None:
            outside = m.margin_port.Eval(ctx).min() < 0
        else:
            outside = h_lo < z_range[0] or h_hi > z_range[1]
        return outside or h_hi >= touchdown

    return limit


def run(m: Model, integrator, duration: float, initialize, limit, bar=None) -> Run:
    """Step 2: advance ``m``'s diagram from ``initialize(root context)`` to ``duration`` s with
    ``integrator`` = (Drake scheme, largest or fixed step s, accuracy, error control), logging
    every accepted step; stop (``Run.stopped``) at the first logged step k whose state x has
    ``limit(ctx, x, k)``; ``bar``: a tqdm bar of simulated time."""
    from pydrake.systems.analysis import ApplySimulatorConfig, Simulator, SimulatorConfig

    from maglev_drake.dynamics.mean_levitation import OutsideGrid

    simulator = Simulator(m.diagram)
    context = simulator.get_mutable_context()
    initialize(context)
    scheme, max_step, accuracy, error_control = integrator
    ApplySimulatorConfig(SimulatorConfig(integration_scheme=scheme, max_step_size=max_step,
                                         accuracy=accuracy, use_error_control=error_control),
                         simulator)
    log, stop = StepLog(m.diagram), []
    simulator.set_monitor(_monitor(m.diagram, log, limit, stop, bar))
    status, message = "ok", ""
    t_wall = _time.perf_counter()
    try:
        simulator.Initialize()
        simulator.AdvanceTo(duration)
    except (RuntimeError, ValueError) as e:  # Drake integrator failures, force-model errors
        text = str(e).strip().splitlines()[0] if str(e).strip() else type(e).__name__
        status = "out_of_range" if isinstance(e, OutsideGrid) else "solver_failure"
        message = f"{text} (stopped at t = {log.t[-1] if log.t else 0.0:.6f} s)"
    wall = _time.perf_counter() - t_wall
    if not log.t:  # failed before the first monitor call: keep the initial state
        log.t.append(context.get_time())
        log.x.append(context.get_continuous_state_vector().CopyToVector())
        log.xd.append(np.zeros_like(log.x[0]))
    if bar is not None:
        bar.close()
    return Run(*log.arrays(), status, message, bool(stop),
               _stats(simulator.get_integrator(), integrator, wall))


def _monitor(diagram, log: StepLog, limit, stop: list, bar):
    """The Simulator monitor: log every step, terminate when ``limit`` holds."""
    from pydrake.systems.framework import EventStatus

    def monitor(ctx):
        x = log.record(ctx)
        if x is None:
            return EventStatus.DidNothing()
        t = log.t[-1]
        if bar is not None:
            bar.update(t - bar.n)
        if limit(ctx, x, len(log.t) - 1):
            stop.append(t)
            return EventStatus.ReachedTermination(diagram, "SCM height limit")
        return EventStatus.Succeeded()

    return monitor


def _stats(integ, integrator, wall: float) -> dict:
    """The integrator's settings and figures of a run of ``wall`` s."""
    scheme, max_step, accuracy, error_control = integrator
    return {"integrator": scheme, "error_control": int(error_control),
            "accuracy": float(accuracy), "max_step_s": float(max_step),
            "integration_s": float(wall),
            "steps": int(integ.get_num_steps_taken()),
            "derivative_evaluations": int(integ.get_num_derivative_evaluations()),
            "step_shrinkages": int(integ.get_num_step_shrinkages_from_error_control()),
            "engine": "drake"}


def plant_index(m: Model):
    """Positions of the plant's state inside the diagram's continuous state vector."""
    ctx = m.diagram.CreateDefaultContext()
    n = ctx.num_continuous_states()
    ctx.SetContinuousState(np.arange(n, dtype=float))
    idx = m.plant.GetMyContextFromRoot(ctx).get_continuous_state_vector().CopyToVector()
    return idx.astype(int)


def heights(plant_state, cfg, dof):
    """SCM heights (..., 2n), paper z down, left 1..n then right 1..n."""
    kin = paper_kinematics(plant_state, dof)
    h = scm_heights_lr(kin, cfg.vehicle.scm_x, cfg.vehicle.scm_y)
    return h.reshape(h.shape[:-2] + (-1,))


def _height_extremes(cfg, dof, own=None):
    """Function of a plant state giving the (lowest, highest) SCM height (paper z down), for the
    per-step monitor: for dof=3 in plain floats (both sides equal and z - X sin(pitch) linear
    in X, so the extremes are at the end SCMs; numpy calls cost more than the check itself),
    else from :func:`heights` or the model's ``own`` heights (SCMs on bogies)."""
    if dof != 3 or own is not None:
        def extremes(state):
            h = heights(state, cfg, dof) if own is None else own(state)
            return h.min(), h.max()
        return extremes
    x_end = (float(min(cfg.vehicle.scm_x)), float(max(cfg.vehicle.scm_x)))

    def extremes3(state):
        z, s = float(z_paper(state[1])), math.sin(float(pitch_paper(state[2])))
        a, b = z - x_end[0] * s, z - x_end[1] * s
        return (a, b) if a <= b else (b, a)
    return extremes3


# ------------------------------------------------------------------------------ 3. record

def resample(m: Model, run_: Run, pidx, cfg: Config, dof: int, duration: float, z_range,
             limit_name: str, pairs=None) -> xr.Dataset:
    """Step 3: the record of ``run_`` resampled at ``cfg.numerics.sample_rate`` up to its end (a
    stopped run's height crossing located on the last step's interpolant: ``run_.status`` and
    ``message`` then say which, ``limit_name`` naming the z range); ``pidx``: the plant's
    columns in the diagram state; ``pairs``: (position, velocity) columns of ``pidx`` for the
    quintic (default: the plant's, :func:`_second_order_pairs`)."""
    fs = cfg.numerics.sample_rate
    if pairs is None:
        pairs = _second_order_pairs(m.plant, np.arange(len(pidx)))
    spline = interpolant(run_.t_log, run_.x_log[:, pidx], run_.xd_log[:, pidx], pairs)
    t_end = duration if run_.status == "ok" else run_.t_log[-1]
    if run_.stopped:
        t_end, run_.status, run_.message = stopped_at(spline, run_.t_log, cfg, dof, z_range,
                                                      limit_name, wheels=m.wheels,
                                                      heights=m.heights)
    if run_.status == "ok":
        n_samp = int(round(duration * fs)) + 1
    else:
        n_samp = int(np.floor(t_end * fs + 1e-9)) + 1
    t = np.arange(n_samp) / fs
    return record(m, spline(t), t, cfg, dof, (run_.t_log, run_.x_log, run_.xd_log))


def stamp(ds: xr.Dataset, cfg: Config, force: str, dof: int, v: float, mmf_kat: float,
          z0_mm: float, status: str, message: str, duration: float, integrator) -> xr.Dataset:
    """The record's attributes: the case, how it ended and the integrator."""
    ds.attrs.update(v_mps=float(v), mmf_kat=float(mmf_kat), model=force, dof=int(dof),
                    pitch_m=float(cfg.ground.pitch), z0_mm=float(z0_mm), status=status,
                    message=message, duration_s=float(duration), integrator=integrator[0],
                    accuracy=float(integrator[2]), scm_x_m=np.asarray(cfg.vehicle.scm_x, float))
    return ds


def record(m: Model, ps, t, cfg, dof, steps):
    """Dataset of the resampled run: pose, paper accelerations and SCM forces at the plant
    states ``ps`` sampled at ``t``, all samples at once: the model's forces at every sample
    (``m.levitation``, or the coupled model's ``m.record`` from the step log ``steps``), then
    the generalized accelerations in closed form for dof=3
    (:func:`maglev_drake.dynamics.planar_body.planar_accelerations`), from the plant per sample for
    dof=6; a model with its own ``dataset`` (the suspended vehicle) records itself."""
    if m.dataset is not None:
        return m.dataset(t, ps, steps)
    plant = m.plant
    nq = N_STATE[dof] // 2
    extra = {}
    if m.levitation is not None:
        f, tau = m.levitation(ps)
    else:
        f, tau, extra = m.record(t, ps, *steps)
    if dof == 3:
        xdot = np.concatenate([ps[:, nq:], planar_accelerations(cfg.vehicle, ps, tau)], axis=1)
    elif m.rates is not None:   # the compiled engine's body (studies/engine_two_side.py)
        xdot = m.rates(ps, tau)
    else:
        pctx = plant.CreateDefaultContext()
        fixed = plant.get_applied_generalized_force_input_port().FixValue(pctx, tau[0])
        xdot = np.empty_like(ps)
        for i in range(len(t)):
            pctx.SetContinuousState(ps[i])
            fixed.GetMutableData().get_mutable_value().SetFromVector(tau[i])
            xdot[i] = plant.EvalTimeDerivatives(pctx).CopyToVector()
    kin = paper_kinematics(ps, dof)
    acc = _paper_accelerations(ps, xdot, nq, dof)
    units = {"drag": "N", "joule_power": "W", "damper_power": "W", "y": "m", "roll": "rad",
             "yaw": "rad", "fy_total": "N", **WHOLE_RUN_UNITS, **CONTROL_UNITS}
    data = {
        "z": ("time", np.asarray(kin.z, float), {"units": "m", "long_name": "body height, down +"}),
        "pitch": ("time", np.asarray(kin.pitch, float),
                  {"units": "rad", "long_name": "pitch, nose up +"}),
        "z_ddot": ("time", acc[0], {"units": "m/s^2"}),
        "pitch_ddot": ("time", acc[1], {"units": "rad/s^2"}),
        "fz_scm": (("time", "scm"), f,
                   {"units": "N", "long_name": "SCM vertical force, paper sign (levitation < 0)"}),
        **{name: ("time", val, {"units": units.get(name, "N" if name.startswith("wheel_load")
                                                   else "")})
           for name, val in extra.items()}}
    # one constructor: each added variable would align and merge the whole Dataset again
    return xr.Dataset(data, coords={
        "time": ("time", t, {"units": "s"}),
        "scm": ("scm", np.arange(1, f.shape[1] + 1),
                {"long_name": "1..n left, n+1..2n right, front to rear"})})


def _paper_accelerations(ps, xdot, nq, dof):
    """(z_ddot, pitch_ddot) in paper axes from plant states and their exact time derivatives.

    The paper rates are linear in the plant velocities, r = A(q) v (:func:`paper_kinematics`),
    so r_dot = A(q) v_dot + (dA/dq q_dot) v. The first term is exact; the second (zero for dof=3,
    products of small rates for dof=6) is a central difference of A along q_dot.
    """
    q, v = ps[:, :nq], ps[:, nq:]
    qdot, vdot = xdot[:, :nq], xdot[:, nq:]
    h = 1e-6
    first = paper_kinematics(np.concatenate([q, vdot], axis=1), dof)
    if dof == 3:   # the second term's difference is exactly +0.0: added, bit for bit
        return tuple(np.asarray(getattr(first, k), float) + 0.0 for k in ("z_dot", "pitch_dot"))
    plus = paper_kinematics(np.concatenate([q + h * qdot, v], axis=1), dof)
    minus = paper_kinematics(np.concatenate([q - h * qdot, v], axis=1), dof)
    return tuple(np.asarray(getattr(first, k), float)
                 + (np.asarray(getattr(plus, k)) - np.asarray(getattr(minus, k))) / (2 * h)
                 for k in ("z_dot", "pitch_dot"))


def interpolant(t, x, xd, pairs):
    """Interpolant of the logged states: quintic Hermite (value, first and second derivative)
    for the positions in ``pairs``, cubic Hermite (value, derivative, :func:`cubic_hermite`)
    for the rest; a constant for a single record."""
    if len(t) == 1:
        return lambda tt: np.broadcast_to(x[0], np.shape(tt) + x[0].shape).copy()
    j, i = np.array(pairs, int).reshape(-1, 2).T
    rest = np.setdiff1d(np.arange(x.shape[1]), j)

    def evaluate(tt):
        scalar = np.ndim(tt) == 0
        tt = np.atleast_1d(np.asarray(tt, float))
        out = np.empty((tt.size, x.shape[1]))
        out[:, rest] = cubic_hermite(t, x[:, rest], xd[:, rest], tt)
        out[:, j] = quintic_hermite(t, x[:, j], xd[:, j], xd[:, i], tt)
        return out[0] if scalar else out

    return evaluate


def _second_order_pairs(plant, pidx):
    """Diagram-state indices (position j, velocity i) of the plant's positions with q_dot_j = v_i
    identically (dof=3: all three; dof=6: the translation), so that q_ddot_j = v_dot_i."""
    ctx = plant.CreateDefaultContext()
    nq, nv = plant.num_positions(), plant.num_velocities()
    rows = []
    for q in np.random.default_rng(0).uniform(-0.3, 0.3, (2, nq)):
        plant.SetPositions(ctx, q)
        rows.append(np.column_stack([plant.MapVelocityToQDot(ctx, e) for e in np.eye(nv)]))
    pairs = []
    for j in range(nq):
        hit = np.flatnonzero(rows[0][j] == 1.0)
        if (len(hit) == 1 and np.count_nonzero(rows[0][j]) == 1
                and np.array_equal(rows[0][j], rows[1][j])):
            pairs.append((pidx[j], pidx[nq + hit[0]]))
    return pairs


def quintic_hermite(t, y, dy, d2y, tt, order=0):
    """Piecewise quintic Hermite interpolant of values, first and second derivatives given at
    the knots ``t`` (along axis 0), at times ``tt`` (a scalar or 1-D, inside [t[0], t[-1]]):
    the same polynomials as ``BPoly.from_derivatives`` with all three orders, vectorised;
    ``order=2`` gives their second derivative."""
    if np.ndim(tt) == 0:
        return quintic_hermite(t, y, dy, d2y, [tt], order)[0]
    tt = np.asarray(tt, float)
    q = np.clip(np.searchsorted(t, tt, side="right") - 1, 0, len(t) - 2)
    h = (t[q + 1] - t[q])[:, None]
    r = ((tt - t[q]) / h[:, 0])[:, None]
    r2 = r * r
    r3 = r2 * r
    if order == 2:
        return ((60 * r - 180 * r2 + 120 * r3) * (y[q + 1] - y[q]) / (h * h)
                + ((-36 * r + 96 * r2 - 60 * r3) * dy[q] + (-24 * r + 84 * r2 - 60 * r3) * dy[q + 1]) / h
                + (1 - 9 * r + 18 * r2 - 10 * r3) * d2y[q] + (3 * r - 12 * r2 + 10 * r3) * d2y[q + 1])
    r4, r5 = r3 * r, r3 * r2
    h5 = 10 * r3 - 15 * r4 + 6 * r5
    return ((1 - h5) * y[q] + h5 * y[q + 1]
            + h * ((r - 6 * r3 + 8 * r4 - 3 * r5) * dy[q] + (-4 * r3 + 7 * r4 - 3 * r5) * dy[q + 1])
            + h * h * (0.5 * (r2 - 3 * r3 + 3 * r4 - r5) * d2y[q]
                       + 0.5 * (r3 - 2 * r4 + r5) * d2y[q + 1]))


def _limit_crossing(spline, t0, t1, cfg, dof, z_range, wheels=False, own=None):
    """Earliest (time, scm, kind, limit) at which an SCM is at or beyond a height limit in
    [t0, t1] (the monitor found one at t1); the time is a root of the Hermite interpolant of
    the plant state. With ``wheels`` (the coupled model) touchdown is no limit; ``own``: the
    model's own SCM heights of a plant state (SCMs on bogies), else :func:`heights`."""
    from scipy.optimize import brentq

    own = own or (lambda state: heights(state, cfg, dof))
    n = len(cfg.vehicle.scm_x)
    limits = (() if wheels else (("touchdown", cfg.vehicle.touchdown_z, +1),)) + (
        ("out_of_range", z_range[1], +1), ("out_of_range", z_range[0], -1))
    best = None
    for kind, lim, sign in limits:
        for k in range(2 * n):
            def g(t, k=k, lim=lim, sign=sign):
                return sign * (own(spline(t))[k] - lim)
            if g(t1) < 0:
                continue
            tc = t0 if g(t0) >= 0 or t0 == t1 else brentq(g, t0, t1, xtol=1e-12)
            if best is None or tc < best[0]:
                best = (tc, k, kind, lim)
    return best


def stopped_at(spline, t_log, cfg, dof, z_range, limit="force-table z limit", wheels=False,
               heights=None):
    """(t_end, status, message) of a run whose monitor stopped it at its last logged step;
    ``limit`` names the z range in the message; ``wheels``: touchdown is no limit;
    ``heights``: as :func:`_limit_crossing`'s ``own``."""
    t0 = t_log[-2] if len(t_log) > 1 else t_log[-1]
    t_end, k, status, lim = _limit_crossing(spline, t0, t_log[-1], cfg, dof, z_range, wheels,
                                            heights)
    what = "touchdown height" if status == "touchdown" else limit
    message = (f"{_scm_name(k, len(cfg.vehicle.scm_x))} reached the {what} "
               f"{1e3 * lim:g} mm at t = {t_end:.6f} s")
    return t_end, status, message


def _scm_name(k, n):
    return f"SCM {k % n + 1} ({'left' if k < n else 'right'})"


# ------------------------------------------------------------------------------- 4. judge

# A run is judged a numerical failure of the fixed step, not physics, when
# * its energy balance (profile runs) misses by more than ENERGY_RESIDUAL_TOL of the propulsion
#   work: the reference whole run and the suspended runs close it to < 1e-3 (tests), the fixed
#   5 ms step's error; 5 % is 50 times that;
# * or a heave acceleration exceeds BLOW_UP_G x vehicle.gravity (or the record is not finite):
#   a hard landing on the reference tyres peaks near 3 g and the magnets at the end of their
#   stroke near 10 g, so 50 g is a step that left RK5's stability region (issue 28: a wheel
#   damping of 1e6 N s/m gave 200 g).
ENERGY_RESIDUAL_TOL = 0.05
BLOW_UP_G = 50.0
NUMERICAL_HINT = ("the fixed step cannot hold this run: lower landing_wheels.stiffness or "
                  "landing_wheels.damping, or the profile's accelerations")


def judge(ds, cfg) -> dict:
    """The report of a record: with wheels (:mod:`maglev_drake.studies.whole_run`) contact,
    lift-off and landing, and with a profile the energy balance; and ``numerical`` (reason and
    suggestion, :func:`numerical_failure`) when the step did not hold the run."""
    out = {}
    if "wheel_force" in ds:
        from maglev_drake.studies.whole_run import contact_summary, energy_balance

        out["wheels"] = contact_summary(ds)
        out["liftoff"] = out["wheels"].pop("liftoff")
        out["landing"] = out["wheels"].pop("landing")
        balance = energy_balance(ds, cfg)
        if balance is not None:
            out["energy_balance"] = balance
    if "control_power" in ds:
        from maglev_drake.studies.control_run import control_summary

        out["control"] = control_summary(ds, cfg)
    failure = numerical_failure(ds, cfg, out.get("energy_balance"))
    if failure is not None:
        out["numerical"] = {"reason": failure, "suggestion": NUMERICAL_HINT}
    return out


def numerical_failure(ds, cfg, balance=None) -> str | None:
    """Why the record is a numerical failure (the rules above), or None."""
    z, zdd = ds["z"].values, ds["z_ddot"].values if "z_ddot" in ds else np.zeros(1)
    if not (np.all(np.isfinite(z)) and np.all(np.isfinite(zdd))):
        return "the state is not finite"
    peak, lim = float(np.max(np.abs(zdd))), BLOW_UP_G * cfg.vehicle.gravity
    if peak > lim:
        return f"a heave acceleration of {peak:.4g} m/s^2 (> {BLOW_UP_G:g} g)"
    res = None if balance is None else balance.get("residual_rel")
    if res is not None and not abs(res) <= ENERGY_RESIDUAL_TOL:
        return (f"the energy balance misses by {res:+.3g} of the propulsion work "
                f"(tolerance {ENERGY_RESIDUAL_TOL:g})")
    return None
