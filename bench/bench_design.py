"""Bench of `maglev-drake design`: a 20 x 20 two-variable map over 10:30:2 m/s (issue 16).

Runs the whole command (a fresh output folder, so no point is reused) with all local cores,
next to `stability --v 10:30:2` of the reference vehicle as the same-process-phase baseline
(one design point's work), and writes bench/results/design.json with the wall times, their
ratio, the machine's load average and the time of measurement.

    .venv/bin/python bench/bench_design.py [--n 20]
"""

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from datetime import datetime, timezone
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
EXE = str(Path(sys.executable).with_name("maglev-drake"))


def timed(cmd):
    t0 = time.perf_counter()
    subprocess.run(cmd, check=True, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    return time.perf_counter() - t0


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--n", type=int, default=20)
    args = ap.parse_args()
    n = args.n
    load0 = os.getloadavg()
    start = datetime.now(timezone.utc).isoformat(timespec="seconds")
    base = timed([EXE, "stability", "--v", "10:30:2", "--mmf", "310", "--json"])
    with tempfile.TemporaryDirectory() as d:
        cmd = [EXE, "design", "--vary", f"bogie_spacing=0.36:1.14:{n}",
               "--vary", f"ground.time_constant=0.015:0.050:{n}", "--v", "10:30:2",
               "--mmf", "310", "--out", d, "--json"]
        wall = timed(cmd)
        summ = json.loads(subprocess.run([EXE, "design"] + cmd[2:], check=True,
                                         capture_output=True, text=True).stdout)
    out = {"measured_utc": start, "cores": len(os.sched_getaffinity(0)),
           "load_average_start": load0, "load_average_end": os.getloadavg(),
           "command": " ".join(["maglev-drake"] + cmd[1:-3] + ["--out", "DIR", "--json"]),
           "points": n * n, "speeds": 11, "design_wall_s": round(wall, 2),
           "stability_10_30_2_wall_s": round(base, 2),
           "design_over_stability": round(wall / base, 2),
           "per_point_core_s": round(wall * len(os.sched_getaffinity(0)) / (n * n), 3),
           "limit_s": 900, "best": summ["best"]}
    (ROOT / "bench" / "results" / "design.json").write_text(json.dumps(out, indent=1))
    print(json.dumps({k: v for k, v in out.items() if k != "best"}, indent=1))


if __name__ == "__main__":
    main()
