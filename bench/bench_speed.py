"""Speed targets of the coupled model (issue 9), measured in one process, ratios in the same run.

10 s simulated at v = 14 m/s, 310 kAt, z(0) = 40 mm:

* ``simulate(cfg, "coupled")`` and ``simulate(cfg, "table")``, the whole call (build, integration,
  recording), best of ``--repeat`` after a warm-up (numba compiled, coupling table built);
* the coupled derivative's cost: one evaluation of the whole diagram's time derivative (plant +
  coil currents) with the compiled kernel and with the numpy reference (the path of the code
  before this work), per call, and the evaluations per simulated second;
* accuracy of the fast run at t = 10 s against a tight reference (the same model, RK5 at fixed
  0.5 ms steps);
* the baseline a user would write instead: the same physics (numpy reference
  ``coupled_model.evaluate`` for the coils, the closed-form planar rigid-body equations of
  ``planar_body.planar_accelerations``, which equal the plant's) in ``scipy.integrate.solve_ivp``
  (RK45), tolerances tightened until it is as accurate as the fast run at t = 10 s.

Writes ``bench/results/speed.json``; prints the machine load (``os.getloadavg``) with it.

    .venv/bin/python bench/bench_speed.py [--repeat 3] [--no-scipy]
"""

from __future__ import annotations

import argparse
import json
import os
import time
from pathlib import Path

import numpy as np

from maglev_drake.config import load_config
from maglev_drake.studies import simulate as sim_mod
from maglev_drake.studies.simulate import simulate

V, MMF, Z0 = 14.0, 310.0, 40.0
OUT = Path(__file__).resolve().parent / "results" / "speed.json"


def best(f, repeat):
    walls, res = [], None
    for _ in range(repeat):
        t0 = time.perf_counter()
        res = f()
        walls.append(time.perf_counter() - t0)
    return min(walls), res


def derivative_cost(cfg, n=2000):
    """us per diagram time derivative (state changed each call), fast kernel and numpy."""
    from maglev_drake.dynamics.builders import build_coupled_diagram

    diagram, h = build_coupled_diagram(cfg, V, MMF)
    ctx = diagram.CreateDefaultContext()
    h.initialize(ctx, 1e-3 * Z0)
    x = ctx.get_continuous_state_vector().CopyToVector()
    deriv = diagram.AllocateTimeDerivatives()
    out = {}
    for fast in (True, False):
        h.coils.fast = fast
        t0 = time.perf_counter()
        for k in range(n):
            x[0] = 1e-5 * k
            ctx.SetContinuousState(x)
            diagram.CalcTimeDerivatives(ctx, deriv)
        out["compiled" if fast else "numpy_reference"] = 1e6 * (time.perf_counter() - t0) / n
    return out


def final_pose(ds):
    return float(ds.z[-1]), float(ds.pitch[-1])


def scipy_baseline(cfg, rtol, atol):
    """solve_ivp (RK45) of the same coupled physics; (wall s, z(10), pitch(10), evaluations)."""
    from scipy.integrate import solve_ivp

    from maglev_drake.em.coupled_model import (coupled_model, coupling_table, evaluate,
                                               steady_currents)
    from maglev_drake.dynamics.planar_body import planar_accelerations

    t0 = time.perf_counter()
    model = coupled_model(cfg, MMF)
    table = coupling_table(model.par, model.cut, model.n_slots)
    X = model.scm_x

    def rhs(t, y):
        x, z, p, xd, zd, pd = y[:6]
        e = evaluate(model, table, y[6:], x, z, p, xd, zd, pd)
        tau = np.array([0.0, -2.0 * e.fz.sum(), 2.0 * np.cos(p) * (e.fz @ X)])
        a = planar_accelerations(cfg.vehicle, np.array([x, -z, -p, xd, -zd, -pd]), tau)
        return np.concatenate([[xd, zd, pd, a[0], -a[1], -a[2]], e.rate])

    y0 = np.concatenate([[0.0, 1e-3 * Z0, 0.0, V, 0.0, 0.0],
                         steady_currents(model, cfg, V, 1e-3 * Z0)])
    sol = solve_ivp(rhs, (0.0, 10.0), y0, method="RK45", rtol=rtol, atol=atol)
    return time.perf_counter() - t0, float(sol.y[1, -1]), float(sol.y[2, -1]), int(sol.nfev)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--no-scipy", action="store_true")
    args = ap.parse_args(argv)
    cfg = load_config(None)
    load_start = os.getloadavg()
    simulate(cfg, "coupled", V, MMF, Z0, duration=0.05)     # warm-up: compile, build the table
    simulate(cfg, "table", V, MMF, Z0, duration=0.05)
    res = {}
    t_c, rc = best(lambda: simulate(cfg, "coupled", V, MMF, Z0), args.repeat)
    t_t, rt = best(lambda: simulate(cfg, "table", V, MMF, Z0), args.repeat)
    from maglev_drake.em.coupled_model import coils_reached

    res["coupled_whole_call_s"] = t_c
    res["coupled_coils_integrated"] = coils_reached(cfg, V, 10.0)
    res["coupled_integration_s"] = rc.stats["integration_s"]
    res["coupled_derivative_evaluations"] = rc.stats["derivative_evaluations"]
    res["coupled_evaluations_per_simulated_s"] = rc.stats["derivative_evaluations"] / 10.0
    res["coupled_us_per_evaluation_in_run"] = 1e6 * rc.stats["integration_s"] / rc.stats[
        "derivative_evaluations"]
    res["table_whole_call_s"] = t_t
    res["table_integration_s"] = rt.stats["integration_s"]
    res["derivative_us"] = derivative_cost(cfg)
    # tight reference: the same model on fixed 0.5 ms RK5 steps
    saved = sim_mod.INTEGRATOR["coupled"]
    sim_mod.INTEGRATOR["coupled"] = (saved[0], 5e-4, saved[2], False)
    try:
        ref = simulate(cfg, "coupled", V, MMF, Z0)
    finally:
        sim_mod.INTEGRATOR["coupled"] = saved
    zr, pr = final_pose(ref.dataset)
    zf, pf = final_pose(rc.dataset)
    res["accuracy_at_10s"] = {"z_um": 1e6 * abs(zf - zr), "pitch_urad": 1e6 * abs(pf - pr),
                              "reference": "RK5 fixed 0.5 ms"}
    if not args.no_scipy:
        runs = []
        for rtol, atol in ((1e-5, 1e-7), (1e-6, 1e-8), (1e-7, 1e-9)):
            wall, zs, ps, nfev = scipy_baseline(cfg, rtol, atol)
            err = (1e6 * abs(zs - zr), 1e6 * abs(ps - pr))
            runs.append({"rtol": rtol, "atol": atol, "wall_s": wall, "nfev": nfev,
                         "z_um": err[0], "pitch_urad": err[1]})
            print("solve_ivp", runs[-1], flush=True)
            if err[0] <= max(10.0, res["accuracy_at_10s"]["z_um"]) and err[1] <= max(
                    10.0, res["accuracy_at_10s"]["pitch_urad"]):
                break
        res["scipy_solve_ivp"] = runs
        res["scipy_over_fast_ratio"] = runs[-1]["wall_s"] / t_c
    res["loadavg_start"] = load_start
    res["loadavg_end"] = os.getloadavg()
    res["cpus"] = len(os.sched_getaffinity(0))
    OUT.write_text(json.dumps(res, indent=1))
    print(json.dumps(res, indent=1))


if __name__ == "__main__":
    main()
