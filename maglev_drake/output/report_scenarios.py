"""The report's "see it and stress it" section (``maglev-drake reproduce``): the animation page
of the headline coupled run, the ride comfort of the beat runs, and the fault and irregularity
scenarios of :mod:`maglev_drake.studies.scenarios` when available.

:func:`write_scenarios` is the one entry point the reproduction calls, after ``report.md`` is
written: it computes, writes its figures and appends its section to ``report.md``.
"""

from __future__ import annotations

from pathlib import Path

import xarray as xr

from maglev_drake.config import Config


def _comfort_lines(beat: dict) -> list[str]:
    lines = ["### Ride comfort of the beat runs (v = 14 m/s, 310 kAt, z(0) = 40 mm, 10 s)", "",
             "Sperling's Wz and the ISO 2631-1 Wk-weighted r.m.s. a_w (m/s²) of the vertical "
             "acceleration at the body origin and at the front/rear SCM stations "
             "(X = ±1.35 m), whole record (`studies/comfort.py`).", "",
             "| location | Wz table | Wz coupled | a_w table | a_w coupled | ISO 2631-1 (coupled) |",
             "|---|---|---|---|---|---|"]
    t, c = (beat.get(k, {}).get("comfort", {}) for k in ("table", "coupled"))
    for loc in ("centre", "front", "rear"):
        if loc not in t or loc not in c:
            continue
        lines.append(f"| {loc} | {t[loc]['sperling_wz']:.2f} | {c[loc]['sperling_wz']:.2f} | "
                     f"{t[loc]['iso_aw_mps2']:.3f} | {c[loc]['iso_aw_mps2']:.3f} | "
                     f"{c[loc]['iso_rating']} |")
    return lines + [""]


def write_scenarios(cfg: Config, out: Path, res: dict, quick: bool = False) -> dict:
    """Animation page, comfort table (and scenarios); append the section to ``report.md``."""
    from maglev_drake.output.animation import write_animation

    out = Path(out)
    result: dict = {}
    lines = ["", "## See it and stress it", ""]
    run = out / "beat_coupled.nc"
    if run.exists():
        with xr.open_dataset(run, engine="h5netcdf") as f:
            ds = f.load()
        page = out / "animation_coupled.html"
        size = write_animation(cfg, ds, page)
        result["animation"] = {"path": page.name, "size_bytes": size,
                               "duration_s": float(ds.time[-1])}
        lines += [f"Animation of the coupled beat run: `{page.name}` ({size / 1e6:.1f} MB, "
                  f"{float(ds.time[-1]):.0f} s, one self-contained Meshcat page; heave and "
                  "pitch ×50 about their means, ground coils coloured by their current).", ""]
    lines += _comfort_lines(res.get("beat", {}))
    result["comfort"] = {k: res.get("beat", {}).get(k, {}).get("comfort")
                         for k in ("table", "coupled")}
    with open(out / "report.md", "a") as f:
        f.write("\n".join(lines))
    return result
