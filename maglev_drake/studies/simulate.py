"""Time-domain runs of one vehicle through Drake's Simulator, resampled to 2000 Hz.

A run starts from rest in heave and pitch: body height z(0) = z0 (paper z, down), pitch 0,
z_dot = pitch_dot = 0 and x_dot = v (x is free: the paper assumes propulsion balances drag).
A coupled run may follow a speed profile instead (``profile``: x prescribed by a feed-forward
propulsion force, from rest on the wheels by default; :mod:`maglev_drake.speed_profile`).
Models: ``"table"`` (per-SCM steady-state force tables, :func:`builders.build_table_diagram`),
``"mean"`` (their Fourier means as nonlinear springs, :func:`builders.build_mean_force_diagram`)
and ``"coupled"`` (coil currents as state, ``builders.build_coupled_diagram``; dof = 6: both
walls, :mod:`maglev_drake.dynamics.two_side_builder`).

:func:`run_vehicle` runs a :class:`~maglev_drake.vehicle_model.VehicleModel` (which first
refuses, in one line, a combination it cannot run: :meth:`VehicleModel.require`) through the
four steps of :mod:`maglev_drake.studies.run_loop` (build -> run -> record -> judge);
:func:`simulate` is the same with the vehicle given as model name, speed and scenario.

Integration: explicit Runge-Kutta, per model with error control or fixed steps
(:data:`INTEGRATOR`); every accepted step is logged and resampled by piecewise Hermite
interpolation with the exact derivatives (:mod:`maglev_drake.studies.run_loop`): quintic for
the positions whose rate is a plant velocity (all of dof=3, the translation of dof=6), cubic
for the other states. Steps are several ms long, so this matters for the force harmonics
(78 Hz at 14 m/s): with 8 ms steps a cubic would distort their few-um contribution to z by tens
of percent, the quintic by a few. The accelerations and output forces are the model's own at
each resampled state (the coupled model's from the compiled kernel
:func:`maglev_drake.em.coupled_kernel.window_forces` with each window coil's current
interpolated from the step log), not differences of z. ``tests/test_coupled_fast.py`` checks
the coupled record against the diagram evaluated at the sampled states (1e-9).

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
* ``"numerical"`` when the fixed step did not hold the run although it ended ``ok``,
  ``out_of_range`` or ``touchdown``: its energy balance misses, or it blew up
  (:func:`maglev_drake.studies.run_loop.numerical_failure`; exit status 1 with the suggestion),

otherwise ``"ok"``. The crossing time is located inside the last step on the Hermite
interpolant, and the record is kept up to it. Accelerations from the plant are in Drake's
world axes and converted to the paper's (z down, pitch nose up) by :mod:`maglev_drake.dynamics.vehicle`.
"""

from __future__ import annotations

import sys
import time as _time
from dataclasses import dataclass, field

import numpy as np
import xarray as xr

from maglev_drake.studies import run_loop, spectra
from maglev_drake.studies.comfort import comfort_indices
from maglev_drake.config import Config, ConfigError, check_damping
from maglev_drake.vehicle_model import VehicleModel, describe
from maglev_drake.em.force_tables import save_atomic

from maglev_drake.studies.run_settings import (BUILD_S, COUPLED_STEPS_PER_PERIOD,  # noqa: F401
                                               INTEGRATOR, MODELS, RUN_RATE_S, coupled_step,
                                               integrator_for, run_cost)
# The parameter of :func:`simulate` that sets each feature of the vehicle description, for a
# refusal of a Python call (the CLI names its options).
PARAMETERS = {"force": "model", "dof": "dof", "drive": "profile", "quench": "quench",
              "offsets": "coil_offsets", "lateral_offsets": "lateral_offsets",
              "damping": "damping"}
