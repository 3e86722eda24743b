"""Benchmark: cold computation of all nine force tables, and the cached load.

    python bench/bench_tables.py

Cold = a fresh, empty cache folder (the steady-state kernels for 3 speeds x 51 heights, scaled
to 3 MMFs); cached = loading the NetCDF file it wrote. Targets on the 2-core machine: cold <= 30 s,
cached <= 1 s. Prints the numbers and writes bench/results/tables.json.
"""

import json
import tempfile
import time
from pathlib import Path

from maglev_drake.config import load_config
from maglev_drake.em.force_tables import load_tables


def main():
    cfg = load_config()
    with tempfile.TemporaryDirectory() as d:
        t0 = time.perf_counter()
        cold = load_tables(cfg, Path(d))
        t_cold = time.perf_counter() - t0
        loads = []
        for _ in range(5):
            t0 = time.perf_counter()
            load_tables(cfg, Path(d))
            loads.append(time.perf_counter() - t0)
    t_cached = min(loads)
    res = {"tables": int(cold.sizes["v"] * cold.sizes["mmf"]), "cold_s": round(t_cold, 3),
           "cached_s": round(t_cached, 4), "cold_over_cached": round(t_cold / t_cached, 1),
           "target_cold_s": 30.0, "target_cached_s": 1.0}
    print(json.dumps(res, indent=2))
    out = Path(__file__).parent / "results" / "tables.json"
    out.parent.mkdir(exist_ok=True)
    out.write_text(json.dumps(res, indent=2) + "\n")


if __name__ == "__main__":
    main()
