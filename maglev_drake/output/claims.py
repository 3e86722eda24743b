"""The paper's checkable claims, shared by the report's sections and the documentation.

:func:`evaluate_claims` judges every checkable statement of Yu et al. (2023) against a
``results.json``-like dict (pure: no computation beyond the numbers in it); :func:`sweep_claims`
judges the §5.2 sweep claims on the plain-value view :func:`sweep_results` of any sweep Dataset
(the table sweep in :mod:`.report`, the coupled one in :mod:`.report_coupled_sweep`);
:func:`claims_table` renders claims as the report's markdown table. ``BEAT_CASE`` is the
headline run every section uses (v = 14 m/s, 310 kAt, z(0) = 40 mm).

This module imports no other report module, so the report's sections form no import cycle.
"""

from __future__ import annotations

import numpy as np

BEAT_CASE = {"v": 14.0, "mmf": 310.0, "z0_mm": 40.0}
PAPER_Z0_300 = {13.0: 43.5, 14.0: 41.4, 15.0: 39.8}
PAPER_MODES_HZ = (2.0, 2.4)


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


def claim(section, text, paper, model, holds):
    """One claim row: where in the paper, what, the paper's and this model's values, verdict."""
    return {"section": section, "claim": text, "paper": paper, "model": model,
            "holds": bool(holds)}


def evaluate_claims(res: dict) -> list[dict]:
    """Every checkable statement of the paper against this model's numbers in ``res``."""
    out = []
    z0 = {(r["v_mps"], r["mmf_kat"]): r["z0_mm"] for r in res["forces"]["z0_mm"]}
    fit = [z0[(v, 300.0)] for v in PAPER_Z0_300]
    out.append(claim("§3", "z0 at 300 kAt, v = 13, 14, 15 m/s (calibration target)",
                      "43.5, 41.4, 39.8 mm", ", ".join(f"{z:.2f}" for z in fit) + " mm",
                      all(abs(z - p) <= 0.5 for z, p in zip(fit, PAPER_Z0_300.values()))))
    vals = np.array([[z0[(v, m)] for m in (300.0, 310.0, 320.0)] for v in (13.0, 14.0, 15.0)])
    out.append(claim("§3, Fig. 7b", "z0 over v x MMF lies in 34-44 mm (validation, 33-45 accepted)",
                      "34-44 mm", f"{vals.min():.2f}-{vals.max():.2f} mm",
                      vals.min() > 33 and vals.max() < 45))
    out.append(claim("§3", "z0 decreases as v grows and as MMF grows", "yes",
                      "yes" if (np.diff(vals, axis=0) < 0).all() and (np.diff(vals, axis=1) < 0).all()
                      else "no",
                      (np.diff(vals, axis=0) < 0).all() and (np.diff(vals, axis=1) < 0).all()))
    f = res["forces"]
    out.append(claim("§2.1", "no force with the SCMs on the null plane (z = 0)", "0 N",
                      f"{f['null_flux_max_abs_fz_N']:.1e} N (peak table force "
                      f"{f['max_abs_fz_N']:.0f} N)",
                      f["null_flux_max_abs_fz_N"] < 1e-9 * f["max_abs_fz_N"]))
    lift = np.array(next(r["lift_N"] for r in f["scm_mean_lift_40mm_N"]
                         if (r["v_mps"], r["mmf_kat"]) == (14.0, 310.0)))
    out.append(claim("§4, §5.2", "mean force on rear SCMs 3+4 exceeds front SCMs 1+2 "
                      "(v = 14, 310 kAt, z = 40 mm)", "3+4 > 1+2",
                      f"{lift[2] + lift[3]:.0f} N vs {lift[0] + lift[1]:.0f} N",
                      lift[2] + lift[3] > lift[0] + lift[1]))
    m = next(r for r in res["modes"] if (r["v_mps"], r["mmf_kat"]) == (14.0, 310.0))
    fm = [mm["freq_hz"] for mm in m["modes"]]
    out.append(claim("§5.1, Fig. 11", "two coupled heave-pitch modes near 2 and 2.4 Hz "
                      "(±10 %, v = 14, 310 kAt, Drake Linearize)", "2.0, 2.4 Hz",
                      f"{fm[0]:.3f}, {fm[1]:.3f} Hz (hand 2-DOF {m['hand_freq_hz'][0]:.3f}, "
                      f"{m['hand_freq_hz'][1]:.3f})",
                      all(abs(a - b) <= 0.1 * b for a, b in zip(fm, PAPER_MODES_HZ))))
    out.append(claim("§5.2", "mean pitch negative at the trim of every (v, MMF)", "< 0",
                      f"{min(r['trim']['pitch_eq'] for r in res['modes']) * 1e3:.2f} to "
                      f"{max(r['trim']['pitch_eq'] for r in res['modes']) * 1e3:.2f} mrad",
                      all(r["trim"]["pitch_eq"] < 0 for r in res["modes"])))
    out += beat_claims(res.get("beat", {}), fm)
    if "sweep" in res:
        out += sweep_claims(res["sweep"])
    return out


