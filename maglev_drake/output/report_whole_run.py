"""The "whole run" section of the report (``maglev-drake reproduce``; issue 15).

1. The test vehicle's run on its 200 m line with the coupled model: at rest on its landing
   wheels, accelerate, lift off, cruise at 14 m/s, brake and land (profile
   :data:`PROFILE` at 310 kAt, :mod:`maglev_drake.studies.whole_run`): the time history of v,
   z, pitch and wheel load (``whole_run.png``), lift-off and landing, contact, the energy
   balance; the record in ``whole_run.nc``.
2. What the growing beat becomes (:mod:`maglev_drake.studies.bifurcation`): the bifurcation
   diagram near the onset at 310 kAt, pitch and heave amplitude against speed from two starts,
   converged cycles as points, landings, decays and undecided runs marked apart, the band and
   the stability map's onset (``bifurcation.png``), and the verdict from the converged cycles'
   amplitude law, from the long runs of ``analyses/bifurcation.py`` (stored, dated, in
   ``analyses/results/bifurcation_310.json``; ~8 min, too long for the report itself), with
   one line each for 300 and 320 kAt when ``bifurcation_300.json`` / ``_320.json`` exist;
   without the 310 kAt results the section says how to make them.
"""

from __future__ import annotations

import json
from pathlib import Path


from maglev_drake.config import Config
from maglev_drake.studies.bifurcation import ONSET_TOL_MPS

PROFILE = "0:0,6:14,14:14,20:0"
QUICK_PROFILE = "0:0,3:14,5:14,8:0"
MMF = 310.0
BIFURCATION = Path(__file__).resolve().parents[2] / "analyses" / "results" / \
    "bifurcation_310.json"
OTHER_MMFS = [BIFURCATION.with_name(f"bifurcation_{m}.json") for m in (300, 320)]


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
                     "(~8 min) and reproduce again.")
        return lines
    lines += bifurcation_lines(bif) + ["", "![bifurcation](bifurcation.png)"]
    return lines


def bifurcation_results(bif: dict) -> list[dict]:
    """The stored study's runs of both starts as one list (each with its start and MMF), in the
    layout :func:`maglev_drake.output.plots_bifurcation.plot_bifurcation_run` draws."""
    from maglev_drake.studies.bifurcation import parse_start

    return [{**r, "start": parse_start(s), "mmf_kat": bif["mmf_kat"]}
            for s in bif["starts"] for r in bif["runs"][s]]


def bifurcation_lines(bif: dict) -> list[str]:
    """The bifurcation findings from converged cycles only: the onset, the outcomes per start,
    the band of cycles and how it ends, the amplitude law and its verdict, the ramps."""
    law, v_on = bif["law"], bif["map_onset_mps"]
    out = [f"What the growing beat becomes (`analyses/bifurcation.py`, measured "
           f"{bif['measured_utc']}, {bif['mmf_kat']:g} kAt, {bif['duration_s']:g} s per speed "
           f"on the compiled engine and the endless line; amplitude = half peak-to-peak of the "
           f"coil-period-averaged pitch over the last {bif['definitions']['span_s']:g} s, "
           f"converged when its {bif['definitions']['window_s']:g} s windows agree within "
           f"{100 * bif['definitions']['tol']:g} % and their fitted rate is below "
           f"{bif['definitions']['rate_tol_per_s']:g} 1/s): stability-map onset {_v(v_on)}.",
           ""]
    for s in bif["starts"]:
        kinds = {}
        for r in bif["runs"][s]:
            kinds.setdefault(r["outcome"], []).append(r)
        parts = [f"{k.replace('_', ' ')} at {_speeds(rs)} m/s" for k, rs in kinds.items()]
        cyc = kinds.get("limit_cycle", [])
        band = (f"; cycles from {min(r['v_mps'] for r in cyc):g} to "
                f"{max(r['v_mps'] for r in cyc):g} m/s, pitch "
                f"{min(r['pitch_amp_mrad'] for r in cyc):.1f}-"
                f"{max(r['pitch_amp_mrad'] for r in cyc):.1f} mrad") if cyc else ""
        out.append(f"- from {s}: " + "; ".join(parts) + band + ".")
    out.append(_law_line(law))
    for r in bif.get("ramps", []):
        a = r["agreement"]
        legs = ", ".join(f"{x['ramp_s']:g} s ({1e3 * x['rate_mps2']:+.2f} mm/s^2, first "
                         f"contact {_v(x['v_landing_mps'])}, last "
                         f"{_v(x.get('v_last_contact_mps'))})" for x in r["runs"])
        out.append(f"- ramp {r['runs'][0]['v_from']:g} -> {r['runs'][0]['v_to']:g} m/s over "
                   f"{legs}: the two rates' amplitudes differ by at most "
                   f"{_v(None if a['max_rel_diff'] is None else 100 * a['max_rel_diff'], ' %')}"
                   f" in {a['bins']} bins of 0.05 m/s.")
    out += _contact_lines(bif)
    for other in bif.get("other_mmfs", []):
        cyc = [r for s in other["starts"] for r in other["runs"][s] if r["outcome"] == "limit_cycle"]
        band = (f"cycles from {min(r['v_mps'] for r in cyc):g} to {max(r['v_mps'] for r in cyc):g}"
                f" m/s (pitch {min(r['pitch_amp_mrad'] for r in cyc):.1f}-"
                f"{max(r['pitch_amp_mrad'] for r in cyc):.1f} mrad)") if cyc else "no cycle"
        out.append(f"- {other['mmf_kat']:g} kAt (measured {other['measured_utc']}, onset "
                   f"{_v(other['map_onset_mps'])}): {band}; "
                   + _law_line(other["law"])[2:].replace("amplitude law", "law", 1))
    ud = bif.get("up_down")
    if ud and ud["max_rel_diff"] is not None:
        out.append(f"- the slower up and down legs differ by at most {100 * ud['max_rel_diff']:.1f}"
                   f" % (at {ud['at_v_mps']:.3f} m/s): hysteresis shows as a difference beyond "
                   "the two rates' own.")
    return out


