"""Figures of a design map (:func:`maglev_drake.studies.design.design_map`).

* One variable: the worst growth rate max sigma over the map's speeds against the variable
  (sigma = 0 drawn), points failing a constraint marked and the height at 14 m/s on a second
  axis with its window.
* Two variables: a heatmap of max sigma (diverging colours centred on 0, non-levitating or
  invalid points blank) with the sigma = 0 contour (solid black) and the constraint contours
  (dashed): the height window at 14 m/s, the drag limit, the spring stroke.

Figures are built on the Agg canvas (no pyplot state).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import xarray as xr
from matplotlib.colors import TwoSlopeNorm
from matplotlib.figure import Figure


def _label(ds, name):
    return f"{name} ({ds[name].attrs.get('units', '')})"


def plot_curve(ds: xr.Dataset, path=None) -> Figure:
    """max sigma against the one variable of ``ds``."""
    (name,) = ds.max_sigma_per_s.dims
    x = ds[name].values
    fig = Figure(figsize=(8, 5), layout="constrained")
    ax = fig.subplots()
    ax.plot(x, ds.max_sigma_per_s, "o-", color="C0", label=r"max $\sigma$ over speeds")
    bad = ~ds.ok.values
    ax.plot(x[bad], ds.max_sigma_per_s.values[bad], "x", color="C3", ms=9,
            label="fails a constraint")
    ax.axhline(0.0, color="k", lw=0.8)
    ax.set_xlabel(_label(ds, name))
    ax.set_ylabel(r"worst growth rate max $\sigma$ (1/s), > 0 grows")
    ax2 = ax.twinx()
    ax2.plot(x, ds.z_14_mm, "s--", color="C2", ms=4, label="height at 14 m/s")
    for z in (ds.attrs.get("z_min_mm"), ds.attrs.get("z_max_mm")):
        if z is not None:
            ax2.axhline(z, color="C2", lw=0.6, ls=":")
    ax2.set_ylabel("trim height at 14 m/s (mm)", color="C2")
    ax.legend(loc="upper left", fontsize=8)
    return _finish(fig, ax, ds, path)


def _finish(fig, ax, ds, path):
    ax.set_title(f"design map, {ds.attrs.get('mmf_kat', 0):g} kAt, speeds "
                 f"{ds.v.values.min():g}-{ds.v.values.max():g} m/s")
    if path is not None:
        fig.savefig(path, dpi=120)
    return fig


def _contour(ax, x, y, field, level, **kw):
    """A contour of ``field`` (y, x) at ``level`` where it crosses it (NaN ignored)."""
    f = np.asarray(field, float)
    if np.isfinite(f).sum() < 4 or not (np.nanmin(f) < level < np.nanmax(f)):
        return None
    return ax.contour(x, y, f, levels=[level], **kw)


def plot_heatmap(ds: xr.Dataset, path=None) -> Figure:
    """Heatmap of max sigma over the two variables of ``ds`` with sigma = 0 and constraints."""
    ny, nx = ds.max_sigma_per_s.dims              # rows: first variable
    x, y = ds[nx].values, ds[ny].values
    s = ds.max_sigma_per_s.values
    fig = Figure(figsize=(8.5, 6.5), layout="constrained")
    ax = fig.subplots()
    lim = np.nanmax(np.abs(s)) if np.isfinite(s).any() else 1.0
    mesh = ax.pcolormesh(x, y, s, shading="nearest", cmap="RdBu_r",
                         norm=TwoSlopeNorm(0.0, -lim - 1e-12, lim + 1e-12))
    fig.colorbar(mesh, ax=ax, label=r"worst growth rate max $\sigma$ (1/s), > 0 grows")
    _contour(ax, x, y, s, 0.0, colors="k", linewidths=2.0)
    legend = [("k", "-", r"$\sigma$ = 0")]
    for field, level, colour, text in (
            ("z_14_mm", ds.attrs.get("z_min_mm"), "C2", "height window at 14 m/s"),
            ("z_14_mm", ds.attrs.get("z_max_mm"), "C2", None),
            ("drag_14_n", ds.attrs.get("drag_max_n"), "C1", "drag limit at 14 m/s"),
            ("deflection_14_mm", ds.attrs.get("stroke_mm"), "C4", "spring stroke")):
        if level is None:
            continue
        if _contour(ax, x, y, ds[field].values, level, colors=colour, linestyles="--") and text:
            legend.append((colour, "--", text))
    bad = ~ds.ok.values
    yy, xx = np.meshgrid(y, x, indexing="ij")
    ax.plot(xx[bad], yy[bad], ".", color="0.3", ms=3)
    legend.append(("0.3", "", "fails a constraint (dots)"))
    from matplotlib.lines import Line2D

    ax.legend([Line2D([], [], color=c, ls=ls or "none", marker="" if ls else ".")
               for c, ls, _ in legend], [t for *_, t in legend], fontsize=8, loc="best")
    ax.set_xlabel(_label(ds, nx))
    ax.set_ylabel(_label(ds, ny))
    return _finish(fig, ax, ds, path)


def plot_design_map(ds: xr.Dataset, out) -> list[Path]:
    """The figure of a one- or two-variable map into ``out`` (none for more variables)."""
    out = Path(out)
    nd = len(ds.max_sigma_per_s.dims)
    if nd == 1:
        plot_curve(ds, out / "design_map.png")
    elif nd == 2:
        plot_heatmap(ds, out / "design_map.png")
    else:
        return []
    return [out / "design_map.png"]


def plot_cures(rows: list[dict], speeds, path=None) -> Figure:
    """Worst growth rate against speed for each cure of the report's table (sigma = 0 drawn)."""
    fig = Figure(figsize=(9, 7.5), layout="constrained")
    ax = fig.subplots()
    for i, r in enumerate(rows):
        s = np.array([np.nan if x is None else x for x in r["sigma_per_s"]])
        ax.plot(speeds, s, "o-" if i else "s--", ms=4, color=f"C{i}", label=r["cure"])
    ax.axhline(0.0, color="k", lw=0.8)
    ax.set_xlabel("speed v (m/s)")
    ax.set_ylabel(r"worst growth rate max $\sigma$ over the modes (1/s), > 0 grows")
    ax.set_title("How to make the vehicle stable: the cures, 310 kAt")
    ax.legend(fontsize=7, loc="upper center", bbox_to_anchor=(0.5, -0.12))  # below the axes
    if path is not None:
        fig.savefig(path, dpi=120)
    return fig
