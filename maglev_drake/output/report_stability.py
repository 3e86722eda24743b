"""The stability section of ``make reproduce``'s report (issue 8: H(Omega), modes, map, cure).

:func:`stage_stability` computes the headline point (14 m/s, 310 kAt: coupled and paper-style
trim, H(0) and H(2 Hz), the modes with and without wake, lag and surge, quasi-static
frequencies, the power balance of each mode), the stability map over 8..100 m/s x 300/310/320
kAt with onset speeds, and the smallest skyhook damping for zeta >= 2 % over 10..30 m/s x
300..320 kAt, writes them to ``out/stability/`` (NetCDF, JSON, figures) and returns a JSON-able
dict; :func:`section_lines` renders it as markdown; :func:`append_stability_section` does both
and appends to the report. 12.7 s CPU, 29 s wall at a load of ~5 on this 2-core machine
(``quick``: coarser grids, 7.7 s CPU).
"""

from __future__ import annotations

import json
import time
from pathlib import Path

import numpy as np

from maglev_drake.config import Config
from maglev_drake.em.force_tables import save_atomic

MAP_SPEEDS = np.arange(8.0, 100.0 + 1e-9, 2.0)
MMFS = (300.0, 310.0, 320.0)
DAMPING_SPEEDS = np.arange(10.0, 30.0 + 1e-9, 2.0)
# ``reproduce --quick``: coarser grids (the tests' smoke run)
QUICK_SPEEDS = np.arange(8.0, 100.0 + 1e-9, 8.0)
QUICK_DAMPING_SPEEDS = np.arange(10.0, 30.0 + 1e-9, 5.0)
ZETA_MIN = 0.02
HEADLINE = (14.0, 310.0)


def stage_stability(cfg: Config, out: Path, quick: bool = False) -> dict:
    from maglev_drake.output.plots_stability import plot_stability
    from maglev_drake.studies import stability as st

    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    t0 = time.perf_counter()
    head = st.headline(cfg, *HEADLINE)
    speeds, d_speeds = (QUICK_SPEEDS, QUICK_DAMPING_SPEEDS) if quick else (MAP_SPEEDS,
                                                                         DAMPING_SPEEDS)
    ds = st.stability_map(cfg, speeds, MMFS, progress=True)
    cross = st.crossings(cfg, ds)
    summary = st.map_summary(ds, cross)
    cure = st.min_damping(cfg, d_speeds, MMFS, ZETA_MIN, progress=True)
    c = cure["c_ns_per_m"]
    tr = st.coupled_trim(cfg, *HEADLINE)
    cured = st.modes_at(cfg, tr, c)
    # skyhook power: 1/2 c w^2 sum |a_k|^2 over 8 SCMs, per mode at 1 mm end-SCM amplitude
    bz = st.scm_maps(cfg, tr["pitch_rad"])[0]
    power = []
    for md in cured:
        q = np.array([complex(*md["shape"]["heave"]), complex(*md["shape"]["pitch"])])
        a = bz @ q
        a = a * 1e-3 / np.abs(a).max()
        power.append(float(np.sum(np.abs(a) ** 2) * c * md["omega"][0] ** 2))  # 2 sides x 1/2
    save_atomic(ds, out / "stability_map.nc")
    figures = [str(p) for p in plot_stability(ds, out)]
    res = {"headline": head, "map": {k: summary[k] for k in ("onset", "crossings")},
           "cure": {**cure, "modes_at_headline": cured, "power_w_per_mm": power,
                    "speeds": [float(d_speeds[0]), float(d_speeds[-1])]},
           "map_speeds": [float(speeds[0]), float(speeds[-1]), len(speeds)],
           "figures": figures, "wall_time_s": time.perf_counter() - t0}
    (out / "stability.json").write_text(json.dumps(res, indent=1, allow_nan=False))
    return res


def _mat(H, omega):
    """Markdown rows of a 4x4 complex matrix: stiffness kN/m and damping N s/m."""
    re, im = np.asarray(H["re"]), np.asarray(H["im"])
    rows = ["| l \\ k | " + " | ".join(f"SCM {k}" for k in range(1, 5)) + " |",
            "|---|---|---|---|---|"]
    for l in range(4):
        cells = []
        for k in range(4):
            cell = f"{re[l, k] / 1e3:.3f}"
            if omega:
                cell += f" ({im[l, k] / omega:+.1f})"
            cells.append(cell)
        rows.append(f"| SCM {l + 1} | " + " | ".join(cells) + " |")
    return rows


