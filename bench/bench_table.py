"""Benchmark of the force-table model: wall time, derivative evaluations and accuracy.

10 s simulated at v = 14 m/s, 310 kAt from z(0) = 40 mm, pitch 0, through
:func:`maglev_drake.studies.simulate.simulate` (Drake's Simulator, every step logged by the monitor,
resampled to 2000 Hz) for a few integrator settings. z and pitch at t = 10 s are compared with a
tight-tolerance reference run of the same model (RK5, 1 ms cap, accuracy 1e-10). Targets:
integration <= 1.5 s wall, errors <= 10 um and <= 10 urad. Wall times depend on the machine's
load; the CPU time of the process is printed too.

Second part, logging: the per-step monitor + Hermite resampling of ``simulate`` against Drake's
dense output (HermitianDenseOutput evaluated at the 20001 sample times) and against
LogVectorOutput with a 1/2000 s publish period (which forces step boundaries).

    .venv/bin/python bench/bench_table.py [--z0 40]
"""

from __future__ import annotations

import argparse
import time

import numpy as np
from pydrake.systems.analysis import ApplySimulatorConfig, Simulator, SimulatorConfig
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import LogVectorOutput

import maglev_drake.studies.simulate as sim_mod
from maglev_drake.config import load_config
from maglev_drake.em.force_tables import table_for
from maglev_drake.dynamics.systems.table_force_system import TableForceSystem
from maglev_drake.dynamics.table_levitation import ForceTable
from maglev_drake.dynamics.vehicle import add_vehicle, set_initial_state

V, MMF, T = 14.0, 310.0, 10.0
RUNS = [("runge_kutta5", 0.008, 1e-4), ("runge_kutta5", 0.004, 1e-4),
        ("runge_kutta5", 0.010, 1e-4), ("runge_kutta5", 0.1, 1e-4), ("runge_kutta5", 0.1, 1e-6),
        ("runge_kutta3", 0.1, 1e-4), ("runge_kutta3", 0.1, 2e-4)]
REFERENCE = ("runge_kutta5", 0.001, 1e-10)


def run(cfg, z0_mm, scheme, max_step, accuracy):
    """simulate() with the table model's integrator set to (scheme, max_step, accuracy)."""
    saved = sim_mod.INTEGRATOR["table"]
    sim_mod.INTEGRATOR["table"] = (scheme, max_step, accuracy, True)
    try:
        c0 = time.process_time()
        r = sim_mod.simulate(cfg, "table", V, MMF, z0_mm, duration=T)
        cpu = time.process_time() - c0
    finally:
        sim_mod.INTEGRATOR["table"] = saved
    return r, cpu


def _table_simulator(cfg, z0_mm, log_period=None):
    """Simulator of the table diagram with the default integrator; optionally a state logger."""
    scheme, max_step, acc, _ = sim_mod.INTEGRATOR["table"]
    b = DiagramBuilder()
    plant, _ = add_vehicle(b, cfg, 3)
    force = b.AddSystem(TableForceSystem(cfg.vehicle,
                                         ForceTable.from_dataset(table_for(cfg, V, MMF))))
    b.Connect(plant.get_state_output_port(), force.GetInputPort("vehicle_state"))
    b.Connect(force.GetOutputPort("generalized_force"),
              plant.get_applied_generalized_force_input_port())
    if log_period is not None:
        LogVectorOutput(plant.get_state_output_port(), b, log_period)
    s = Simulator(b.Build())
    set_initial_state(plant, plant.GetMyMutableContextFromRoot(s.get_mutable_context()), 3,
                      1e-3 * z0_mm, 0.0, V)
    ApplySimulatorConfig(SimulatorConfig(integration_scheme=scheme, max_step_size=max_step,
                                         accuracy=acc), s)
    s.Initialize()
    return s


def logging_comparison(cfg, z0_mm):
    """Wall time, evaluations and steps of the two alternatives to the per-step monitor."""
    fs = cfg.numerics.sample_rate
    t_out = np.arange(int(round(T * fs)) + 1) / fs
    out = {}
    s = _table_simulator(cfg, z0_mm)
    t0 = time.perf_counter()
    integ = s.get_mutable_integrator()
    integ.StartDenseIntegration()
    s.AdvanceTo(T)
    traj = integ.StopDenseIntegration()
    states = np.array([traj.value(t)[:, 0] for t in t_out])
    assert states.shape == (len(t_out), 6)
    out["dense"] = (time.perf_counter() - t0, integ.get_num_derivative_evaluations(),
                    integ.get_num_steps_taken())
    s = _table_simulator(cfg, z0_mm, log_period=1 / fs)
    t0 = time.perf_counter()
    s.AdvanceTo(T)
    integ = s.get_integrator()
    out["log_vector"] = (time.perf_counter() - t0, integ.get_num_derivative_evaluations(),
                         integ.get_num_steps_taken())
    return out


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--z0", type=float, default=40.0, help="initial height, mm")
    a = ap.parse_args()
    cfg = load_config(None)
    ref, ref_cpu = run(cfg, a.z0, *REFERENCE)
    zr, pr = float(ref.dataset.z[-1]), float(ref.dataset.pitch[-1])
    ref_wall = ref.stats["integration_s"]
    print(f"reference {REFERENCE}: {ref.stats['derivative_evaluations']} evaluations, "
          f"{ref_wall:.2f} s integration; z(10 s) = {zr * 1e3:.6f} mm, "
          f"pitch(10 s) = {pr * 1e3:.6f} mrad")
    print(f"{'scheme':>13} {'max_step':>8} {'acc':>6} {'integr s':>8} {'total s':>7} "
          f"{'cpu s':>6} {'evals':>6} {'steps':>5} {'dz um':>8} {'dp urad':>8} {'ref/run':>7}")
    for scheme, max_step, acc in RUNS:
        r, cpu = run(cfg, a.z0, scheme, max_step, acc)
        dz = 1e6 * abs(float(r.dataset.z[-1]) - zr)
        dp = 1e6 * abs(float(r.dataset.pitch[-1]) - pr)
        mark = " <- default" if (scheme, max_step, acc, True) == sim_mod.INTEGRATOR["table"] else ""
        print(f"{scheme:>13} {max_step:8.3f} {acc:6.0e} {r.stats['integration_s']:8.2f} "
              f"{r.wall_time:7.2f} {cpu:6.2f} {r.stats['derivative_evaluations']:6d} "
              f"{r.stats['steps']:5d} {dz:8.3f} {dp:8.3f} "
              f"{ref_wall / r.stats['integration_s']:7.1f}{mark}", flush=True)
    d, cpu = run(cfg, a.z0, *sim_mod.INTEGRATOR["table"][:3])
    print(f"\nlogging, default integrator: monitor every step + Hermite resampling "
          f"{d.stats['integration_s']:.2f} s integration, {d.wall_time:.2f} s whole simulate() "
          f"(incl. forces and plant accelerations at the 20001 samples)")
    for how, (wall, ev, st) in logging_comparison(cfg, a.z0).items():
        what = ("dense output + evaluation at 20001 times" if how == "dense"
                else "LogVectorOutput, 0.5 ms publish period")
        print(f"  {what}: {wall:.2f} s, {ev} evaluations, {st} steps")


if __name__ == "__main__":
    main()
