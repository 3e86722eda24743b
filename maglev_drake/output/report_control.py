"""Report section "active damping in the loop" (issue 26): the controller against the passive
cures, and its robustness.

1. Comparison (:func:`comparison_rows`): the rigid vehicle, the ideal skyhook, the secondary
   suspension and the optimiser's design (the margins of the design section's table,
   ``res["design"]``, the same speeds and MMF), the skyhook controller on the rigid vehicle
   (damper coils at the SCMs) and on the suspended one with ``c_z = 0`` (bogie actuators), and
   the LQG controller on both (:func:`lqg_rows`: its gain schedule over the measured speed,
   :mod:`maglev_drake.dynamics.gain_schedule`). Worst sigma and zeta over the speeds
   (moving-frame route); from one coupled run per row at 14 m/s, 4 s, from 40 mm (the
   controllers in the Drake diagram, the suspended ones with their bogie actuators): comfort a_w at the C.G. (ISO 2631,
   :mod:`maglev_drake.studies.comfort`), the peak actuator (per SCM or bogie) or damper force
   per side, the mean power absorbed (W, both sides); and
   the static stroke of the suspension's spring (mm).
2. Robustness (:mod:`maglev_drake.studies.control_robustness`): worst zeta per plant variant
   and vehicle, and the whole run with the force limit cut (saturation).

``quick``: three speeds, no time runs (their columns "–"), no saturation run.
"""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np

from maglev_drake.config import Config

SPEEDS = np.arange(10.0, 30.0 + 1e-9, 2.0)
QUICK_SPEEDS = np.array([10.0, 20.0, 30.0])
MMF = 310.0
RUN = {"v": 14.0, "z0_mm": 40.0, "duration": 4.0}


def _run_row(cfg: Config, damping: float = 0.0) -> dict:
    """a_w, peak force, mean absorbed power of the module docstring's run of ``cfg``."""
    from maglev_drake.studies.simulate import run_summary, simulate

    r = simulate(cfg, "coupled", RUN["v"], MMF, RUN["z0_mm"], RUN["duration"], damping=damping)
    s, ds = run_summary(r), r.dataset
    row = {"a_w_mps2": s["comfort"]["centre"]["iso_aw_mps2"], "peak_force_n": None,
           "absorbed_w": None}
    if "control" in s:
        row.update(peak_force_n=s["control"]["peak_force_n"],
                   absorbed_w=-s["control"]["mean_power_w"])
    elif damping > 0:   # z_dot_k = z_dot - X_k cos(pitch) pitch_dot (paper axes)
        zd = ds["z_dot"].values[:, None] - (np.cos(ds["pitch"].values) * ds["pitch_dot"].values
                                            )[:, None] * np.asarray(cfg.vehicle.scm_x)
        row.update(absorbed_w=s["damper_power_mean_w"], peak_force_n=float(damping
                                                                           * np.abs(zd).max()))
    elif "damper_force" in ds:
        row.update(peak_force_n=float(np.abs(ds["damper_force"].values).max()) / 2,
                   absorbed_w=float(ds["suspension_damper_power"].sum("bogie").mean()))
    return row


def _cure_row(cfg: Config, cure: dict, label: str, quick: bool) -> dict:
    from maglev_drake.studies import design as de

    dcfg, _ = de.design_config(cfg, cure["values"])
    row = {"row": label, "max_sigma_per_s": cure["max_sigma_per_s"],
           "min_zeta": cure["min_zeta"], "stroke_mm": cure.get("deflection_14_mm")}
    if not quick:
        row.update(_run_row(dcfg, cure["skyhook_ns_per_m"]))
    return row


