"""Benchmark of the coupled model: wall time, derivative evaluations and accuracy.

10 s simulated at v = 14 m/s, 310 kAt from z(0) = 40 mm, pitch 0 (steady-start currents), with
Drake's Simulator. A run is ``scheme:accuracy:max_step``; accuracy ``fixed`` switches error
control off (fixed steps of max_step). z and pitch at t = 2, 5 and 10 s are compared with a
reference run of the same model, RK5 at fixed 0.5 ms steps, whose own error is estimated from a
1 ms run (RK5: error ~ h^5, so the 0.5 ms error is ~1/32 of their difference). Both are cached
in the maglev-drake cache folder, keyed by the config digest and the model's source. The
speed-up is the reference run's wall time over each run's (same process, same machine load).

    .venv/bin/python bench/bench_coupled.py [--runs runge_kutta5:fixed:4e-3 ...]
"""

from __future__ import annotations

import argparse
import hashlib
import time
from pathlib import Path

import numpy as np
from pydrake.systems.analysis import ApplySimulatorConfig, Simulator, SimulatorConfig

from maglev_drake.em import coil_window
from maglev_drake.dynamics.builders import build_coupled_diagram
from maglev_drake.config import load_config
from maglev_drake.em.force_tables import cache_dir
from maglev_drake.dynamics.frames import pitch_paper, z_paper
from maglev_drake.em import coupled_model as coil_currents

V, MMF, Z0 = 14.0, 310.0, 0.040
TIMES = (2.0, 5.0, 10.0)


def run(cfg, spec):
    """z and pitch (paper) at TIMES, wall seconds, derivative evaluations, steps, for a run
    ``scheme:accuracy:max_step``."""
    scheme, acc, max_step = spec.split(":")
    diagram, h = build_coupled_diagram(cfg, V, MMF)
    sim = Simulator(diagram)
    h.initialize(sim.get_mutable_context(), Z0)
    ApplySimulatorConfig(SimulatorConfig(
        integration_scheme=scheme, max_step_size=float(max_step),
        accuracy=1e-4 if acc == "fixed" else float(acc), use_error_control=acc != "fixed",
        publish_every_time_step=False), sim)
    sim.Initialize()
    plant_ctx = h.plant.GetMyContextFromRoot(sim.get_context())
    z, pitch = [], []
    t0 = time.perf_counter()
    for t in TIMES:
        sim.AdvanceTo(t)
        q = h.plant.GetPositions(plant_ctx)
        z.append(z_paper(q[1]))
        pitch.append(pitch_paper(q[2]))
    wall = time.perf_counter() - t0
    integ = sim.get_integrator()
    return dict(z=np.array(z), pitch=np.array(pitch), wall=wall,
                evals=integ.get_num_derivative_evaluations(), steps=integ.get_num_steps_taken())


def cached_run(cfg, spec):
    code = hashlib.sha256(b"".join(Path(m.__file__).read_bytes()
                                   for m in (coil_window, coil_currents))).hexdigest()[:12]
    path = cache_dir() / f"bench-coupled-{cfg.digest()}-{code}-{spec.replace(':', '_')}.npz"
    if path.exists():
        return dict(np.load(path))
    r = run(cfg, spec)
    path.parent.mkdir(parents=True, exist_ok=True)
    np.savez(path, **r)
    return r


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--runs", nargs="+",
                    default=["runge_kutta5:fixed:5e-3", "runge_kutta5:fixed:6e-3",
                             "runge_kutta5:fixed:4e-3", "runge_kutta5:1e-3:5e-3",
                             "runge_kutta5:1e-4:0.01", "runge_kutta5:1e-5:1.3e-3",
                             "runge_kutta3:fixed:2e-3"])
    a = ap.parse_args()
    cfg = load_config(None)
    ref = cached_run(cfg, "runge_kutta5:fixed:5e-4")
    check = cached_run(cfg, "runge_kutta5:fixed:1e-3")
    print(f"reference RK5 fixed 0.5 ms: {int(ref['evals'])} evaluations, "
          f"{float(ref['wall']):.1f} s wall; " + ", ".join(
              f"t={t:g} s: z={z * 1e3:.4f} mm pitch={p * 1e3:.4f} mrad"
              for t, z, p in zip(TIMES, ref["z"], ref["pitch"])))
    dz, dp = np.abs(check["z"] - ref["z"]) / 32, np.abs(check["pitch"] - ref["pitch"]) / 32
    print("reference error estimate (|1 ms - 0.5 ms| / 32): " + ", ".join(
        f"t={t:g} s: {a * 1e9:.3f} nm, {b * 1e9:.3f} nrad" for t, a, b in zip(TIMES, dz, dp)))
    head = " ".join(f"{f'dz{t:g} um':>9} {f'dp{t:g} urad':>10}" for t in TIMES)
    print(f"{'run':>26} {'wall s':>7} {'evals':>7} {'steps':>6} {'us/eval':>7} {head} "
          f"{'speed-up':>8}")
    for spec in a.runs:
        r = run(cfg, spec)
        errs = " ".join(f"{(zi - zri) * 1e6:9.2f} {(pi - pri) * 1e6:10.2f}"
                        for zi, zri, pi, pri in zip(r["z"], ref["z"], r["pitch"], ref["pitch"]))
        print(f"{spec:>26} {r['wall']:7.2f} {r['evals']:7d} {r['steps']:6d} "
              f"{r['wall'] / r['evals'] * 1e6:7.1f} {errs} {float(ref['wall']) / r['wall']:8.1f}",
              flush=True)


if __name__ == "__main__":
    main()
