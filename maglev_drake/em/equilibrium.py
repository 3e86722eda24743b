"""Theory equilibrium height z0 of the mean-force model (paper §3, Eq. 18-22, Fig. 7).

F_z_all(z) = sum_i 2 |F_z_mean,i(z)| is the total mean levitation (upward, both sides) at body
height z (down, pitch 0). Following the paper it is fitted by a cubic without constant term,
a1 z^3 + a2 z^2 + a3 z, passing exactly through the origin and the three grid points nearest the
equilibrium; z0 solves F_z_all(z0) = m g in 0 < z0 < 80 mm.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import xarray as xr

Z0_MAX = 0.080


@dataclass(frozen=True)
class Equilibrium:
    """Result for one (v, MMF): z0 (m) or None, the cubic's coefficients and the fit points."""

    v: float
    mmf: float
    z0: float | None
    coeffs: tuple[float, float, float]
    fit_z: tuple[float, float, float]
    reason: str = ""


def total_levitation(fz_mean: np.ndarray) -> np.ndarray:
    """F_z_all (N, up +) from per-SCM mean forces of one side (..., n_scm, n_z), paper sign."""
    return -2.0 * np.sum(fz_mean, axis=-2)


def cubic_equilibrium(z: np.ndarray, f_all: np.ndarray, weight: float):
    """Paper's cubic fit and root. Returns (z0 or None, (a1, a2, a3), fit points, reason)."""
    above = np.nonzero((f_all >= weight) & (z > 0))[0]
    if len(above) == 0:
        return None, (np.nan,) * 3, (np.nan,) * 3, "levitation never reaches the weight"
    i = above[0]
    if i == 0 or z[i - 1] <= 0:
        i = max(i, 2)
    # the three grid points nearest the crossing between z[i-1] and z[i]
    cand = [k for k in (i - 2, i - 1, i, i + 1) if 1 <= k < len(z)]
    zc = 0.5 * (z[i - 1] + z[i])
    pts = sorted(sorted(cand, key=lambda k: abs(z[k] - zc))[:3])
    zp, fp = z[pts], f_all[pts]
    A = np.stack([zp**3, zp**2, zp], axis=1)
    a = np.linalg.solve(A, fp)
    roots = np.roots([a[0], a[1], a[2], -weight])
    real = roots[np.abs(roots.imag) < 1e-9].real
    ok = real[(real > 0) & (real < Z0_MAX)]
    if len(ok) == 0:
        return None, tuple(a), tuple(zp), f"no root of the cubic in (0, {Z0_MAX * 1e3:.0f}) mm"
    return float(ok[np.argmin(np.abs(ok - zc))]), tuple(a), tuple(zp), ""


def equilibria(tables: xr.Dataset, mass: float, gravity: float) -> list[Equilibrium]:
    """z0 for every (v, MMF) of the tables."""
    out = []
    z = tables.z.values
    for v in tables.v.values:
        for m in tables.mmf.values:
            f_all = total_levitation(tables.fz_mean.sel(v=v, mmf=m).values)
            z0, a, zp, why = cubic_equilibrium(z, f_all, mass * gravity)
            out.append(Equilibrium(float(v), float(m), z0, a, zp, why))
    return out


def equilibrium_table(tables: xr.Dataset, mass: float, gravity: float) -> dict:
    """JSON-ready z0 table: {"z0_mm": [{"v_mps", "mmf_kat", "z0_mm"}, ...], ...} (z0_mm null
    with a ``"reason"`` where there is no equilibrium; the fit's coefficients are then NaN,
    null in strict JSON), with the cubic fits, the coil constants, the null-flux residual and each SCM's mean lift at 40 mm."""
    eqs = equilibria(tables, mass, gravity)
    rows = [{"v_mps": e.v, "mmf_kat": e.mmf, "z0_mm": round(e.z0 * 1e3, 3)} if e.z0 is not None
            else {"v_mps": e.v, "mmf_kat": e.mmf, "z0_mm": None, "reason": e.reason} for e in eqs]
    fits = [{"v_mps": e.v, "mmf_kat": e.mmf, "a1_N_per_m3": e.coeffs[0],
             "a2_N_per_m2": e.coeffs[1], "a3_N_per_m": e.coeffs[2],
             "fit_z_mm": [round(1e3 * q, 3) for q in e.fit_z], "reason": e.reason} for e in eqs]
    lift = -tables.fz_mean.sel(z=0.04, method="nearest")  # levitation, up positive
    return {"z0_mm": rows, "cubic_fits": fits, "weight_N": mass * gravity,
            "coil": {"L_H": tables.attrs["L"], "R_ohm": tables.attrs["R"],
                     "tau_s": tables.attrs["tau"]},
            "null_flux_max_abs_fz_N": float(abs(tables.fz.sel(z=0.0)).max()),
            "max_abs_fz_N": float(abs(tables.fz).max()),
            "scm_mean_lift_40mm_N": [
                {"v_mps": float(v), "mmf_kat": float(m),
                 "lift_N": [round(float(f), 2) for f in lift.sel(v=v, mmf=m).values]}
                for v in tables.v.values for m in tables.mmf.values]}
