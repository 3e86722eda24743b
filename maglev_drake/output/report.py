"""The full reproduction of the paper and its paper-vs-model report (``maglev-drake reproduce``).

Stages, each writing into the output folder as it finishes:

1. force tables and theory equilibrium (paper §2.3, §3; Figs. 5, 7);
2. trim and Drake-linearised modes for every (v, MMF) (the beat's two frequencies), and the
   wiring of the three Drake diagrams (the analogue of the paper's Fig. 8 model);
3. the beat runs at v = 14 m/s, 310 kAt, z(0) = 40 mm (paper §5.1; Figs. 9-11): the paper's
   decoupled table model and the coupled coil-current model side by side;
4. the traversing-method sweep (paper §5.2; Figs. 12-14), then the same 189 cases with the
   coupled model and the §5.2 claims re-judged on it (:mod:`.report_coupled_sweep`);
5. ``report.md``: every quantitative and qualitative claim of the paper against this model, and
   ``results.json`` with every number the report quotes.

The claims are evaluated by :func:`evaluate_claims`, a pure function of ``results.json``.
"""

from __future__ import annotations

import time
from pathlib import Path

import numpy as np

from maglev_drake.config import Config, load_config
from maglev_drake.inputs import to_json

BEAT_CASE = {"v": 14.0, "mmf": 310.0, "z0_mm": 40.0}
PAPER_Z0_300 = {13.0: 43.5, 14.0: 41.4, 15.0: 39.8}
PAPER_MODES_HZ = (2.0, 2.4)


def _log(msg: str) -> None:
    print(f"[reproduce {time.strftime('%H:%M:%S')}] {msg}", flush=True)


def write_forces(cfg: Config, out: Path, progress: bool = True) -> dict:
    """Force tables, equilibrium table and Figs. 5 and 7 into ``out``; returns the z0 table."""
    from maglev_drake.em.equilibrium import equilibrium_table
    from maglev_drake.em.force_tables import line_forces, load_tables, save_atomic
    from maglev_drake.output.plots_forces import plot_equilibrium, plot_line_forces, plot_table_periods

    out.mkdir(parents=True, exist_ok=True)
    tables = load_tables(cfg, progress=progress)
    save_atomic(tables, out / "force_tables.nc")
    v, m = float(tables.v.values[0]), float(tables.mmf.values[0])
    line = line_forces(cfg, v, m, [0.02, 0.04, 0.06, 0.08], x_step=0.004, x_max=8.0)
    plot_line_forces(line, out / "fig05_line_forces.png")
    plot_table_periods(tables, v, m, path=out / "fig05b_steady_forces.png")
    plot_equilibrium(tables, cfg.vehicle.mass, cfg.vehicle.gravity,
                     path=out / "fig07_equilibrium.png")
    eq = equilibrium_table(tables, cfg.vehicle.mass, cfg.vehicle.gravity)
    (out / "equilibrium.json").write_text(to_json(eq, indent=2))
    return eq


def stage_modes(cfg: Config) -> list[dict]:
    from maglev_drake.dynamics.mean_levitation import curves_for
    from maglev_drake.studies.modes import hand_modes, linearize_modes

    rows = []
    for v in cfg.numerics.speeds:
        for m in cfg.numerics.mmfs_kat:
            curves = curves_for(cfg, v, m)
            t = linearize_modes(cfg, curves).to_dict()
            rows.append({"v_mps": v, "mmf_kat": m, "trim": t["trim"], "modes": t["modes"],
                         "hand_freq_hz": [float(f) for f in hand_modes(cfg, curves)]})
    return rows


def stage_beat(cfg: Config, out: Path, modal_hz, duration: float) -> dict:
    from maglev_drake.output import plots_run as plots
    from maglev_drake.studies.simulate import run_summary, save_run, simulate

    runs, summaries = {}, {}
    for model in ("table", "coupled"):
        _log(f"beat run, {model} model, {duration:g} s")
        r = simulate(cfg, model, BEAT_CASE["v"], BEAT_CASE["mmf"], BEAT_CASE["z0_mm"],
                     duration=duration)
        save_run(r, out / f"beat_{model}.nc")
        runs[model] = r.dataset
        summaries[model] = {"wall_time_s": r.wall_time, **run_summary(r, modal_hz)}
    ds = runs["table"]
    plots.plot_time_response(ds, out / "fig09_time_response.png")
    plots.plot_accelerations(ds, out / "fig10_accelerations.png")
    plots.plot_spectra(ds, modal_hz, out / "fig11_spectra.png")
    plots.plot_spectra(runs["coupled"], modal_hz, out / "fig11_spectra_coupled.png")
    plots.plot_compare(ds, runs["coupled"], ("table", "coupled"), out / "compare_table_coupled.png",
                       modal_hz=modal_hz)
    return summaries


