"""Cost of one table-model force evaluation and of one batched derivative, compiled vs reference.

* one vehicle's SCM forces and generalized force at a state: the compiled kernel
  (``TableKernel.forces``, what ``TableForceSystem`` calls for dof=3) against the numpy
  reference ``TableLevitation``;
* one time derivative of N = 10 vehicles (the sweep's batch size): the vectorised
  ``BatchTableVehicleSystem`` diagram against N 3-DOF bodies in one continuous MultibodyPlant
  (zero applied force: the plant's own cost, before any force system);
* one sweep batch: ``simulate_batch`` of 10 cases of mixed speeds and MMFs, 10 s each (build,
  integration, record and each case's ``run_summary``), per case.

Each timing is the best of 3 loops of 2000 calls with the state changed every call, all in one
process. Writes ``bench/results/table_kernel.json``.

    .venv/bin/python bench/bench_table_kernel.py
"""

from __future__ import annotations

import json
import os
import time
from pathlib import Path

import numpy as np

from maglev_drake.config import load_config

OUT = Path(__file__).resolve().parent / "results" / "table_kernel.json"
N, CALLS = 10, 2000


def per_call_us(f, calls=CALLS, repeat=3):
    best = float("inf")
    for _ in range(repeat):
        t0 = time.perf_counter()
        for k in range(calls):
            f(k)
        best = min(best, (time.perf_counter() - t0) / calls)
    return 1e6 * best


def derivative_us(diagram, set_state, n_state):
    ctx = diagram.CreateDefaultContext()
    deriv = diagram.AllocateTimeDerivatives()
    x = np.zeros(n_state)

    def call(k):
        x[0] = 1e-5 * k
        set_state(ctx, x)
        diagram.CalcTimeDerivatives(ctx, deriv)
    return ctx, call


def main():
    from pydrake.systems.framework import DiagramBuilder

    from maglev_drake.dynamics.table_kernel import TableKernel
    from maglev_drake.dynamics.table_levitation import ForceTable, TableLevitation
    from maglev_drake.dynamics.vehicle import add_planar_vehicles, paper_state
    from maglev_drake.em.force_tables import table_for
    from maglev_drake.studies.batch_simulate import build_batch_table_diagram, simulate_batch

    cfg = load_config()
    table = ForceTable.from_dataset(table_for(cfg, 14.0, 310.0))
    state = paper_state(3, 0.04, 0.002, x_dot=14.0)
    kernel, ref = TableKernel(cfg.vehicle, [table]), TableLevitation(cfg.vehicle, table, 3)
    one, tid = np.ones(1), np.zeros(1, np.int64)
    s = state.copy()

    def compiled(k):
        s[0] = 1e-5 * k
        kernel.forces(s[None, :3], tid, one)

    def reference(k):
        s[0] = 1e-5 * k
        ref(s)

    kernel.forces(s[None, :3], tid, one)
    force = {"compiled_us": per_call_us(compiled), "numpy_reference_us": per_call_us(reference)}

    diagram, system = build_batch_table_diagram(cfg, 14.0, [310.0] * N)
    ctx, vec = derivative_us(diagram, lambda c, x: c.SetContinuousState(x), 6 * N)
    system.set_states(system.GetMyMutableContextFromRoot(ctx), [state] * N)
    builder = DiagramBuilder()
    plant, _ = add_planar_vehicles(builder, cfg, N)
    plant_diagram = builder.Build()
    pctx, mbp = derivative_us(plant_diagram, lambda c, x: c.SetContinuousState(x), 6 * N)
    plant.get_applied_generalized_force_input_port().FixValue(
        plant.GetMyMutableContextFromRoot(pctx), np.zeros(3 * N))
    vec_us, plant_us = per_call_us(vec), per_call_us(mbp)

    from maglev_drake.studies.sweep import _tables

    tables = {v: _tables(cfg, v, 300.0) for v in (13.0, 14.0, 15.0)}
    speeds, mmfs = [13.0, 14.0, 15.0] * 3 + [14.0], [300.0] * 3 + [310.0] * 3 + [320.0] * 4
    z0 = list(np.arange(30.0, 50.0, 2.0))
    batch = []
    for _ in range(3):  # the first also compiles/loads and builds the kernel
        t0 = time.perf_counter()
        simulate_batch(cfg, speeds, mmfs, z0, tables=tables)
        batch.append((time.perf_counter() - t0) / N)
    res = {"force_evaluation": force,
           "batch_derivative": {"vehicles": N, "vectorised_system_us": vec_us,
                                "multibody_plant_us": plant_us,
                                "vectorised_per_vehicle_us": vec_us / N,
                                "plant_per_vehicle_us": plant_us / N,
                                "plant_over_vectorised": plant_us / vec_us},
           "sweep_batch": {"cases": N, "seconds_per_case": min(batch[1:]), "runs": batch},
           "loadavg": os.getloadavg()}
    OUT.write_text(json.dumps(res, indent=1))
    print(json.dumps(res, indent=1))


if __name__ == "__main__":
    main()
