"""The near-onset study of :mod:`maglev_drake.studies.bifurcation` at 310 kAt (issue 25):
the band of converged limit cycles above the onset, how it ends, the amplitude law from
converged cycles only, two starts, and up/down speed ramps at two rates.

1. The stability map's onset at the MMF (moving-frame model, 0.05 m/s grid around it).
2. A fine grid of constant-speed runs (``--v``, default from the onset rounded to 0.02 m/s,
   -0.08 to +0.36 m/s every 0.02 m/s: 9.86-10.30 m/s at 310 kAt,
   ``--duration`` s each, default 1500), on the compiled engine and the endless line
   (:func:`maglev_drake.studies.bifurcation_run.run_study`, resumable in ``--work``), from the
   trim + 1 mm and from a large start (trim + 8 mm + 12 mrad, about a cycle's extremes at
   10.1 m/s).
3. The amplitude law (:func:`maglev_drake.studies.bifurcation.amplitude_law`) from the
   converged cycles, its fit and residual, and the verdict.
4. Up and down ramps across the band (:func:`ramp`), each from the large start held at its
   first speed until on the cycle, at two rates: the ramp is slow enough where the two rates
   give the same amplitude against speed (their largest difference is reported, at speeds
   0.05 m/s or more above the onset: nearer, the relaxation time diverges and no ramp is slow
   enough); hysteresis shows as a different amplitude on the two legs at the same speed
   (``up_down``: the slower legs compared) or a landing on one leg only; a third ramp starts
   landed beyond the band's end and comes down: its last wheel contact against the band's end
   (the landed state persisting below it is hysteresis).
5. From the state that ramp ended in (on its wheels, at rest), constant-speed runs at
   :data:`CONTACT_SPEEDS` (:func:`contact_runs`): a wheel contact that persists where the trim
   starts decay or settle on a cycle is a coexisting attractor.

Writes ``analyses/results/bifurcation_310.json`` (dated) and ``bifurcation_310.nc`` (the
grid from the small start); ~10-15 min on the shared 2-core machine.

    .venv/bin/python analyses/bifurcation.py [--mmf 310] [--v 9.86:10.30:0.02]
        [--duration 1500] [--workers 2] [--work /tmp/bifurcation_310] [--no-ramps]

The ramps' speeds (:data:`RAMPS`) are those of 310 kAt: at another MMF run with
``--no-ramps`` (``bifurcation_300.json``, ``bifurcation_320.json``).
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
STARTS = ("trim+1mm", "trim+8mm+12mrad")
# ramps: (v_from, v_to, hold s, ramp s), each from the large start (the hold puts it on the
# cycle) and also at twice the ramp time
# (the third starts landed, beyond the band's end: does the rocking on the wheels persist below
# it on the way down?)
RAMPS = ((10.00, 10.30, 400.0, 800.0), (10.20, 9.80, 300.0, 800.0),
         (10.30, 9.80, 300.0, 800.0))
RAMP_WINDOW_S = 10.0   # amplitude windows along a ramp (s)
CONTACT_SPEEDS = (9.86, 9.94, 10.0, 10.1, 10.2)   # runs from the landed ramp's end state
RAMP_BIN_MPS = 0.05    # speed bins in which the two rates are compared
# bins compared only this far above the onset: there the relaxation time 1 / |2 sigma| diverges
# and no ramp is slow enough
RAMP_ABOVE_ONSET_MPS = 0.05


def ramp(cfg, mmf_kat: float, v_from: float, v_to: float, hold_s: float, ramp_s: float,
         start: str) -> dict:
    """One ramp on the compiled engine and the endless line: ``hold_s`` s at ``v_from`` (from
    ``start``), then linearly to ``v_to`` in ``ramp_s`` s; the pitch amplitude (half
    peak-to-peak of the coil-period average, the study's definition, over windows of
    :data:`RAMP_WINDOW_S`) against the window's mean speed, and the first wheel contact."""
    from maglev_drake.speed_profile import SpeedProfile
    from maglev_drake.studies import bifurcation as bf
    from maglev_drake.studies.simulate import RunOptions, run_vehicle
    from maglev_drake.studies.stability import coupled_trim
    from maglev_drake.vehicle_model import describe

    rc = bf.run_config(cfg)
    prof = SpeedProfile.from_points("ramp", [(0.0, v_from), (hold_s, v_from),
                                             (hold_s + ramp_s, v_to)], rc)
    s, trim = bf.parse_start(start), coupled_trim(rc, v_from, mmf_kat)
    z0 = 1e3 * trim["z_m"] + s["dz_mm"]
    run = run_vehicle(describe(rc, "coupled", 3, profile=prof, engine="compiled"), mmf_kat,
                      z0, hold_s + ramp_s,
                      RunOptions(pitch0_mrad=1e3 * trim["pitch_rad"] + s["dpitch_mrad"]))
    ds = run.dataset
    t = ds.time.values
    tm, pbar = bf.coil_average(t, ds.pitch.values, rc.ground.pitch / max(v_from, v_to))
    wm, wa = bf.window_amplitudes(tm, pbar, RAMP_WINDOW_S)
    touch = (ds.wheel_force.values > 0) & (t > t[0])
    t_land = float(t[np.argmax(touch)]) if touch.any() else None
    t_last = float(t[touch][-1]) if touch.any() else None
    keep = wm > hold_s
    return {"v_from": v_from, "v_to": v_to, "hold_s": hold_s, "ramp_s": ramp_s,
            "rate_mps2": (v_to - v_from) / ramp_s, "start": start,
            "v_mps": prof.speed(wm[keep]).tolist(), "pitch_amp_mrad": (1e3 * wa[keep]).tolist(),
            "t_landing_s": t_land, "v_landing_mps": None if t_land is None else
            float(prof.speed(t_land)), "v_last_contact_mps": None if t_last is None else
            float(prof.speed(t_last)), "z_end_mm": 1e3 * float(ds.z.values[-1]),
            "pitch_end_mrad": 1e3 * float(ds.pitch.values[-1]), "status": run.status,
            "wall_time_s": run.wall_time}


