"""Time-domain runs of one levitation model through Drake's Simulator, resampled to 2000 Hz.

A run starts from rest in heave and pitch: body height z(0) = z0 (paper z, down), pitch 0,
z_dot = pitch_dot = 0 and x_dot = v (x is free: the paper assumes propulsion balances drag).
A coupled run may follow a speed profile instead (``profile``: x prescribed by a feed-forward
propulsion force, from rest on the wheels by default; :mod:`maglev_drake.speed_profile`).
Models: ``"table"`` (per-SCM steady-state force tables, :func:`builders.build_table_diagram`),
``"mean"`` (their Fourier means as nonlinear springs, :func:`builders.build_mean_force_diagram`)
and ``"coupled"`` (coil currents as state, ``builders.build_coupled_diagram``).

Integration: explicit Runge-Kutta, per model with error control or fixed steps
(:data:`INTEGRATOR`). Every step is logged
by a Simulator monitor (time, the diagram's continuous state and its time derivative), so
logging never shortens a step; the record is then resampled at ``cfg.numerics.sample_rate`` by
piecewise Hermite interpolation with the exact derivatives: quintic for the positions whose
rate is a plant velocity (q, q_dot = v, q_ddot = v_dot at both step ends; all of dof=3, the
translation of dof=6), cubic (x, x_dot) for the other states. Steps are several ms long, so
this matters for the force harmonics (78 Hz at 14 m/s): with 8 ms steps a cubic would distort
their few-um contribution to z by tens of percent, the quintic by a few (dof=6 pitch keeps the
cubic). The accelerations and output forces are the model's own at each resampled state, all
samples at once: the forces from the force model's vectorised call (table, mean) or, for the
coupled model, from the compiled kernel
:func:`maglev_drake.em.coupled_kernel.window_forces` with each window coil's current
interpolated from the step log (cubic Hermite of current and rate, like the other states), and
the generalized accelerations from the closed-form 3-DOF rigid-body equations
(:func:`maglev_drake.dynamics.vehicle.planar_accelerations`, equal to the plant's; dof=6: the
plant per sample), not differences of z. ``tests/test_coupled_fast.py`` checks the coupled
record against the diagram evaluated at the sampled states (1e-9).

The mean model also stops on its curves' own range error (a Runge-Kutta
stage outside the grid raises there before the step ends).

Termination: the monitor checks every accepted step. A run stops with status

* ``"touchdown"`` when an SCM reaches ``cfg.vehicle.touchdown_z`` (landing wheels on the track;
  table and mean models: the coupled model has the landing wheels as a contact and lands on
  them, the run goes on, :mod:`maglev_drake.studies.whole_run`),
* ``"out_of_range"`` when an SCM leaves the force model's z range (the table system's
  ``range_margin`` output turns negative, or the height leaves the grid of the mean model, or
  the coupled model's stroke, :func:`model_z_range`),
* ``"solver_failure"`` when Drake's integrator throws,

otherwise ``"ok"``. The crossing time is located inside the last step on the Hermite
interpolant, and the record is kept up to it. Accelerations from the plant are in Drake's
world axes and converted to the paper's (z down, pitch nose up) by :mod:`maglev_drake.dynamics.vehicle`.
"""

from __future__ import annotations

import math
import time as _time
from dataclasses import dataclass, field

import numpy as np
import xarray as xr
from pydrake.systems.analysis import ApplySimulatorConfig, Simulator, SimulatorConfig
from pydrake.systems.framework import EventStatus
from scipy.interpolate import CubicHermiteSpline
from scipy.optimize import brentq

from maglev_drake.studies import spectra
from maglev_drake.studies.comfort import comfort_indices
from maglev_drake.studies.suspended_run import build_model as suspended_model
from maglev_drake.studies.whole_run import UNITS as WHOLE_RUN_UNITS
from maglev_drake.config import Config, ConfigError, check_damping
from maglev_drake.em.force_tables import save_atomic, table_for
from maglev_drake.dynamics.frames import pitch_paper, z_paper
from maglev_drake.dynamics.mean_levitation import OutsideGrid
from maglev_drake.dynamics.table_levitation import both_sides
from maglev_drake.dynamics.vehicle import (DOFS, N_STATE, paper_kinematics, planar_accelerations,
                                           scm_heights_lr, set_initial_state)

from maglev_drake.studies.run_settings import (BUILD_S, COUPLED_STEPS_PER_PERIOD,  # noqa: F401
                                               INTEGRATOR, MODELS, RUN_RATE_S, coupled_step,
                                               integrator_for, run_cost)
