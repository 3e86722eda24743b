"""The compiled engine against the Drake engine on what a user waits for, paired in one process.

Three single runs of ``maglev-drake simulate --model coupled`` through the Python API that the
command calls (:func:`maglev_drake.studies.simulate.run_vehicle`: check, build or pack, integrate,
resample, record, judge; ``wall_time`` of the result), each with ``engine="drake"`` and
``engine="compiled"`` in turn per round (the machine's speed drifts), medians over rounds:

1. a 10 s run at 14 m/s, 310 kAt, z(0) = 40 mm;
2. the whole run on the reference profile 0:0,6:14,14:14,20:0 (20 s, from rest on the wheels);
3. a long run at 10.3 m/s on the endless line (``--long`` s, compiled only: the Drake engine
   holds every coil of the line and the 200 m line ends after ~19 s);

and 1. and 2. again for the suspended vehicle (``suspension.enabled``: the bogies' plant, the
rows ``susp_run10`` and ``susp_whole_run``).

The integration alone (``integration_s``) is reported too. Process start and imports (~3 s)
are not in these figures: ``/usr/bin/time -v`` the command for those.

    .venv/bin/python bench/bench_engine.py [--rounds 3] [--long 1000]
"""

from __future__ import annotations

import argparse
import json
import statistics
import time
from pathlib import Path

from maglev_drake.config import load_config
from maglev_drake.speed_profile import SpeedProfile
from maglev_drake.studies.simulate import run_vehicle
from maglev_drake.vehicle_model import describe


def _case(cfg, engine, duration, profile=None, v=14.0, z0=40.0):
    m = describe(cfg, "coupled", 3, v=v, profile=profile, engine=engine)
    r = run_vehicle(m, 310.0, z0, duration)
    return {"wall_s": r.wall_time, "integration_s": r.stats["integration_s"],
            "steps": r.stats["steps"], "status": r.status}


def one_round(cfg, profile):
    out = {}
    susp = cfg.replace(suspension={"enabled": True})
    for engine in ("drake", "compiled"):
        for prefix, c in (("", cfg), ("susp_", susp)):
            out[f"{prefix}run10_{engine}"] = _case(c, engine, 10.0)
            out[f"{prefix}whole_run_{engine}"] = _case(c, engine, 20.0, profile, z0=None)
    return out


def paired(rounds, keys) -> dict:
    """Per case ``key`` and figure the medians over ``rounds`` (dicts of ``{key}_{engine}``
    results) on both engines and their ratio compiled / Drake."""
    out = {}
    for key in keys:
        for field in ("wall_s", "integration_s"):
            d, c = (statistics.median(r[f"{key}_{e}"][field] for r in rounds)
                    for e in ("drake", "compiled"))
            out[f"{key}_{field}"] = {"drake": d, "compiled": c, "ratio": c / d}
    return out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--rounds", type=int, default=3)
    ap.add_argument("--long", type=float, default=1000.0)
    args = ap.parse_args(argv)
    cfg = load_config()
    profile = SpeedProfile.parse("--profile", "0:0,6:14,14:14,20:0", cfg)
    one_round(cfg, profile)                      # warm up: numba caches, force tables
    rounds = [one_round(cfg, profile) for _ in range(args.rounds)]
    res = {"date": time.strftime("%Y-%m-%d %H:%M UTC", time.gmtime()), "rounds": args.rounds,
           **paired(rounds, ("run10", "whole_run", "susp_run10", "susp_whole_run"))}
    endless = cfg.replace(ground={"endless": True})
    res["endless_long"] = {"duration_s": args.long,
                           **_case(endless, "compiled", args.long, v=10.3)}
    print(json.dumps(res, indent=1))
    out = Path(__file__).parent / "results" / "engine.json"
    out.write_text(json.dumps(res, indent=1) + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