def stage_sweep(cfg: Config, out: Path, quick: bool, duration: float) -> dict:
    from maglev_drake.output.plots_sweep import plot_sweep
    from maglev_drake.studies.sweep import run_sweep

    z0 = np.arange(30.0, 51.0, 5.0 if quick else 1.0)
    ds = run_sweep(cfg, out / "sweep", model="table", z0_mm=z0, duration=duration)
    plot_sweep(ds, out)
    return sweep_results(ds)


def sweep_results(ds) -> dict:
    """Plain-value view of a sweep Dataset for results.json."""
    keep = ["z_mean", "z_amp", "pitch_mean", "pitch_amp"]
    return {
        "z0_mm": [float(z) for z in ds.z0.values], "v": [float(v) for v in ds.v.values],
        "mmf": [float(m) for m in ds.mmf.values],
        **{k: np.asarray(ds[k].values, float).tolist() for k in keep},
        "z0_theory": np.asarray(ds["z0_theory"].values, float).tolist(),
        "status": np.asarray(ds["status"].values).astype(str).tolist(),
    }


# ----------------------------------------------------------------------------- claims


def _claim(section, text, paper, model, holds):
    return {"section": section, "claim": text, "paper": paper, "model": model,
            "holds": bool(holds)}


def evaluate_claims(res: dict) -> list[dict]:
    """Every checkable statement of the paper against this model's numbers in ``res``."""
    out = []
    z0 = {(r["v_mps"], r["mmf_kat"]): r["z0_mm"] for r in res["forces"]["z0_mm"]}
    fit = [z0[(v, 300.0)] for v in PAPER_Z0_300]
    out.append(_claim("§3", "z0 at 300 kAt, v = 13, 14, 15 m/s (calibration target)",
                      "43.5, 41.4, 39.8 mm", ", ".join(f"{z:.2f}" for z in fit) + " mm",
                      all(abs(z - p) <= 0.5 for z, p in zip(fit, PAPER_Z0_300.values()))))
    vals = np.array([[z0[(v, m)] for m in (300.0, 310.0, 320.0)] for v in (13.0, 14.0, 15.0)])
    out.append(_claim("§3, Fig. 7b", "z0 over v x MMF lies in 34-44 mm (validation, 33-45 accepted)",
                      "34-44 mm", f"{vals.min():.2f}-{vals.max():.2f} mm",
                      vals.min() > 33 and vals.max() < 45))
    out.append(_claim("§3", "z0 decreases as v grows and as MMF grows", "yes",
                      "yes" if (np.diff(vals, axis=0) < 0).all() and (np.diff(vals, axis=1) < 0).all()
                      else "no",
                      (np.diff(vals, axis=0) < 0).all() and (np.diff(vals, axis=1) < 0).all()))
    f = res["forces"]
    out.append(_claim("§2.1", "no force with the SCMs on the null plane (z = 0)", "0 N",
                      f"{f['null_flux_max_abs_fz_N']:.1e} N (peak table force "
                      f"{f['max_abs_fz_N']:.0f} N)",
                      f["null_flux_max_abs_fz_N"] < 1e-9 * f["max_abs_fz_N"]))
    lift = np.array(next(r["lift_N"] for r in f["scm_mean_lift_40mm_N"]
                         if (r["v_mps"], r["mmf_kat"]) == (14.0, 310.0)))
    out.append(_claim("§4, §5.2", "mean force on rear SCMs 3+4 exceeds front SCMs 1+2 "
                      "(v = 14, 310 kAt, z = 40 mm)", "3+4 > 1+2",
                      f"{lift[2] + lift[3]:.0f} N vs {lift[0] + lift[1]:.0f} N",
                      lift[2] + lift[3] > lift[0] + lift[1]))
    m = next(r for r in res["modes"] if (r["v_mps"], r["mmf_kat"]) == (14.0, 310.0))
    fm = [mm["freq_hz"] for mm in m["modes"]]
    out.append(_claim("§5.1, Fig. 11", "two coupled heave-pitch modes near 2 and 2.4 Hz "
                      "(±10 %, v = 14, 310 kAt, Drake Linearize)", "2.0, 2.4 Hz",
                      f"{fm[0]:.3f}, {fm[1]:.3f} Hz (hand 2-DOF {m['hand_freq_hz'][0]:.3f}, "
                      f"{m['hand_freq_hz'][1]:.3f})",
                      all(abs(a - b) <= 0.1 * b for a, b in zip(fm, PAPER_MODES_HZ))))
    out.append(_claim("§5.2", "mean pitch negative at the trim of every (v, MMF)", "< 0",
                      f"{min(r['trim']['pitch_eq'] for r in res['modes']) * 1e3:.2f} to "
                      f"{max(r['trim']['pitch_eq'] for r in res['modes']) * 1e3:.2f} mrad",
                      all(r["trim"]["pitch_eq"] < 0 for r in res["modes"])))
    out += _beat_claims(res.get("beat", {}), fm)
    if "sweep" in res:
        out += _sweep_claims(res["sweep"])
    return out