# Records shorter than this get the sweep metrics only, no spectral summary (the beat analysis
# trims 1 s at each end and needs several beat periods).
MIN_SPECTRAL_S = 4.0
# run_summary also gives z_amp over the first HALF_WINDOW_S of a record (the paper's 10 s / 2)
HALF_WINDOW_S = 5.0


@dataclass
class SimResult:
    """One run: the resampled record and how it ended.

    ``dataset`` has coordinate ``time`` (s) and variables ``z`` (m, down), ``pitch`` (rad, nose
    up), ``z_ddot`` (m/s^2), ``pitch_ddot`` (rad/s^2), ``fz_scm`` (N, paper sign; scm 1..4 left,
    5..8 right) and, for the coupled model, ``drag`` (N) and ``joule_power`` (W).
    ``wall_time`` (s) covers the whole call (build, integration, resampling); ``stats`` holds the
    integrator settings, the integration's own wall time ``integration_s``, steps, derivative
    evaluations and step shrinkages from error control; ``report`` the whole-run keys of a
    coupled run (``wheels``, ``liftoff``, ``landing``, ``energy_balance``:
    :func:`_judge`), merged into :func:`run_summary`.
    """

    dataset: xr.Dataset
    status: str
    message: str
    wall_time: float
    stats: dict = field(default_factory=dict)
    report: dict = field(default_factory=dict)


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


def check_run(cfg, model, v, mmf_kat, z0_mm, duration, dof, accuracy=None, z_range=None,
              names=None, damping=0.0) -> float:
    """Check a run's inputs and its estimated cost (:func:`run_cost` against the budget of
    :mod:`maglev_drake.inputs`) before any work; return the duration in s.

    ``names`` maps a parameter to the name the caller shows (e.g. ``{"v": "--v"}``).
    Raises :class:`ConfigError` for the first bad input.
    """
    from maglev_drake.inputs import (check_budget, check_duration, check_mmf, check_speed,
                                     check_vehicle, check_z0)

    key = {k: k for k in ("model", "dof", "v", "mmf_kat", "z0_mm", "duration", "accuracy",
                          "damping")}
    key.update(names or {})
    if model not in MODELS:
        raise ConfigError(key["model"], model, f"must be one of {MODELS}")
    check_damping(key["damping"], damping)
    check_vehicle(cfg, "simulate", model, dof, damping, {
        "force": (key["model"], model), "dof": (key["dof"], dof),
        "damping": (key["damping"], damping)})
    if damping > 0 and model != "coupled":
        raise ConfigError(key["damping"], damping,
                          "skyhook dampers exist in the coupled model only")
    if dof not in DOFS:
        raise ConfigError(key["dof"], dof, f"must be one of {DOFS}")
    check_speed(key["v"], v, cfg)
    check_mmf(key["mmf_kat"], mmf_kat)
    if z_range is None and model == "coupled":
        z_range = model_z_range(cfg, model)
    if z_range is None:
        check_z0(key["z0_mm"], z0_mm, cfg)
    else:
        lo, hi = 1e3 * z_range[0], 1e3 * z_range[1]
        what = "coupled model's stroke" if model == "coupled" else "force table's range"
        if not (np.isfinite(z0_mm) and lo <= z0_mm <= hi):
            raise ConfigError(key["z0_mm"], z0_mm, f"must lie in the {what} [{lo:g}, {hi:g}] mm")
    duration = check_duration(key["duration"], duration, cfg)
    if accuracy is not None and not 0 < accuracy < 1e-2:
        raise ConfigError(key["accuracy"], accuracy, "must be in (0, 1e-2)")
    nbytes, seconds = run_cost(cfg, model, duration, dof, v)
    check_budget(key["duration"], duration, f"a {duration:g} s {model}-model run (record of "
                 f"{duration * cfg.numerics.sample_rate:.3g} samples)", nbytes, seconds)
    return duration


def model_z_range(cfg: Config, model: str, tables=None) -> tuple[float, float]:
    """SCM heights (m, paper z down) a model holds: the coupled model's stroke
    (:func:`maglev_drake.em.coil_window.stroke`, -120..+160 mm for the reference), the force
    tables' z grid (``tables`` or ``numerics.z_grid_mm``, 0..100 mm) for the others."""
    if model == "coupled":
        from maglev_drake.em.circuit import coil_parameters
        from maglev_drake.em.coil_window import stroke

        return stroke(coil_parameters(cfg))
    if tables is not None:
        return float(tables.z[0]), float(tables.z[-1])
    zg = np.asarray(cfg.numerics.z_grid_mm) * 1e-3
    return float(zg[0]), float(zg[-1])


