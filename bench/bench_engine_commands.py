"""Whole commands where a user waits, each paired against the Drake engine and the floor.

Each figure is a fresh process (start-up and imports included), run in turn with its pair
(A B A B ..., the machine's speed drifts): wall seconds and CPU seconds (user + sys of the
command and of the processes it waited for, ``resource.getrusage``: a sweep's workers, children
of its fork server, may be left out), medians over ``--rounds`` and the median of the pairwise
ratios A/B. The pairs:

* ``config_typo``: ``simulate --config BAD.toml`` (``[vehicle] mas = 3``) against the floor
  ``maglev-drake --version`` (target: reported in <= 1.5 s);
* ``whole_run``: ``simulate --model coupled --profile 0:0,6:14,14:14,20:0 --duration 20
  --mmf 310 --json``, ``--engine compiled`` against ``--engine drake`` and against the floor
  (target <= 2 s compiled);
* ``whole_run_lqg``: the same whole run with the LQG controller (``[control]`` ``enabled =
  true``, ``kind = "lqg"``, ideal sensors), compiled against drake;
* ``sweep``: ``sweep --model coupled --out DIR`` (189 cases x 10 s), compiled against drake
  (target <= 15 s compiled), and the largest relative difference of their metrics
  (``metrics_max_rel_diff``); ``--sweep-z0 30:50:10`` runs a 27-case grid instead;
* ``montecarlo``: ``montecarlo --n N --coil-offsets-mm 1 --v 14 --mmf 310 --duration 10 --out
  DIR``, compiled against drake.

The 1-minute load average before and after each pair is recorded: on the shared 2-core machine
the wall times scale with it (quote the CPU seconds and the ratios). Updates
``bench/results/engine_commands.json`` (the pairs run, and ``date``; the others kept).

    .venv/bin/python bench/bench_engine_commands.py [--rounds 3]
        [--only whole_run,whole_run_lqg,sweep] [--sweep-z0 30:50:1] [--mc-n 20]
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
CLI = str(Path(sys.executable).with_name("maglev-drake"))
WHOLE_RUN = ["simulate", "--model", "coupled", "--profile", "0:0,6:14,14:14,20:0",
             "--duration", "20", "--mmf", "310", "--json"]


def timed(argv, cli: str = CLI) -> dict:
    """Wall and CPU seconds (this run's children) and the exit status of ``cli argv``."""
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    t0 = time.perf_counter()
    r = subprocess.run([cli, *argv], capture_output=True, text=True)
    wall = time.perf_counter() - t0
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
    return {"wall_s": wall, "cpu_s": cpu, "exit": r.returncode}


def paired(make_a, make_b, rounds: int, cli_b: str = CLI) -> dict:
    """A and B in turn ``rounds`` times (``make_x(i)`` -> argv; B run by ``cli_b``, another
    checkout's maglev-drake for a before/after pair); medians and the median ratio."""
    load0 = os.getloadavg()[0]
    runs = [(timed(make_a(i)), timed(make_b(i), cli_b)) for i in range(rounds)]
    out = {"date": time.strftime("%Y-%m-%d %H:%M UTC", time.gmtime()), "a": make_a(0),
           "b": make_b(0), "rounds": rounds, "loadavg_before": load0,
           "loadavg_after": os.getloadavg()[0],
           "exit": sorted({(a["exit"], b["exit"]) for a, b in runs})}
    for field in ("wall_s", "cpu_s"):
        out[field] = {"a": statistics.median(a[field] for a, _ in runs),
                      "b": statistics.median(b[field] for _, b in runs),
                      "ratio": statistics.median(a[field] / b[field] for a, b in runs)}
    return out


def record_speed(key: str, res: dict) -> dict:
    """``res`` under ``key`` in bench/results/speed_commands.json (the other keys kept)."""
    out = ROOT / "bench" / "results" / "speed_commands.json"
    kept = json.loads(out.read_text()) if out.exists() else {}
    out.write_text(json.dumps({**kept, key: res}, indent=1) + "\n")
    return res


def sweep_agreement(a: Path, b: Path) -> float:
    """The largest relative difference, over every case and float metric, between two
    ``sweep.nc`` (relative to each metric's largest magnitude; ``wall_time`` left out)."""
    import numpy as np
    import xarray as xr

    with xr.open_dataset(a) as da, xr.open_dataset(b) as db:
        worst = 0.0
        for name, x in da.data_vars.items():
            if x.dtype.kind != "f" or name == "wall_time":
                continue
            u, w = x.values, db[name].values
            scale = np.nanmax(np.abs(w)) if np.isfinite(w).any() else 0.0
            if scale > 0:
                worst = max(worst, float(np.nanmax(np.abs(u - w)) / scale))
        return worst


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--rounds", type=int, default=3)
    ap.add_argument("--only", default="config_typo,whole_run,whole_run_lqg,montecarlo,sweep")
    ap.add_argument("--sweep-z0", default="30:50:1",
                    help="the sweep's --z0-mm (default: the 189 cases)")
    ap.add_argument("--mc-n", type=int, default=20, help="lines of the Monte Carlo (default 20)")
    args = ap.parse_args(argv)
    only = set(args.only.split(","))
    floor = lambda i: ["--version"]  # noqa: E731
    res = {"date": time.strftime("%Y-%m-%d %H:%M UTC", time.gmtime()),
           "cpus": len(os.sched_getaffinity(0))}
    subprocess.run([CLI, "simulate", "--model", "coupled", "--engine", "compiled",
                    "--duration", "0.1"], capture_output=True)      # warm: numba's cache
    with tempfile.TemporaryDirectory() as tmp:
        bad = Path(tmp) / "bad.toml"
        bad.write_text("[vehicle]\nmas = 3\n")
        if "config_typo" in only:
            res["config_typo_vs_floor"] = paired(
                lambda i: ["simulate", "--config", str(bad)], floor, args.rounds)
        if "whole_run" in only:
            res["whole_run_vs_floor"] = paired(
                lambda i: [*WHOLE_RUN, "--engine", "compiled"], floor, args.rounds)
            res["whole_run_vs_drake"] = paired(
                lambda i: [*WHOLE_RUN, "--engine", "compiled"],
                lambda i: [*WHOLE_RUN, "--engine", "drake"], args.rounds)
        if "whole_run_lqg" in only:
            lqg = Path(tmp) / "lqg.toml"
            lqg.write_text('[control]\nenabled = true\nkind = "lqg"\n')
            run = [*WHOLE_RUN, "--config", str(lqg)]
            res["whole_run_lqg_vs_drake"] = paired(lambda i: [*run, "--engine", "compiled"],
                                                   lambda i: [*run, "--engine", "drake"],
                                                   args.rounds)
        if "montecarlo" in only:
            mc = ["montecarlo", "--n", str(args.mc_n), "--coil-offsets-mm", "1", "--v", "14",
                  "--mmf", "310", "--duration", "10"]
            res["montecarlo_vs_drake"] = paired(
                lambda i: [*mc, "--engine", "compiled", "--out", f"{tmp}/mc-c{i}"],
                lambda i: [*mc, "--engine", "drake", "--out", f"{tmp}/mc-d{i}"], 1)
        if "sweep" in only:
            sw = ["sweep", "--model", "coupled", "--z0-mm", args.sweep_z0]
            res["sweep_vs_drake"] = paired(
                lambda i: [*sw, "--engine", "compiled", "--out", f"{tmp}/sw-c{i}"],
                lambda i: [*sw, "--engine", "drake", "--out", f"{tmp}/sw-d{i}"], 1)
            res["sweep_vs_drake"]["metrics_max_rel_diff"] = sweep_agreement(
                Path(tmp) / "sw-c0" / "sweep.nc", Path(tmp) / "sw-d0" / "sweep.nc")
    print(json.dumps(res, indent=1))
    out = ROOT / "bench" / "results" / "engine_commands.json"
    kept = json.loads(out.read_text()) if out.exists() else {}   # the pairs not run this time
    out.write_text(json.dumps({**kept, **res}, indent=1) + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
