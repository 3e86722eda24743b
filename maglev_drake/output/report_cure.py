"""The report section "The cure on the test line" (``maglev-drake reproduce``; issue 24).

1. The whole run (:data:`~maglev_drake.output.report_whole_run.PROFILE` at 310 kAt; ``quick``:
   its short profile) of the rigid vehicle, the reference suspension and the optimiser's
   design (:mod:`maglev_drake.studies.cure`), side by side in ``cure.png``: lift-off, landing,
   touchdowns while levitated, the plateau's decay against ``stability``'s sigma, the energy
   balance with the dampers, damper force and power, spring deflection. The rigid run is the
   whole-run section's own record (``whole_run.nc``) when that section ran on this config.
2. Comfort on the plateau: Sperling Wz and ISO 2631 a_w at the body's front, centre and rear,
   rigid against cured, on the perfect line and (not ``quick``) on a 1 mm irregular line.
3. §5.2 on a stable vehicle: the coupled sweep of the reference suspended vehicle (compiled
   engine, case by case, into ``OUT/sweep_suspended``; ``quick``: 4 cases of 2 s, a smoke test),
   the paper's claims (:func:`maglev_drake.output.claims.sweep_claims`) judged on it beside the
   table sweep and the rigid coupled sweep (``res["sweep_coupled"]``) when the beat decays.
4. The lateral designs: the hook :data:`LATERAL` (``lateral_cure_section(cfg, out, res,
   quick)``, appending its part to ``OUT/report.md``) runs when that module exists.
"""

from __future__ import annotations

import importlib
import importlib.util
from pathlib import Path

import numpy as np

from maglev_drake.config import Config
from maglev_drake.inputs import to_json
from maglev_drake.output.report_whole_run import MMF, PROFILE, QUICK_PROFILE

LATERAL = "maglev_drake.output.report_lateral_cure"
# the suspended case costs ~4.7x the rigid Drake case (24 against 5.1 CPU s per 10 s case,
# measured 2026-12-22 on the shared 2-core machine): the coupled sweep's quick grid, z(0) 30,
# 40, 50 mm x 3 speeds x 3 MMFs, 27 cases (~11 CPU min); the paper's 189 would take ~76
SWEEP_FULL = {"z0_mm": [30.0, 40.0, 50.0], "speeds": None, "mmfs": None}
# --quick: a smoke test of the route (the claims along MMF then have no step to judge)
SWEEP_QUICK = {"z0_mm": [30.0, 50.0], "speeds": [13.0, 15.0], "mmfs": [310.0]}
SWEEP_QUICK_S = 2.0
NAMES = ("rigid", "reference", "optimised")


def _rigid_record(cfg: Config, out: Path, profile: str) -> dict:
    """The whole-run section's record of this profile as the rigid perfect-line run, when it
    ran on the rigid vehicle of this config; else {} (the study runs it)."""
    import xarray as xr

    from maglev_drake.studies.run_loop import judge

    path = out / "whole_run.nc"
    if cfg.suspension.enabled or not path.is_file():
        return {}
    ds = xr.load_dataset(path)
    pts = np.array([[float(x) for x in p.split(":")] for p in profile.split(",")])
    same = all(np.array_equal(np.ravel(ds.attrs.get(k, [])), pts[:, i])
               for i, k in enumerate(("profile_t_s", "profile_v_mps")))
    if not same or float(ds.attrs["mmf_kat"]) != MMF:
        return {}
    return {("rigid", "perfect"): (ds, judge(ds, cfg))}


def stage_runs(cfg: Config, out: Path, quick: bool) -> dict:
    """The whole runs, ``cure.png`` and the cured records ``cure_<name>.nc``; the summaries."""
    from maglev_drake.em.force_tables import save_atomic
    from maglev_drake.output.plots_cure import plot_cure
    from maglev_drake.studies.cure import run_cure

    profile = QUICK_PROFILE if quick else PROFILE
    res = run_cure(cfg, profile, MMF, irregular=not quick,
                   records=_rigid_record(cfg, out, profile))
    records = res.pop("records")
    perfect = {n: records[n, "perfect"][0] for n in NAMES}
    plot_cure(perfect, {n: res["runs"][n]["perfect"] for n in NAMES},
              cfg.vehicle.touchdown_z, f"The whole run {profile} (s:m/s) at {MMF:g} kAt: rigid, "
              "reference suspension, optimiser's design (grey: on the wheels)", out / "cure.png")
    for n in NAMES[1:]:
        save_atomic(perfect[n], out / f"cure_{n}.nc")
    return {**res, "figure": "cure.png"}


