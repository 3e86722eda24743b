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
from maglev_drake.output import report_lateral_cure, report_whole_run
from maglev_drake.output.claims import BEAT_CASE, claims_table, evaluate_claims, sweep_results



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


def write_report(res: dict, claims: list[dict], path: Path) -> None:
    lines = ["# maglev-drake: reproduction of Yu et al. (2023)", "",
             f"Generated {time.strftime('%Y-%m-%d %H:%M')} by `maglev-drake reproduce`. "
             f"{sum(c['holds'] for c in claims)} of {len(claims)} checked claims hold.", "",
             *claims_table(claims)]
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


def _scenarios(cfg: Config, out: Path, res: dict, quick: bool) -> None:
    from maglev_drake.output.report_scenarios import write_scenarios

    res["scenarios"] = write_scenarios(cfg, out, res, quick)


def _stability(cfg: Config, out: Path, res: dict, quick: bool) -> None:
    from maglev_drake.output.report_stability import append_stability_section

    res["stability"] = append_stability_section(cfg, out, quick)


def _design(cfg: Config, out: Path, res: dict, quick: bool) -> None:
    from maglev_drake.output.report_design import design_section

    design_section(cfg, out, res, quick)


def _coupled_sweep(cfg: Config, out: Path, res: dict, quick: bool) -> None:
    from maglev_drake.output.report_coupled_sweep import append_coupled_sweep

    append_coupled_sweep(cfg, out, quick, 2.0 if quick else cfg.numerics.duration, res,
                         out / "report.md")


# The report's sections after the paper's claims, in order: (log line, section). A section
# ``f(cfg, out, res, quick)`` computes, writes its files, stores its numbers in ``res`` and
# appends its part to ``out/report.md``; it imports :mod:`.claims`, never this module.
SECTIONS = [
    ("animation, ride comfort and scenarios", _scenarios),
    ("electromechanical stability (H(Omega), map, onset, damping)", _stability),
    ("how to make the vehicle stable (design study)", _design),
    ("coupled-model sweep", _coupled_sweep),
    ("the whole run (landing wheels, speed profile, bifurcation)", report_whole_run.section),
    ("the lateral cure (lateral suspension designs)", report_lateral_cure.lateral_cure_section),
]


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
    (out / "claims.json").write_text(to_json(claims, indent=1))
    for what, section in SECTIONS:
        _log(what)
        section(cfg, out, res, quick)
        res_path.write_text(to_json(res, indent=1))
    _log(f"wrote {out / 'report.md'}: {sum(c['holds'] for c in claims)} of {len(claims)} "
         "claims hold")
    return 0
