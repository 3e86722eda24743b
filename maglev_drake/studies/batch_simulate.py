"""Many runs in one Drake diagram: the sweep's batches of table-model and coupled-model cases.

Table model: N independent 3-DOF vehicles, each at its own speed, MMF and z(0), in one
:class:`maglev_drake.dynamics.systems.batch_table_vehicle_system.BatchTableVehicleSystem`, which
evaluates all N x 2 x n SCM forces and the N bodies' accelerations per derivative in one compiled
call; vehicle k reads the force tables of its speed and runs at its own MMF through the exact
scaling F ∝ MMF^2. The vehicles do not interact.

Integration: the table model's settings of :data:`maglev_drake.studies.run_settings.INTEGRATOR` (RK5,
steps capped at 8 ms, accuracy 1e-4). Drake's error control takes the infinity norm of the
weighted error over all states, i.e. the worst vehicle's, so every vehicle gets at least the
accuracy of its single run; at the reference settings the single runs take every step at the
cap, and so does the batch (same steps, same trajectories to round-off: ``tests/test_batch.py``).

Record: a monitor logs every step (time, the state, its derivative). z and the pitch are
resampled at ``cfg.numerics.sample_rate`` by the quintic Hermite interpolant of
:mod:`maglev_drake.studies.run_loop` (z, z_dot, z_ddot at both step ends), for all vehicles in one
vectorised evaluation. The accelerations z_ddot, pitch_ddot (for the modal peaks of
:func:`maglev_drake.studies.spectra.run_summary`) are that interpolant's second derivative: the
exact accelerations at the step ends, C2 in between (no per-sample evaluation).

Failures: when any vehicle leaves the table's z range or reaches touchdown (the monitor's check
of :func:`maglev_drake.studies.simulate.simulate`), or Drake's integrator throws, the batch stops and
every one of its cases is run again in a batch of its own; a case that fails alone is run
through :func:`maglev_drake.studies.simulate.run_case` (with the same tables), so a failing
vehicle gets exactly the status and message of a single run and the others the results they
have in any batch. On the paper's grid this never happens.

Coupled model: :func:`simulate_batch_coupled` (N vehicles on their own coil lines, one plant).
"""

from __future__ import annotations

import time as _time

import numpy as np
import xarray as xr
from pydrake.systems.framework import DiagramBuilder

from maglev_drake.config import Config
from maglev_drake.vehicle_model import describe
from maglev_drake.dynamics.frames import pitch_paper, z_paper
from maglev_drake.dynamics.vehicle import add_planar_vehicles, paper_state, planar_state_index
from maglev_drake.studies import run_loop
from maglev_drake.studies.run_settings import INTEGRATOR, integrator_for
from maglev_drake.studies.simulate import (SimResult, check_on_line, check_run, model_z_range,
                                           run_case, run_summary, simulate)


def _batch_tables(cfg, v, tables):
    """Per distinct speed its force-table Dataset (attribute ``mmf``): from ``tables`` (a mapping
    speed -> Dataset) or :func:`maglev_drake.em.force_tables.table_for` at the configuration's
    first MMF (whatever the batch holds, so a case's forces do not depend on its batch)."""
    from maglev_drake.em.force_tables import table_for

    ref = float(cfg.numerics.mmfs_kat[0])
    return {vk: table_for(cfg, vk, ref) if tables is None else tables[vk]
            for vk in dict.fromkeys(v)}


_KERNELS: dict = {}  # (cfg, (speed, id(Dataset)) ...) -> (the Datasets, TableKernel)


def _kernel(cfg, ds):
    """The compiled tables of the Datasets ``ds`` (speed -> Dataset), built once per set of
    Dataset objects (kept referenced with the entry, so an id is not reused while it lives; the
    Datasets must not be modified): a sweep's worker reuses its tables' splines across batches."""
    from maglev_drake.dynamics.table_kernel import TableKernel
    from maglev_drake.dynamics.table_levitation import ForceTable

    key = (cfg, tuple((s, id(d)) for s, d in ds.items()))
    if key not in _KERNELS:
        if len(_KERNELS) >= 8:
            _KERNELS.pop(next(iter(_KERNELS)))
        tables = [ForceTable.from_dataset(d) for d in ds.values()]
        _KERNELS[key] = (tuple(ds.values()), TableKernel(cfg.vehicle, tables))
    return _KERNELS[key][1]


