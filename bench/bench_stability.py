"""Benchmark: the stability study from H(Omega) (issue 8).

    python bench/bench_stability.py

* ``headline_s``: one operating point (coupled trim + both modes, 14 m/s, 310 kAt) in this
  process, with the coupling grid already cached on disk (``headline_cold_grid_s``: the grid
  built first, an empty cache folder). Target <= 5 s.
* ``map_s``: the map for one MMF (310 kAt) over 47 speeds 8..100 m/s, re-trimmed at each speed,
  and ``map_onset_s`` the same plus the onset search (levitation speed and sign changes by
  bisection to 0.05 m/s). Target <= 60 s.
* Baseline in the same process: Drake ``Linearize`` of the mean-force model at the same point
  (``studies.modes.linearize_modes``, the paper's quasi-static modes), ``baseline_s``.

The machine is shared: the 1-minute load average before and after is recorded. Whole-command
wall times: ``/usr/bin/time .venv/bin/maglev-drake stability --v 14 --mmf 310 --json``.
Writes bench/results/stability.json.
"""

import json
import os
import tempfile
import time
from pathlib import Path

import numpy as np


def timed(f, *a, **k):
    t0 = time.perf_counter()
    out = f(*a, **k)
    return out, time.perf_counter() - t0


def main():
    load0 = os.getloadavg()[0]
    with tempfile.TemporaryDirectory() as d:
        os.environ["MAGLEV_DRAKE_CACHE"] = d       # an empty cache: the first call builds the grid
        from maglev_drake.config import load_config
        from maglev_drake.dynamics.mean_levitation import curves_for
        from maglev_drake.em import harmonic_response as hr
        from maglev_drake.studies import stability as st
        from maglev_drake.studies.modes import linearize_modes

        cfg = load_config()
        _, t_cold = timed(st.harmonic_modes, cfg, 14.0, 310.0)
        hr.coupling_grid.cache_clear()              # next: load the grid from the disk cache
        modes, t_head = timed(st.harmonic_modes, cfg, 14.0, 310.0)
        speeds = np.arange(8.0, 100.0 + 1e-9, 2.0)
        ds, t_map = timed(st.stability_map, cfg, speeds, [310.0])
        cross, t_cross = timed(st.crossings, cfg, ds)
        curves = curves_for(cfg, 14.0, 310.0)
        _, t_base = timed(linearize_modes, cfg, curves)
    res = {"headline_s": round(t_head, 3), "headline_cold_grid_s": round(t_cold, 3),
           "map_speeds": len(speeds), "map_s": round(t_map, 2),
           "map_onset_s": round(t_map + t_cross, 2), "baseline_s": round(t_base, 3),
           "headline_over_baseline": round(t_head / t_base, 2),
           "headline_modes": [{k: m[k] for k in ("f_hz", "sigma_per_s", "zeta")} for m in modes],
           "onset_310": st.onset(ds, cross),
           "load_1min_before_after": [round(load0, 2), round(os.getloadavg()[0], 2)],
           "cores": os.cpu_count(), "target_headline_s": 5.0, "target_map_s": 60.0}
    print(json.dumps(res, indent=2))
    out = Path(__file__).parent / "results" / "stability.json"
    out.parent.mkdir(exist_ok=True)
    out.write_text(json.dumps(res, indent=2) + "\n")


if __name__ == "__main__":
    main()