@dataclass
class _Model:
    """A built diagram and what the runner needs to know about it."""

    diagram: object
    plant: object
    levitation: object = None   # batch state -> (scm forces, generalized force), or None
    margin_port: object = None  # diagram output reporting the force model's own range check
    record: object = None       # coupled: (t, plant states, step log) -> (f, tau, {name: values})
    initialize: object = None   # (root context, z0, pitch0) -> None, for states beyond the plant
    wheels: bool = False        # landing wheels as a contact (coupled, dof=3): no touchdown stop
    dataset: object = None      # (t, plant states, step log) -> the whole record (suspended)
    heights: object = None      # plant state -> SCM heights (2n), SCMs not on the body (bogies)


def _build(cfg, model, v, mmf_kat, dof, tables, quench=None, coil_offsets=None, damping=0.0,
           duration=None, profile=None, lateral0=(0.0, 0.0, 0.0), lateral_offsets=None):
    """The model's diagram; the coupled model's coil line cut after the coils a run of
    ``duration`` can reach (``coil_current_system.coils_reached``; None: the whole line), with
    its landing wheels and, given a ``profile``, the feed-forward propulsion."""
    from maglev_drake.dynamics import builders

    if model == "coupled" and dof == 6:   # both walls, eight SCMs (studies/lateral_simulate.py)
        from maglev_drake.studies.lateral_simulate import build_model

        if quench is not None or damping > 0:
            raise ConfigError("--dof", dof, "6 with the coupled model takes no quench or damping")
        return build_model(cfg, v, mmf_kat, coil_offsets, duration, lateral0, _Model,
                           lateral_offsets)
    if model == "coupled":
        from maglev_drake.dynamics.systems.coil_current_system import coils_reached
        from maglev_drake.studies.whole_run import with_wheels_and_profile

        source = None
        if quench is not None:  # studies/scenarios.py
            from maglev_drake.dynamics.systems.quench_source import QuenchSource

            source = QuenchSource(np.asarray(cfg.vehicle.polarity, float) * mmf_kat,
                                  quench.scm, quench.t_q, quench.tau)
        n_coils = None
        x_first = _x_first(cfg, profile)
        if duration is not None:
            n_coils = coils_reached(cfg, _run_distance(v, duration, profile) / duration, duration,
                                    x_first=x_first)
        if cfg.suspension.enabled:   # bogies under the body (studies/suspended_run.py)
            return suspended_model(cfg, v, mmf_kat, source, coil_offsets, n_coils, x_first,
                                   profile, duration, _Model)
        diagram, handles = builders.build_coupled_diagram(
            cfg, v, mmf_kat, dof, coil_offsets=coil_offsets, scm_current_source=source,
            damping=damping, n_coils=n_coils, profile=profile, duration=duration,
            x_first=x_first)
        coils = handles.coils
        ctx = diagram.CreateDefaultContext()
        ctx.SetContinuousState(np.arange(ctx.num_continuous_states(), dtype=float))
        cidx = coils.GetMyContextFromRoot(ctx).get_continuous_state_vector().CopyToVector()
        assert np.array_equal(cidx, cidx[0] + np.arange(len(cidx)))
        record = coupled_recorder(coils.model, coils.table, coils.kernel_args, int(cidx[0]), dof,
                                  (cfg.vehicle, damping) if damping > 0 else None,
                                  None if source is None else source.inputs)
        return _Model(diagram, handles.plant,
                      record=with_wheels_and_profile(record, cfg, dof, profile),
                      initialize=handles.initialize, wheels=True)
    ds = table_for(cfg, v, mmf_kat) if tables is None else tables
    if model == "table":
        diagram, handles = builders.build_table_diagram(cfg, v, mmf_kat, dof, tables=ds,
                                                        coil_offsets=coil_offsets)
        lev = handles.force.levitation

        def forces(states):
            r = lev(states)
            return both_sides(r.f), r.tau

        return _Model(diagram, handles.plant, forces,
                      diagram.GetOutputPort("range_margin"))
    from maglev_drake.dynamics.mean_levitation import MeanForceCurves, mean_force_model

    curves = MeanForceCurves(ds.z.values, ds.fz_mean.transpose("scm", "z").values)
    diagram, handles = builders.build_mean_force_diagram(cfg, curves, dof)
    return _Model(diagram, handles.plant,
                  lambda s: mean_force_model(s, cfg.vehicle, curves, dof))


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
    from maglev_drake.dynamics.systems.coil_current_system import (KA, evaluate,
                                                                    fast_generalized_force)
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
        done = window_forces(args[0], args[1], args[2], args[3], np.ascontiguousarray(u),
                             t_log, x_log, xd_log, np.ascontiguousarray(col), coil0, t, seg,
                             model.par.R, fz, fx, p_scm, joule, i2)
        for i in range(done, len(t)):   # a height outside the coupling table: the reference
            h = (t[i] - t_log[seg[i]]) / (t_log[seg[i] + 1] - t_log[seg[i]])
            i_ka = _hermite(x_log, xd_log, t_log, seg[i], h)[coil0:coil0 + model.line.n_coils]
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


