"""The coupled model's floor: the same equations and fixed-step RK5 in plain compiled code
(maglev_drake/dynamics/coupled_floor.py) against the Drake runs, side by side in one process.

1. One run (14 m/s, 310 kAt, z(0) = 40 mm, ``--duration`` s): Drake's integration time
   (``integration_s`` of :func:`maglev_drake.studies.simulate.simulate`: ``AdvanceTo`` with the
   per-step log the run records from) over the floor's, and the largest difference of z and
   pitch at the common step times.
2. A batch as the coupled sweep runs it (``--batch`` cases of the paper's grid in one diagram,
   :func:`maglev_drake.studies.batch_simulate.simulate_batch_coupled`; its ``integration_s``
   is a case's 1/N share) against the floor's batch of the same cases.

Each round runs Drake and the floor in turn (the machine's speed drifts); medians over rounds.
The sweep figure: 189 cases x 10 s as the coupled sweep batches them, per core, from the
batch's per-case costs (Drake: integration only; the sweep's whole command adds building,
recording and the workers' start).

    .venv/bin/python bench/bench_floor.py [--rounds 3] [--duration 10] [--batch 21]
"""

from __future__ import annotations

import argparse
import json
import os
import time
from pathlib import Path

import numpy as np

from maglev_drake.config import load_config
from maglev_drake.studies.batch_simulate import simulate_batch_coupled
from maglev_drake.studies.floor import floor_batch, floor_run
from maglev_drake.studies.simulate import run_summary, simulate

V, MMF, Z0 = 14.0, 310.0, 40.0
SWEEP_CASES = 189


def grid_cases(n: int):
    """The first ``n`` cases of the paper's grid (z0 30..50 mm x v 13..15 x MMF 300..320),
    spread over speeds and MMFs."""
    cases = [(v, m, float(z)) for z in range(30, 51) for v in (13.0, 14.0, 15.0)
             for m in (300.0, 310.0, 320.0)]
    return cases[:: max(1, len(cases) // n)][:n]


def one_round(cfg, duration, cases):
    s = run_summary(simulate(cfg, "coupled", V, MMF, Z0, duration))
    fl = floor_run(cfg, V, MMF, Z0, duration)
    b = simulate_batch_coupled(cfg, *np.array(cases).T, duration=duration)
    fb = floor_batch(cfg, *np.array(cases).T, duration)
    return {"drake_run_s": s["integration_s"], "floor_run_s": fl.integration_s,
            "drake_batch_per_case_s": b[0]["integration_s"],
            "floor_batch_per_case_s": fb.integration_s / len(cases),
            "drake_steps": s["steps"], "floor_steps": fl.steps,
            "batch_ok": sum(r["status"] == "ok" for r in b)}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--rounds", type=int, default=3)
    ap.add_argument("--duration", type=float, default=10.0)
    ap.add_argument("--batch", type=int, default=21)
    ap.add_argument("--out", default=str(Path(__file__).parent / "results" / "floor.json"))
    args = ap.parse_args(argv)
    cfg = load_config()
    cases = grid_cases(args.batch)
    one_round(cfg, 0.1, cases[:2])  # warm-up: tables, numba caches
    rounds = [one_round(cfg, args.duration, cases) for _ in range(args.rounds)]
    med = {k: float(np.median([r[k] for r in rounds])) for k in rounds[0]}
    run_ratio = float(np.median([r["floor_run_s"] / r["drake_run_s"] for r in rounds]))
    batch_ratio = float(np.median([r["floor_batch_per_case_s"] / r["drake_batch_per_case_s"]
                                   for r in rounds]))
    out = {"measured_utc": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime()),
           "load_avg_1min": os.getloadavg()[0], "duration_s": args.duration,
           "batch_cases": cases, "rounds": rounds, "median": med,
           "floor_over_drake_run": run_ratio, "floor_over_drake_batch": batch_ratio,
           "sweep_integration_per_core_s": {
               "drake": SWEEP_CASES * med["drake_batch_per_case_s"],
               "floor": SWEEP_CASES * med["floor_batch_per_case_s"]}}
    print(f"one run ({args.duration:g} s): Drake {med['drake_run_s']:.3f} s, floor "
          f"{med['floor_run_s']:.4f} s, floor/Drake {run_ratio:.4f}")
    print(f"batch of {len(cases)} ({args.duration:g} s each), per case: Drake "
          f"{med['drake_batch_per_case_s']:.4f} s, floor {med['floor_batch_per_case_s']:.5f} s, "
          f"floor/Drake {batch_ratio:.4f}")
    sw = out["sweep_integration_per_core_s"]
    print(f"{SWEEP_CASES} cases x {args.duration:g} s, integration on one core: Drake "
          f"{sw['drake']:.1f} s, floor {sw['floor']:.2f} s (load {out['load_avg_1min']:.1f})")
    Path(args.out).write_text(json.dumps(out, indent=1) + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
