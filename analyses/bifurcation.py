"""The long runs of :mod:`maglev_drake.studies.bifurcation`: what the growing beat becomes,
8-40 m/s at 300 / 310 / 320 kAt, with the stability map's onset speeds.

1. The stability map (moving-frame model) over 8-40 m/s: onset speeds per MMF and mode.
2. The time-domain onset per MMF (free-vibration growth rates of the Drake model at the map's
   onset +- 0.4 m/s).
3. Beat runs at constant speed (``--duration`` s each, from the coupled trim + 0.5 mm): limit
   cycle, landing, decay; amplitudes; the Landau fit of the levitated growth.
4. Up and down in speed: one profile per MMF, 9 -> 16 m/s over 25 s and back to 9 m/s over
   25 s (the down leg continues from the up leg's state): the amplitude along v(t) on both legs
   (a longer ramp's record exceeds the memory budget: the line's coils are all state).

5. ``--near-onset``: one long run just above the onset (11 m/s, 310 kAt, 60 s): the growth
   rate against the amplitude up to the wheels (``near_onset.json``).

Writes ``analyses/results/bifurcation.json`` (all of it, dated) and
``analyses/results/bifurcation.nc`` (the beat runs' diagram). Takes ~20-30 min on the loaded
2-core machine.

    .venv/bin/python analyses/bifurcation.py [--duration 30] [--quick] [--onset-only]
        [--reuse-diagram]
"""

from __future__ import annotations

import argparse
import datetime
import json
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
OUT = ROOT / "analyses" / "results"
MMFS = (300.0, 310.0, 320.0)
SPEEDS = (8.0, 9.0, 10.0, 11.0, 12.0, 14.0, 17.0, 20.0, 25.0, 30.0, 35.0, 40.0)
RAMP = (9.0, 16.0, 25.0)   # v_low, v_high (m/s), seconds per leg
NEAR_ONSET = (11.0, 310.0, 60.0)   # v (m/s), MMF (kAt), duration (s): just above the onset


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--duration", type=float, default=30.0)
    ap.add_argument("--quick", action="store_true", help="3 speeds, 1 MMF (a smoke test)")
    ap.add_argument("--onset-only", action="store_true",
                    help="recompute the map's and the time-domain onsets into the stored JSON")
    ap.add_argument("--near-onset", action="store_true",
                    help="only the long run near the onset (11 m/s, 310 kAt, 60 s) into "
                         "near_onset.json")
    ap.add_argument("--reuse-diagram", action="store_true",
                    help="read the beat runs from the stored bifurcation.nc instead of running")
    args = ap.parse_args()
    from maglev_drake.config import load_config
    from maglev_drake.inputs import to_json
    from maglev_drake.studies import bifurcation as bf
    from maglev_drake.studies.stability import crossings, onset, stability_map

    cfg = load_config()
    if args.near_onset:
        started = datetime.datetime.now(datetime.timezone.utc).isoformat(timespec="seconds")
        r = bf.beat_run(cfg, *NEAR_ONSET)
        (OUT / "near_onset.json").write_text(to_json({"measured_utc": started, **r}, indent=1))
        print(r)
        return
    mmfs = MMFS[1:2] if args.quick else MMFS
    speeds = (10.0, 14.0, 20.0) if args.quick else SPEEDS
    t0 = time.perf_counter()
    started = datetime.datetime.now(datetime.timezone.utc).isoformat(timespec="seconds")
    smap = stability_map(cfg, np.arange(8.0, 40.5, 1.0), mmfs)
    map_onset = onset(smap, crossings(cfg, smap))
    print("map onset:", [(r["mmf_kat"], r["mode"], r["v_mps"]) for r in map_onset], flush=True)
    td = onsets(cfg, mmfs, map_onset, bf)
    if args.onset_only:
        stored = json.loads((OUT / "bifurcation.json").read_text())
        stored.update(map_onset=map_onset, time_domain_onset=td, onset_measured_utc=started)
        (OUT / "bifurcation.json").write_text(to_json(stored, indent=1))
        return
    if args.reuse_diagram:
        import xarray as xr

        with xr.open_dataset(OUT / "bifurcation.nc") as f:
            diagram = f.load()
        speeds, mmfs = diagram.v.values.tolist(), diagram.mmf.values.tolist()
    else:
        diagram = bf.bifurcation_diagram(cfg, speeds, mmfs, args.duration, progress=True)
        diagram.to_netcdf(OUT / "bifurcation.nc")
    out = {"measured_utc": started, "duration_s": float(diagram.attrs["duration_s"]),
           "map_onset": map_onset, "time_domain_onset": td,
           "map": {"v": smap.v.values.tolist(), "mmf": smap.mmf.values.tolist(),
                   "sigma_per_s": smap.sigma_per_s.values.tolist()},
           "diagram": {k: diagram[k].values.tolist() for k in diagram.data_vars},
           "speeds": list(speeds), "mmfs": list(mmfs), "ramps": []}
    (OUT / "bifurcation.json").write_text(to_json(out, indent=1))
    for m in mmfs:   # up 9 -> 16 m/s in 25 s, down again in 25 s: the record fits the budget
        r = bf.ramp_run_up_down(cfg, m, *RAMP)
        out["ramps"].append(r)
        print("ramp", m, r["summary"], flush=True)
        out["wall_s"] = time.perf_counter() - t0
        (OUT / "bifurcation.json").write_text(to_json(out, indent=1))
    print(f"wrote {OUT / 'bifurcation.json'} ({out['wall_s']:.0f} s)")


def onsets(cfg, mmfs, map_onset, bf) -> list:
    """Time-domain onset per MMF around the map's lowest onset (+- 0.4 m/s)."""
    td = []
    for m in mmfs:
        rows = [r for r in map_onset if r["mmf_kat"] == m and r["v_mps"] is not None]
        if rows:
            v_on = min(r["v_mps"] for r in rows)
            td.append(bf.onset_speed(cfg, m, v_on - 0.4, v_on + 0.4))
            print("time-domain onset:", td[-1], flush=True)
    return td


if __name__ == "__main__":
    main()