def _hermite(x_log, xd_log, t_log, q, r):
    """Cubic Hermite of the logged states on step q at fraction r."""
    h = t_log[q + 1] - t_log[q]
    return ((2 * r ** 3 - 3 * r ** 2 + 1) * x_log[q] + (r ** 3 - 2 * r ** 2 + r) * h * xd_log[q]
            + (-2 * r ** 3 + 3 * r ** 2) * x_log[q + 1] + (r ** 3 - r ** 2) * h * xd_log[q + 1])


def _plant_index(m: _Model):
    """Positions of the plant's state inside the diagram's continuous state vector."""
    ctx = m.diagram.CreateDefaultContext()
    n = ctx.num_continuous_states()
    ctx.SetContinuousState(np.arange(n, dtype=float))
    idx = m.plant.GetMyContextFromRoot(ctx).get_continuous_state_vector().CopyToVector()
    return idx.astype(int)


def _heights(plant_state, cfg, dof):
    """SCM heights (..., 2n), paper z down, left 1..n then right 1..n."""
    kin = paper_kinematics(plant_state, dof)
    h = scm_heights_lr(kin, cfg.vehicle.scm_x, cfg.vehicle.scm_y)
    return h.reshape(h.shape[:-2] + (-1,))


def _height_extremes(cfg, dof, heights=None):
    """Function of a plant state giving the (lowest, highest) SCM height (paper z down), for the
    per-step monitor: for dof=3 in plain floats (both sides equal and z - X sin(pitch) linear
    in X, so the extremes are at the end SCMs; numpy calls cost more than the check itself),
    else from :func:`_heights` or the model's own ``heights`` (SCMs on bogies)."""
    if dof != 3 or heights is not None:
        def extremes(state):
            h = _heights(state, cfg, dof) if heights is None else heights(state)
            return h.min(), h.max()
        return extremes
    x_end = (float(min(cfg.vehicle.scm_x)), float(max(cfg.vehicle.scm_x)))

    def extremes3(state):
        z, s = float(z_paper(state[1])), math.sin(float(pitch_paper(state[2])))
        a, b = z - x_end[0] * s, z - x_end[1] * s
        return (a, b) if a <= b else (b, a)
    return extremes3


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


def _interpolant(t, x, xd, pairs):
    """Interpolant of the logged states: quintic Hermite (value, first and second derivative)
    for the positions in ``pairs``, cubic Hermite (value, derivative) for the rest; a constant
    for a single record."""
    if len(t) == 1:
        return lambda tt: np.broadcast_to(x[0], np.shape(tt) + x[0].shape).copy()
    cubic = CubicHermiteSpline(t, x, xd, axis=0)
    if not pairs:
        return cubic
    j, i = np.array(pairs).T

    def evaluate(tt):
        out = cubic(tt)
        out[..., j] = quintic_hermite(t, x[:, j], xd[:, j], xd[:, i], tt)
        return out

    return evaluate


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


def _limit_crossing(spline, t0, t1, cfg, dof, z_range, wheels=False, heights=None):
    """Earliest (time, scm, kind, limit) at which an SCM is at or beyond a height limit in
    [t0, t1] (the monitor found one at t1); the time is a root of the Hermite interpolant of
    the plant state. With ``wheels`` (the coupled model) touchdown is no limit; ``heights``:
    the model's own SCM heights of a plant state (SCMs on bogies), else :func:`_heights`."""
    heights = heights or (lambda state: _heights(state, cfg, dof))
    n = len(cfg.vehicle.scm_x)
    limits = (() if wheels else (("touchdown", cfg.vehicle.touchdown_z, +1),)) + (
        ("out_of_range", z_range[1], +1), ("out_of_range", z_range[0], -1))
    best = None
    for kind, lim, sign in limits:
        for k in range(2 * n):
            def g(t, k=k, lim=lim, sign=sign):
                return sign * (heights(spline(t))[k] - lim)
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
    ``heights``: as :func:`_limit_crossing`'s."""
    t0 = t_log[-2] if len(t_log) > 1 else t_log[-1]
    t_end, k, status, lim = _limit_crossing(spline, t0, t_log[-1], cfg, dof, z_range, wheels,
                                            heights)
    what = "touchdown height" if status == "touchdown" else limit
    message = (f"{_scm_name(k, len(cfg.vehicle.scm_x))} reached the {what} "
               f"{1e3 * lim:g} mm at t = {t_end:.6f} s")
    return t_end, status, message