# Records shorter than this get the sweep metrics only, no spectral summary (the beat analysis
# trims 1 s at each end and needs several beat periods).
MIN_SPECTRAL_S = 4.0
# The progress bar of simulated time on stderr (shown after 2 s of wall time)
PROGRESS_FORMAT = ("{desc}: {percentage:3.0f}%|{bar}| {n:.2f}/{total:.2f} s simulated "
                   "[{elapsed}<{remaining}]")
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
    :func:`maglev_drake.studies.run_loop.judge`), merged into :func:`run_summary`.
    """

    dataset: xr.Dataset
    status: str
    message: str
    wall_time: float
    stats: dict = field(default_factory=dict)
    report: dict = field(default_factory=dict)




def check_run(cfg, model, v, mmf_kat, z0_mm, duration, dof, accuracy=None, z_range=None,
              names=None, damping=0.0, engine="drake") -> float:
    """Check a run's values and its estimated cost (:func:`run_cost` against the budget of
    :mod:`maglev_drake.inputs`) before any work; return the duration in s. Which combinations
    of model, DOF, body and scenario run is the vehicle description's to say
    (:meth:`maglev_drake.vehicle_model.VehicleModel.require`, asked first).

    ``names`` maps a parameter to the name the caller shows (e.g. ``{"v": "--v"}``).
    Raises :class:`ConfigError` for the first bad input.
    """
    from maglev_drake.inputs import check_budget, check_duration, check_mmf, check_speed, check_z0

    key = {k: k for k in ("v", "mmf_kat", "z0_mm", "duration", "accuracy", "damping")}
    key.update(names or {})
    check_damping(key["damping"], damping)
    check_speed(key["v"], v, cfg)
    check_mmf(key["mmf_kat"], mmf_kat)
    if model == "coupled":
        check_rest_pose(cfg)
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
    nbytes, seconds = run_cost(cfg, model, duration, dof, v, engine)
    check_budget(key["duration"], duration, f"a {duration:g} s {model}-model run (record of "
                 f"{duration * cfg.numerics.sample_rate:.3g} samples)", nbytes, seconds)
    return duration


def check_rest_pose(cfg: Config) -> None:
    """The coupled model's landing wheels hold the body inside its stroke: the pose at rest on
    them (:func:`maglev_drake.dynamics.landing_wheels.rest_pose`, a profile run's start) lies in
    :func:`model_z_range`; :class:`ConfigError` naming ``vehicle.touchdown_z`` (the wheels touch
    beyond the stroke) or ``landing_wheels.stiffness`` (the tyres' static deflection carries the
    body past it) otherwise."""
    from maglev_drake.dynamics.landing_wheels import rest_pose

    lo, hi = (1e3 * z for z in model_z_range(cfg, "coupled"))
    td, k = 1e3 * cfg.vehicle.touchdown_z, cfg.landing_wheels.stiffness
    z_rest = 1e3 * rest_pose(cfg)[0]
    if not lo <= td <= hi:
        raise ConfigError("vehicle.touchdown_z", cfg.vehicle.touchdown_z,
                          f"the landing wheels must touch inside the coupled model's stroke "
                          f"[{lo:.4g}, {hi:.4g}] mm (paper z down), not at {td:.4g} mm")
    if not lo <= z_rest <= hi:
        raise ConfigError("landing_wheels.stiffness", k,
                          f"the body at rest on its wheels sits at {z_rest:.4g} mm: the tyres' "
                          f"static deflection m g / (2 n k) carries it past the coupled model's "
                          f"stroke [{lo:.4g}, {hi:.4g}] mm",
                          {"vehicle.touchdown_z": cfg.vehicle.touchdown_z,
                           "vehicle.mass": cfg.vehicle.mass,
                           "vehicle.gravity": cfg.vehicle.gravity})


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




























def simulate(cfg: Config, model: str, v: float, mmf_kat: float, z0_mm: float | None,
             duration: float | None = None, dof: int = 3, accuracy: float | None = None,
             progress: bool = False, *, tables: xr.Dataset | None = None,
             pitch0_mrad: float = 0.0, quench=None, coil_offsets=None,
             damping: float = 0.0, profile=None, lateral0=(0.0, 0.0, 0.0),
             lateral_offsets=None, engine: str = "drake") -> SimResult:
    """Run one model from rest at height ``z0_mm`` and speed ``v``: :func:`run_vehicle` of the
    vehicle these arguments describe (:func:`maglev_drake.vehicle_model.describe`).

    Parameters
    ----------
    cfg : Config
    model : {"table", "mean", "coupled"}
    v, mmf_kat : float
        Speed, m/s (a ``profile`` run starts at its v(0)); SCM magnetomotive force, kA-turns.
    z0_mm : float or None
        Initial body height (paper z, down), mm; None (a profile run only): at rest on the
        wheels (:func:`maglev_drake.dynamics.landing_wheels.rest_pose`, its pitch too).
    duration, dof, accuracy : optional
        Simulated time, s (``cfg.numerics.duration``); 3 or 6; Drake integrator accuracy
        (default: the model's measured entry in :data:`INTEGRATOR`).
    progress : bool
        A tqdm bar of simulated time on stderr.
    tables : xarray.Dataset, optional
        Force tables replacing ``table_for(cfg, v, mmf_kat)`` (table and mean models).
    pitch0_mrad : float
        Initial pitch, mrad (nose up); the paper's runs start at 0.
    quench, coil_offsets : optional
        SCM quench (:class:`maglev_drake.studies.scenarios.Quench`, coupled); vertical
        ground-coil offsets (n_coils,), m, paper z down (:mod:`maglev_drake.studies.scenarios`).
    damping : float
        Skyhook c (N s/m per SCM position and side), coupled model; the record then has
        ``damper_power`` (W, absorbed). 0: none.
    profile : maglev_drake.speed_profile.SpeedProfile, optional
        Prescribed speed v(t), coupled, dof=3 (:mod:`maglev_drake.studies.whole_run`).
    lateral0, lateral_offsets : optional
        Coupled, dof=6: initial (y0 m, roll0 rad, yaw0 rad); lateral coil offsets (2, n_coils)
        towards the SCMs, m, left and right wall.
    engine : {"drake", "compiled"}
        ``compiled``: the same equations and steps on a moving coil window (engine_run).

    Returns
    -------
    SimResult
        ``status``, ``message``, ``dataset`` (the xarray record, paper z down, SI units),
        ``wall_time`` (s), integrator ``stats``.

    Examples
    --------
    >>> from maglev_drake.config import load_config
    >>> run = simulate(load_config(), "table", v=14.0, mmf_kat=310.0, z0_mm=40.0, duration=0.5)
    >>> run.status, run.dataset.time.size, 0.030 < float(run.dataset.z.mean()) < 0.045
    ('ok', 1001, True)
    """
    vehicle = describe(cfg, model, dof, v=v, profile=profile, quench=quench,
                       offsets=coil_offsets, lateral_offsets=lateral_offsets,
                       damping=check_damping("damping", damping), engine=engine,
                       names=_parameter_names(model, dof, damping))
    return run_vehicle(vehicle, mmf_kat, z0_mm, duration,
                       RunOptions(accuracy, progress, tables, pitch0_mrad, lateral0))


@dataclass(frozen=True)
class RunOptions:
    """How to run a vehicle (not what it is): ``accuracy`` (None: the model's
    :data:`INTEGRATOR` entry), ``progress`` (a tqdm bar), ``tables`` (force tables replacing
    ``table_for``), ``pitch0_mrad`` (initial pitch, nose up) and ``lateral0`` (y0 m, roll0 rad,
    yaw0 rad; the two-wall model)."""

    accuracy: float | None = None
    progress: bool = False
    tables: xr.Dataset | None = None
    pitch0_mrad: float = 0.0
    lateral0: tuple = (0.0, 0.0, 0.0)


@dataclass(frozen=True)
class _Case:
    """A run's checked start and length: z0 (mm), pitch0 (mrad), the speed v_run its checks and
    step use (a profile's top speed), duration (s) and the model's z range (m)."""

    z0_mm: float
    pitch0_mrad: float
    v_run: float
    duration: float
    z_range: tuple


def run_vehicle(vehicle: VehicleModel, mmf_kat: float, z0_mm: float | None,
                duration: float | None = None, options: RunOptions = RunOptions()) -> SimResult:
    """Run ``vehicle`` at SCM MMF ``mmf_kat`` (kAt) from rest at ``z0_mm`` (mm, paper z down;
    None, a profile run only: at rest on the wheels) for ``duration`` s (default
    ``cfg.numerics.duration``): refused first if the route cannot serve it, every value
    checked, then build -> run -> record -> judge (:mod:`maglev_drake.studies.run_loop`)."""
    vehicle.require("simulate")
    case = _check_case(vehicle, mmf_kat, z0_mm, duration, options)
    cfg, t_start = vehicle.cfg, _time.perf_counter()
    pairs = None
    if vehicle.engine == "compiled":   # the same equations and steps outside Drake
        from maglev_drake.studies import engine_run

        m, ran = _run_compiled(vehicle, mmf_kat, case, options)
        pidx, pairs = engine_run.columns(vehicle)
    else:
        m = run_loop.build(vehicle, mmf_kat, case.duration, options.tables, options.lateral0)
        pidx = run_loop.plant_index(m)
        ran = _run(m, vehicle, case, pidx, options)
    ds = run_loop.resample(m, ran, pidx, cfg, vehicle.dof, case.duration, case.z_range,
                           "coupling z limit" if vehicle.force == "coupled"
                           else "force-table z limit", pairs)
    _stamp(ds, vehicle, mmf_kat, case, ran)
    report = run_loop.judge(ds, cfg)
    status, message = ran.status, ran.message
    if "numerical" in report and status in ("ok", "out_of_range", "touchdown"):
        status = "numerical"
        message = f"{report['numerical']['reason']}: {report['numerical']['suggestion']}"
        ds.attrs.update(status=status, message=message)
    return SimResult(ds, status, message, _time.perf_counter() - t_start, ran.stats, report)


def _check_case(vehicle: VehicleModel, mmf_kat, z0_mm, duration, options) -> _Case:
    """The run's values checked (:func:`check_run`, :func:`check_on_line`) before any work."""
    cfg, profile, force = vehicle.cfg, vehicle.profile, vehicle.force
    z_range = model_z_range(cfg, force, options.tables if force in ("table", "mean") else None)
    pitch0_mrad, v_run = options.pitch0_mrad, vehicle.v
    if profile is not None:
        z0_mm, pitch0_mrad = _profile_start(cfg, z0_mm, pitch0_mrad)
        v_run = max(profile.v_max, 1e-3)          # the check's speed rule and the step cap
    duration = check_run(cfg, force, v_run, mmf_kat, z0_mm, duration, vehicle.dof,
                         options.accuracy, z_range, damping=vehicle.damping,
                         engine=vehicle.engine)
    if force == "coupled":
        key, value = vehicle.given("drive") if profile is not None else ("duration", duration)
        check_on_line(cfg, vehicle.v, duration, profile, key, value)
    return _Case(z0_mm, pitch0_mrad, v_run, duration, z_range)


def _run(m, vehicle: VehicleModel, case: _Case, pidx, options: RunOptions) -> run_loop.Run:
    """Step 2 of a single case: its start, integrator, height limit and progress bar."""
    cfg, dof, profile = vehicle.cfg, vehicle.dof, vehicle.profile
    v0 = vehicle.v if profile is None else profile.v[0]
    integrator = integrator_for(cfg, vehicle.force, case.v_run)
    if options.accuracy is not None:
        integrator = (integrator[0], integrator[1], options.accuracy, True)
    bar = None
    if options.progress:
        from tqdm.auto import tqdm
        bar = tqdm(total=case.duration, file=sys.stderr, delay=2.0, desc=f"{vehicle.force} "
                   f"v={v0:g} m/s z0={case.z0_mm:g} mm", bar_format=PROGRESS_FORMAT)
    ran = run_loop.run(m, integrator, case.duration,
                       run_loop.start_at(m, dof, case.z0_mm, case.pitch0_mrad, v0),
                       run_loop.height_limit(m, cfg, dof, pidx, case.z_range), bar)
    if vehicle.force == "coupled":   # the line cut by build held every coil the run reached
        from maglev_drake.em.coupled_model import REACH_SLACK

        x_end = float(ran.x_log[-1, pidx[0 if dof == 3 else 3]])   # x: q[0] (3-DOF), q[3]
        assert x_end <= run_loop.run_distance(vehicle.v, case.duration, profile) + REACH_SLACK
    return ran


def _run_compiled(vehicle: VehicleModel, mmf_kat, case: _Case, options: RunOptions):
    """Step 2 of a single case on the compiled engine (:mod:`maglev_drake.studies.engine_run`):
    the Drake route's start and fixed step; its (model, run) for the record step."""
    from maglev_drake.studies import engine_run

    profile = vehicle.profile
    v0 = vehicle.v if profile is None else profile.v[0]
    integrator = integrator_for(vehicle.cfg, vehicle.force, case.v_run)
    if options.accuracy is not None:
        raise ConfigError("accuracy", options.accuracy, "the compiled engine takes the fixed "
                          "step of the coupled model (no error control)")
    start = (vehicle, mmf_kat, 1e-3 * case.z0_mm, 1e-3 * case.pitch0_mrad, v0, case.duration,
             integrator)
    if vehicle.dof == 6:   # both walls (studies/engine_two_side.py, its suspended sibling)
        if vehicle.suspended:
            from maglev_drake.studies import engine_two_side_suspended as route
        else:
            from maglev_drake.studies import engine_two_side as route

        return route.run(*start, options.lateral0)
    return engine_run.run(*start)


def _stamp(ds, vehicle: VehicleModel, mmf_kat, case: _Case, ran) -> None:
    """The single run's record attributes (:func:`run_loop.stamp`, the dampers, the profile)."""
    profile = vehicle.profile
    integrator = (ran.stats["integrator"], None, ran.stats["accuracy"])
    run_loop.stamp(ds, vehicle.cfg, vehicle.force, vehicle.dof,
                   vehicle.v if profile is None else profile.v_max, mmf_kat, case.z0_mm,
                   ran.status, ran.message, case.duration, integrator)
    ds.attrs.update(damping_ns_per_m=float(vehicle.damping), engine=vehicle.engine)
    if profile is not None:
        ds.attrs.update(profile_t_s=np.asarray(profile.t), profile_v_mps=np.asarray(profile.v))


def _parameter_names(model, dof, damping) -> dict:
    """Feature -> (parameter of :func:`simulate`, value) for a refusal of a Python call."""
    values = {"force": model, "dof": dof, "damping": damping}
    return {f: (p, values.get(f, "given")) for f, p in PARAMETERS.items()}


def check_on_line(cfg, v, duration, profile=None, key="duration", value=None) -> None:
    """A coupled run's front SCM stays over the line (``ground.track_length``): the model holds
    every coil the run passes and no more; :class:`ConfigError` naming ``key`` otherwise. An
    endless line (``ground.endless``) never ends."""
    from maglev_drake.em.coupled_model import line_end_distance

    if cfg.ground.endless:
        return
    s = run_loop.run_distance(v, duration, profile)
    lim = line_end_distance(cfg, run_loop.line_start(cfg, profile))
    if s > lim:
        raise ConfigError(key, duration if value is None else value,
                          f"the run covers {s:.1f} m: its front SCM would leave the "
                          f"{cfg.ground.track_length:g} m line (ground.track_length) after "
                          f"{lim:.1f} m")


def _profile_start(cfg, z0_mm, pitch0_mrad):
    """(z0_mm, pitch0_mrad) of a profile run: at rest on the wheels unless z0 is given."""
    if z0_mm is not None:
        return z0_mm, pitch0_mrad
    from maglev_drake.dynamics.landing_wheels import rest_pose

    z, th = rest_pose(cfg)
    return 1e3 * z, 1e3 * th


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
