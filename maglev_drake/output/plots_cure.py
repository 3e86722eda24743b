"""The cure on the test line, one figure: the whole runs of the rigid vehicle, the reference
suspension and the optimiser's design side by side (:mod:`maglev_drake.studies.cure`).

Columns: the vehicles; rows, shared y axes per row: speed v (m/s), the car body's height z (mm,
paper z down: the axis inverted, the touchdown height dotted) and pitch (mrad, nose up), the
bogie centres' heights (mm, down), the total wheel load (kN, upward) and the damper force of
each bogie (kN, both sides, > 0 pushing the body up). Grey bands: on the wheels; dashed lines:
lift-off (green) and landing (red); the plateau shaded in the speed row. The rigid vehicle has
no bogies and no dampers: its two rows say so.
"""

from __future__ import annotations

import numpy as np
from matplotlib.figure import Figure

ROWS = (("v", 1.0, "v (m/s)"), ("z", 1e3, "body z (mm, down)"),
        ("pitch", 1e3, r"body $\gamma$ (mrad)"), ("bogie_z", 1e3, "bogie z (mm, down)"),
        ("wheel_force", 1e-3, "wheel load (kN)"), ("damper_force", 1e-3, "damper force (kN)"))


def _contacts(ax, t, wheel_force):
    on = np.asarray(wheel_force) > 0
    edges = np.flatnonzero(np.diff(np.concatenate([[0], on.astype(int), [0]])))
    for a, b in zip(edges[::2], edges[1::2]):
        ax.axvspan(t[a], t[min(b, len(t) - 1)], color="0.85", lw=0)


def _column(axes, ds, summary, touchdown_z):
    """One vehicle's column of panels."""
    t = ds["time"].values
    for ax, (name, scale, _) in zip(axes, ROWS):
        _contacts(ax, t, ds["wheel_force"].values)
        if name not in ds:
            ax.text(0.5, 0.5, "rigid: no bogies, no dampers", transform=ax.transAxes,
                    ha="center", va="center", color="0.4")
            continue
        y = scale * ds[name].values
        if y.ndim == 2:
            for b in range(y.shape[1]):
                ax.plot(t, y[:, b], lw=0.7, label=f"bogie {b + 1}")
        else:
            ax.plot(t, y, lw=0.7)
        for key, colour in (("liftoff", "g"), ("landing", "r")):
            ev = summary.get(key)
            if ev:
                ax.axvline(ev["t_s"], color=colour, ls="--", lw=0.8)
        ax.grid(True, alpha=0.3)
    axes[0].axvspan(*summary["plateau_s"], color="C2", alpha=0.12, lw=0)
    axes[1].axhline(1e3 * touchdown_z, color="k", ls=":", lw=0.8)


def plot_cure(records: dict, summaries: dict, touchdown_z: float, title: str = "", path=None):
    """``records`` / ``summaries``: vehicle name -> its record and its
    :func:`maglev_drake.studies.cure.summarize` (same keys, drawn in that order)."""
    names = list(records)
    fig = Figure(figsize=(4.2 * len(names), 13), layout="constrained")
    axes = fig.subplots(len(ROWS), len(names), sharex=True, sharey="row", squeeze=False)
    for j, name in enumerate(names):
        s = summaries[name]
        _column(axes[:, j], records[name], s, touchdown_z)
        lo, la = s.get("liftoff"), s.get("landing")
        axes[0, j].set_title(f"{name}: lift-off {lo['t_s']:.2f} s, landing {la['t_s']:.2f} s,"
                             f"\n{s['touchdowns_levitated']} touchdowns while levitated"
                             if lo and la else name, fontsize="medium")
        axes[-1, j].set_xlabel("time t (s)")
    for i, (_, _, label) in enumerate(ROWS):
        axes[i, 0].set_ylabel(label)
    axes[1, 0].invert_yaxis()
    axes[3, 0].invert_yaxis()
    for ax in axes[3]:
        if ax.get_legend_handles_labels()[0]:
            ax.legend(loc="upper right", fontsize="small")
            break
    fig.suptitle(title or "The whole run, rigid vs suspended (grey: on the wheels)")
    if path is not None:
        fig.savefig(path, dpi=110)
    return fig