def binned(r: dict, v_min: float) -> dict:
    """Bin index -> mean amplitude of one ramp's windows at v >= ``v_min``, before it lands."""
    v, amp = np.asarray(r["v_mps"]), np.asarray(r["pitch_amp_mrad"])
    ok = v >= v_min
    if r["v_landing_mps"] is not None:
        ok &= (v - r["v_landing_mps"]) * np.sign(r["rate_mps2"]) < 0
    k = np.floor(v[ok] / RAMP_BIN_MPS + 1e-9).astype(int)
    return {int(j): float(amp[ok][k == j].mean()) for j in np.unique(k)}


def largest_difference(a: dict, b: dict, v_min: float) -> dict:
    """Two ramps compared in :data:`RAMP_BIN_MPS` speed bins at v >= ``v_min``: the largest
    relative difference of their bin-mean amplitudes, the bins compared and its speed."""
    ba, bb = binned(a, v_min), binned(b, v_min)
    diffs = {j: abs(ba[j] - bb[j]) / max(ba[j], bb[j]) for j in sorted(set(ba) & set(bb))
             if max(ba[j], bb[j]) > 0}
    j = max(diffs, key=diffs.get) if diffs else None
    return {"bins": len(diffs), "max_rel_diff": None if j is None else diffs[j],
            "at_v_mps": None if j is None else (j + 0.5) * RAMP_BIN_MPS,
            "v_landing_mps": [a["v_landing_mps"], b["v_landing_mps"]]}


def contact_runs(cfg, args, landed: dict) -> list:
    """Constant-speed runs (:data:`CONTACT_SPEEDS`, ``--duration`` s) from the state the
    landed down-ramp ended in (its z and pitch, at rest): does the wheel contact persist at
    speeds where the trim starts decay or settle on a cycle (coexisting attractors)?"""
    from maglev_drake.studies import bifurcation as bf

    start = {"kind": "file", "z0_mm": landed["z_end_mm"], "pitch0_mrad": landed["pitch_end_mrad"]}
    rows = []
    for v in CONTACT_SPEEDS:
        r = bf.speed_run(cfg, v, args.mmf, args.duration, start)
        rows.append({k: r.get(k) for k in (*bf.ENTRY, "t_last_contact_s", "start", "status")})
        print("contact start", v, r["outcome"], r["t_last_contact_s"], flush=True)
    return rows