def _modes_row(name, modes):
    m1, m2 = modes
    return (f"| {name} | {m1['f_hz']:.4f} | {m1['sigma_per_s']:+.4f} | {100 * m1['zeta']:+.3f} | "
            f"{m2['f_hz']:.4f} | {m2['sigma_per_s']:+.4f} | {100 * m2['zeta']:+.3f} |")


def section_lines(res: dict) -> list[str]:
    """The stability section of the report: the headline trim, H(Omega) and modes, the power
    balance of each mode, the stability map and the skyhook cure (markdown lines)."""
    h = res["headline"]
    return (_headline_lines(h) + _frequency_lines(h) + _energy_lines(h) + _map_lines(res)
            + _cure_lines(res, h["v_mps"], h["mmf_kat"]))


def _headline_lines(h: dict) -> list[str]:
    """The trims at the headline point and H(0), H(2 pi f_h) per side."""
    v, mmf = h["v_mps"], h["mmf_kat"]
    tr, pt = h["trim"], h["paper_trim"]
    f_h = h["f_h_hz"]
    lines = ["", "## Electromechanical stability (moving-frame H(Ω), coupled trim)", "",
             f"At v = {v:g} m/s, {mmf:g} kAt. `maglev-drake stability --v {v:g} --mmf {mmf:g}`; "
             "H(Ω) per side: `em/harmonic_response.py`, modes: `studies/stability.py`.", "",
             "| trim | z (mm) | pitch (mrad) | SCM heights 1..4 (mm) |", "|---|---|---|---|",
             f"| coupled (own heights, all wakes) | {1e3 * tr['z_m']:.3f} | "
             f"{1e3 * tr['pitch_rad']:.4f} | "
             + ", ".join(f"{1e3 * z:.3f}" for z in tr["z_scm_m"]) + " |",
             f"| paper-style (uniform-height tables) | {1e3 * pt['z_m']:.3f} | "
             f"{1e3 * pt['pitch_rad']:.4f} | "
             + ", ".join(f"{1e3 * z:.3f}" for z in pt["z_scm_m"]) + " |", "",
             "H(0) = −dF_z,l/dz_k per side (kN/m), SCM 1 front:", ""]
    lines += _mat(h["H0"], 0.0)
    lines += ["", f"H(2π·{f_h:g} Hz): stiffness Re H (kN/m), in brackets the damping Im H/Ω "
              "(N s/m, > 0 dissipates):", ""]
    lines += _mat(h["H_f"], 2 * np.pi * f_h)
    return lines


def _frequency_lines(h: dict) -> list[str]:
    """The modes' frequencies and growth of each model (paper, mean force, H variants)."""
    qs, mf = h["quasi_static_hz"], h["mean_force_hz"]
    lines = ["", "| model | f1 (Hz) | σ1 (1/s) | ζ1 (%) | f2 (Hz) | σ2 (1/s) | ζ2 (%) |",
             "|---|---|---|---|---|---|---|",
             "| paper (quasi-static) | 2.0 | – | – | 2.4 | – | – |",
             f"| mean-force model (uniform-height tables) | {mf[0]:.4f} | 0 | 0 | {mf[1]:.4f} | 0 | 0 |",
             f"| quasi-static 4×4 Re H(0) at the coupled trim | {qs[0]:.4f} | 0 | 0 | {qs[1]:.4f} | 0 | 0 |"]
    labels = {"full": "H(Ω), all effects", "no_wake": "H(Ω) without the wake (diagonal only)",
              "no_lag": "without lag: H(0) at every Ω", "no_surge": "H(Ω) without surge (x fixed)"}
    lines += [_modes_row(labels[k], h["modes"][k]) for k in ("full", "no_wake", "no_lag",
                                                              "no_surge")]
    return lines