def build_batch_table_diagram(cfg: Config, v, mmf_kats, tables=None):
    """N 3-DOF vehicles (vehicle k at speed ``v[k]``, MMF ``mmf_kats[k]`` kAt; ``v`` may be one
    speed for all) in a :class:`BatchTableVehicleSystem`; return ``(diagram, system)``.

    ``tables`` (a mapping speed -> Dataset like :func:`maglev_drake.em.force_tables.table_for`'s,
    with attribute ``mmf``) replaces ``table_for``. The diagram exports ``vehicle_states``.
    """
    from maglev_drake.dynamics.systems.batch_table_vehicle_system import BatchTableVehicleSystem

    mmf_kats = np.atleast_1d(np.asarray(mmf_kats, float))
    v = np.broadcast_to(np.asarray(v, float), mmf_kats.shape)
    ds = _batch_tables(cfg, v.tolist(), tables)
    speeds = list(ds)
    kernel = _kernel(cfg, ds)
    ref_mmf = np.array([float(ds[vk].attrs["mmf"]) for vk in v.tolist()])
    builder = DiagramBuilder()
    system = builder.AddSystem(BatchTableVehicleSystem(
        kernel, [speeds.index(vk) for vk in v.tolist()], (mmf_kats / ref_mmf) ** 2))
    system.set_name("batch_table_vehicles")
    builder.ExportOutput(system.GetOutputPort("vehicle_states"), "vehicle_states")
    diagram = builder.Build()
    diagram.set_name(f"batch_table_{len(mmf_kats)}x3dof")
    return diagram, system


def simulate_batch(cfg: Config, v, mmf_kats, z0_mm, duration: float | None = None,
                   tables=None) -> list[dict]:
    """Run N table-model cases in one diagram; see the module docstring.

    Parameters
    ----------
    cfg : Config
    v : float or array_like (N,)
        Speed of each vehicle (or of all), m/s.
    mmf_kats, z0_mm : array_like (N,)
        Each vehicle's MMF (kAt) and initial height (mm, paper z down); it starts from rest in
        heave and pitch like :func:`maglev_drake.studies.simulate.simulate`.
    duration : float, optional
        Simulated time, s (default ``cfg.numerics.duration``).
    tables : mapping, optional
        Speed -> force tables at that speed for the MMF in their attribute ``mmf``.

    Returns
    -------
    list of dict
        Per vehicle, what :func:`maglev_drake.studies.simulate.run_summary` gives for its single run
        (status, message, the four metrics, modal and harmonic peaks, beat, ...), with
        ``wall_time`` the vehicle's share (1/N) of the whole call, the batch's integrator
        statistics and ``batch_size`` N.
    """
    describe(cfg, "table", 3).require("sweep")
    v, mmf_kats, z0_mm = _table_cases(v, mmf_kats, z0_mm)
    t_start = _time.perf_counter()
    ds = _batch_tables(cfg, v.tolist(), tables)
    first = next(iter(ds.values()))
    z_range = (float(first.z[0]), float(first.z[-1]))
    for vk, mmf, z0 in zip(v, mmf_kats, z0_mm):
        duration_s = check_run(cfg, "table", vk, mmf, z0, duration, 3, None, z_range)
    n = len(z0_mm)
    diagram, system = build_batch_table_diagram(cfg, v, mmf_kats, tables=ds)

    def initialize(context):
        system.set_states(system.GetMyMutableContextFromRoot(context),
                          [paper_state(3, 1e-3 * z0, x_dot=vk) for vk, z0 in zip(v, z0_mm)])

    ran = run_loop.run(run_loop.Model(diagram, None), INTEGRATOR["table"], duration_s,
                       initialize, _table_limit(cfg, n, z_range))
    if (ran.status != "ok" or ran.stopped) and n > 1:  # each case again in a batch of its own
        return [simulate_batch(cfg, vk, [mmf], [z0], duration_s, ds)[0]
                for vk, mmf, z0 in zip(v, mmf_kats, z0_mm)]
    if ran.status != "ok" or ran.stopped:
        return _single(cfg, v[0], mmf_kats[0], z0_mm[0], duration_s, tables, ds)
    stats = _batch_stats(ran.stats, n)
    records = _table_records(cfg, ran, v, mmf_kats, z0_mm, duration_s)
    share = (_time.perf_counter() - t_start) / n
    return [run_summary(SimResult(rec, "ok", "", share, dict(stats))) for rec in records]