def _scm_name(k, n):
    return f"SCM {k % n + 1} ({'left' if k < n else 'right'})"


def simulate(cfg: Config, model: str, v: float, mmf_kat: float, z0_mm: float | None,
             duration: float | None = None, dof: int = 3, accuracy: float | None = None,
             progress: bool = False, *, tables: xr.Dataset | None = None,
             pitch0_mrad: float = 0.0, quench=None, coil_offsets=None,
             damping: float = 0.0, profile=None, lateral0=(0.0, 0.0, 0.0),
             lateral_offsets=None) -> SimResult:
    """Run one model from rest at height ``z0_mm`` and speed ``v``; see the module docstring.

    Parameters
    ----------
    cfg : Config
    model : {"table", "mean", "coupled"}
    v : float
        Speed, m/s (with a ``profile``: not used, the run starts at the profile's v(0)).
    mmf_kat : float
        SCM magnetomotive force, kA-turns.
    z0_mm : float or None
        Initial body height (paper z, down), mm; None (a profile run only): at rest on the
        wheels (:func:`maglev_drake.dynamics.landing_wheels.rest_pose`, its pitch too).
    duration : float, optional
        Simulated time, s (default ``cfg.numerics.duration``).
    dof : 3 or 6
    accuracy : float, optional
        Drake integrator accuracy (default: the model's entry in :data:`INTEGRATOR`, chosen by
        measurement; ``cfg.numerics.accuracy`` is not used here).
    progress : bool
        Show a tqdm bar of simulated time.
    tables : xarray.Dataset, optional
        Force tables replacing ``table_for(cfg, v, mmf_kat)`` (table and mean models).
    pitch0_mrad : float
        Initial pitch, mrad (nose up); the paper's runs start at 0.
    quench : maglev_drake.studies.scenarios.Quench, optional
        SCM quench (coupled model only).
    coil_offsets : array (n_coils,), optional
        Vertical ground-coil offsets, m, paper z down (coupled model; the table model by the
        approximation of :mod:`maglev_drake.studies.scenarios`).
    damping : float
        Skyhook damping c (N s/m per SCM position and side) added to the coupled model
        (:mod:`maglev_drake.dynamics.systems.skyhook_damper_system`); the record then has
        ``damper_power`` (W, absorbed). 0: none.
    profile : maglev_drake.speed_profile.SpeedProfile, optional
        Prescribed speed v(t) (coupled model, dof=3 only; :mod:`maglev_drake.studies.whole_run`).
    lateral0 : (y0 m, roll0 rad, yaw0 rad)
        Initial lateral offsets (coupled model, dof=6: both walls,
        :mod:`maglev_drake.studies.lateral_simulate`, whose record adds y, roll, yaw and the
        guide-wheel loads).
    lateral_offsets : array (2, n_coils), optional
        Lateral ground-coil offsets towards the SCMs (m), left and right wall (coupled, dof=6).

    Returns
    -------
    SimResult
    """
    z_range = model_z_range(cfg, model, tables if model in ("table", "mean") else None)
    if profile is not None:
        z0_mm, pitch0_mrad = _profile_start(cfg, model, dof, z0_mm, pitch0_mrad)
        v_run = max(profile.v_max, 1e-3)          # the check's speed rule and the step cap
    else:
        v_run = v
    duration = check_run(cfg, model, v_run, mmf_kat, z0_mm, duration, dof, accuracy, z_range,
                         damping=damping)
    if model == "coupled":
        check_on_line(cfg, v, duration, profile, "profile" if profile is not None else "duration")
    if quench is not None and model != "coupled":
        raise ConfigError("quench", quench, "needs the coupled model (SCM currents as input)")
    if coil_offsets is not None and model == "mean":
        raise ConfigError("coil_offsets", "given", "needs the coupled or the table model")
    t_start = _time.perf_counter()
    m = _build(cfg, model, v, mmf_kat, dof, tables, quench, coil_offsets, damping, duration,
               profile, lateral0, lateral_offsets)
    run = _integrate(m, cfg, model, v if profile is None else profile.v[0], v_run, z0_mm,
                     pitch0_mrad, duration, dof, accuracy, z_range, progress)
    if model == "coupled":   # the line cut by _build held every coil the run reached
        from maglev_drake.dynamics.systems.coil_current_system import REACH_SLACK

        x_end = float(run.x_log[-1, run.pidx[0 if dof == 3 else 3]])   # x: q[0] or q[3] (6-DOF)
        assert x_end <= _run_distance(v, duration, profile) + REACH_SLACK
    ds = _finish(m, run, cfg, model, dof, duration, z_range)
    ds.attrs.update(v_mps=float(v if profile is None else profile.v_max), mmf_kat=float(mmf_kat),
                    model=model, dof=int(dof), pitch_m=float(cfg.ground.pitch),
                    z0_mm=float(z0_mm), status=run.status, message=run.message,
                    duration_s=float(duration), integrator=run.stats["integrator"],
                    accuracy=run.stats["accuracy"],
                    scm_x_m=np.asarray(cfg.vehicle.scm_x, float),
                    damping_ns_per_m=float(damping))
    if profile is not None:
        ds.attrs.update(profile_t_s=np.asarray(profile.t), profile_v_mps=np.asarray(profile.v))
    return SimResult(ds, run.status, run.message, _time.perf_counter() - t_start, run.stats,
                     _judge(ds, cfg))


