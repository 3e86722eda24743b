"""The whole ``simulate(cfg, MODEL, 14, 310, 40)`` call (10 s simulated; MODEL coupled or table)
of this checkout against another git revision, in ONE process, calls interleaved A B A B ...

The machine's speed drifts by 2x within minutes when it is shared, so only a ratio taken pair
by pair in the same process means anything. The other revision is exported with
``git archive`` into a temporary folder and its package renamed ``maglev_base`` (every
``maglev_drake`` in its sources), so both import side by side. Prints and writes
``bench/results/speed_ab.json`` (``speed_ab_table.json`` for the table model): both walls per pair, the pair ratios and their median, whether
the two records agree (per variable: bitwise or the largest difference relative to its peak).

    .venv/bin/python bench/bench_speed_ab.py [--rev main] [--pairs 6] [--model coupled]
"""

from __future__ import annotations

import argparse
import io
import json
import os
import subprocess
import sys
import tarfile
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
OUT = ROOT / "bench" / "results" / "speed_ab.json"
ARGS = (14.0, 310.0, 40.0)


def export_renamed(rev: str, dest: Path) -> str:
    """Package of ``rev`` as ``dest/maglev_base``; returns the full commit hash."""
    commit = subprocess.run(["git", "rev-parse", rev], cwd=ROOT, check=True, capture_output=True,
                            text=True).stdout.strip()
    tar = subprocess.run(["git", "archive", commit, "maglev_drake"], cwd=ROOT, check=True,
                         capture_output=True).stdout
    with tarfile.open(fileobj=io.BytesIO(tar)) as t:
        t.extractall(dest, filter="data")
    (dest / "maglev_drake").rename(dest / "maglev_base")
    for path in (dest / "maglev_base").rglob("*.py"):
        path.write_text(path.read_text().replace("maglev_drake", "maglev_base"))
    return commit


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--rev", default="main")
    ap.add_argument("--pairs", type=int, default=6)
    ap.add_argument("--model", default="coupled", choices=["coupled", "table"])
    args = ap.parse_args(argv)
    run_args = (args.model, *ARGS)
    with tempfile.TemporaryDirectory() as tmp:
        commit = export_renamed(args.rev, Path(tmp))
        sys.path.insert(0, tmp)
        import maglev_base.config as config_b
        import maglev_base.studies.simulate as sim_b

        import maglev_drake.config as config_a
        import maglev_drake.studies.simulate as sim_a

        runs = {"this": (sim_a.simulate, config_a.load_config(None)),
                args.rev: (sim_b.simulate, config_b.load_config(None))}
        for simulate, cfg in runs.values():           # warm-up: compile, build/read tables
            simulate(cfg, *run_args, duration=0.05)
        load = os.getloadavg()
        walls = {k: [] for k in runs}
        last = {}
        for _ in range(args.pairs):
            for name, (simulate, cfg) in runs.items():
                t0 = time.perf_counter()
                last[name] = simulate(cfg, *run_args).dataset
                walls[name].append(time.perf_counter() - t0)
    a, b = last["this"], last[args.rev]
    agree = {k: (0.0 if np.array_equal(a[k].values, b[k].values) else
                 float(np.abs(a[k].values - b[k].values).max() / np.abs(b[k].values).max()))
             for k in b.data_vars}
    ratios = [x / y for x, y in zip(walls["this"], walls[args.rev])]
    res = {"model": args.model, "rev": args.rev, "commit": commit, "wall_s": walls, "pair_ratio": ratios,
           "median_ratio": float(np.median(ratios)),
           "best_s": {k: min(v) for k, v in walls.items()},
           "record_max_rel_difference": agree,
           "loadavg_start": load, "loadavg_end": os.getloadavg()}
    out = OUT if args.model == "coupled" else OUT.with_name("speed_ab_table.json")
    out.write_text(json.dumps(res, indent=1))
    print(json.dumps(res, indent=1))


if __name__ == "__main__":
    main()