def _table_cases(v, mmf_kats, z0_mm):
    """(v, mmf_kats, z0_mm) of a table batch as 1-D arrays of one length (v broadcast)."""
    mmf_kats = np.atleast_1d(np.asarray(mmf_kats, float))
    z0_mm = np.atleast_1d(np.asarray(z0_mm, float))
    if mmf_kats.shape != z0_mm.shape or mmf_kats.ndim != 1:
        raise ValueError(f"mmf_kats and z0_mm must be 1-D of equal length, got "
                         f"{mmf_kats.shape} and {z0_mm.shape}")
    try:
        v = np.broadcast_to(np.asarray(v, float), mmf_kats.shape).copy()
    except ValueError:
        raise ValueError(f"v must be one speed or one per case, got shape {np.shape(v)}") from None
    return v, mmf_kats, z0_mm


def _table_limit(cfg, n: int, z_range):
    """The table batch's stop: any vehicle's SCM outside the table's z range or at touchdown
    (the single run's limit, all vehicles at once)."""
    touchdown = cfg.vehicle.touchdown_z
    scm_x = np.asarray(cfg.vehicle.scm_x, float)

    def limit(ctx, x, k):
        s = x.reshape(n, 6)  # SCM heights, paper z (left = right; heights() costs ~50 us here)
        h = z_paper(s[:, 1:2]) - scm_x * np.sin(pitch_paper(s[:, 2:3]))
        return h.min() < z_range[0] or h.max() > z_range[1] or h.max() >= touchdown

    return limit


def _table_records(cfg, ran, v, mmf_kats, z0_mm, duration_s) -> list:
    """Step 3 of a table batch: per vehicle z, pitch and their accelerations at the samples,
    from one quintic Hermite of (z_d, theta_d) of all vehicles (q, q_dot = v, q_ddot = v_dot)."""
    n = len(z0_mm)
    col = np.arange(6 * n).reshape(n, 6)
    pos, vel = col[:, 1:3].ravel(), col[:, 4:6].ravel()
    knots = (ran.t_log, ran.x_log[:, pos], ran.xd_log[:, pos], ran.xd_log[:, vel])
    fs = cfg.numerics.sample_rate
    t = np.arange(int(round(duration_s * fs)) + 1) / fs
    q = run_loop.quintic_hermite(*knots, t).reshape(len(t), n, 2)
    qdd = run_loop.quintic_hermite(*knots, t, order=2).reshape(len(t), n, 2)
    out = []
    for k in range(n):
        rec = xr.Dataset(
            {"z": ("time", z_paper(q[:, k, 0]), {"units": "m", "long_name": "body height, down +"}),
             "pitch": ("time", pitch_paper(q[:, k, 1]),
                       {"units": "rad", "long_name": "pitch, nose up +"}),
             "z_ddot": ("time", z_paper(qdd[:, k, 0]), {"units": "m/s^2"}),
             "pitch_ddot": ("time", pitch_paper(qdd[:, k, 1]), {"units": "rad/s^2"})},
            coords={"time": ("time", t, {"units": "s"})})
        out.append(run_loop.stamp(rec, cfg, "table", 3, v[k], mmf_kats[k], z0_mm[k], "ok", "",
                                  duration_s, INTEGRATOR["table"]))
    return out


def _batch_stats(stats: dict, n: int) -> dict:
    """The integrator statistics of a batch run (``integration_s``: a vehicle's 1/n share)."""
    return {**stats, "integration_s": stats["integration_s"] / n, "batch_size": n}


def _single(cfg, v, mmf, z0, duration, tables, ds):
    """A failing case as a single run (:func:`run_case`, with ``tables`` scaled to its MMF), for
    the single run's status and message."""
    if tables is None:
        return [run_case(cfg, "table", v, mmf, z0, duration)]
    tab = ds[float(v)]
    own = tab.assign(fz=tab.fz * (mmf / float(tab.attrs["mmf"])) ** 2)
    return [run_summary(simulate(cfg, "table", v, mmf, z0, duration, tables=own))]


# ----------------------------------------------------------------------------- coupled model