def stage_sweep(cfg: Config, out: Path, quick: bool, res: dict) -> dict:
    """The suspended vehicle's §5.2 sweep and the claims judged on it (module docstring)."""
    from maglev_drake.output.claims import sweep_claims
    from maglev_drake.output.report_coupled_sweep import claims_view, landed
    from maglev_drake.studies.cure import stable_sweep

    grid = SWEEP_QUICK if quick else SWEEP_FULL
    duration = SWEEP_QUICK_S if quick else cfg.numerics.duration
    ds = stable_sweep(cfg, out / "sweep_suspended", grid["z0_mm"],
                      grid["speeds"] or cfg.numerics.speeds, grid["mmfs"] or cfg.numerics.mmfs_kat,
                      duration)
    rigid = res.get("sweep_coupled", {}).get("claims", {})
    sigma = ds.z_growth_per_s.values
    return {"cases": int(ds.status.size), "duration_s": duration, "engine": ds.attrs["engine"],
            "ok": int((ds.status.values == "ok").sum()), "landed": int(landed(ds).sum()),
            "growth_per_s": ([float(np.nanmin(sigma)), float(np.nanmax(sigma))]
                             if np.isfinite(sigma).any() else None),
            "wall_time_s": float(np.nansum(ds.wall_time.values)),
            "claims": {"table": rigid.get("table"), "rigid": rigid.get("coupled_full"),
                       "suspended": sweep_claims(claims_view(ds)),
                       "suspended_levitated": sweep_claims(claims_view(ds, require="levitated"))}}


# ------------------------------------------------------------------------------- text

def _ev(e):
    return "none" if not e else f"{e['t_s']:.2f} s at {e['v_mps']:.2f} m/s"


def _fmt(x, f="{:+.3f}"):
    return "n/a" if x is None else f.format(x)


def run_lines(cure: dict) -> list[str]:
    """The whole runs' table: events, decay, energy, suspension."""
    lines = ["| vehicle | lift-off | landing | touchdowns while levitated (on the plateau) | "
             "plateau sigma fitted / stability (1/s) | envelope rate z, pitch (1/s) | "
             "energy residual | damper peak force, mean power | spring deflection |",
             "|---|---|---|---|---|---|---|---|---|"]
    for n, s in ((n, cure["runs"][n]["perfect"]) for n in NAMES):
        p, eb, su = s["plateau"], s["energy_balance"] or {}, s["suspension"]
        fit = ("; ".join(f"{f['sigma_per_s']:+.3f} / {m['sigma_per_s']:+.3f}"
                         for f, m in zip(p["fitted"], p["stability"]))
               if p["fitted"] else "no fit (contact or short) / " + ", ".join(
                   f"{m['sigma_per_s']:+.3f}" for m in p["stability"]))
        env = p["envelope_rate_per_s"] or {"z": None, "pitch": None}
        susp = ("—", "—") if su is None else (
            f"{su['damper_force_peak_n'] / 1e3:.2f} kN, {su['damper_power_mean_w']:.0f} W",
            f"{1e3 * su['spring_static_m'][0]:.1f} mm static, "
            f"{1e3 * su['spring_levitated_m'][0]:.1f}-{1e3 * su['spring_levitated_m'][1]:.1f}"
            f" mm levitated (stroke {1e3 * su['stroke_m']:.0f} mm)")
        lines.append(f"| {n} | {_ev(s['liftoff'])} | {_ev(s['landing'])} | "
                     f"{s['touchdowns_levitated']} ({s['touchdowns_plateau']}) | {fit} | "
                     f"{_fmt(env['z'])}, {_fmt(env['pitch'])} | "
                     f"{_fmt(eb.get('residual_rel'), '{:.1e}')} | {susp[0]} | {susp[1]} |")
    return lines


def decay_lines(cure: dict) -> list[str]:
    """The verdicts on the plateau's decay against ``stability`` (10 %)."""
    out = []
    for n in NAMES[1:]:
        p = cure["runs"][n]["perfect"]["plateau"]
        if p["fitted"] is None:
            out.append(f"- {n}: no free decay on the plateau (contact or too short) to fit.")
            continue
        worst = max(abs(f["rel_diff"]) for f in p["fitted"])
        out.append(
            f"- {n}: the two least damped modes fitted to the plateau's decay differ from "
            f"`stability`'s by at most {100 * worst:.1f} % "
            f"({'within' if p['fit_agrees'] else '**not** within'} 10 %); the envelope rate "
            f"{'lies' if p['envelope_agrees'] else '**does not** lie'} between the two modes' "
            f"sigma (10 %): its smallest half-second mean is {p['envelope_floor_rel']:.1e} of "
            f"its first, the least damped mode alone would leave "
            f"{p['envelope_expected_rel']:.1e} (below ~1e-2 the envelope meets the floor of "
            "the forced motion and its rate averages it in).")
    return out


