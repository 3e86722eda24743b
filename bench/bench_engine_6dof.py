"""The compiled engine of the 6-DOF vehicle between both walls (rigid and suspended) against the
Drake engine, paired in one process.

``maglev-drake simulate --model coupled --dof 6`` through the Python API the command calls
(:func:`maglev_drake.studies.simulate.run_vehicle`: check, build or pack, integrate, resample,
record, judge; ``wall_time`` of the result), with ``engine="drake"`` and ``engine="compiled"``
in turn per round (the machine's speed drifts), medians over rounds, for a 10 s run at 14 m/s,
310 kAt, z(0) = 40 mm from a lateral start (y0 = 2 mm):

1. ``two_wall``: the reference vehicle (two walls, guide wheels on);
2. ``cross``: cross-connected walls (null-flux guidance), guide wheels on;
3. ``suspended``: the reference vehicle on its bogies (``suspension.enabled``);

and a long run on the endless line (``--long`` s at 10.3 m/s, compiled only: the Drake engine
holds every coil of the 200 m line, which ends after ~19 s; this vehicle has no landing wheels,
so a growing beat ends the run at touchdown, ``status``). The integration alone
(``integration_s``) is reported too, and each figure's ratio compiled / Drake. Process start
and imports are not in these figures: time the command for those.

    .venv/bin/python bench/bench_engine_6dof.py [--rounds 2] [--long 60]
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

from bench_engine import paired   # (run as a script: bench/ is on the path)
from maglev_drake.config import load_config
from maglev_drake.studies.simulate import RunOptions, run_vehicle
from maglev_drake.vehicle_model import describe

LATERAL0 = (2e-3, 0.0, 0.0)


def _case(cfg, engine, duration, v=14.0):
    m = describe(cfg, "coupled", 6, v=v, engine=engine)
    r = run_vehicle(m, 310.0, 40.0, duration, RunOptions(lateral0=LATERAL0))
    return {"wall_s": r.wall_time, "integration_s": r.stats["integration_s"],
            "steps": r.stats["steps"], "status": r.status}


def cases(cfg):
    """The benchmarked vehicles: name -> config."""
    return {"two_wall": cfg, "cross": cfg.replace(ground={"cross_connected": True}),
            "suspended": cfg.replace(suspension={"enabled": True})}


def one_round(cfg):
    return {f"{name}_{engine}": _case(c, engine, 10.0)
            for engine in ("drake", "compiled") for name, c in cases(cfg).items()}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--rounds", type=int, default=2)
    ap.add_argument("--long", type=float, default=60.0)
    args = ap.parse_args(argv)
    cfg = load_config()
    _case(cfg, "compiled", 0.1)                  # warm up: numba caches
    _case(cfg, "drake", 0.1)
    rounds = [one_round(cfg) for _ in range(args.rounds)]
    res = {"date": time.strftime("%Y-%m-%d %H:%M UTC", time.gmtime()), "rounds": args.rounds,
           "machine": "2 cores shared with other sessions", **paired(rounds, cases(cfg))}
    endless = cfg.replace(ground={"endless": True})
    res["endless_long"] = {"duration_s": args.long, "v_mps": 10.3,
                           **_case(endless, "compiled", args.long, v=10.3)}
    text = json.dumps(res, indent=1)
    print(text)
    (Path(__file__).parent / "results" / "engine_6dof.json").write_text(text + "\n")
    return 0

if __name__ == "__main__":
    raise SystemExit(main())
