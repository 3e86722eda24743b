"""Benchmark of the coupled model: wall time, derivative evaluations and accuracy.

10 s simulated at v = 14 m/s, 310 kAt from z(0) = 40 mm (steady-start currents), with Drake's
RK5 and error control at a few accuracies; z and pitch at t = 10 s are compared with a
tight-tolerance reference of the same model (cached in a .npz next to this file's output, keyed
by the config digest and the reference accuracy, since it takes minutes). The ratio is vs the
run at the reference accuracy... see the printed table.

    .venv/bin/python bench/bench_coupled.py [--accuracies 1e-4 1e-5] [--reference 1e-8]
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import numpy as np
from pydrake.systems.analysis import ApplySimulatorConfig, Simulator, SimulatorConfig

from maglev_drake.builders import build_coupled_diagram
from maglev_drake.config import load_config
from maglev_drake.frames import pitch_paper, z_paper

V, MMF, Z0, T = 14.0, 310.0, 0.040, 10.0


def run(cfg, accuracy, t_end=T, scheme="runge_kutta5", max_step=0.01):
    """(z, pitch) at t_end, wall seconds, derivative evaluations, steps."""
    diagram, h = build_coupled_diagram(cfg, V, MMF)
    sim = Simulator(diagram)
    h.initialize(sim.get_mutable_context(), Z0)
    ApplySimulatorConfig(SimulatorConfig(integration_scheme=scheme, max_step_size=max_step,
                                         accuracy=accuracy, use_error_control=True,
                                         publish_every_time_step=False), sim)
    sim.Initialize()
    t0 = time.perf_counter()
    sim.AdvanceTo(t_end)
    wall = time.perf_counter() - t0
    q = h.plant.GetPositions(h.plant.GetMyContextFromRoot(sim.get_context()))
    integ = sim.get_integrator()
    return (z_paper(q[1]), pitch_paper(q[2]), wall, integ.get_num_derivative_evaluations(),
            integ.get_num_steps_taken())


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--accuracies", type=float, nargs="+", default=[1e-3, 1e-4, 1e-5])
    ap.add_argument("--reference", type=float, default=1e-8)
    ap.add_argument("--scheme", default="runge_kutta5")
    ap.add_argument("--cache", default=str(Path.home() / ".cache" / "maglev-drake"))
    a = ap.parse_args()
    cfg = load_config(None)
    from maglev_drake.systems.coil_currents import MARGIN
    path = Path(a.cache) / f"bench-coupled-ref-{cfg.digest()}-m{MARGIN:g}-{a.reference:g}.npz"
    if path.exists():
        ref = np.load(path)
        zr, pr, wr, nr = float(ref["z"]), float(ref["pitch"]), float(ref["wall"]), int(ref["evals"])
    else:
        zr, pr, wr, nr, _ = run(cfg, a.reference)
        path.parent.mkdir(parents=True, exist_ok=True)
        np.savez(path, z=zr, pitch=pr, wall=wr, evals=nr)
    print(f"reference: accuracy {a.reference:g}, z(10 s) = {zr * 1e3:.6f} mm, "
          f"pitch = {pr * 1e6:.3f} urad, {nr} evaluations, {wr:.1f} s wall")
    print(f"{'accuracy':>9} {'wall s':>7} {'evals':>7} {'steps':>6} {'us/eval':>8} "
          f"{'dz um':>8} {'dpitch urad':>11} {'speed-up':>8}")
    for acc in a.accuracies:
        z, p, wall, n, steps = run(cfg, acc, scheme=a.scheme)
        print(f"{acc:9.0e} {wall:7.2f} {n:7d} {steps:6d} {wall / n * 1e6:8.1f} "
              f"{(z - zr) * 1e6:8.2f} {(p - pr) * 1e6:11.2f} {wr / wall:8.1f}")


if __name__ == "__main__":
    main()