def comparison_rows(cfg: Config, design: dict | None, robustness: list[dict],
                    quick: bool) -> list[dict]:
    """The module docstring's table, one dict per row."""
    from maglev_drake.studies import design as de
    from maglev_drake.studies.control_robustness import vehicles

    rows = []
    cures = (design or {}).get("cures", [])
    picks = [("rigid vehicle", lambda c: c["cure"].startswith("rigid")),
             ("ideal skyhook", lambda c: c["skyhook_ns_per_m"] > 0),
             ("passive suspension", lambda c: c["cure"].startswith("secondary suspension (")),
             ("optimiser's design", lambda c: c["cure"].startswith("optimum"))]
    for label, pick in picks:
        cure = next((c for c in cures if pick(c)), None)
        if cure is not None:
            rows.append(_cure_row(cfg, cure, cure["cure"], quick))
    for name, vcfg in vehicles(cfg).items():
        nominal = next(r for r in robustness if r["variant"] == "nominal" and r["vehicle"] == name)
        row = {"row": f"skyhook controller, {name} ({nominal['site']} actuators)",
               "max_sigma_per_s": nominal["max_sigma_per_s"], "min_zeta": nominal["min_zeta"],
               "stroke_mm": (de.evaluate_point(vcfg, {}, [14.0], MMF).get("deflection_14_mm")
                             if name == "suspended" else None)}
        if not quick:
            row.update(_run_row(vcfg))
        rows.append(row)
    rows += lqg_rows(cfg, robustness, quick)
    return rows


def lqg_rows(cfg: Config, robustness: list[dict], quick: bool = False) -> list[dict]:
    """The LQG controller's rows: worst modes with its gain schedule (moving-frame route: the
    robustness table's nominal rows) and, unless ``quick``, the module docstring's run with the
    scheduled LqgSystem in the diagram."""
    from maglev_drake.dynamics.control_law import actuator_site
    from maglev_drake.studies.control_robustness import vehicles

    rows = []
    for name, vcfg in vehicles(cfg).items():
        lcfg = vcfg.replace(control={"kind": "lqg"})
        worst = next(r["lqg"] for r in robustness
                     if r["variant"] == "nominal" and r["vehicle"] == name)
        rows.append({"row": f"LQG controller, {name} ({actuator_site(lcfg)} actuators)",
                     "max_sigma_per_s": worst["max_sigma_per_s"], "min_zeta": worst["min_zeta"]})
        if not quick:
            rows[-1].update(_run_row(lcfg))
    return rows


def stage_control(cfg: Config, out: Path, res: dict, quick: bool = False) -> dict:
    """Robustness table, saturation run and comparison table (JSON-able dict)."""
    import time

    from maglev_drake.studies import control_robustness as cr

    t0 = time.perf_counter()
    speeds = QUICK_SPEEDS if quick else SPEEDS
    rob = cr.robustness_table(cfg, speeds, MMF, measure=not quick)
    worst = next(r["at_mps"] for r in rob if r["variant"] == "nominal" and r["vehicle"] == "rigid")
    return {"speeds_mps": [float(v) for v in speeds], "mmf_kat": MMF, "robustness": rob,
            "saturation": None if quick else cr.saturation_run(cfg, mmf_kat=MMF),
            "sampling": None if quick or worst is None else cr.sampling_effect(cfg, worst, MMF),
            "comparison": comparison_rows(cfg, res.get("design"), rob, quick),
            "control": {**dataclasses.asdict(cfg.control), "enabled": True},
            "wall_time_s": time.perf_counter() - t0}


def _f(x, spec):
    return "–" if x is None else format(x, spec)


def _comparison_lines(rows: list[dict]) -> list[str]:
    lines = ["| | worst sigma (1/s) | min zeta | a_w (m/s^2) | peak force (N) | "
             "absorbed (W) | stroke (mm) |", "|---|---|---|---|---|---|---|"]
    for r in rows:
        z = r.get("min_zeta")
        lines.append(f"| {r['row']} | {_f(r.get('max_sigma_per_s'), '+.3f')} | "
                     f"{'–' if z is None else f'{100 * z:.1f} %'} | {_f(r.get('a_w_mps2'), '.3f')}"
                     f" | {_f(r.get('peak_force_n'), '.0f')} | {_f(r.get('absorbed_w'), '.1f')} |"
                     f" {_f(r.get('stroke_mm'), '.1f')} |")
    return lines


