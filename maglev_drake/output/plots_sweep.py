"""Figures of the traversing-method sweep (paper Figs. 12-14, §5.2).

One figure per MMF, four panels against the initial height z(0): (a) z_mean, (b) z_amp,
(c) pitch_mean, (d) pitch_amp, one curve per speed. Heights are drawn in mm and the pitch in
mrad. The theory equilibrium z0 of each speed (``z0_theory``) is marked by a dashed vertical line
in its colour on every panel and, on the z_mean panel, also by a dotted horizontal line at the
level z0 (z_mean lies slightly above it, paper §5.2). Cases whose status is not ``"ok"`` are left
out of the curves and marked by crosses on the horizontal axis; a coupled case whose vehicle
landed on its wheels (``touchdowns`` > 0, a result) stays on its curve, marked by a filled
triangle. Figures are built on the Agg canvas (no pyplot state).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import xarray as xr
from matplotlib.figure import Figure

# variable, panel title, scale from the dataset's SI units, unit
PANELS = (("z_mean", r"(a) $z_{mean}$", 1e3, "mm"),
          ("z_amp", r"(b) $z_{amp}$", 1e3, "mm"),
          ("pitch_mean", r"(c) $\gamma_{mean}$", 1e3, "mrad"),
          ("pitch_amp", r"(d) $\gamma_{amp}$", 1e3, "mrad"))
FIRST_FIGURE = 12


def plot_sweep_mmf(ds: xr.Dataset, mmf: float, path=None) -> Figure:
    """The four §5.2 panels for one MMF of a :func:`maglev_drake.studies.sweep.run_sweep` Dataset."""
    d = ds.sel(mmf=mmf)
    z0 = d.z0.values
    fig = Figure(figsize=(10, 7))  # fixed margins: constrained layout costs ~0.3 s a figure
    fig.subplots_adjust(left=0.08, right=0.98, bottom=0.08, top=0.91, hspace=0.28, wspace=0.22)
    axes = fig.subplots(2, 2, sharex=True).ravel()
    colors = [f"C{k}" for k in range(d.sizes["v"])]
    for ax, (name, title, scale, unit) in zip(axes, PANELS):
        for v, c in zip(d.v.values, colors):
            dv = d.sel(v=v)
            ok = dv.status.values == "ok"
            y = np.where(ok, dv[name].values * scale, np.nan)
            ax.plot(z0, y, "o-", ms=3, color=c, label=f"v = {v:g} m/s")
            if "touchdowns" in dv:
                landed = np.nan_to_num(dv.touchdowns.values.astype(float)) > 0
                ax.plot(z0[landed], y[landed], "v", ms=6, color=c)
            if not ok.all():
                ax.plot(z0[~ok], np.full((~ok).sum(), 0.0), "x", color=c,
                        transform=ax.get_xaxis_transform(), clip_on=False)
            zt = float(d.z0_theory.sel(v=v)) * 1e3
            if np.isfinite(zt):
                ax.axvline(zt, color=c, ls="--", lw=0.8)
                if name == "z_mean":
                    ax.axhline(zt, color=c, ls=":", lw=0.8)
        ax.set_title(title)
        ax.set_ylabel(f"{title.split(' ', 1)[1]} ({unit})")
        ax.grid(alpha=0.3)
    for ax in axes[2:]:
        ax.set_xlabel("initial height z(0) (mm)")
    axes[0].legend(fontsize="small", title="dashed: theory $z_0$; ▼ landed")
    fig.suptitle(f"Traversing-method sweep, MMF = {mmf:g} kAt, {ds.attrs.get('model', '')} "
                 f"model, {ds.attrs.get('duration_s', float('nan')):g} s per run")
    if path is not None:   # zlib level 1: ~0.1 s a figure less than the default 6, ~10 % larger
        fig.savefig(path, dpi=150, pil_kwargs={"compress_level": 1})
    return fig


def plot_sweep(ds: xr.Dataset, out_dir) -> list[Path]:
    """Write one figure per MMF (fig12_mmf300.png, fig13_mmf310.png, ...); return the paths."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    paths = []
    for k, m in enumerate(ds.mmf.values):
        p = out / f"fig{FIRST_FIGURE + k}_mmf{m:g}.png"
        plot_sweep_mmf(ds, float(m), p)
        paths.append(p)
    return paths