def build_batch_coupled_diagram(cfg: Config, mmf_kats, n_coils: int | None = None):
    """N 3-DOF vehicles (one per entry of ``mmf_kats``, kAt) +
    :class:`maglev_drake.dynamics.systems.batch_coil_current_system.BatchCoilCurrentSystem`,
    each on the first ``n_coils`` coils of its line (default all); return
    ``(diagram, plant, coils, state_index)``; the landing wheels of every vehicle
    (:class:`BatchLandingWheelSystem`) join the coils' force. The diagram exports
    ``vehicle_states``."""
    from pydrake.systems.primitives import Adder

    from maglev_drake.dynamics.systems.batch_coil_current_system import BatchCoilCurrentSystem
    from maglev_drake.dynamics.systems.batch_landing_wheel_system import BatchLandingWheelSystem

    mmf_kats = np.atleast_1d(np.asarray(mmf_kats, float))
    builder = DiagramBuilder()
    plant, vehicles = add_planar_vehicles(builder, cfg, len(mmf_kats))
    index = planar_state_index(plant, vehicles)
    coils = builder.AddSystem(BatchCoilCurrentSystem(cfg, mmf_kats, index, n_coils=n_coils))
    coils.set_name("batch_coil_currents")
    builder.Connect(plant.get_state_output_port(), coils.GetInputPort("plant_state"))
    wheels = builder.AddSystem(BatchLandingWheelSystem(cfg, index))
    wheels.set_name("batch_landing_wheels")
    builder.Connect(plant.get_state_output_port(), wheels.GetInputPort("plant_state"))
    adder = builder.AddSystem(Adder(2, 3 * len(mmf_kats)))
    builder.Connect(coils.GetOutputPort("generalized_force"), adder.get_input_port(0))
    builder.Connect(wheels.GetOutputPort("generalized_force"), adder.get_input_port(1))
    builder.Connect(adder.get_output_port(), plant.get_applied_generalized_force_input_port())
    builder.ExportOutput(plant.get_state_output_port(), "vehicle_states")
    diagram = builder.Build()
    diagram.set_name(f"batch_coupled_{len(mmf_kats)}x3dof")
    return diagram, plant, coils, index


def simulate_batch_coupled(cfg: Config, v, mmf_kats, z0_mm, duration: float | None = None,
                           keep_records: bool = False):
    """Run N coupled-model cases (each its own speed, MMF and z(0)) in one diagram.

    Every vehicle starts like :func:`maglev_drake.studies.simulate.simulate`'s coupled run (at
    rest in heave and pitch, periodic steady coil currents), on the same fixed RK5 steps, so its
    trajectory equals the single run's to round-off; its record is made by the same recorder
    (forces at every sample from the step log, exact accelerations). A vehicle reaching a
    height limit gets the single run's status, message and record up to the crossing (located
    on the same step's interpolant), and is then set inactive in the batch; the others go on.
    When the integrator throws, the batch's cases run one by one.

    Returns
    -------
    list of dict
        Per case, :func:`maglev_drake.studies.simulate.run_summary` of its run (``wall_time`` its
        1/N share, the batch's integrator statistics with the case's own ``steps`` and
        ``derivative_evaluations`` (those of its single run), and ``batch_size``); with
        ``keep_records``
        a list of (summary, record Dataset).
    """
    describe(cfg, "coupled", 3).require("sweep")
    if cfg.suspension.enabled:
        raise ValueError("the coupled batch holds rigid vehicles: run the suspended one "
                         "case by case (simulate)")
    n = len(np.atleast_1d(z0_mm))
    v, mmf_kats, z0_mm = (np.broadcast_to(np.asarray(a, float), (n,)).copy()
                          for a in (v, mmf_kats, z0_mm))
    z_range = model_z_range(cfg, "coupled")
    for vk, mmf, z0 in zip(v, mmf_kats, z0_mm):
        duration_s = check_run(cfg, "coupled", vk, mmf, z0, duration, 3, None, z_range)
        check_on_line(cfg, vk, duration_s)
    t_start = _time.perf_counter()
    m, coils, index, col = _build_coupled(cfg, v, mmf_kats, duration_s)
    integrator = integrator_for(cfg, "coupled", v)  # one step for the batch: its fastest case's
    last = np.full(n, -1)            # index of each stopped vehicle's last logged step
    ran = run_loop.run(m, integrator, duration_s, _coupled_start(m, coils, index, v, z0_mm),
                       _coupled_limit(cfg, coils, col, z_range, last))
    if ran.status != "ok":
        return [_single_coupled(cfg, vk, mk, z0, duration_s, keep_records)
                for vk, mk, z0 in zip(v, mmf_kats, z0_mm)]
    from maglev_drake.em.coupled_model import REACH_SLACK

    # the cut line held every coil a vehicle reached
    assert float(np.max(ran.x_log[-1][col[:, 0]])) <= float(v.max()) * duration_s + REACH_SLACK
    stats = _batch_stats(ran.stats, n)
    case = (cfg, m, coils, ran, duration_s, z_range, integrator)
    records = [_coupled_record(case, k, col[k], last[k], v[k], mmf_kats[k], z0_mm[k])
               for k in range(n)]
    share = (_time.perf_counter() - t_start) / n
    out = [run_summary(SimResult(rec, rec.attrs["status"], rec.attrs["message"], share,
                                 _case_stats(stats, last[k]), run_loop.judge(rec, cfg)))
           for k, rec in enumerate(records)]
    return list(zip(out, records)) if keep_records else out


