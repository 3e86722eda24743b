"""The "whole run" section of the report (``maglev-drake reproduce``; issue 15).

1. The test vehicle's run on its 200 m line with the coupled model: at rest on its landing
   wheels, accelerate, lift off, cruise at 14 m/s, brake and land (profile
   :data:`PROFILE` at 310 kAt, :mod:`maglev_drake.studies.whole_run`): the time history of v,
   z, pitch and wheel load (``whole_run.png``), lift-off and landing, contact, the energy
   balance; the record in ``whole_run.nc``.
2. What the growing beat becomes (:mod:`maglev_drake.studies.bifurcation`): the bifurcation
   diagram, pitch amplitude against speed at 300 / 310 / 320 kAt with the stability map's
   onset speeds (``bifurcation.png``), from the long runs of ``analyses/bifurcation.py``
   (stored in ``analyses/results/bifurcation.json`` and ``near_onset.json``, dated; they take
   ~25-35 min, too long for the report itself); without them the section says how to make
   them.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
from matplotlib.figure import Figure

from maglev_drake.config import Config

PROFILE = "0:0,6:14,14:14,20:0"
QUICK_PROFILE = "0:0,3:14,5:14,8:0"
MMF = 310.0
BIFURCATION = Path(__file__).resolve().parents[2] / "analyses" / "results" / "bifurcation.json"
NEAR_ONSET = BIFURCATION.with_name("near_onset.json")
# outcome: (marker, colour)
MARKERS = {"limit_cycle": ("o", "C2"), "landing": ("v", "C0"), "decays": ("o", "C1"),
           "growing": ("^", "C3"), "no_trim": ("x", "0.5")}


def stage_whole_run(cfg: Config, out: Path, quick: bool = False) -> dict:
    """Run the profile, write ``whole_run.nc`` and ``whole_run.png``; its summary keys."""
    from maglev_drake.output.plots_run import plot_whole_run
    from maglev_drake.speed_profile import SpeedProfile
    from maglev_drake.studies.simulate import run_summary, save_run, simulate

    text = QUICK_PROFILE if quick else PROFILE
    prof = SpeedProfile.parse("profile", text, cfg)
    duration = float(prof.t[-1])
    r = simulate(cfg, "coupled", prof.v_max, MMF, None, duration, profile=prof)
    save_run(r, out / "whole_run.nc")
    plot_whole_run(r.dataset, cfg.vehicle.touchdown_z, r.report, out / "whole_run.png")
    s = run_summary(r)
    keep = ("status", "liftoff", "landing", "wheels", "energy_balance", "wall_time")
    return {"profile": text, "mmf_kat": MMF, "duration_s": duration,
            **{k: s.get(k) for k in keep}, "figure": "whole_run.png"}


def plot_bifurcation(data: dict, path=None) -> Figure:
    """Pitch r.m.s. amplitude of the beat runs against speed, one panel per MMF, the marker by
    outcome (limit cycle, landing: the amplitude before the wheels, decays, still growing); the
    up/down speed ramps as lines; the stability map's onset speeds (dashed) and the time-domain
    onsets (dotted)."""
    mmfs = data["mmfs"]
    fig = Figure(figsize=(8, 2.8 * len(mmfs)), layout="constrained")
    axes = np.atleast_1d(fig.subplots(len(mmfs), 1, sharex=True))
    d = data["diagram"]
    for i, (ax, m) in enumerate(zip(axes, mmfs)):
        amp = 1e3 * np.asarray(d["pitch_rms_rad"][i], float)
        for kind, (mk, colour) in MARKERS.items():
            sel = np.asarray(d["outcome"][i]) == kind
            if sel.any():
                ax.plot(np.asarray(data["speeds"])[sel], amp[sel], mk, ms=7, ls="none",
                        color=colour, label=kind.replace("_", " "))
        for r in data.get("ramps", []):
            if r["mmf_kat"] != m:
                continue
            leg = np.asarray(r["leg"])
            for name, style in (("up", "k-"), ("down", "m-")):
                sel = leg == name
                ax.plot(np.asarray(r["v_mps"])[sel], 1e3 * np.asarray(r["pitch_rms_rad"])[sel],
                        style, lw=0.8, label=f"ramp {name}")
        for r in data["map_onset"]:
            if r["mmf_kat"] == m and r["v_mps"] is not None:
                ax.axvline(r["v_mps"], color="k", ls="--", lw=0.8)
        for r in data.get("time_domain_onset", []):
            if r["mmf_kat"] == m and r["v_onset_mps"] is not None:
                ax.axvline(r["v_onset_mps"], color="g", ls=":", lw=1.2)
        ax.set_yscale("log")
        ax.set_ylabel(r"pitch r.m.s. (mrad)")
        ax.set_title(f"MMF = {m:g} kAt (dashed: stability-map onsets; dotted: time-domain onset)",
                     fontsize="small")
        ax.grid(alpha=0.3)
    axes[0].legend(fontsize="x-small", ncol=3)
    axes[-1].set_xlabel("speed v (m/s)")
    fig.suptitle("What the growing beat becomes (coupled model, wheels as a contact)")
    if path is not None:
        fig.savefig(path, dpi=130)
    return fig


def section_lines(run: dict, bif: dict | None) -> list[str]:
    """Markdown of the section."""
    lo, la, w = run["liftoff"], run["landing"], run["wheels"]
    b = run.get("energy_balance") or {}
    ev = (lambda e: "none" if not e else f"t = {e['t_s']:.2f} s at {e['v_mps']:.2f} m/s")
    lines = ["", "## The whole run on the test line", "",
             f"Coupled model (Drake engine), {run['mmf_kat']:g} kAt, speed profile "
             f"`{run['profile']}` "
             f"(s:m/s), from rest on the landing wheels: lift-off {ev(lo)}, landing {ev(la)}; "
             f"{w['touchdowns']} touchdowns after the start, {w['time_on_wheels_s']:.2f} s on "
             f"the wheels, peak wheel load {w['peak_wheel_force_n'] / 1e3:.1f} kN.",
             ""]
    lev = w.get("levitated")
    if lev:
        lines.append(f"While levitated ({lev['time_s']:.2f} s): z from {1e3 * lev['z_min_m']:.1f}"
                     f" to {1e3 * lev['z_max_m']:.1f} mm, pitch from "
                     f"{1e3 * lev['pitch_min_rad']:.1f} to {1e3 * lev['pitch_max_rad']:.1f} mrad.")
    if b:
        lines.append(f"Energy balance: propulsion work {b['propulsion_work_j'] / 1e3:.1f} kJ = "
                     f"Joule {b['joule_j'] / 1e3:.1f} + kinetic {b['delta_kinetic_j'] / 1e3:.2f} "
                     f"+ potential {b['delta_potential_j'] / 1e3:.3f} + magnetic "
                     f"{b['delta_magnetic_j'] / 1e3:.3f} + wheels {b['wheels_j'] / 1e3:.2f} + "
                     f"rolling {b['rolling_j'] / 1e3:.2f} kJ, residual "
                     f"{b['residual_rel']:.1e} of the propulsion work.")
    lines += ["", f"![whole run]({run['figure']})", ""]
    if bif is None:
        lines.append("Bifurcation diagram: run `.venv/bin/python analyses/bifurcation.py` "
                     "(~20-30 min) and reproduce again.")
        return lines
    lines += bifurcation_lines(bif) + ["", "![bifurcation](bifurcation.png)"]
    return lines


def bifurcation_lines(bif: dict) -> list[str]:
    """The bifurcation findings: onsets (map vs time domain), outcomes per MMF, the Landau
    coefficient's sign, the ramps' hysteresis."""
    out = [f"What the growing beat becomes (`analyses/bifurcation.py`, measured "
           f"{bif['measured_utc']}, {bif['duration_s']:g} s per speed):", ""]
    for r in bif["time_domain_onset"]:
        mp = min((m["v_mps"] for m in bif["map_onset"] if m["mmf_kat"] == r["mmf_kat"]
                  and m["v_mps"] is not None), default=None)
        out.append(f"- {r['mmf_kat']:g} kAt: onset {r['v_onset_mps']:.2f} m/s in the time "
                   f"domain (mode {r['mode']}), {mp:.2f} m/s in the stability map.")
    d = bif["diagram"]
    for i, m in enumerate(bif["mmfs"]):
        kinds = {}
        for v, k in zip(bif["speeds"], d["outcome"][i]):
            kinds.setdefault(k, []).append(f"{v:g}")
        l1 = [x for x, k in zip(d["landau_l1"][i], d["outcome"][i])
              if x is not None and np.isfinite(x) and k in ("landing", "growing")]
        out.append(f"- {m:g} kAt: " + "; ".join(f"{k.replace('_', ' ')} at {', '.join(v)} m/s"
                                                for k, v in kinds.items())
                   + (f"; Landau l_1 of the levitated growth from {min(l1):+.3g} to "
                      f"{max(l1):+.3g} 1/(s rad^2)"
                      + (" (no consistent sign: the growth is close to exponential up to the "
                         "wheels)" if min(l1) < 0 < max(l1) else "") if l1 else ""))
    near = bif.get("near_onset")
    if near and near.get("landau_l1") is not None:
        s0, l1 = near["landau_sigma0_per_s"], near["landau_l1"]
        kind = "supercritical" if l1 < 0 else "subcritical"
        cycle = (f"its limit cycle would have a pitch r.m.s. of {1e3 * (s0 / -l1) ** 0.5:.1f} "
                 f"mrad" if l1 < 0 else "no small limit cycle")
        out.append(f"- near the onset ({near['v_mps']:g} m/s, {near['mmf_kat']:g} kAt, "
                   f"measured {near['measured_utc']}): the growth rate "
                   f"{'falls' if l1 < 0 else 'rises'} with the amplitude, "
                   f"Landau fit sigma_0 = {s0:.3f} 1/s, l_1 = {l1:.0f} 1/(s rad^2) (r.m.s.): "
                   f"{kind}; {cycle}, the wheels were reached at "
                   f"{1e3 * near['pitch_rms_rad']:.1f} mrad r.m.s. (t = "
                   f"{_v(near['t_landing_s'], ' s')}).")
    for r in bif.get("ramps", []):
        s = r["summary"]
        out.append(f"- ramp {r['v_low']:g} -> {r['v_high']:g} -> {r['v_low']:g} m/s at "
                   f"{r['mmf_kat']:g} kAt: first touchdown on the way up at "
                   f"{_v(s['first_touchdown_up_mps'])}, last contact on the way down at "
                   f"{_v(s['last_contact_down_mps'])}; largest down/up amplitude ratio "
                   f"{_v(s['max_down_over_up'], '')} at {_v(s['v_max_ratio_mps'])}.")
    return out


def _v(x, unit=" m/s"):
    return "n/a" if x is None else f"{x:.2f}{unit}"


def append_whole_run(cfg: Config, out: Path, quick: bool, res: dict, report: Path) -> None:
    """Run the whole-run stage, draw the bifurcation diagram from the stored long runs, store
    the results in ``res["whole_run"]`` and append the section to ``report``."""
    run = stage_whole_run(cfg, out, quick)
    bif = json.loads(BIFURCATION.read_text()) if BIFURCATION.is_file() else None
    if bif is not None and NEAR_ONSET.is_file():
        bif["near_onset"] = json.loads(NEAR_ONSET.read_text())
    if bif is not None:
        plot_bifurcation(bif, out / "bifurcation.png")
    res["whole_run"] = {"run": run, "bifurcation": None if bif is None else {
        k: bif[k] for k in ("measured_utc", "map_onset", "time_domain_onset")}}
    report.write_text(report.read_text() + "\n".join(section_lines(run, bif)) + "\n")


def section(cfg: Config, out: Path, res: dict, quick: bool) -> None:
    """The report's section hook (``output.report.SECTIONS``)."""
    append_whole_run(cfg, out, quick, res, out / "report.md")
