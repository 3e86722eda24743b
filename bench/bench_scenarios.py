"""Scenario runs against the plain coupled run of the same length, side by side in one process.

The issue-17 case: 14 m/s, 310 kAt, z(0) = 40 mm, 4 s; scenarios: a quench of SCM 1 at 3.9 s
(time-dependent SCM currents), ground-coil offsets N(0, 1 mm^2) (seed 1), skyhook dampers
c = 450 N s/m. Each round runs the plain case and every scenario once, in turn (the machine's
speed drifts: the ratio is taken within a round); the figure is the median over rounds of the
integration time (``integration_s``: Simulator.AdvanceTo only) of the scenario over the plain
run's, with both runs' steps and derivative evaluations.

    .venv/bin/python bench/bench_scenarios.py [--rounds 5]   # -> bench/results/scenarios.json
"""

from __future__ import annotations

import argparse
import json
import os
import time
from pathlib import Path

import numpy as np

from maglev_drake.config import load_config
from maglev_drake.studies import scenarios
from maglev_drake.studies.simulate import run_summary, simulate

V, MMF, Z0, DURATION = 14.0, 310.0, 40.0, 4.0


def scenario_kwargs(cfg) -> dict:
    n = scenarios.line_coils(cfg)[1]
    return {"quench": {"quench": scenarios.Quench(1, 3.9)},
            "coil_offsets": {"coil_offsets": scenarios.parse_offsets("1:1", n)},
            "damping": {"damping": 450.0}}


def one(cfg, **kw) -> dict:
    s = run_summary(simulate(cfg, "coupled", V, MMF, Z0, DURATION, **kw))
    return {k: s[k] for k in ("integration_s", "steps", "derivative_evaluations")}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--rounds", type=int, default=5)
    ap.add_argument("--out", default=str(Path(__file__).parent / "results" / "scenarios.json"))
    args = ap.parse_args(argv)
    cfg = load_config()
    kinds = scenario_kwargs(cfg)
    one(cfg)  # warm-up: tables, numba caches
    for kw in kinds.values():
        one(cfg, **kw)
    rounds = []
    for _ in range(args.rounds):
        r = {"plain": one(cfg)}
        r.update({name: one(cfg, **kw) for name, kw in kinds.items()})
        rounds.append(r)
    out = {"measured_utc": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime()),
           "load_avg_1min": os.getloadavg()[0], "case": {"v_mps": V, "mmf_kat": MMF,
                                                          "z0_mm": Z0, "duration_s": DURATION},
           "rounds": rounds, "ratio_median": {}}
    for name in kinds:
        ratios = [r[name]["integration_s"] / r["plain"]["integration_s"] for r in rounds]
        out["ratio_median"][name] = float(np.median(ratios))
        print(f"{name:13s} / plain: integration {np.median(ratios):.3f} (min {min(ratios):.3f}, "
              f"max {max(ratios):.3f}); steps {rounds[0][name]['steps']} vs "
              f"{rounds[0]['plain']['steps']}, evaluations "
              f"{rounds[0][name]['derivative_evaluations']} vs "
              f"{rounds[0]['plain']['derivative_evaluations']}")
    Path(args.out).write_text(json.dumps(out, indent=1) + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
