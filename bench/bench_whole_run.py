"""Cost of the whole-run scenario (landing wheels, speed profile) against the plain coupled run,
in ONE process, runs interleaved so that the ratios are taken pair by pair (the machine's speed
drifts 2-4x when it is shared; issue 17 asks <= 1.3x).

Three 20 s coupled runs at 310 kAt, each on the same 4000 fixed 5 ms RK5 steps:

* ``plain``: 14 m/s from 40 mm, the diagram without wheels (``build_coupled_diagram(...,
  wheels=False)``: the coupled model before the wheels);
* ``wheels``: the same run with the landing wheels (today's constant-speed coupled run);
* ``profile``: ``--profile 0:0,6:14,14:14,20:0`` from rest on the wheels (wheels and the
  feed-forward propulsion source; it lands on its wheels repeatedly).

Per run: the integration's wall time (``stats["integration_s"]``), its steps and the whole
call's wall time. The plain run leaves the coupling's range (no wheels: it falls through the
wheel height to +160 mm) at ~14 s, so the ratios are of the integration's wall time PER STEP
(the steps are the same fixed 5 ms). Writes ``bench/results/whole_run.json`` with the date and
time of measurement, every pair's figures and the median ratios.

    .venv/bin/python bench/bench_whole_run.py [--pairs 5]
    .venv/bin/python bench/bench_whole_run.py --command [--baseline PATH/maglev-drake] [--pairs 5]

``--command``: the whole compiled run as a command, ``maglev-drake simulate --model coupled
--profile 0:0,6:14,14:14,20:0 --duration 20 --mmf 310 --engine compiled --json`` (start-up,
imports, run, record, summary), in turn with the same command of ``--baseline`` (another
checkout's ``maglev-drake``, e.g. main's; default ``maglev-drake --version``, the floor of any
command): wall and CPU seconds, medians and the median pairwise ratio
(``bench_engine_commands.paired``); written to bench/results/speed_commands.json under
``"whole_run"`` (target <= 2 s).
"""

from __future__ import annotations

import argparse
import datetime
import functools
import json
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
OUT = ROOT / "bench" / "results" / "whole_run.json"


def command(baseline: str | None, rounds: int) -> dict:
    """The whole compiled run as a command against ``baseline`` (module docstring)."""
    from bench_engine_commands import CLI, WHOLE_RUN, paired, record_speed

    ours = [*WHOLE_RUN, "--engine", "compiled"]
    theirs = ours if baseline else ["--version"]
    res = paired(lambda i: ours, lambda i: theirs, rounds, baseline or CLI)
    return record_speed("whole_run", {"cli": CLI, "baseline": baseline or "--version", **res})


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--pairs", type=int, default=5)
    ap.add_argument("--command", action="store_true", help="the whole compiled run command")
    ap.add_argument("--baseline", default=None, help="--command: the other maglev-drake")
    args = ap.parse_args()
    if args.command:
        print(json.dumps(command(args.baseline, args.pairs), indent=1))
        return
    from maglev_drake.config import load_config
    from maglev_drake.dynamics import builders
    from maglev_drake.speed_profile import SpeedProfile
    from maglev_drake.studies.simulate import simulate

    cfg = load_config()
    profile = SpeedProfile.parse("--profile", "0:0,6:14,14:14,20:0", cfg)
    with_wheels = builders.build_coupled_diagram

    def run(kind):
        builders.build_coupled_diagram = (functools.partial(with_wheels, wheels=False)
                                          if kind == "plain" else with_wheels)
        try:
            if kind == "profile":
                r = simulate(cfg, "coupled", 14.0, 310.0, None, 20.0, profile=profile)
            else:
                r = simulate(cfg, "coupled", 14.0, 310.0, 40.0, 20.0)
        finally:
            builders.build_coupled_diagram = with_wheels
        return {"integration_s": r.stats["integration_s"], "wall_s": r.wall_time,
                "steps": r.stats["steps"], "status": r.status}

    run("plain")   # warm-up: numba caches, coupling table
    rows = []
    started = datetime.datetime.now(datetime.timezone.utc).isoformat(timespec="seconds")
    for _ in range(args.pairs):
        row = {k: run(k) for k in ("plain", "wheels", "profile")}
        rows.append(row)
        print({k: round(v["integration_s"], 3) for k, v in row.items()})
    def per_step(r):
        return r["integration_s"] / r["steps"]

    ratio = {k: float(np.median([per_step(r[k]) / per_step(r["plain"]) for r in rows]))
             for k in ("wheels", "profile")}
    out = {"measured_utc": started,
           "finished_utc": datetime.datetime.now(datetime.timezone.utc).isoformat(
               timespec="seconds"),
           "what": "20 s coupled runs at 310 kAt: integration wall time, pairs interleaved",
           "median_per_step_integration_ratio_vs_plain": ratio, "pairs": rows}
    OUT.write_text(json.dumps(out, indent=1) + "\n")
    print(json.dumps(ratio))


if __name__ == "__main__":
    main()
