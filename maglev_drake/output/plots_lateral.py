"""Figure of the 6-DOF stability map (:func:`maglev_drake.studies.lateral_stability.six_dof_map`).

:func:`plot_lateral_map`: three panels against speed: the frequency and the growth rate sigma
(1/s, > 0 grows) of the five named modes (one colour per name, one line style per MMF; a mode
with no positive static stiffness is left out at that speed), and the magnetic static sway
stiffness with and without cross-connection. Built on the Agg canvas (no pyplot state).
"""

from __future__ import annotations

from matplotlib.figure import Figure

NAMES = ("heave", "pitch", "sway", "roll", "yaw")


def plot_lateral_map(summary: dict, path=None) -> Figure:
    fig = Figure(figsize=(9, 9), layout="constrained")
    ax_f, ax_s, ax_k = fig.subplots(3, 1, sharex=True)
    mmfs = sorted({r["mmf_kat"] for r in summary["modes"]})
    for j, m in enumerate(mmfs):
        ls = ("-", "--", ":", "-.")[j % 4]
        for i, name in enumerate(NAMES):
            rows = sorted((r["v_mps"], r["f_hz"], r["sigma_per_s"]) for r in summary["modes"]
                          if r["mmf_kat"] == m and r["name"] == name and r["f_hz"] is not None)
            if rows:
                v, f, s = zip(*rows)
                ax_f.plot(v, f, ls, color=f"C{i}", marker=".", label=f"{name}, {m:g} kAt")
                ax_s.plot(v, s, ls, color=f"C{i}", marker=".")
        for key, c, lab in (("k_sway_unconnected_n_per_m", "C7", "unconnected"),
                            ("k_sway_connected_n_per_m", "C3", "cross-connected")):
            rows = sorted((t["v_mps"], t[key]) for t in summary["trim"]
                          if t["mmf_kat"] == m and t[key] is not None)
            if rows:
                v, k = zip(*rows)
                ax_k.plot(v, [1e-3 * x for x in k], ls, color=c, label=f"{lab}, {m:g} kAt")
    ax_s.axhline(0.0, color="k", lw=0.8)
    ax_f.set_ylabel("frequency f (Hz)")
    ax_s.set_ylabel(r"growth rate $\sigma$ (1/s), > 0 grows")
    ax_k.set_ylabel("magnetic sway stiffness (kN/m)")
    ax_k.set_xlabel("speed v (m/s)")
    ax_f.set_yscale("log")
    ax_f.legend(fontsize=7, ncol=3)
    ax_k.legend(fontsize=8)
    wiring = "cross-connected" if summary["cross_connected"] else "unconnected"
    wheels = "guide wheels" if summary["guide_wheels"] else "no guide wheels"
    ax_f.set_title(f"6-DOF modes, moving-frame route ({wiring} coils, {wheels})")
    if path is not None:
        fig.savefig(path, dpi=120)
    return fig