def beat_claims(beat: dict, fm) -> list[dict]:
    """The §5.1 claims on the table-model beat run's summary; ``fm`` the modal frequencies."""
    out = []
    t = beat.get("table")
    if not t or t.get("status") != "ok":
        return [claim("§5.1", "table-model beat run", "runs", t and t.get("message"), False)]
    peaks = sorted(p["freq_hz"] for p in t["modal_peaks"]["z_ddot"])
    out.append(claim("§5.1, Fig. 11", "FFT peaks of z'' at the two modal frequencies "
                      "(within 0.15 Hz of Linearize)", "2, 2.4 Hz",
                      ", ".join(f"{p:.3f}" for p in peaks) + " Hz",
                      len(peaks) == 2 and all(abs(a - b) <= 0.15 for a, b in zip(peaks, fm))))
    h = {(p["n"], p["offset_hz"]): p for p in t["harmonic_peaks"]["z_ddot"]}
    a1, a2 = h[(1, 0.0)], h[(2, 0.0)]
    out.append(claim("§5.1, Fig. 11", "harmonics at v/p and 2v/p in z'', the second stronger",
                      "38.9, 77.8 Hz; 2nd dominant",
                      f"{a1['freq_hz']:.2f} Hz ({a1['amp']:.3g} m/s²), {a2['freq_hz']:.2f} Hz "
                      f"({a2['amp']:.3g} m/s²)",
                      abs(a1["freq_hz"] - 14 / 0.36) < 0.2 and abs(a2["freq_hz"] - 28 / 0.36) < 0.2
                      and a2["amp"] > a1["amp"]))
    side = [p for p in t["harmonic_peaks"]["z_ddot"] if p["offset_hz"] != 0.0]
    found = [p for p in side if abs(p["freq_hz"] - p["f_expected_hz"]) < 0.1]
    out.append(claim("§5.1, Fig. 11", "sidebands n v/p ± λ around the harmonics",
                      "present", f"{len(found)} of {len(side)} found within 0.1 Hz",
                      len(side) > 0 and len(found) >= len(side) // 2))
    beat_hz = t["beat_hz"]["z"]
    shown = (f"{beat_hz:.3f} Hz" if beat_hz is not None
             else f"not resolved ({t['beat_reason']['z']})")
    out.append(claim("§5.1, Figs. 9-10", "beat in z(t): envelope frequency = f2 - f1",
                      "≈ 0.4 Hz", f"{shown} (f2 - f1 = {fm[1] - fm[0]:.3f} Hz)",
                      beat_hz is not None and abs(beat_hz - (fm[1] - fm[0])) <= 0.05))
    return out


def _nanargmin(arr):
    """Index of the smallest finite value, or None when there is none (every case failed)."""
    arr = np.asarray(arr, float)
    return None if np.isnan(arr).all() else int(np.nanargmin(arr))


def _interior(arr) -> bool:
    k = _nanargmin(arr)
    return k is not None and 0 < k < len(arr) - 1


def sweep_claims(s: dict) -> list[dict]:
    """The §5.2 claims judged on a :func:`sweep_results` view (cases not ``ok`` left out)."""
    out = []
    z0 = np.array(s["z0_mm"])
    zm, za = np.array(s["z_mean"]) * 1e3, np.array(s["z_amp"]) * 1e3
    pm, pa = np.array(s["pitch_mean"]), np.array(s["pitch_amp"])
    th = np.array(s["z0_theory"]) * 1e3
    ok = np.array(s["status"]) == "ok"
    n_ok = int(ok.sum())
    out.append(claim("§5.2", "all sweep cases run to the end", f"{ok.size} cases",
                      f"{n_ok} ok", n_ok == ok.size))
    dz = np.nanmedian(np.where(ok, zm - th[None], np.nan), axis=0)
    out.append(claim("§5.2, Figs. 12-14a", "z_mean slightly above the theory z0 "
                      "(median over z(0), each v, MMF)", "slightly larger",
                      f"{np.nanmin(dz):+.2f} to {np.nanmax(dz):+.2f} mm", (dz > 0).all() and
                      (dz < 3).all()))
    arg = [_nanargmin(np.where(ok[:, i, j], za[:, i, j], np.nan))
           for i in range(th.shape[0]) for j in range(th.shape[1])]
    near = [np.inf if k is None else abs(z0[k] - t) for k, t in zip(arg, th.ravel())]
    out.append(claim("§5.2, Figs. 12-14b", "z_amp smallest for z(0) near z0, larger away",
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
            out.append(claim(sec, f"{key} decreases as {what} grows (mean over z(0))",
                              "decreasing", f"{int((d < 0).sum())} of {d.size} steps decrease"
                              + extra, (d < 0).all()))
    out.append(claim("§5.2", "mean pitch negative in every case", "< 0",
                      f"max {np.nanmax(np.where(ok, pm, np.nan)) * 1e3:.2f} mrad",
                      (np.where(ok, pm, -1) < 0).all()))
    shapes = [("z_mean first decreases then increases with z(0)", zm),
              ("|pitch_mean| first increases then decreases with z(0)", -np.abs(pm)),
              ("pitch_amp first decreases then increases with z(0)", pa)]
    for text, arr in shapes:
        inner = [_interior(np.where(ok[:, i, j], arr[:, i, j], np.nan))
                 for i in range(th.shape[0]) for j in range(th.shape[1])]
        out.append(claim("§5.2 (1)", text, "yes", f"{sum(inner)} of {len(inner)} (v, MMF)",
                          all(inner)))
    return out


def claims_table(claims: list[dict]) -> list[str]:
    """Markdown lines of the claims table (§, claim, paper, this model, holds)."""
    lines = ["| § | claim | paper | this model | holds |", "|---|---|---|---|---|"]
    for c in claims:
        lines.append(f"| {c['section']} | {c['claim']} | {c['paper']} | {c['model']} | "
                     f"{'yes' if c['holds'] else '**no**'} |")
    return lines
