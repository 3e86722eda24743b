"""Figures of the stability map (:func:`maglev_drake.studies.stability.stability_map`).

* :func:`plot_growth`: growth rate sigma (1/s, > 0 grows) and damping ratio zeta against speed,
  both modes (solid: mode 1, dashed: mode 2), one colour per MMF; speeds where the magnets
  cannot carry the weight are shaded.
* :func:`plot_root_locus`: the eigenvalues lambda = i Omega in the complex plane (Re lambda =
  sigma, Im lambda = 2 pi f), coloured by speed, one marker per mode; the imaginary axis (the
  stability boundary) drawn.

Figures are built on the Agg canvas (no pyplot state).
"""

from __future__ import annotations

from pathlib import Path

import xarray as xr
from matplotlib.figure import Figure


def plot_growth(ds: xr.Dataset, path=None) -> Figure:
    fig = Figure(figsize=(9, 6.5), layout="constrained")
    ax_s, ax_z = fig.subplots(2, 1, sharex=True)
    v = ds.v.values
    for i, m in enumerate(ds.mmf.values):
        d = ds.sel(mmf=m)
        for mode, ls in ((1, "-"), (2, "--")):
            ax_s.plot(v, d.sigma_per_s.sel(mode=mode), ls, color=f"C{i}",
                      label=f"{m:g} kAt, mode {mode}")
            ax_z.plot(v, 100 * d.zeta.sel(mode=mode), ls, color=f"C{i}")
        for ax in (ax_s, ax_z):
            for vv in v[~d.levitates.values]:
                ax.axvspan(vv - 0.5, vv + 0.5, color="0.85", lw=0)
    ax_s.axhline(0.0, color="k", lw=0.8)
    ax_z.axhline(0.0, color="k", lw=0.8)
    ax_s.set_ylabel(r"growth rate $\sigma$ (1/s), > 0 grows")
    ax_z.set_ylabel(r"damping ratio $\zeta$ (%)")
    ax_z.set_xlabel("speed v (m/s)")
    ax_s.legend(fontsize=8, ncol=2)
    c = float(ds.attrs.get("damping_ns_per_m", 0.0))
    ax_s.set_title("heave-pitch modes from H(Omega), coupled trim"
                   + (f", skyhook c = {c:g} N s/m" if c else ""))
    if path is not None:
        fig.savefig(path, dpi=120)
    return fig


def plot_root_locus(ds: xr.Dataset, path=None) -> Figure:
    fig = Figure(figsize=(8, 6), layout="constrained")
    ax = fig.subplots()
    v = ds.v.values
    sc = None
    for mode, marker in ((1, "o"), (2, "s")):
        for m in ds.mmf.values:
            d = ds.sel(mmf=m, mode=mode)
            sc = ax.scatter(-d.omega_im.values, d.omega_re.values, c=v, cmap="viridis", s=14,
                            marker=marker, vmin=v.min(), vmax=v.max())
        ax.plot([], [], marker, color="0.4", ls="", label=f"mode {mode}")
    ax.axvline(0.0, color="k", lw=0.8)
    ax.set_xlabel(r"Re $\lambda$ = $\sigma$ (1/s)")
    ax.set_ylabel(r"Im $\lambda$ = $2\pi f$ (rad/s)")
    ax.set_title("root locus over speed (MMF " + ", ".join(f"{m:g}" for m in ds.mmf.values)
                 + " kAt)")
    ax.legend(fontsize=8)
    if sc is not None:
        fig.colorbar(sc, ax=ax, label="speed v (m/s)")
    if path is not None:
        fig.savefig(path, dpi=120)
    return fig


def plot_stability(ds: xr.Dataset, out) -> list[Path]:
    """Both figures into folder ``out``; returns their paths."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    paths = [out / "stability_sigma_zeta.png", out / "stability_root_locus.png"]
    plot_growth(ds, paths[0])
    plot_root_locus(ds, paths[1])
    return paths
