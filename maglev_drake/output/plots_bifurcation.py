"""The bifurcation diagram of :mod:`maglev_drake.studies.bifurcation`: the pitch and heave
amplitudes (half peak-to-peak of the coil-period averages, the module's one definition)
against speed. Converged cycles are filled points, landings (the amplitude of the window before
the wheels touch) open down-triangles, decays crosses at the axis floor, undecided runs open
grey squares (never drawn as cycles); the band of converged cycles is shaded and the onset
speed, when given, dashed."""

from __future__ import annotations

import numpy as np
from matplotlib.figure import Figure

# outcome: (marker, face colour, edge colour, label)
STYLE = {"limit_cycle": ("o", "C2", "C2", "limit cycle (converged)"),
         "landing": ("v", "none", "C0", "landing (amplitude before)"),
         "decay": ("x", "C1", "C1", "decay"),
         "undecided": ("s", "none", "0.5", "undecided (not a cycle)")}
FLOOR_MRAD = 1e-2   # where decays are drawn (log axis)


def _draw(ax, results, key: str, floor: float) -> None:
    """One panel: ``key`` against v, one series per outcome and start."""
    starts = list(dict.fromkeys(_start_name(r) for r in results))
    for j, name in enumerate(starts):
        for kind, (mk, face, edge, label) in STYLE.items():
            sel = [r for r in results if r["outcome"] == kind and _start_name(r) == name]
            if not sel:
                continue
            y = [floor if kind == "decay" or r.get(key) is None else max(r[key], floor)
                 for r in sel]
            ax.plot([r["v_mps"] for r in sel], y, mk, ms=8 - 3 * j, ls="none", mfc=face,
                    mec=edge, color=edge,
                    label=f"{label}, from {name}" if len(starts) > 1 else label)
    cyc = [r["v_mps"] for r in results if r["outcome"] == "limit_cycle"]
    if cyc:
        ax.axvspan(min(cyc), max(cyc), color="C2", alpha=0.08, lw=0)


def _start_name(r) -> str:
    s = r.get("start") or {}
    if s.get("kind") != "trim":
        return "file"
    return f"trim+{s['dz_mm']:g}mm" + (f"+{s['dpitch_mrad']:g}mrad" if s.get("dpitch_mrad")
                                        else "")


def plot_bifurcation_run(results, path=None, v_onset: float | None = None,
                         title: str | None = None) -> Figure:
    """Pitch (mrad) and heave (mm) amplitude against speed (module docstring); ``v_onset``
    dashed; saved to ``path`` when given."""
    fig = Figure(figsize=(8, 6), layout="constrained")
    axes = fig.subplots(2, 1, sharex=True)
    for ax, key, name in zip(axes, ("pitch_amp_mrad", "z_amp_mm"), ("pitch (mrad)", "heave (mm)")):
        _draw(ax, results, key, FLOOR_MRAD)
        if v_onset is not None:
            ax.axvline(v_onset, color="k", ls="--", lw=0.8, label="stability-map onset")
        ax.set_yscale("log")
        ax.set_ylabel(f"{name.split()[0]} amplitude {name.split()[1]}")
        ax.grid(alpha=0.3)
    axes[0].legend(fontsize="x-small", ncol=2)
    axes[1].set_xlabel("speed v (m/s)")
    mmf = results[0]["mmf_kat"] if results else np.nan
    fig.suptitle(title or f"What the beat becomes, {mmf:g} kAt (half peak-to-peak of the "
                 "coil-period averages)", fontsize="medium")
    if path is not None:
        fig.savefig(path, dpi=130)
    return fig