def comfort_lines(cure: dict) -> list[str]:
    """The comfort table: vehicle x line x station."""
    st = cure["stations_m"]
    r = cure["runs"]["rigid"]["perfect"]
    (a, b), v = r["plateau_s"], r["v_plateau_mps"]
    cell = (lambda c: f"{c['sperling_wz']:.2f} / {c['iso_aw_mps2']:.3f} ({c['iso_rating']})")
    rows = [f"| {n} | {line} | " + " | ".join(cell(s["comfort"][k])
                                               for k in ("front", "centre", "rear")) + " |"
            for n in NAMES for line, s in cure["runs"][n].items()]
    return [f"Comfort on the plateau ({a:g}-{b:g} s at {v:g} m/s) at the body's front (X = "
            f"{st[0]:+.2f} m), centre and rear (X = {st[1]:+.2f} m), the same body points for "
            "every vehicle: Sperling Wz / ISO 2631 a_w (m/s², rating).", "",
            "| vehicle | line | front | centre | rear |", "|---|---|---|---|---|", *rows]


def _verdict(rigid, susp) -> str:
    if rigid is None:
        return "holds" if susp["holds"] else "fails"
    return {(True, True): "holds, beat growing or decaying",
            (False, True): "holds once the beat decays",
            (True, False): "holds only while the beat grows",
            (False, False): "holds in neither"}[(rigid["holds"], susp["holds"])]


def sweep_lines(sw: dict) -> list[str]:
    """The §5.2 claims on the stable vehicle's sweep."""
    c = sw["claims"]
    lines = [f"§5.2 on a stable vehicle: the coupled sweep of the reference suspended vehicle, "
             f"{sw['cases']} cases of {sw['duration_s']:g} s ({sw.get('engine', 'drake')} "
             f"engine, case by case: "
             f"{sw['wall_time_s']:.0f} s of worker time), {sw['ok']} ran to the end, "
             f"{sw['landed']} touched the wheels; envelope growth rate of z "
             + ("n/a (runs too short)" if sw["growth_per_s"] is None else
                f"from {sw['growth_per_s'][0]:+.3f} to {sw['growth_per_s'][1]:+.3f} 1/s")
             + ".", "",
             "| claim | table model | coupled, rigid | coupled, suspended | suspended, "
             "levitated runs | verdict |", "|---|---|---|---|---|---|"]
    n = len(c["suspended"])
    for i in range(n):
        t, r = ((c[k] or [None] * n)[i] for k in ("table", "rigid"))
        s, sl = c["suspended"][i], c["suspended_levitated"][i]
        cell = (lambda x: "—" if x is None else f"{'yes' if x['holds'] else '**no**'}: "
                f"{x['model']}")
        lines.append(f"| {s['section']}: {s['claim']} | {cell(t)} | {cell(r)} | {cell(s)} | "
                     f"{cell(sl)} | {_verdict(r, s)} |")
    return lines


def section_lines(cure: dict, sweep: dict) -> list[str]:
    """Markdown of the section."""
    o = cure["optimised"]
    lines = ["", "## The cure on the test line", "",
             f"Whole run `{cure['profile']}` (s:m/s) at {cure['mmf_kat']:g} kAt, coupled model, "
             "from rest on the landing wheels (`studies/cure.py`): the rigid vehicle, the "
             "reference secondary suspension (`suspension.enabled = true`) and the optimiser's "
             "design (`design --optimize`: " + ", ".join(f"{k} = {v:g}" for k, v in o.items())
             + ").", "", *run_lines(cure), "", *decay_lines(cure), "",
             f"![the cure on the test line]({cure['figure']})", "", *comfort_lines(cure)]
    if cure.get("irregular"):
        lines += ["", f"Irregular line: vertical coil offsets N(0, "
                  f"({cure['irregular']['sigma_mm']:g} mm)²), seed {cure['irregular']['seed']} "
                  "(`--coil-offsets-mm 1:1`)."]
    return lines + ["", *sweep_lines(sweep), ""]


def section(cfg: Config, out: Path, res: dict, quick: bool) -> None:
    """The report's section hook (``output.report.SECTIONS``): the runs, the sweep, the text,
    then the lateral designs' hook (:data:`LATERAL`)."""
    cure = stage_runs(cfg, out, quick)
    sweep = stage_sweep(cfg, out, quick, res)
    res["cure"] = {**cure, "sweep": sweep}
    (out / "results.json").write_text(to_json(res, indent=1))
    report = out / "report.md"
    report.write_text(report.read_text() + "\n".join(section_lines(cure, sweep)) + "\n")
    if importlib.util.find_spec(LATERAL) is not None:
        importlib.import_module(LATERAL).lateral_cure_section(cfg, out, res, quick)
