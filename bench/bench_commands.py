"""Whole-command wall times of issue 9's targets, each a fresh process (start-up included).

* ``maglev-drake sweep --out DIR``: the 189 table cases, warm table cache (target <= 10 s);
* ``maglev-drake sweep --model coupled --out DIR``: the 189 coupled cases (target <= 120 s);
* with ``--reproduce``: ``make reproduce`` in a fresh clone of this repository (target
  <= 5 min; the venv is created, the table cache of the user is shared).

Each DIR is new, so nothing is resumed. The machine load (1-minute load average) before and after
each command is recorded with it: on a shared machine the wall times scale with it. Writes
``bench/results/commands.json``; the README's figures are this script's.

    .venv/bin/python bench/bench_commands.py [--reproduce]
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
CLI = str(Path(sys.executable).with_name("maglev-drake"))


def timed(cmd, cwd=None):
    load0 = os.getloadavg()[0]
    t0 = time.perf_counter()
    r = subprocess.run(cmd, cwd=cwd, capture_output=True, text=True)
    return {"command": " ".join(cmd), "wall_s": time.perf_counter() - t0, "exit": r.returncode,
            "loadavg_before": load0, "loadavg_after": os.getloadavg()[0]}


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--reproduce", action="store_true")
    args = ap.parse_args(argv)
    out = {}
    with tempfile.TemporaryDirectory() as tmp:
        subprocess.run([CLI, "forces", "--out", f"{tmp}/forces"], capture_output=True)  # warm
        out["table_sweep"] = timed([CLI, "sweep", "--out", f"{tmp}/table"])
        out["coupled_sweep"] = timed([CLI, "sweep", "--model", "coupled", "--out",
                                      f"{tmp}/coupled"])
        if args.reproduce:
            subprocess.run(["git", "clone", "-q", str(ROOT), f"{tmp}/clone"], check=True)
            out["reproduce_fresh_clone"] = timed(["make", "reproduce", f"OUT={tmp}/repro"],
                                                 cwd=f"{tmp}/clone")
    out["cpus"] = len(os.sched_getaffinity(0))
    (ROOT / "bench" / "results" / "commands.json").write_text(json.dumps(out, indent=1))
    print(json.dumps(out, indent=1))


if __name__ == "__main__":
    main()
