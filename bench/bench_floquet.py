"""Floquet modes of the coupled model: timing, step convergence, free-vibration check, skyhook cure.

1. Headline point (14 m/s, 310 kAt): wall time of ``floquet_modes`` first in the process (force
   tables from the cache, the coupling spline built) and again (warm); the same process's 10 s
   coupled ``simulate`` run as the baseline (ratio), and the machine load.
2. Step convergence: the default RK5 step (T / N, N >= 8, <= 5 ms) against T / 20 at the
   headline point, and at 100 m/s the time-domain model's 5 ms (N = 1) against N = 8 and 16.
3. Free vibration, 20 s from the kicked orbit (0.1 mm, 0.1 mrad), fitted, against Floquet at
   several speeds (issue 8, item 3).
4. Skyhook dampers: the smallest c (bisection to 1 N s/m) with zeta >= 2 % for both modes at
   the headline point; Floquet and a 20 s free vibration with ``C_CURE``; and the headline run
   of ``maglev-drake simulate --model coupled`` (10 s from z(0) = 40 mm) without and with it:
   envelope growth rates and the damper's mean and peak power.

    .venv/bin/python bench/bench_floquet.py        # writes bench/results/floquet.json
"""

from __future__ import annotations

import json
import os
import time
from pathlib import Path

from maglev_drake.config import load_config
from maglev_drake.studies.floquet import floquet_modes
from maglev_drake.studies.free_vibration import free_vibration
from maglev_drake.studies.simulate import run_summary, simulate

V, MMF = 14.0, 310.0
SPEEDS = (9.5, 10.0, 14.0, 20.0, 25.0)
C_CURE = 450.0   # tests/test_floquet.py
OUT = Path(__file__).resolve().parent / "results" / "floquet.json"


def modes(res):
    return [{k: m[k] for k in ("mode", "f_hz", "sigma_per_s", "zeta")} for m in res.modes]


def main():
    cfg = load_config(None)
    out = {"load_average_start": os.getloadavg()}
    t = time.perf_counter()
    first = floquet_modes(cfg, V, MMF)
    cold = time.perf_counter() - t
    t = time.perf_counter()
    warm = floquet_modes(cfg, V, MMF)
    warm_s = time.perf_counter() - t
    t = time.perf_counter()
    run_summary(simulate(cfg, "coupled", V, MMF, 40.0, 10.0))
    sim_s = time.perf_counter() - t
    fine = floquet_modes(cfg, V, MMF, max_step=first.period_s / 20)
    T100 = cfg.ground.pitch / 100.0
    high = [{"steps_per_period": r.steps_per_period, "modes": modes(r)}
            for r in (floquet_modes(cfg, 100.0, MMF, max_step=step)
                      for step in (0.005, T100 / 8, T100 / 16))]
    print(f"100 m/s: {high}", flush=True)
    out["headline"] = {
        "v_mps": V, "mmf_kat": MMF, "first_call_s": cold, "warm_call_s": warm_s,
        "period_runs": warm.period_runs, "newton_iterations": warm.newton_iterations,
        "simulate_coupled_10s_s": sim_s, "warm_over_simulate": warm_s / sim_s,
        "result": first.to_dict(),
        "step_convergence": {"steps_per_period": [first.steps_per_period, fine.steps_per_period],
                             "modes": [modes(first), modes(fine)],
                             "v_100_mps": high}}
    print(f"headline: first {cold:.2f} s, warm {warm_s:.2f} s ({warm.period_runs} one-period "
          f"runs); 10 s simulate {sim_s:.2f} s; modes {modes(first)}; T/20: {modes(fine)}",
          flush=True)
    rows = []
    for v in SPEEDS:
        fl = first if v == V else floquet_modes(cfg, v, MMF)
        fv = free_vibration(cfg, v, MMF, duration=20.0, floquet=fl)
        rows.append({"v_mps": v, "mmf_kat": MMF, "trim": fl.trim, "floquet": modes(fl),
                     "free_vibration": fv.modes, "free_vibration_wall_s": fv.wall_time_s,
                     "df_rel": [b["f_hz"] / a["f_hz"] - 1 for a, b in zip(fl.modes, fv.modes)],
                     "dsigma_rel": [b["sigma_per_s"] / a["sigma_per_s"] - 1
                                    for a, b in zip(fl.modes, fv.modes)]})
        print(f"v = {v:g}: Floquet {modes(fl)}; free vibration {fv.modes} "
              f"({fv.wall_time_s:.1f} s)", flush=True)
    out["free_vibration"] = rows

    lo, hi = 0.0, 1000.0   # min zeta of the two modes: < 2 % at lo, >= 2 % at hi
    while hi - lo > 1.0:
        c = 0.5 * (lo + hi)
        zmin = min(m["zeta"] for m in floquet_modes(cfg, V, MMF, damping=c).modes)
        lo, hi = (c, hi) if zmin < 0.02 else (lo, c)
    cured = floquet_modes(cfg, V, MMF, damping=C_CURE)
    fv = free_vibration(cfg, V, MMF, C_CURE, duration=20.0, floquet=cured)
    runs = {}
    for c in (0.0, C_CURE):
        s = run_summary(simulate(cfg, "coupled", V, MMF, 40.0, 10.0, damping=c))
        runs[str(c)] = {k: s[k] for k in ("z_amp", "pitch_amp", "envelope_rate_per_s",
                                            "damper_power_mean_w", "damper_power_peak_w",
                                            "joule_power_mean_w") if k in s}
    out["skyhook"] = {"c_min_zeta_2pct": hi, "c_cure": C_CURE, "floquet": modes(cured),
                      "free_vibration": fv.modes, "headline_run_10s_z0_40mm": runs}
    print(f"skyhook: c_min = {hi:.0f} N s/m; c = {C_CURE:g}: Floquet {modes(cured)}; free "
          f"vibration {fv.modes}; 10 s runs {runs}", flush=True)
    out["load_average_end"] = os.getloadavg()
    OUT.write_text(json.dumps(out, indent=1, allow_nan=False) + "\n")
    print(f"wrote {OUT}")


if __name__ == "__main__":
    main()