def _x_first(cfg, profile):
    """Coil 0 of the coupled model's line: near the vehicle for a profile run from rest
    (``coil_current_system.start_on_line``), else the default (the steady start's wake)."""
    if profile is None or profile.v[0] > 0:
        return None
    from maglev_drake.dynamics.systems.coil_current_system import start_on_line

    return start_on_line(cfg)


def check_on_line(cfg, v, duration, profile=None, key="duration") -> None:
    """A coupled run's front SCM stays over the line (``ground.track_length``): the model holds
    every coil the run passes and no more; :class:`ConfigError` naming ``key`` otherwise."""
    from maglev_drake.dynamics.systems.coil_current_system import line_end_distance

    s, lim = _run_distance(v, duration, profile), line_end_distance(cfg, _x_first(cfg, profile))
    if s > lim:
        raise ConfigError(key, duration if profile is None else "given",
                          f"the run covers {s:.1f} m: its front SCM would leave the "
                          f"{cfg.ground.track_length:g} m line (ground.track_length) after "
                          f"{lim:.1f} m")


def _run_distance(v, duration, profile):
    """Distance (m) the body's x covers in ``duration`` s at ``v`` or on ``profile``."""
    return v * duration if profile is None else float(profile.distance(duration))


def _profile_start(cfg, model, dof, z0_mm, pitch0_mrad):
    """(z0_mm, pitch0_mrad) of a profile run: at rest on the wheels unless z0 is given."""
    if model != "coupled" or dof != 3:
        raise ConfigError("profile", "given", "needs the coupled model with dof 3 (the table "
                          "and mean models are built per constant speed; the 6-DOF coupled "
                          "model, studies/lateral_simulate.py, has no landing wheels)")
    if z0_mm is not None:
        return z0_mm, pitch0_mrad
    from maglev_drake.dynamics.landing_wheels import rest_pose

    z, th = rest_pose(cfg)
    return 1e3 * z, 1e3 * th


@dataclass
class _Run:
    """What the integration left: the step log, how it ended and the integrator's figures."""

    t_log: np.ndarray
    x_log: np.ndarray
    xd_log: np.ndarray
    pidx: np.ndarray
    status: str
    message: str
    stopped: bool
    stats: dict


def _integrate(m, cfg, model, v0, v_run, z0_mm, pitch0_mrad, duration, dof, accuracy, z_range,
               progress) -> _Run:
    """Initialise the diagram at (z0, pitch0, v0) and advance it to ``duration`` with the
    per-step monitor (:func:`_monitor`); step size for speeds up to ``v_run``."""
    simulator = Simulator(m.diagram)
    context = simulator.get_mutable_context()
    if m.initialize is not None:  # the coupled model starts from its periodic steady currents
        m.initialize(context, 1e-3 * z0_mm, 1e-3 * pitch0_mrad)
    else:
        set_initial_state(m.plant, m.plant.GetMyMutableContextFromRoot(context), dof,
                          1e-3 * z0_mm, 1e-3 * pitch0_mrad, v0)
    scheme, max_step, default_accuracy, error_control = integrator_for(cfg, model, v_run)
    if accuracy is None:
        accuracy = default_accuracy
    else:
        error_control = True
    ApplySimulatorConfig(SimulatorConfig(integration_scheme=scheme, max_step_size=max_step,
                                         accuracy=accuracy, use_error_control=error_control),
                         simulator)
    log = StepLog(m.diagram)
    pidx = _plant_index(m)
    bar = None
    if progress:
        from tqdm.auto import tqdm
        bar = tqdm(total=duration, unit="s", desc=f"{model} v={v0:g} z0={z0_mm:g}mm")
    stop = []
    simulator.set_monitor(_monitor(m, cfg, model, dof, log, pidx, z_range, stop, bar))
    status, message = "ok", ""
    t_wall = _time.perf_counter()
    try:
        simulator.Initialize()
        simulator.AdvanceTo(duration)
    except (RuntimeError, ValueError) as e:  # Drake integrator failures, force-model errors
        text = str(e).strip().splitlines()[0] if str(e).strip() else type(e).__name__
        status = "out_of_range" if isinstance(e, OutsideGrid) else "solver_failure"
        t_fail = log.t[-1] if log.t else 0.0
        message = f"{text} (stopped at t = {t_fail:.6f} s)"
    wall = _time.perf_counter() - t_wall
    if not log.t:  # failed before the first monitor call: keep the initial state
        log.t.append(context.get_time())
        log.x.append(context.get_continuous_state_vector().CopyToVector())
        log.xd.append(np.zeros_like(log.x[0]))
    if bar is not None:
        bar.close()
    integ = simulator.get_integrator()
    stats = {"integrator": scheme, "error_control": int(error_control),
             "accuracy": float(accuracy), "max_step_s": float(max_step),
             "integration_s": float(wall),
             "steps": int(integ.get_num_steps_taken()),
             "derivative_evaluations": int(integ.get_num_derivative_evaluations()),
             "step_shrinkages": int(integ.get_num_step_shrinkages_from_error_control())}
    return _Run(*log.arrays(), pidx, status, message, bool(stop), stats)


