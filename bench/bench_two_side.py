"""Cost of one two-wall evaluation (em/two_side_circuit.py), compiled kernel vs numpy reference,
and of a 6-DOF coupled run against the 3-DOF run at the same point, in one process.

* one evaluation (8 SCMs, 8 slots each, cross-connected, random state changed every call): the
  compiled ``evaluate_compiled`` against the numpy ``evaluate``, best of 3 loops of 2000 calls;
* ``simulate --model coupled`` 2 s at 14 m/s, 310 kAt, z0 = 40 mm: dof=6 (both walls) against
  dof=3 (one side, doubled), wall time of each, paired.

Writes ``bench/results/two_side.json`` (dated; the machine's speed swings 2-4x, compare the
ratios).

    .venv/bin/python bench/bench_two_side.py
"""

from __future__ import annotations

import json
import time
from datetime import datetime, timezone
from pathlib import Path

import numpy as np

from bench_table_kernel import per_call_us   # (run as a script: bench/ is on the path)

from maglev_drake.config import load_config

OUT = Path(__file__).resolve().parent / "results" / "two_side.json"


def main():
    from maglev_drake.dynamics.systems.two_side_coil_current_system import two_side_model
    from maglev_drake.em.two_side_circuit import evaluate, evaluate_compiled, kernel_args
    from maglev_drake.studies.simulate import simulate

    cfg = load_config().replace(ground={"cross_connected": True})
    model, _ = two_side_model(cfg, 310.0, n_coils=100)
    args = kernel_args(model)
    rng = np.random.default_rng(0)
    states = [(rng.normal(0, 5, model.n_state),
               np.array([rng.uniform(3, 8), 1e-3, 0.04, 1e-3, -1e-3, 1e-3]),
               np.array([14.0, 0.01, 0.01, 0.01, 0.01, 0.01])) for _ in range(16)]
    evaluate_compiled(model, args, *states[0])
    ref = per_call_us(lambda k: evaluate(model, *states[k % 16]))
    fast = per_call_us(lambda k: evaluate_compiled(model, args, *states[k % 16]))
    base = load_config()
    runs = {}
    for dof in (3, 6, 3, 6):
        t0 = time.perf_counter()
        simulate(base, "coupled", 14.0, 310.0, 40.0, duration=2.0, dof=dof)
        runs.setdefault(dof, []).append(time.perf_counter() - t0)
    out = {"date": datetime.now(timezone.utc).isoformat(timespec="seconds"),
           "evaluation_us": {"numpy": ref, "compiled": fast, "ratio": ref / fast},
           "run_2s_wall_s": {str(d): min(v) for d, v in runs.items()},
           "run_ratio_6dof_to_3dof": min(runs[6]) / min(runs[3])}
    OUT.parent.mkdir(exist_ok=True)
    OUT.write_text(json.dumps(out, indent=1) + "\n")
    print(json.dumps(out, indent=1))


if __name__ == "__main__":
    main()