def onset_at(cfg, mmf_kat: float) -> float | None:
    """The stability map's lowest onset speed at ``mmf_kat`` (9.6-10.4 m/s, 0.1 m/s grid)."""
    from maglev_drake.studies.stability import crossings, onset, stability_map

    ds = stability_map(cfg, np.arange(9.6, 10.41, 0.1), [mmf_kat])
    rows = [r for r in onset(ds, crossings(cfg, ds)) if r["v_mps"] is not None]
    return min(r["v_mps"] for r in rows) if rows else None


def grid(cfg, args, work: Path, v_on: float) -> dict:
    """The constant-speed runs from both starts: {start: results}."""
    from maglev_drake.studies import bifurcation as bf
    from maglev_drake.studies.bifurcation_run import run_study
    from maglev_drake.studies.sweep import parse_range

    if args.v is None:
        lo = 0.02 * round(v_on / 0.02)
        args.v = f"{lo - 0.08:.2f}:{lo + 0.36:.2f}:0.02"
    speeds = parse_range(args.v, "--v", 0.0, np.inf)
    out = {}
    for s in STARTS:
        res = run_study(cfg, work / s, speeds, args.mmf, args.duration, bf.parse_start(s),
                        args.workers)
        out[s] = res
        print(s, [(r["v_mps"], r["outcome"], r.get("pitch_amp_mrad")) for r in res], flush=True)
    return out


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--mmf", type=float, default=310.0)
    ap.add_argument("--v", default=None, help="START:STOP:STEP (default: the map's onset, "
                    "rounded to 0.02 m/s, -0.08 to +0.36 m/s every 0.02 m/s)")
    ap.add_argument("--duration", type=float, default=1500.0)
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--work", default=None, help="case folder (default /tmp/bifurcation_MMF)")
    ap.add_argument("--no-ramps", action="store_true")
    args = ap.parse_args()
    from maglev_drake.config import load_config
    from maglev_drake.inputs import to_json
    from maglev_drake.studies import bifurcation as bf
    from maglev_drake.em.force_tables import save_atomic

    cfg, t0 = load_config(), time.perf_counter()
    started = datetime.datetime.now(datetime.timezone.utc).isoformat(timespec="seconds")
    v_on = onset_at(cfg, args.mmf)
    print("map onset", v_on, flush=True)
    runs = grid(cfg, args, Path(args.work or f"/tmp/bifurcation_{args.mmf:g}"), v_on)
    both = [r for res in runs.values() for r in res]
    out = {"measured_utc": started, "mmf_kat": args.mmf, "duration_s": args.duration,
           "map_onset_mps": v_on, "definitions": bf.definitions(), "starts": list(STARTS),
           "runs": {s: [{k: r.get(k) for k in (*bf.ENTRY, "z_shift_mm", "wheel_gap_mm", "status")}
                        for r in res] for s, res in runs.items()},
           "law": bf.amplitude_law(both, v_on),
           "law_small_start": bf.amplitude_law(runs[STARTS[0]], v_on), "ramps": []}
    name = f"bifurcation_{args.mmf:g}"
    save_atomic(bf.to_dataset(runs[STARTS[0]], {"mmf_kat": args.mmf, "measured_utc": started,
                                                **bf.definitions()}), OUT / f"{name}.nc")
    (OUT / f"{name}.json").write_text(to_json(out, indent=1))
    v_min = v_on + RAMP_ABOVE_ONSET_MPS
    for leg in ([] if args.no_ramps else RAMPS):
        pair = [ramp(cfg, args.mmf, *leg[:3], k * leg[3], STARTS[1]) for k in (1, 2)]
        out["ramps"].append({"runs": pair, "agreement": largest_difference(*pair, v_min)})
        print("ramp", leg, out["ramps"][-1]["agreement"], flush=True)
        (OUT / f"{name}.json").write_text(to_json(out, indent=1))
    if len(out["ramps"]) >= 2:   # the slower up leg against the slower down leg
        out["up_down"] = largest_difference(out["ramps"][0]["runs"][1],
                                            out["ramps"][1]["runs"][1], v_min)
    if len(out["ramps"]) == 3:
        out["contact_start"] = contact_runs(cfg, args, out["ramps"][2]["runs"][1])
    out["wall_s"] = time.perf_counter() - t0
    (OUT / f"{name}.json").write_text(to_json(out, indent=1))
    print(f"wrote {OUT / name}.json ({out['wall_s']:.0f} s)")


if __name__ == "__main__":
    main()
