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
from maglev_drake.output.claims import BEAT_CASE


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


def _f(x, scale=1.0, fmt="{:.2f}"):
    return "n/a" if x is None else fmt.format(scale * x)


def _quench(cfg: Config, out: Path, quick: bool) -> tuple[dict, list[str]]:
    from maglev_drake.output.plots_scenarios import plot_quench
    from maglev_drake.studies.quench_runs import quench_study
    from maglev_drake.studies.scenarios import quench_trim

    b = BEAT_CASE
    t_q = 2.0
    cases = quench_study(cfg, b["v"], b["mmf"], b["z0_mm"], t_q=t_q,
                         duration=4.0 if quick else 7.0)
    plot_quench(cases, cfg.vehicle.touchdown_z, out / "quench.png")
    rows = []
    for m, _ in cases:
        m["static_trim_without_scm"] = quench_trim(cfg, b["v"], b["mmf"], m["scm"])
        rows.append(m)
    lines = [f"### SCM quench (coupled model, v = {b['v']:g} m/s, {b['mmf']:g} kAt, z(0) = "
             f"{b['z0_mm']:g} mm; SCM k of both sides decays from t_q = {t_q:g} s with "
             f"tau = {rows[0]['tau_s']:g} s)", "",
             "Before: means over the 2 s before t_q. Excursions from those means; drag as a "
             "positive force, both sides. 'after' = mean over the settled end of the run, or "
             "n/a when an SCM touched down (the run stops there). Static trim: the mean-force "
             "trim with SCM pair k carrying nothing, where the vehicle would settle.", "",
             "| quenched SCM | z before (mm) | pitch before (mrad) | z after (mm) | pitch after "
             "(mrad) | peak heave exc. (mm) | peak pitch exc. (mrad) | touchdown | peak drag "
             "change (N) | static trim without it |", "|---|---|---|---|---|---|---|---|---|---|"]
    for m in rows:
        st = m["static_trim_without_scm"]
        trim_txt = (f"z = {1e3 * st['z_eq_m']:.1f} mm, pitch = {1e3 * st['pitch_eq_rad']:.2f} "
                    f"mrad" + ("" if st["levitated"] else ", an SCM below the touchdown height")
                    if st["z_eq_m"] is not None else f"none: {st['reason']}")
        td = (f"yes, t = {m['t_end_s']:.3f} s ({m['message'].split(' reached')[0]})"
              if m["touchdown"] else "no")
        lines.append(f"| {m['scm']} | {_f(m['z_mean_before_m'], 1e3)} | "
                     f"{_f(m['pitch_mean_before_rad'], 1e3)} | {_f(m['z_mean_after_m'], 1e3)} | "
                     f"{_f(m['pitch_mean_after_rad'], 1e3)} | "
                     f"{_f(m['peak_heave_excursion_m'], 1e3)} | "
                     f"{_f(m['peak_pitch_excursion_rad'], 1e3)} | {td} | "
                     f"{_f(m.get('peak_drag_change_n'), 1.0, '{:+.0f}')} | {trim_txt} |")
    return {"cases": rows}, lines + ["", "Figure: quench.png.", ""]


def _irregularity(cfg: Config, out: Path, quick: bool, sigma_mm=1.0, seed=1):
    from maglev_drake.output.plots_scenarios import plot_irregularity
    from maglev_drake.studies.scenarios import line_coils, random_offsets, spectrum_change
    from maglev_drake.studies.simulate import simulate

    b = BEAT_CASE
    n = line_coils(cfg)[1]
    offsets = random_offsets(sigma_mm, seed, n)
    result, lines = {"sigma_mm": sigma_mm, "seed": seed}, []
    label = f"coil offsets sigma = {sigma_mm:g} mm (seed {seed})"
    for model in ("coupled", "table"):
        perfect_nc = out / f"beat_{model}.nc"
        with xr.open_dataset(perfect_nc, engine="h5netcdf") as f:
            perfect = f.load()
        run = simulate(cfg, model, b["v"], b["mmf"], b["z0_mm"], float(perfect.time[-1]),
                       coil_offsets=offsets)
        ch = spectrum_change(perfect, run.dataset, b["v"], cfg.ground.pitch)
        ch["status"], ch["message"] = run.status, run.message
        result[model] = ch
        if model == "coupled":
            plot_irregularity(perfect, run.dataset, label, out / "irregularity_coupled.png")
    lines += [f"### Guideway irregularity ({label}, both sides; v = {b['v']:g} m/s, "
              f"{b['mmf']:g} kAt, z(0) = {b['z0_mm']:g} mm)", "",
              "Coupled model: each coil's coupling at its own height (exact). Table model: "
              "each SCM reads its table at its height minus the offset interpolated between "
              "the two coils around it (quasi-static, `em/coil_offsets.py`). Amplitudes of "
              "z'' from the Hann spectrum (m/s²); floor = median amplitude in "
              f"{result['coupled']['band_hz'][0]:g}-{result['coupled']['band_hz'][1]:g} Hz.",
              "", "| model | line | z'' r.m.s. | modal peak (Hz: amp) | v/p line | 2v/p line | "
              "floor | Wz centre | a_w centre |", "|---|---|---|---|---|---|---|---|---|"]
    for model in ("coupled", "table"):
        ch = result[model]
        for name in ("perfect", "irregular"):
            r = ch[name]
            lines.append(f"| {model} | {name} | {r['z_ddot_rms']:.3f} | {r['modal_peak_hz']:.2f}:"
                         f" {r['modal_peak_amp']:.3f} | {r['harmonic1_amp']:.3f} | "
                         f"{r['harmonic2_amp']:.3f} | {r['floor_amp']:.2e} | "
                         f"{r['sperling_wz_centre']:.2f} | {r['iso_aw_centre']:.3f} |")
    for model in ("coupled", "table"):
        if result[model]["status"] != "ok":
            lines += ["", f"The irregular {model} run stopped: {result[model]['message']}; "
                      f"both records are compared over its first "
                      f"{result[model]['duration_s']:.2f} s."]
    return result, lines + ["", "Figure: irregularity_coupled.png.", ""]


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
    result["quench"], more = _quench(cfg, out, quick)
    lines += more
    if (out / "beat_coupled.nc").exists() and (out / "beat_table.nc").exists():
        result["irregularity"], more = _irregularity(cfg, out, quick)
        lines += more
    with open(out / "report.md", "a") as f:
        f.write("\n".join(lines))
    return result