def _monitor(m, cfg, model, dof, log, pidx, z_range, stop, bar):
    """The Simulator monitor: log every step, stop at a height limit (the force model's range;
    touchdown too, except for a model with landing wheels, which lands on them)."""
    extremes = _height_extremes(cfg, dof, m.heights)
    touchdown = math.inf if m.wheels else cfg.vehicle.touchdown_z

    def monitor(ctx):
        x = log.record(ctx)
        if x is None:
            return EventStatus.DidNothing()
        t = log.t[-1]
        if bar is not None:
            bar.update(t - bar.n)
        h_lo, h_hi = extremes(x[pidx])
        if m.margin_port is not None:
            outside = m.margin_port.Eval(ctx).min() < 0
        else:
            outside = h_lo < z_range[0] or h_hi > z_range[1]
        if outside or h_hi >= touchdown:
            stop.append(t)
            return EventStatus.ReachedTermination(m.diagram, "SCM height limit")
        return EventStatus.Succeeded()

    return monitor


def _finish(m, run: _Run, cfg, model, dof, duration, z_range) -> xr.Dataset:
    """The resampled record up to the end of the run (a height crossing located on the
    step's interpolant)."""
    fs = cfg.numerics.sample_rate
    local = np.arange(len(run.pidx))
    spline = _interpolant(run.t_log, run.x_log[:, run.pidx], run.xd_log[:, run.pidx],
                          _second_order_pairs(m.plant, local))
    t_end = duration if run.status == "ok" else run.t_log[-1]
    if run.stopped:
        t_end, run.status, run.message = stopped_at(
            spline, run.t_log, cfg, dof, z_range,
            "coupling z limit" if model == "coupled" else "force-table z limit",
            wheels=m.wheels, heights=m.heights)
    if run.status == "ok":
        n_samp = int(round(duration * fs)) + 1
    else:
        n_samp = int(np.floor(t_end * fs + 1e-9)) + 1
    t = np.arange(n_samp) / fs
    return _record(m, spline(t), t, cfg, dof, (run.t_log, run.x_log, run.xd_log))


def _judge(ds, cfg) -> dict:
    """The whole-run report of a record with wheels (:mod:`maglev_drake.studies.whole_run`):
    contact, lift-off and landing, and with a profile the energy balance; {} otherwise."""
    if "wheel_force" not in ds:
        return {}
    from maglev_drake.studies.whole_run import contact_summary, energy_balance

    out = {"wheels": contact_summary(ds)}
    out["liftoff"] = out["wheels"].pop("liftoff")
    out["landing"] = out["wheels"].pop("landing")
    balance = energy_balance(ds, cfg)
    if balance is not None:
        out["energy_balance"] = balance
    return out