def _zeta_cell(worst: dict) -> str:
    """'min zeta % (at m/s)' of a :func:`~maglev_drake.studies.control_robustness.worst_modes`
    result, or a dash."""
    if worst.get("min_zeta") is None:
        return "–"
    return f"{100 * worst['min_zeta']:.1f} % ({worst['at_mps']:g})"


def _robustness_lines(rob: list[dict], sat: dict | None,
                      sampling: dict | None = None) -> list[str]:
    lines = ["| plant | rigid: min zeta (at m/s) | suspended: min zeta (at m/s) | "
             "LQG rigid | LQG suspended | "
             "force noise, N rms (analytic; in time +- s.e.) |", "|---|---|---|---|---|---|"]
    for label in dict.fromkeys(r["variant"] for r in rob):
        cells = {r["vehicle"]: r for r in rob if r["variant"] == label}
        z = [_zeta_cell(cells[v]) for v in ("rigid", "suspended")]
        z += [_zeta_cell(cells[v].get("lqg") or {}) for v in ("rigid", "suspended")]
        r, t = cells["rigid"], cells["rigid"].get("force_noise_measured_n")
        noise = f"{r['force_noise_rms_n']:.1f}" + (
            "" if t is None else f"; {t:.2f} +- {r['force_noise_measured_se_n']:.2f}")
        lines.append(f"| {label} | {' | '.join(z)} | {noise} |")
    if sat is not None:
        lines += ["", f"Saturation: the whole run (`{sat['profile']}`, rigid vehicle) with the "
                  f"force limit cut to {sat['force_limit_n']:g} N: "
                  f"{sat['touchdowns_levitated']} touchdowns while levitated, peak force "
                  f"{sat['peak_force_n']:.0f} N, mean power {sat['mean_power_w']:.1f} W."]
    if sampling is not None:   # studies/control_robustness.sampling_effect
        z = {k: 100 * v["min_zeta"] for k, v in sampling.items() if isinstance(v, dict)}
        lines += ["", f"Sampling in time (rigid vehicle's free vibration at "
                  f"{sampling['v_mps']:g} m/s): worst zeta {z['ideal']:.2f} % with the ideal "
                  f"loop, {z['simulated']:.2f} % with simulated noise-free sensors "
                  f"(Floquet {z['floquet']:.2f} %)."]
    return lines


def section_lines(c: dict) -> list[str]:
    """The section as markdown lines."""
    k = c["control"]
    lines = ["", "## Active damping in the loop (controller against the passive cures)", "",
             f"Skyhook controller (`[control]`, `dynamics/control_law.py`): gains sky "
             f"{k['sky_gain']:g} / ground {k['ground_gain']:g} N s/m per actuator and side, "
             f"actuator {k['bandwidth_hz']:g} Hz, delay {1e3 * k['delay']:g} ms, sampling "
             f"{k['sample_rate']:g} Hz, limit {k['force_limit']:g} N. Worst mode over "
             f"{c['speeds_mps'][0]:g}-{c['speeds_mps'][-1]:g} m/s ({len(c['speeds_mps'])} "
             f"speeds) at {c['mmf_kat']:g} kAt (moving-frame route); a_w, peak force and "
             f"absorbed power from a {RUN['duration']:g} s coupled run at {RUN['v']:g} m/s from "
             f"{RUN['z0_mm']:g} mm; stroke: the spring's static deflection.", ""]
    lines += _comparison_lines(c["comparison"])
    lines += ["", "Robustness: the controller designed on the nominal vehicle, solved on "
              "perturbed plants (`studies/control_robustness.py`); the LQG columns: its gain "
              "schedule designed on the nominal vehicle at the nominal MMF.", ""]
    return lines + _robustness_lines(c["robustness"], c["saturation"], c.get("sampling")) + [""]


def control_section(cfg: Config, out: Path, res: dict, quick: bool) -> None:
    """The report's section hook (``output.report.SECTIONS``): ``res["control"]`` and the
    section appended to ``out/report.md``."""
    res["control"] = stage_control(cfg, out, res, quick)
    report = Path(out) / "report.md"
    report.write_text(report.read_text() + "\n".join(section_lines(res["control"])) + "\n")