def _law_line(law: dict) -> str:
    """The amplitude law's finding and its verdict, from converged cycles only."""
    head = (f"- amplitude law from the {law['n']} converged cycles within {law['near_mps']:g} "
            f"m/s above the onset")
    if law["v0_mps"] is None:
        return head + f": too few to fit: **{law['verdict']}**."
    coexist = law["coexisting_v_mps"]
    return (head + f": pitch A^2 = {law['slope_mrad2_per_mps']:.0f} (v - {law['v0_mps']:.3f} "
            f"m/s) mrad^2, residual r.m.s. {law['residual_rms']:.1f} mrad^2; A^2 ~ (v - v_onset)"
            f"^{law['beta']:.2f} (1 for the square-root law); "
            + (f"a cycle and a landing or decay from different starts at "
               f"{', '.join(f'{v:g}' for v in coexist)} m/s (bistable: hysteresis)" if coexist
               else "no speed with a cycle from one start and a landing or decay from the other")
            + (f"; its zero {law['v_onset_mps'] - law['v0_mps']:.2f} m/s below the onset (a "
               "finite amplitude there)" if law["v0_mps"] < law["v_onset_mps"] - ONSET_TOL_MPS else "")
            + f": **{law['verdict']}**.")


def _contact_lines(bif: dict) -> list[str]:
    """The runs from a landed state: speeds where the wheel contact lasts to the run's end."""
    rows = bif.get("contact_start") or []
    if not rows:
        return []
    stay = [r for r in rows if r["outcome"] == "landing"
            and r.get("t_last_contact_s") is not None
            and r["t_last_contact_s"] >= bif["duration_s"] - 1.0]
    s = rows[0]["start"]
    return [f"- from the state the landed down-ramp ended in (z = {s['z0_mm']:.1f} mm, pitch "
            f"{s['pitch0_mrad']:.1f} mrad, at rest on the wheels): the vehicle stays on its "
            f"wheels to the end of the run at {_speeds(stay) or 'no speed'} m/s of "
            f"{_speeds(rows)} m/s: a wheel-contact state coexisting with the levitated trim "
            "and cycles there (hysteresis at the band's end, not at the onset)."]


def _speeds(rows) -> str:
    return ", ".join(f"{r['v_mps']:g}" for r in rows)


def _v(x, unit=" m/s"):
    return "n/a" if x is None else f"{x:.2f}{unit}"


def append_whole_run(cfg: Config, out: Path, quick: bool, res: dict, report: Path) -> None:
    """Run the whole-run stage, draw the bifurcation diagram from the stored long runs, store
    the results in ``res["whole_run"]`` and append the section to ``report``."""
    from maglev_drake.output.plots_bifurcation import plot_bifurcation_run

    run = stage_whole_run(cfg, out, quick)
    bif = json.loads(BIFURCATION.read_text()) if BIFURCATION.is_file() else None
    if bif is not None:
        bif["other_mmfs"] = [json.loads(p.read_text()) for p in OTHER_MMFS if p.is_file()]
        plot_bifurcation_run(bifurcation_results(bif), out / "bifurcation.png",
                             bif["map_onset_mps"])
    res["whole_run"] = {"run": run, "bifurcation": None if bif is None else {
        k: bif[k] for k in ("measured_utc", "map_onset_mps", "law")}}
    report.write_text(report.read_text() + "\n".join(section_lines(run, bif)) + "\n")


def section(cfg: Config, out: Path, res: dict, quick: bool) -> None:
    """The report's section hook (``output.report.SECTIONS``)."""
    append_whole_run(cfg, out, quick, res, out / "report.md")
