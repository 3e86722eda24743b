"""Where the time of one ``simulate(cfg, "coupled", 14, 310, 40)`` call goes (10 s simulated).

After a warm-up (numba compiled, coupling table built), one call under cProfile: the wall
splits of the call (build, integration with the per-step monitor, recording) from the
profile's cumulative times, and the functions with the largest own time. The profile inflates
Python-heavy parts; the unprofiled whole call (best of ``--repeat``) is printed beside it.

    .venv/bin/python bench/profile_coupled.py [--repeat 3] [--top 15]

Writes ``bench/results/profile_coupled.json``.
"""

from __future__ import annotations

import argparse
import cProfile
import json
import os
import pstats
import time
from pathlib import Path

from maglev_drake.config import load_config
from maglev_drake.studies.simulate import simulate

V, MMF, Z0 = 14.0, 310.0, 40.0
OUT = Path(__file__).resolve().parent / "results" / "profile_coupled.json"
# profile entries (file suffix, function name) -> split name
SPLITS = {("studies/simulate.py", "simulate"): "whole call",
          ("studies/simulate.py", "_build"): "build",
          ("studies/simulate.py", "_plant_index"): "plant_index",
          ("<built-in method pydrake.systems.analysis.AdvanceTo>", None): "integration",
          ("studies/simulate.py", "monitor"): "monitor (in integration)",
          ("studies/simulate.py", "_interpolant"): "interpolant",
          ("studies/simulate.py", "_record"): "record"}


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--top", type=int, default=15)
    args = ap.parse_args(argv)
    cfg = load_config(None)
    simulate(cfg, "coupled", V, MMF, Z0, duration=0.05)
    walls = []
    for _ in range(args.repeat):
        t0 = time.perf_counter()
        simulate(cfg, "coupled", V, MMF, Z0)
        walls.append(time.perf_counter() - t0)
    prof = cProfile.Profile()
    prof.enable()
    simulate(cfg, "coupled", V, MMF, Z0)
    prof.disable()
    st = pstats.Stats(prof)
    splits, own = {}, []
    for (path, _, name), (_, ncalls, tottime, cumtime, _) in st.stats.items():
        for (suffix, fname), split in SPLITS.items():
            if (fname is None and name == suffix) or (path.endswith(suffix) and name == fname):
                splits[split] = cumtime
        own.append((tottime, ncalls, f"{Path(path).name}:{name}"))
    own.sort(reverse=True)
    res = {"whole_call_s_best": min(walls), "whole_call_s_all": walls,
           "profiled_total_s": st.total_tt, "splits_profiled_s": splits,
           "top_own_time": [{"own_s": t, "calls": n, "function": f} for t, n, f in
                            own[:args.top]],
           "loadavg": os.getloadavg()}
    OUT.write_text(json.dumps(res, indent=1))
    print(json.dumps(res, indent=1))


if __name__ == "__main__":
    main()
