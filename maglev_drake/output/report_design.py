"""Report section "how to make the vehicle stable" and the files of a design map.

:func:`write_map` writes what ``maglev-drake design`` leaves in its folder (NetCDF, CSV, JSON
and the figure of :mod:`maglev_drake.output.plots_design`).

:func:`stage_design` evaluates the cures of the report's table at 310 kAt over 10-30 m/s (the
rigid reference; the ideal skyhook at each SCM with the smallest c for zeta >= 2 %; SCM spacing
1.08 m; tau = 15 ms with 0.90 m spacing; the reference secondary suspension with and without
its dampers; the optimum of a small ``design --optimize`` run over the default variables,
checked in the coupled Drake diagram; with ``quick`` a rigid two-variable smoke run), each with
its margin (worst growth rate) and costs (height and drag at 14 m/s, spring static deflection,
mean damper power in steady running from the periodic orbit of the coupled Drake diagram), the
figure of worst sigma against speed, and the plain recommendation the numbers support
(:func:`recommendation`).
:func:`append_design_section` writes them to ``out/design/`` and appends the section to the
report.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from maglev_drake.config import Config
from maglev_drake.output.plots_design import plot_design_map


def write_map(ds, summ: dict, out_dir) -> list[Path]:
    """DIR/design_map.nc, design_map.csv, design_map.json (the summary) and the figure."""
    from maglev_drake.em.force_tables import save_atomic
    from maglev_drake.inputs import to_json
    from maglev_drake.studies.sweep import _write_atomic

    out = Path(out_dir)
    save_atomic(ds, out / "design_map.nc")
    names = [d for d in ds.max_sigma_per_s.dims]
    cols = [k for k, a in ds.data_vars.items() if a.dims == tuple(names)]
    _write_atomic(out / "design_map.csv",
                  ds[cols].to_dataframe().reset_index().to_csv(index=False, float_format="%.10g"))
    _write_atomic(out / "design_map.json", to_json(summ, indent=1))
    return [out / "design_map.nc", out / "design_map.csv", out / "design_map.json",
            *plot_design_map(ds, out)]


# --------------------------------------------------------------------------- the report section

SPEEDS = np.arange(10.0, 30.0 + 1e-9, 2.0)
QUICK_SPEEDS = np.array([10.0, 20.0, 30.0])
MMF = 310.0
ZETA_MIN = 0.02
SUSPENSION = {"enabled": True}     # the reference [suspension] (k_z, c_z of reference.toml)
OPT = {"maxiter": 2, "popsize": 3, "seed": 1, "zeta_target": 0.01, "verify_duration": 20.0}
QUICK_OPT = {"maxiter": 1, "popsize": 2, "seed": 1, "zeta_target": 0.01, "verify_duration": 0.0}


def _cures(cfg: Config) -> list[tuple[str, dict]]:
    """(label, design values) of each passive cure (the skyhook row is added by
    :func:`stage_design`)."""
    sp = cfg.suspension
    return [("rigid reference vehicle (no cure)", {}),
            ("SCM spacing 1.08 m in each bogie (centres kept)", {"bogie_spacing": 1.08}),
            ("ground-coil tau = 15 ms, spacing 0.90 m", {"ground.time_constant": 0.015,
                                                          "bogie_spacing": 0.90}),
            (f"secondary suspension, springs only (k = {sp.k_z / 1e3:g} kN/m, c = 0)",
             {"suspension.c_z": 0.0}),
            (f"secondary suspension (k = {sp.k_z / 1e3:g} kN/m, c = {sp.c_z / 1e3:g} kN s/m per "
             "bogie and side)", {"suspension.k_z": sp.k_z})]


def _steady_damper_power(cfg: Config, v: float, mmf: float, skyhook: float) -> float | None:
    """Mean power (W, both sides) the dampers take in steady running (the coil-ripple motion
    of the periodic orbit of the coupled Drake diagram): skyhook c sum_k z_k'^2 at the 8 SCMs,
    or the secondary dampers' c s_b'^2."""
    if skyhook == 0 and (not cfg.suspension.enabled or cfg.suspension.c_z == 0):
        return 0.0
    from maglev_drake.dynamics.vehicle import paper_kinematics
    from maglev_drake.studies.floquet import floquet_modes
    from maglev_drake.studies.suspension_checks import suspended_floquet_modes

    fl = (suspended_floquet_modes(cfg, v, mmf) if cfg.suspension.enabled
          else floquet_modes(cfg, v, mmf, skyhook))
    pm, t, p = fl.period_map, [], []

    def record(tt, x):
        t.append(tt)
        if cfg.suspension.enabled:
            vel = x[pm.kin.nq:]
            p.append(pm.kin.sv.c * sum(vel[h.position_start()] ** 2
                                       for h in pm.handles.vehicle.bogie_z))
        else:
            k = paper_kinematics(x, 3)
            zd = k.z_dot - np.cos(k.pitch) * k.pitch_dot * np.asarray(cfg.vehicle.scm_x)
            p.append(2 * skyhook * float(np.sum(zd ** 2)))

    pm(fl.orbit, record=record)
    return float(np.trapezoid(p, t) / (t[-1] - t[0]))


def _evaluate_cure(cfg: Config, label: str, values: dict, skyhook: float, speeds,
                   power: bool = True) -> dict:
    """Margin over the speeds and the costs of one cure (JSON-able row); ``power``: also the
    steady damper power (a periodic orbit of the coupled Drake diagram, a few s)."""
    from maglev_drake.studies import design as de
    from maglev_drake.studies.stability import stability_map

    dcfg, _ = de.design_config(cfg, values)
    ds = stability_map(dcfg, speeds, [MMF], skyhook)
    lev = ds.levitates.isel(mmf=0).values
    worst = ds.sigma_per_s.isel(mmf=0).max("mode").values
    zeta = ds.zeta.isel(mmf=0).min("mode").values
    rec = de.evaluate_point(dcfg, {}, [14.0], MMF)      # a skyhook does not move the trim
    row = {"cure": label, "values": values, "skyhook_ns_per_m": skyhook,
           "sigma_per_s": [None if not ok else float(s) for s, ok in zip(worst, lev)],
           "max_sigma_per_s": float(np.nanmax(worst[lev])) if lev.any() else None,
           "min_zeta": float(np.nanmin(zeta[lev])) if lev.any() else None,
           "levitates_from_mps": float(ds.v.values[lev][0]) if lev.any() else None,
           "suspension": dcfg.suspension.enabled}
    row.update(z_14_mm=rec.get("z_14_mm"), drag_14_n=rec.get("drag_14_n"),
               deflection_14_mm=rec.get("deflection_14_mm"))
    row["damper_power_14_w"] = (_steady_damper_power(dcfg, 14.0, MMF, skyhook)
                                if power and row["z_14_mm"] is not None else None)
    return row


def stage_design(cfg: Config, out: Path, quick: bool = False) -> dict:
    """The cures over 10-30 m/s, the skyhook the rigid vehicle needs, a small optimisation
    (:mod:`maglev_drake.studies.optimize`), the figure; JSON-able dict."""
    import time

    from maglev_drake.inputs import default_workers, to_json
    from maglev_drake.output.plots_design import plot_cures
    from maglev_drake.studies import design as de
    from maglev_drake.studies import optimize as op
    from maglev_drake.studies.stability import min_damping

    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    t0 = time.perf_counter()
    speeds = QUICK_SPEEDS if quick else SPEEDS
    sky = min_damping(cfg, speeds, [MMF], ZETA_MIN)["c_ns_per_m"]
    power = not quick
    rows = [_evaluate_cure(cfg, label, vals, 0.0, speeds, power)
            for label, vals in _cures(cfg)]
    rows.insert(1, _evaluate_cure(cfg, f"ideal skyhook c = {sky:.0f} N s/m at each SCM "
                                  f"(zeta >= {100 * ZETA_MIN:g} %)", {}, sky, speeds, power))
    settings = QUICK_OPT if quick else OPT
    bounds = ({k: op.DEFAULT_BOUNDS[k] for k in ("bogie_spacing", "ground.time_constant")}
              if quick else dict(op.DEFAULT_BOUNDS))     # --quick: a smoke test, rigid
    opt = op.optimize(cfg, bounds, speeds[::2], MMF, de.Constraints(), settings,
                      out / "optimize", 1 if quick else default_workers())
    op.write_design(cfg, opt, out / "optimize")
    best = opt["best"]["values"]
    rows.append(_evaluate_cure(cfg, "optimum of design --optimize: " + ", ".join(
        f"{k} = {v:.4g}" for k, v in best.items()), best, 0.0, speeds, power))
    plot_cures(rows, speeds, out / "design_cures.png")
    res = {"speeds_mps": [float(v) for v in speeds], "mmf_kat": MMF, "skyhook_ns_per_m": sky,
           "cures": rows, "optimize": {k: opt[k] for k in ("best", "stable", "verification",
                                                           "diagnosis", "evaluations")},
           "figure": str(out / "design_cures.png"), "wall_time_s": time.perf_counter() - t0}
    (out / "design_cures.json").write_text(to_json(res, indent=1))
    return res


def _fmt(x, spec):
    return "–" if x is None else format(x, spec)


def recommendation(res: dict) -> str:
    """The plain recommendation the numbers support."""
    rows = res["cures"]
    ref = rows[0]
    passive = [r for r in rows[2:] if r["max_sigma_per_s"] is not None
               and r["max_sigma_per_s"] < 0 and r["z_14_mm"] is not None
               and 30 <= r["z_14_mm"] <= 50]
    if not passive:
        return ("No passive cure in the table makes every mode decay at every levitating speed "
                f"of {res['speeds_mps'][0]:g}-{res['speeds_mps'][-1]:g} m/s inside the height "
                f"window: keep the active (skyhook) damping of {res['skyhook_ns_per_m']:.0f} "
                "N s/m per SCM.")
    best = max(passive, key=lambda r: r["min_zeta"])
    simple = [r for r in passive if r["suspension"] and "optimum" not in r["cure"]]
    pick = simple[0] if simple else best
    return (f"Recommended: **{pick['cure']}**. It turns the worst growth rate over "
            f"{res['speeds_mps'][0]:g}-{res['speeds_mps'][-1]:g} m/s from "
            f"{ref['max_sigma_per_s']:+.3f} 1/s into {pick['max_sigma_per_s']:+.3f} 1/s "
            f"(smallest damping ratio {100 * pick['min_zeta']:.1f} %) without an inertial "
            "reference or a power supply: the secondary dampers take out of the bogies the "
            "energy the front SCMs' wake feeds in, which moving the SCMs or changing tau only "
            "shifts in speed. Layout and tau changes alone leave the band of growth in place "
            "(see the table); the optimiser's best design "
            f"(min zeta {100 * best['min_zeta']:.1f} %) shows what tuning adds on top.")


def section_lines(res: dict) -> list[str]:
    """The report section as markdown lines."""
    lines = ["", "## How to make the vehicle stable (design study)", "",
             f"Each cure re-trimmed and solved at every speed of {res['speeds_mps'][0]:g}-"
             f"{res['speeds_mps'][-1]:g} m/s ({len(res['speeds_mps'])} speeds), "
             f"{res['mmf_kat']:g} kAt (`maglev-drake design`, `studies/design.py`; margin = "
             "worst growth rate over the modes and levitating speeds, < 0: every mode decays). "
             "Costs: height and drag at 14 m/s (reference 3.18 kN), spring static deflection, "
             "and the mean power the dampers take in steady running at 14 m/s (the coil "
             "ripple, from the periodic orbit of the coupled Drake diagram). The bogies' mass "
             "is part of the vehicle's (redistributed, none added).", "",
             "| cure | max σ (1/s) | min ζ (%) | first levitating speed (m/s) | "
             "z at 14 m/s (mm) | "
             "drag at 14 m/s (N) | static deflection (mm) | damper power at 14 m/s (W) |",
             "|---|---|---|---|---|---|---|---|"]
    for r in res["cures"]:
        lines.append(f"| {r['cure']} | {_fmt(r['max_sigma_per_s'], '+.3f')} | "
                     f"{_fmt(None if r['min_zeta'] is None else 100 * r['min_zeta'], '+.2f')} | "
                     f"{_fmt(r['levitates_from_mps'], 'g')} | {_fmt(r['z_14_mm'], '.2f')} | "
                     f"{_fmt(r['drag_14_n'], '.0f')} | {_fmt(r['deflection_14_mm'], '.1f')} | "
                     f"{_fmt(r['damper_power_14_w'], '.3g')} |")
    o = res["optimize"]
    v = o["verification"]
    check = ("not run" if not v.get("done") else
             f"free vibration of the coupled model from its periodic orbit "
             f"({v.get('engine', 'drake')} engine) at {v['v_mps']:g} m/s: σ fitted "
             + ", ".join(f"{m['sigma_fitted']:+.3f} vs {m['sigma_predicted']:+.3f} predicted"
                         for m in v["modes"])
             + (" (within 10 %)" if v["agrees"] else " (NOT within 10 %)"))
    lines += ["", f"Optimiser (`design --optimize`, differential evolution, {o['evaluations']} "
              f"designs): stable at every speed: {'yes' if o['stable'] else 'no'}; {check}.",
              "", f"![cures]({Path(res['figure']).name})", "", recommendation(res), "",
              f"(design section: {res['wall_time_s']:.0f} s)", ""]
    return lines


def append_design_section(cfg: Config, out: Path, quick: bool = False) -> dict:
    """Run :func:`stage_design` into ``out/design`` and append its section to
    ``out/report.md``."""
    res = stage_design(cfg, Path(out) / "design", quick)
    res["figure"] = str(Path("design") / Path(res["figure"]).name)
    with open(Path(out) / "report.md", "a") as f:
        f.write("\n".join(section_lines(res)))
    return res


def design_section(cfg: Config, out: Path, res: dict, quick: bool) -> None:
    """The report's section hook (``report.SECTIONS``): numbers into ``res["design"]``."""
    res["design"] = append_design_section(cfg, out, quick)