def _beat_claims(beat: dict, fm) -> list[dict]:
    out = []
    t = beat.get("table")
    if not t or t.get("status") != "ok":
        return [_claim("§5.1", "table-model beat run", "runs", t and t.get("message"), False)]
    peaks = sorted(p["freq_hz"] for p in t["modal_peaks"]["z_ddot"])
    out.append(_claim("§5.1, Fig. 11", "FFT peaks of z'' at the two modal frequencies "
                      "(within 0.15 Hz of Linearize)", "2, 2.4 Hz",
                      ", ".join(f"{p:.3f}" for p in peaks) + " Hz",
                      len(peaks) == 2 and all(abs(a - b) <= 0.15 for a, b in zip(peaks, fm))))
    h = {(p["n"], p["offset_hz"]): p for p in t["harmonic_peaks"]["z_ddot"]}
    a1, a2 = h[(1, 0.0)], h[(2, 0.0)]
    out.append(_claim("§5.1, Fig. 11", "harmonics at v/p and 2v/p in z'', the second stronger",
                      "38.9, 77.8 Hz; 2nd dominant",
                      f"{a1['freq_hz']:.2f} Hz ({a1['amp']:.3g} m/s²), {a2['freq_hz']:.2f} Hz "
                      f"({a2['amp']:.3g} m/s²)",
                      abs(a1["freq_hz"] - 14 / 0.36) < 0.2 and abs(a2["freq_hz"] - 28 / 0.36) < 0.2
                      and a2["amp"] > a1["amp"]))
    side = [p for p in t["harmonic_peaks"]["z_ddot"] if p["offset_hz"] != 0.0]
    found = [p for p in side if abs(p["freq_hz"] - p["f_expected_hz"]) < 0.1]
    out.append(_claim("§5.1, Fig. 11", "sidebands n v/p ± λ around the harmonics",
                      "present", f"{len(found)} of {len(side)} found within 0.1 Hz",
                      len(side) > 0 and len(found) >= len(side) // 2))
    beat_hz = t["beat_hz"]["z"]
    out.append(_claim("§5.1, Figs. 9-10", "beat in z(t): envelope frequency = f2 - f1",
                      "≈ 0.4 Hz", f"{beat_hz:.3f} Hz (f2 - f1 = {fm[1] - fm[0]:.3f} Hz)",
                      abs(beat_hz - (fm[1] - fm[0])) <= 0.05))
    return out


def _nanargmin(arr):
    """Index of the smallest finite value, or None when there is none (every case failed)."""
    arr = np.asarray(arr, float)
    return None if np.isnan(arr).all() else int(np.nanargmin(arr))


def _interior(arr) -> bool:
    k = _nanargmin(arr)
    return k is not None and 0 < k < len(arr) - 1


def _sweep_claims(s: dict) -> list[dict]:
    out = []
    z0 = np.array(s["z0_mm"])
    zm, za = np.array(s["z_mean"]) * 1e3, np.array(s["z_amp"]) * 1e3
    pm, pa = np.array(s["pitch_mean"]), np.array(s["pitch_amp"])
    th = np.array(s["z0_theory"]) * 1e3
    ok = np.array(s["status"]) == "ok"
    n_ok = int(ok.sum())
    out.append(_claim("§5.2", "all sweep cases run to the end", f"{ok.size} cases",
                      f"{n_ok} ok", n_ok == ok.size))
    dz = np.nanmedian(np.where(ok, zm - th[None], np.nan), axis=0)
    out.append(_claim("§5.2, Figs. 12-14a", "z_mean slightly above the theory z0 "
                      "(median over z(0), each v, MMF)", "slightly larger",
                      f"+{np.nanmin(dz):.2f} to +{np.nanmax(dz):.2f} mm", (dz > 0).all() and
                      (dz < 3).all()))
    arg = [_nanargmin(np.where(ok[:, i, j], za[:, i, j], np.nan))
           for i in range(th.shape[0]) for j in range(th.shape[1])]
    near = [np.inf if k is None else abs(z0[k] - t) for k, t in zip(arg, th.ravel())]
    out.append(_claim("§5.2, Figs. 12-14b", "z_amp smallest for z(0) near z0, larger away",
                      "min near z0", f"argmin within {max(near):.1f} mm of z0",
                      max(near) <= 2.5 * (z0[1] - z0[0])))
    mean_z0 = {k: np.nanmean(np.where(ok, v, np.nan), axis=0) for k, v in
               (("z_mean", zm), ("z_amp", za), ("|pitch_mean|", np.abs(pm)), ("pitch_amp", pa))}
    def along(arr, axis):
        """z_amp at the lowest and highest z(0), along v (first MMF) or MMF (first v)."""
        row = (lambda a: a[:, 0]) if axis == 0 else (lambda a: a[0])
        return "".join(f"; z(0) = {z0[k]:g} mm: "
                       + " → ".join(f"{x:.1f}" if np.isfinite(x) else "n/a" for x in row(arr[k]))
                       + " mm" for k in (0, -1))

    for axis, sec, what, keys in (
            (0, "§5.2 (2)", "v", ("z_mean", "z_amp", "|pitch_mean|")),
            (1, "§5.2 (3)", "MMF", ("z_mean", "z_amp", "|pitch_mean|", "pitch_amp"))):
        for key in keys:
            d = np.diff(mean_z0[key], axis=axis)
            extra = along(za, axis) if key == "z_amp" else ""
            out.append(_claim(sec, f"{key} decreases as {what} grows (mean over z(0))",
                              "decreasing", f"{int((d < 0).sum())} of {d.size} steps decrease"
                              + extra, (d < 0).all()))
    out.append(_claim("§5.2", "mean pitch negative in every case", "< 0",
                      f"max {np.nanmax(np.where(ok, pm, np.nan)) * 1e3:.2f} mrad",
                      (np.where(ok, pm, -1) < 0).all()))
    shapes = [("z_mean first decreases then increases with z(0)", zm),
              ("|pitch_mean| first increases then decreases with z(0)", -np.abs(pm)),
              ("pitch_amp first decreases then increases with z(0)", pa)]
    for text, arr in shapes:
        inner = [_interior(np.where(ok[:, i, j], arr[:, i, j], np.nan))
                 for i in range(th.shape[0]) for j in range(th.shape[1])]
        out.append(_claim("§5.2 (1)", text, "yes", f"{sum(inner)} of {len(inner)} (v, MMF)",
                          all(inner)))
    return out


def write_report(res: dict, claims: list[dict], path: Path) -> None:
    lines = ["# maglev-drake: reproduction of Yu et al. (2023)", "",
             f"Generated {time.strftime('%Y-%m-%d %H:%M')} by `maglev-drake reproduce`. "
             f"{sum(c['holds'] for c in claims)} of {len(claims)} checked claims hold.", "",
             "| § | claim | paper | this model | holds |", "|---|---|---|---|---|"]
    for c in claims:
        lines.append(f"| {c['section']} | {c['claim']} | {c['paper']} | {c['model']} | "
                     f"{'yes' if c['holds'] else '**no**'} |")
    lines += ["", "## Modes (mean-force model, Drake Linearize)", "",
              "| v (m/s) | MMF (kAt) | trim z (mm) | trim pitch (mrad) | f1 (Hz) | ζ1 | f2 (Hz) | ζ2 |",
              "|---|---|---|---|---|---|---|---|"]
    for r in res["modes"]:
        m1, m2 = r["modes"][:2]
        lines.append(f"| {r['v_mps']:g} | {r['mmf_kat']:g} | {r['trim']['z_eq'] * 1e3:.2f} | "
                     f"{r['trim']['pitch_eq'] * 1e3:.3f} | {m1['freq_hz']:.3f} | "
                     f"{m1['damping_ratio']:.1e} | {m2['freq_hz']:.3f} | {m2['damping_ratio']:.1e} |")
    if "beat" in res:
        lines += ["", "## Table model vs coupled coil-current model (v = 14 m/s, 310 kAt, "
                  "z(0) = 40 mm)", "", "| quantity | table | coupled |", "|---|---|---|"]
        t, c = res["beat"].get("table", {}), res["beat"].get("coupled", {})

        def g(d, *keys, fmt="{:.4g}"):
            try:
                for k in keys:
                    d = d[k]
                return fmt.format(d)
            except (KeyError, TypeError, IndexError):
                return "n/a"

        for label, keys, fmt in [
            ("status", ("status",), "{}"), ("z_mean (m)", ("z_mean",), "{:.5f}"),
            ("z_amp (m)", ("z_amp",), "{:.5f}"), ("pitch_mean (rad)", ("pitch_mean",), "{:.5f}"),
            ("pitch_amp (rad)", ("pitch_amp",), "{:.5f}"),
            ("beat frequency of z (Hz)", ("beat_hz", "z"), "{:.3f}"),
            ("envelope growth rate of z (1/s, < 0 decays)", ("envelope_rate_per_s", "z"),
             "{:+.4f}"),
            ("mean drag, both sides (N)", ("drag_mean_n",), "{:.0f}"),
            ("mean Joule power, both sides (W)", ("joule_power_mean_w",), "{:.0f}"),
            ("wall time (s)", ("wall_time_s",), "{:.2f}")]:
            lines.append(f"| {label} | {g(t, *keys, fmt=fmt)} | {g(c, *keys, fmt=fmt)} |")
        for name, d in (("table", t), ("coupled", c)):
            hp = d.get("harmonic_peaks", {}).get("z_ddot", [])
            if hp:
                lines.append("")
                lines.append(f"z'' lines and sidebands, {name} model: " + "; ".join(
                    f"{p['f_expected_hz']:.1f} Hz → {p['amp']:.3g}" for p in hp))
    lines += ["", "Figures: forces/fig05_line_forces.png, forces/fig07_equilibrium.png, "
              "fig09_time_response.png, fig10_accelerations.png, fig11_spectra.png, "
              "compare_table_coupled.png, fig12_mmf300.png, fig13_mmf310.png, fig14_mmf320.png.", ""]
    path.write_text("\n".join(lines))


def reproduce(config: str | None, out_dir, quick: bool = False) -> int:
    """Run every stage; returns 0 when all claims were evaluated (whether or not they hold)."""
    cfg = load_config(config)
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    res_path = out / "results.json"
    res: dict = {}
    _log("force tables and equilibrium")
    res["forces"] = write_forces(cfg, out / "forces")
    _log("modes and model diagrams (Fig. 8 analogue)")
    res["modes"] = stage_modes(cfg)
    from maglev_drake.output.graphviz import write_model_diagrams

    res["diagrams"] = [str(p) for p in write_model_diagrams(cfg, out / "diagrams")]
    res_path.write_text(to_json(res, indent=1))
    m = next(r for r in res["modes"] if (r["v_mps"], r["mmf_kat"]) == (BEAT_CASE["v"],
                                                                       BEAT_CASE["mmf"]))
    modal_hz = [mm["freq_hz"] for mm in m["modes"]]
    duration = 5.0 if quick else cfg.numerics.duration
    res["beat"] = stage_beat(cfg, out, modal_hz, duration)
    res_path.write_text(to_json(res, indent=1))
    _log("sweep")
    res["sweep"] = stage_sweep(cfg, out, quick, 2.0 if quick else cfg.numerics.duration)
    res_path.write_text(to_json(res, indent=1))
    claims = evaluate_claims(res)
    write_report(res, claims, out / "report.md")
    from maglev_drake.output.report_scenarios import write_scenarios

    _log("animation, ride comfort and scenarios")
    res["scenarios"] = write_scenarios(cfg, out, res, quick)
    res_path.write_text(to_json(res, indent=1))
    _log("electromechanical stability (H(Omega), map, onset, damping)")
    from maglev_drake.output.report_stability import append_stability_section

    res["stability"] = append_stability_section(cfg, out, quick)
    from maglev_drake.output.report_design import append_design_section

    res["design"] = append_design_section(cfg, out, quick)
    res_path.write_text(to_json(res, indent=1))
    (out / "claims.json").write_text(to_json(claims, indent=1))
    _log("coupled-model sweep")
    from maglev_drake.output.report_coupled_sweep import append_coupled_sweep

    append_coupled_sweep(cfg, out, quick, 2.0 if quick else cfg.numerics.duration, res,
                         out / "report.md")
    _log(f"wrote {out / 'report.md'}: {sum(c['holds'] for c in claims)} of {len(claims)} "
         "claims hold")
    return 0