def _energy_lines(h: dict) -> list[str]:
    """The power balance of each mode's heave/pitch motion."""
    e = h["energy"]
    lines = ["", "Power balance of each mode's heave/pitch motion (both sides, per m² of the "
             "normalised shape; `oscillation_energy`):", "",
             "| mode | fed = Δpropulsion − ΔJoule (W) | −(Ω/2) Im aᴴHa (W) | own currents (W) | "
             "wake (W) | σ = fed/2E (1/s) | σ of the mode (1/s) |", "|---|---|---|---|---|---|---|"]
    for n, (en, md) in enumerate(zip(e, h["modes"]["no_surge"]), start=1):
        lines.append(f"| {n} | {en['fed_balance']:.5g} | {en['fed_force']:.5g} | "
                     f"{en['fed_self']:.4g} | {en['fed_wake']:.4g} | {en['sigma_energy']:+.4f} | "
                     f"{md['sigma_per_s']:+.4f} |")
    return lines


def _map_lines(res: dict) -> list[str]:
    """The mechanism, then the stability map's crossings and onsets per MMF and mode."""
    mp = res["map"]
    lines = ["", "Mechanism: the lag alone (diagonal H) damps both modes; the currents the "
             "leading SCMs leave in the coils (the off-diagonal, wake terms) feed more power "
             "into the motion than the own currents take out, so both modes grow. Without the "
             "lag (H(0)) the model is conservative.", "",
             f"Stability map (v = {res['map_speeds'][0]:g} … {res['map_speeds'][1]:g} m/s, "
             f"{res['map_speeds'][2]} speeds, re-trimmed; `out/stability/stability_map.nc`, "
             "`stability_sigma_zeta.png`, `stability_root_locus.png`):", "",
             "| MMF (kAt) | mode | levitates from (m/s) | onset (m/s) | strongest growth | "
             "grows at 100 m/s |", "|---|---|---|---|---|---|"]
    lev = {(c["mmf_kat"], c["mode"]): c for c in mp["crossings"] if c["direction"] == "levitates"}
    for o in mp["onset"]:
        lv = lev.get((o["mmf_kat"], o["mode"]))
        on = "none" if o["v_mps"] is None else f"{o['v_mps']:.2f}"
        grow = ("–" if o["sigma_max_per_s"] is None else
                f"{o['sigma_max_per_s']:+.3f} 1/s at {o['v_max_growth_mps']:g} m/s")
        lines.append(f"| {o['mmf_kat']:g} | {o['mode']} | "
                     f"{'–' if lv is None else format(lv['v_mps'], '.2f')} | {on} | {grow} | "
                     f"{'yes' if o['unstable_at_highest'] else 'no'} |")
    return lines


def _cure_lines(res: dict, v: float, mmf: float) -> list[str]:
    """The skyhook damping that cures both modes, and the section's wall time."""
    cure = res["cure"]
    cm = cure["modes_at_headline"]
    return ["", f"Cure: an ideal skyhook damper, force −c ż at each of the 8 SCM positions, "
            f"needs **c = {cure['c_ns_per_m']:.0f} N s/m** for ζ ≥ {100 * cure['zeta_min']:g} % "
            f"of both modes over {cure['speeds'][0]:g}–{cure['speeds'][1]:g} m/s × "
            f"{MMFS[0]:g}–{MMFS[-1]:g} kAt (worst point {cure['v_mps']:.2f} m/s, "
            f"{cure['mmf_kat']:g} kAt). This is what an active damping coil or a controller "
            "would have to supply (the magnetic damping of the guideway itself is negative). "
            f"At {v:g} m/s, {mmf:g} kAt it gives f = {cm[0]['f_hz']:.3f} / {cm[1]['f_hz']:.3f} Hz, "
            f"ζ = {100 * cm[0]['zeta']:.2f} / {100 * cm[1]['zeta']:.2f} %; mean damper power "
            f"{cure['power_w_per_mm'][0]:.1f} / {cure['power_w_per_mm'][1]:.1f} W per "
            "(mm of end-SCM amplitude)² (all 8 dampers).",
            "", f"(stability section: {res['wall_time_s']:.0f} s)", ""]


def append_stability_section(cfg: Config, out: Path, quick: bool = False) -> dict:
    """Run :func:`stage_stability` into ``out/stability`` and append its section to
    ``out/report.md``."""
    res = stage_stability(cfg, Path(out) / "stability", quick)
    with open(Path(out) / "report.md", "a") as f:
        f.write("\n".join(section_lines(res)))
    return res
