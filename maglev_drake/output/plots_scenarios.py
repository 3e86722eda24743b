"""Figures of the fault and irregularity scenarios (:mod:`maglev_drake.studies.scenarios`).

Heights in mm (paper z, down: a sinking vehicle goes up the axis), pitch in mrad (nose up +);
built on the Agg canvas (no pyplot state), like :mod:`maglev_drake.output.plots_run`.
"""

from __future__ import annotations

import numpy as np
from matplotlib.figure import Figure

from maglev_drake.studies.spectra import amplitude_spectrum, sample_rate


def plot_quench(cases, touchdown_z: float, path=None) -> Figure:
    """z(t), pitch(t) and drag(t) of each single-SCM quench; ``cases`` = [(metrics, ds)]."""
    fig = Figure(figsize=(9, 8), layout="constrained")
    ax = fig.subplots(3, 1, sharex=True)
    for m, ds in cases:
        t = ds.time.values
        label = f"SCM {m['scm']}" + (" (touchdown)" if m["touchdown"] else "")
        ax[0].plot(t, 1e3 * ds.z.values, lw=0.8, label=label)
        ax[1].plot(t, 1e3 * ds.pitch.values, lw=0.8)
        if "drag" in ds:
            ax[2].plot(t, -1e-3 * ds.drag.values, lw=0.8)
    t_q = cases[0][0]["t_q_s"]
    for a in ax:
        a.axvline(t_q, color="k", ls=":", lw=0.8)
    ax[0].axhline(1e3 * touchdown_z, color="r", ls="--", lw=0.8, label="touchdown (SCM height)")
    ax[0].set_ylabel("z (mm, down)")
    ax[1].set_ylabel("pitch (mrad, nose up)")
    ax[2].set_ylabel("drag (kN, both sides)")
    ax[2].set_xlabel("t (s)")
    ax[0].legend(fontsize=8, ncol=3)
    m0 = cases[0][0]
    ax[0].set_title(f"Quench of one SCM pair at t = {t_q:g} s, tau = {m0['tau_s']:g} s "
                    "(coupled model)")
    if path is not None:
        fig.savefig(path, dpi=110)
    return fig


def plot_irregularity(perfect, irregular, label: str, path=None) -> Figure:
    """z_ddot(t) and its amplitude spectrum, perfect line against irregular coils."""
    fig = Figure(figsize=(9, 7), layout="constrained")
    ax = fig.subplots(2, 1)
    for ds, name, lw in ((perfect, "perfect line", 1.0), (irregular, label, 0.7)):
        ax[0].plot(ds.time.values, ds.z_ddot.values, lw=lw, label=name)
        f, amp = amplitude_spectrum(ds.z_ddot.values, sample_rate(ds))
        keep = (f > 0.2) & (f < 200)
        ax[1].semilogy(f[keep], np.maximum(amp[keep], 1e-7), lw=lw, label=name)
    ax[0].set_xlabel("t (s)")
    ax[0].set_ylabel(r"$\ddot z$ (m/s$^2$)")
    ax[1].set_xlabel("f (Hz)")
    ax[1].set_ylabel(r"amplitude of $\ddot z$ (m/s$^2$)")
    ax[1].set_ylim(1e-5, None)
    for a in ax:
        a.legend(fontsize=8)
    if path is not None:
        fig.savefig(path, dpi=110)
    return fig