def _record(m: _Model, ps, t, cfg, dof, steps):
    """Dataset of the resampled run: pose, paper accelerations and SCM forces at the plant
    states ``ps`` sampled at ``t``, all samples at once: the model's forces at every sample
    (``m.levitation``, or the coupled model's ``m.record`` from the step log ``steps``), then
    the generalized accelerations in closed form for dof=3
    (:func:`maglev_drake.dynamics.vehicle.planar_accelerations`), from the plant per sample for
    dof=6."""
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
    ds = xr.Dataset(
        {
            "z": ("time", np.asarray(kin.z, float),
                  {"units": "m", "long_name": "body height, down +"}),
            "pitch": ("time", np.asarray(kin.pitch, float),
                      {"units": "rad", "long_name": "pitch, nose up +"}),
            "z_ddot": ("time", acc[0], {"units": "m/s^2"}),
            "pitch_ddot": ("time", acc[1], {"units": "rad/s^2"}),
            "fz_scm": (("time", "scm"), f,
                       {"units": "N",
                        "long_name": "SCM vertical force, paper sign (levitation < 0)"}),
        },
        coords={"time": ("time", t, {"units": "s"}),
                "scm": ("scm", np.arange(1, f.shape[1] + 1),
                        {"long_name": "1..n left, n+1..2n right, front to rear"})},
    )
    units = {"drag": "N", "joule_power": "W", "damper_power": "W", "y": "m", "roll": "rad",
             "yaw": "rad", "fy_total": "N", **WHOLE_RUN_UNITS}
    for name, val in extra.items():
        ds[name] = ("time", val, {"units": units.get(name, "N" if name.startswith("wheel_load")
                                                     else "")})
    return ds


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
    plus = paper_kinematics(np.concatenate([q + h * qdot, v], axis=1), dof)
    minus = paper_kinematics(np.concatenate([q - h * qdot, v], axis=1), dof)
    return tuple(np.asarray(getattr(first, k), float)
                 + (np.asarray(getattr(plus, k)) - np.asarray(getattr(minus, k))) / (2 * h)
                 for k in ("z_dot", "pitch_dot"))


def run_summary(result: SimResult, modal_hz=None) -> dict:
    """JSON-ready summary of a run: :func:`maglev_drake.studies.spectra.run_summary` of its record
    (z_mean, z_amp, pitch_mean, pitch_amp, modal and harmonic peaks, beat), with the run's
    status, message, wall time (s, the whole call) and integrator statistics, and ``comfort``
    (:func:`maglev_drake.studies.comfort.comfort_indices` of the whole record, when its
    attributes carry ``scm_x_m``). A record shorter than :data:`MIN_SPECTRAL_S` (a run stopped
    early) gets the four metrics only (and comfort)."""
    ds = result.dataset
    out = {"status": result.status, "message": result.message,
           "wall_time": float(result.wall_time), "dof": int(ds.attrs["dof"]),
           "z0_mm": float(ds.attrs["z0_mm"]), **result.stats}
    t = ds["time"].values
    if t[-1] - t[0] >= MIN_SPECTRAL_S:
        out.update(spectra.run_summary(ds, modal_hz))
    if t[-1] >= HALF_WINDOW_S:   # a growing oscillation's z_amp depends on the window
        k = np.searchsorted(t, HALF_WINDOW_S, "right")  # as ds.sel(time=slice(None, 5.0))
        out["z_amp_5s"] = spectra.summary_metrics(ds["z"].values[:k], ds["pitch"].values[:k])["z_amp"]
    else:
        out.update(model=ds.attrs["model"], v_mps=float(ds.attrs["v_mps"]),
                   mmf_kat=float(ds.attrs["mmf_kat"]), pitch_m=float(ds.attrs["pitch_m"]))
        out.update(spectra.summary_metrics(ds["z"].values, ds["pitch"].values))
    if "scm_x_m" in ds.attrs and ds.time.size > 1:
        out["comfort"] = comfort_indices(ds["z_ddot"].values, ds["pitch_ddot"].values,
                                         spectra.sample_rate(ds), np.ravel(ds.attrs["scm_x_m"]))
    out.update(result.report)
    if "damper_power" in ds:
        out.update(damping_ns_per_m=float(ds.attrs["damping_ns_per_m"]),
                   damper_power_mean_w=float(ds["damper_power"].mean()),
                   damper_power_peak_w=float(ds["damper_power"].max()))
    return out


def run_case(cfg: Config, model: str, v: float, mmf_kat: float, z0_mm: float,
             duration: float | None = None, dof: int = 3) -> dict:
    """One sweep case in a worker process: :func:`simulate` then :func:`run_summary`.

    Inputs and output are plain picklable values; the diagram lives only inside the call.
    """
    return run_summary(simulate(cfg, model, v, mmf_kat, z0_mm, duration, dof))


def save_run(result: SimResult, path) -> None:
    """Write the run's record atomically, with status, message, wall time and the integrator
    statistics as attributes: NetCDF, or a MATLAB file when ``path`` ends in ``.mat``
    (:mod:`maglev_drake.studies.matlab`)."""
    ds = result.dataset.copy()
    ds.attrs.update(status=result.status, message=result.message,
                    wall_time_s=float(result.wall_time),
                    **{f"stats_{k}": v for k, v in result.stats.items()})
    if str(path).endswith(".mat"):
        from maglev_drake.studies.matlab import save_mat   # scipy.io only when needed

        save_mat(ds, path)
    else:
        save_atomic(ds, path)
