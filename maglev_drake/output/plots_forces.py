"""Figures of the electromagnetic core: force tables (paper Fig. 5) and equilibrium (Fig. 7).

Forces are drawn as levitation (up positive, kN), i.e. the negative of the paper-sign F_z, the
way the paper plots them. Figures are built on the Agg canvas (no pyplot state).
"""

from __future__ import annotations

import numpy as np
import xarray as xr
from matplotlib.figure import Figure

from maglev_drake.em.equilibrium import cubic_equilibrium, total_levitation


def plot_line_forces(line: xr.Dataset, path=None) -> Figure:
    """Fig. 5: levitation on each left SCM along the line, one curve per height z."""
    n = line.sizes["scm"]
    fig = Figure(figsize=(10, 2.2 * n), layout="constrained")
    axes = fig.subplots(n, 1, sharex=True)
    for k, ax in enumerate(np.atleast_1d(axes)):
        for iz, z in enumerate(line.z.values):
            ax.plot(line.x, -line.fz.isel(scm=k, z=iz) / 1e3, lw=0.8, label=f"z = {z * 1e3:.0f} mm")
        ax.set_ylabel(f"$F_{{z{k + 1}}}$ lift (kN)")
        ax.grid(alpha=0.3)
    ax.set_xlabel("vehicle position x (m)")
    np.atleast_1d(axes)[0].legend(fontsize="small", ncol=len(line.z), loc="lower right")
    fig.suptitle(f"Levitation force per SCM, v = {line.attrs['v']:.0f} m/s, "
                 f"MMF = {line.attrs['mmf']:.0f} kAt (start transient, then periodic in p)")
    if path is not None:
        fig.savefig(path, dpi=150)
    return fig


def plot_table_periods(tables: xr.Dataset, v: float, mmf: float, z_mm=(20, 40, 60, 80),
                       path=None) -> Figure:
    """Steady-state F_z,i(x) over two pitches for several heights, each SCM."""
    t = tables.sel(v=v, mmf=mmf)
    p = tables.attrs["pitch"]
    x = np.concatenate([t.x.values, t.x.values + p])
    fig = Figure(figsize=(10, 6), layout="constrained")
    axes = fig.subplots(2, 2, sharex=True).ravel()
    for k, ax in enumerate(axes[: t.sizes["scm"]]):
        for zm in z_mm:
            f = -t.fz.isel(scm=k).sel(z=zm * 1e-3, method="nearest").values / 1e3
            ax.plot(x, np.tile(f, 2), label=f"{zm} mm")
        ax.set_title(f"SCM {k + 1} (X = {tables.attrs['scm_x'][k]:+.2f} m)")
        ax.set_ylabel("lift (kN)")
        ax.grid(alpha=0.3)
    for ax in axes[2:]:
        ax.set_xlabel("x (m)")
    axes[0].legend(fontsize="small", title="z")
    fig.suptitle(f"Steady-state levitation force, v = {v:.0f} m/s, MMF = {mmf:.0f} kAt")
    if path is not None:
        fig.savefig(path, dpi=150)
    return fig


def plot_equilibrium(tables: xr.Dataset, mass: float, gravity: float, mmf_a: float | None = None,
                     path=None) -> Figure:
    """Fig. 7: (a) F_z_all(z) per speed at one MMF with m g and z0; (b) z0 over v x MMF."""
    mmf_a = float(tables.mmf.values[0]) if mmf_a is None else mmf_a
    z = tables.z.values
    w = mass * gravity
    fig = Figure(figsize=(11, 4.2), layout="constrained")
    ax_a, ax_b = fig.subplots(1, 2)
    for v in tables.v.values:
        f = total_levitation(tables.fz_mean.sel(v=v, mmf=mmf_a).values)
        (line,) = ax_a.plot(z * 1e3, f / 1e3, "o-", ms=2.5, label=f"v = {v:.0f} m/s")
        z0, a, _, _ = cubic_equilibrium(z, f, w)
        if z0 is not None:
            zz = np.linspace(0, 1.2 * z0, 50)
            ax_a.plot(zz * 1e3, (a[0] * zz**3 + a[1] * zz**2 + a[2] * zz) / 1e3, "--",
                      color=line.get_color(), lw=0.8)
            ax_a.plot(z0 * 1e3, w / 1e3, "k*", ms=9)
            ax_a.annotate(f"{z0 * 1e3:.1f} mm", (z0 * 1e3, w / 1e3), textcoords="offset points",
                          xytext=(4, -12 - 10 * list(tables.v.values).index(v)), fontsize=8)
    ax_a.axhline(w / 1e3, color="k", lw=0.8, label="m g")
    ax_a.set(xlabel="z (mm, down)", ylabel=r"$F_{z\_all}$ (kN)",
             title=f"(a) total mean levitation, MMF = {mmf_a:.0f} kAt")
    ax_a.grid(alpha=0.3)
    ax_a.legend(fontsize="small")
    for m in tables.mmf.values:
        z0s = []
        for v in tables.v.values:
            f = total_levitation(tables.fz_mean.sel(v=v, mmf=m).values)
            z0 = cubic_equilibrium(z, f, w)[0]
            z0s.append(np.nan if z0 is None else z0 * 1e3)
        ax_b.plot(tables.v.values, z0s, "o-", label=f"{m:.0f} kAt")
    ax_b.set(xlabel="v (m/s)", ylabel="$z_0$ (mm)", title="(b) theory equilibrium point")
    ax_b.grid(alpha=0.3)
    ax_b.legend(fontsize="small", title="MMF")
    if path is not None:
        fig.savefig(path, dpi=150)
    return fig
