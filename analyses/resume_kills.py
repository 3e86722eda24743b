"""Does a killed and resumed sweep give the uninterrupted sweep's results? (issue 9, item 3)

Runs ``maglev-drake sweep --out REF`` once, then ``--kills`` times: the same command into a new
folder, SIGKILLed (its whole process group) after a random delay, then run again to completion.
Every numeric field of every case (``wall_time`` excepted) of the resumed ``sweep.nc`` is
compared with the reference: the number of bitwise-identical sweeps and the largest relative
difference per field. Writes ``analyses/results/resume_kills.json``.

    .venv/bin/python analyses/resume_kills.py [--kills 6] [--model table] [--seed 0]
"""

from __future__ import annotations

import argparse
import json
import os
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
import xarray as xr

CLI = str(Path(sys.executable).with_name("maglev-drake"))
OUT = Path(__file__).resolve().parent / "results" / "resume_kills.json"


def sweep(out, model, kill_after=None):
    cmd = [CLI, "sweep", "--model", model, "--out", str(out)]
    proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                            start_new_session=True)
    t0 = time.perf_counter()
    if kill_after is None:
        proc.wait()
        return time.perf_counter() - t0
    try:
        proc.wait(timeout=kill_after)
    except subprocess.TimeoutExpired:
        os.killpg(proc.pid, signal.SIGKILL)
        proc.wait()
    return time.perf_counter() - t0


def numeric(ds):
    return {k: ds[k].values for k in ds.data_vars
            if ds[k].dtype.kind == "f" and k != "wall_time"}


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--kills", type=int, default=6)
    ap.add_argument("--model", default="table", choices=["table", "coupled"])
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args(argv)
    rng = np.random.default_rng(args.seed)
    runs = []
    with tempfile.TemporaryDirectory() as tmp:
        wall = sweep(Path(tmp) / "ref", args.model)
        ref = numeric(xr.open_dataset(Path(tmp) / "ref" / "sweep.nc").load())
        for k in range(args.kills):
            out = Path(tmp) / f"kill{k}"
            delay = float(rng.uniform(0.3, 0.9) * wall)
            sweep(out, args.model, kill_after=delay)
            done = len(list((out / "cases").glob("*.json")))
            sweep(out, args.model)
            got = numeric(xr.open_dataset(out / "sweep.nc").load())
            rel = {name: float(np.nanmax(np.abs(got[name] - a)
                                         / np.maximum(np.abs(a), np.finfo(float).tiny),
                                         initial=0.0))
                   for name, a in ref.items()}
            same = all(np.array_equal(got[n], a, equal_nan=True) for n, a in ref.items())
            runs.append({"kill_after_s": delay, "cases_done_at_kill": done, "bitwise": same,
                         "max_rel_diff": max(rel.values()), "max_rel_diff_per_field": rel})
            print(f"kill {k}: after {delay:.1f} s, {done} cases done, bitwise {same}, "
                  f"max rel diff {max(rel.values()):.3g}", flush=True)
    result = {"model": args.model, "uninterrupted_wall_s": wall, "kills": len(runs),
              "bitwise_identical": sum(r["bitwise"] for r in runs),
              "max_rel_diff": max((r["max_rel_diff"] for r in runs), default=0.0), "runs": runs}
    OUT.write_text(json.dumps(result, indent=1, allow_nan=False))
    print(json.dumps({k: v for k, v in result.items() if k != "runs"}, indent=1))


if __name__ == "__main__":
    main()