def _build_coupled(cfg, v, mmf_kats, duration_s):
    """Step 1 of a coupled batch: (Model, the batch coil system, each vehicle's plant-state
    index (N, 6) in the plant and its columns in the diagram state), on the coils the fastest vehicle can reach (the
    others' runs are the same on a longer line)."""
    from maglev_drake.em.coupled_model import coils_reached

    diagram, plant, coils, index = build_batch_coupled_diagram(
        cfg, mmf_kats, coils_reached(cfg, float(v.max()), duration_s))
    m = run_loop.Model(diagram, plant, wheels=True)
    return m, coils, index, run_loop.plant_index(m)[index]


def _coupled_start(m, coils, index, v, z0_mm):
    """``initialize(root context)``: every vehicle at rest in heave and pitch at its z(0),
    moving at its speed, its coils at their periodic steady currents."""
    plant = m.plant

    def initialize(context):
        x0 = np.zeros(plant.num_multibody_states())
        for k in range(len(v)):
            x0[index[k]] = paper_state(3, 1e-3 * z0_mm[k], x_dot=v[k])
        plant.SetPositionsAndVelocities(plant.GetMyMutableContextFromRoot(context), x0)
        coils.set_steady_currents(coils.GetMyMutableContextFromRoot(context), 1e-3 * z0_mm, v)

    return initialize


def _coupled_limit(cfg, coils, col, z_range, last):
    """The coupled batch's stop: a vehicle whose SCM leaves the stroke is set inactive (its
    last logged step kept in ``last``); the batch stops when none is active (wheels: no
    touchdown stop)."""
    def limit(ctx, x, k):
        h = run_loop.heights(x[col], cfg, 3)                          # (N, 8)
        out = (h.min(axis=1) < z_range[0]) | (h.max(axis=1) > z_range[1])
        new = out & coils.active
        if new.any():
            last[new] = k
            coils.active = coils.active & ~new
            return not coils.active.any()
        return False

    return limit


def _coupled_record(case, k, col_k, last, v, mmf, z0):
    """Steps 3 of vehicle k of a coupled batch: its own step log (up to its stop), resampled
    and recorded by the single run's recorder, with the single run's attributes."""
    from maglev_drake.studies.whole_run import with_wheels_and_profile

    cfg, m, coils, ran, duration_s, z_range, integrator = case
    q = len(ran.t_log) if last < 0 else last + 1
    own = run_loop.Run(ran.t_log[:q], ran.x_log[:q], ran.xd_log[:q], "ok", "", last >= 0,
                       ran.stats)
    coil0 = run_loop.state_start(m.diagram, coils) + k * coils.n_coils
    m_k = run_loop.Model(m.diagram, m.plant, wheels=True, record=with_wheels_and_profile(
        run_loop.coupled_recorder(coils.models[k], coils.table, coils.kernel_args, coil0, 3),
        cfg, 3))
    rec = run_loop.resample(m_k, own, col_k, cfg, 3, duration_s, z_range, "coupling z limit",
                            pairs=((0, 3), (1, 4), (2, 5)))
    return run_loop.stamp(rec, cfg, "coupled", 3, v, mmf, z0, own.status, own.message,
                          duration_s, integrator)


def _case_stats(stats: dict, last: int) -> dict:
    """A coupled batch case's own integrator statistics: a vehicle that stopped at logged
    step ``last`` (the log's entry 0 is t = 0) took ``last`` of the batch's fixed steps, as its
    single run does; ``derivative_evaluations`` in proportion (fixed steps: a constant number
    per step). ``last`` < 0: the vehicle ran the whole batch."""
    own = dict(stats)
    if last >= 0 and stats["steps"]:
        own["steps"] = int(last)
        own["derivative_evaluations"] = int(round(stats["derivative_evaluations"] * last
                                                  / stats["steps"]))
    return own


def _single_coupled(cfg, v, mmf, z0, duration, keep_records):
    res = simulate(cfg, "coupled", float(v), float(mmf), float(z0), duration)
    summary = run_summary(res)
    return (summary, res.dataset) if keep_records else summary
