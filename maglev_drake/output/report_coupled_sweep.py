"""The paper's §5.2 sweep with the coupled coil-current model, beside the table model's, for the
report (``maglev-drake reproduce``, stage 4b).

The same 189 cases (z(0) x v x MMF) run with the coupled model
(:func:`maglev_drake.studies.sweep.run_sweep`, ``model="coupled"``: batched, resumable) into
``OUT/sweep_coupled``. Figures ``fig12..14_compare_mmf*.png`` put the table model's four §5.2
panels (left) and the coupled model's (right) on the same axes, with the envelope growth rate
sigma (the fifth metric: envelope ~ exp(sigma t)) and z_amp over the first 5 s as extra rows.

Re-judging the paper's §5.2 claims: the coupled model's beat grows (negative magnetic damping,
DESIGN §7), so a case's z_amp depends on the run length, and with the full stroke and the
landing wheels (issue 15) no run ends early: a growing beat that reaches the wheels lands
(bounces or rolls on them) and the run goes on, a result counted (``landed``) and marked in
the figures (filled triangles). Every claim of :func:`maglev_drake.output.claims.sweep_claims`
is evaluated (a) on the table sweep, (b) on the coupled sweep over the cases that ran 10 s
(landed ones included), (b') over the cases that stayed levitated (never touched the wheels),
and (c) for the z_amp claims, on the coupled sweep's z_amp over the first 5 s (every case that
ran 5 s). A claim that holds in (b) but not in (c), or the reverse, depends on the window.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from matplotlib.figure import Figure

from maglev_drake.config import Config
from maglev_drake.inputs import to_json
from maglev_drake.output.claims import sweep_claims, sweep_results

ROWS = (("z_mean", r"$z_{mean}$", 1e3, "mm"), ("z_amp", r"$z_{amp}$ (whole run)", 1e3, "mm"),
        ("z_amp_5s", r"$z_{amp}$ (first 5 s)", 1e3, "mm"),
        ("pitch_mean", r"$\gamma_{mean}$", 1e3, "mrad"),
        ("pitch_amp", r"$\gamma_{amp}$", 1e3, "mrad"),
        ("z_growth_per_s", r"growth rate $\sigma$ of z's envelope", 1.0, "1/s"))


def plot_compare(table, coupled, mmf: float, path=None) -> Figure:
    """Table (left) and coupled (right) sweep metrics against z(0) for one MMF, same y axes per
    row. Cases that did not run to the end are drawn hollow (their metric covers the record up to
    where they stopped) and crossed on the axis."""
    fig = Figure(figsize=(10, 16), layout="constrained")
    axes = fig.subplots(len(ROWS), 2, sharex=True, sharey="row")
    for col, (ds, name) in enumerate(((table, "table"), (coupled, "coupled"))):
        d = ds.sel(mmf=mmf)
        z0 = d.z0.values
        for row, (var, title, scale, unit) in enumerate(ROWS):
            ax = axes[row, col]
            for k, v in enumerate(d.v.values):
                dv = d.sel(v=v)
                y = dv[var].values * scale
                ok = dv.status.values == "ok"
                ax.plot(z0, np.where(ok, y, np.nan), "o-", ms=3, color=f"C{k}",
                        label=f"v = {v:g} m/s")
                ax.plot(z0[~ok], y[~ok], "o", ms=3, mfc="none", color=f"C{k}")
                if "touchdowns" in dv:
                    landed = np.nan_to_num(dv.touchdowns.values.astype(float)) > 0
                    ax.plot(z0[landed], y[landed], "v", ms=6, color=f"C{k}")
                if not ok.all():
                    ax.plot(z0[~ok], np.zeros((~ok).sum()), "x", color=f"C{k}",
                            transform=ax.get_xaxis_transform(), clip_on=False)
                zt = float(d.z0_theory.sel(v=v)) * 1e3
                if np.isfinite(zt):
                    ax.axvline(zt, color=f"C{k}", ls="--", lw=0.8)
            ax.set_title(f"{name}: {title}")
            ax.set_ylabel(unit)
            ax.grid(alpha=0.3)
        axes[-1, col].set_xlabel("initial height z(0) (mm)")
    axes[0, 0].legend(fontsize="small")
    fig.suptitle(f"§5.2 sweep, MMF = {mmf:g} kAt: table model (left) vs coupled model (right); "
                 "hollow/crossed: ended early; ▼: landed")
    if path is not None:
        fig.savefig(path, dpi=110)
    return fig


def claims_view(ds, amp="z_amp", require="ok") -> dict:
    """:func:`maglev_drake.output.claims.sweep_results` of ``ds`` with ``amp`` as z_amp and the
    cases that meet ``require`` (``"ok"``; ``"5s"``: ran at least 5 s; ``"levitated"``: ran to
    the end without touching the wheels) as ok."""
    s = sweep_results(ds)
    s["z_amp"] = np.asarray(ds[amp].values, float).tolist()
    if require == "5s":
        s["status"] = np.where(np.isfinite(ds["z_amp_5s"].values), "ok", "short").tolist()
    elif require == "levitated":
        s["status"] = np.where(landed(ds), "landed", ds.status.values).tolist()
    return s


def landed(ds) -> np.ndarray:
    """Cases whose vehicle touched its landing wheels (bool, the sweep's shape)."""
    if "touchdowns" not in ds:
        return np.zeros(ds.status.shape, bool)
    return np.nan_to_num(ds.touchdowns.values.astype(float)) > 0


def append_coupled_sweep(cfg: Config, out: Path, quick: bool, duration: float, res: dict,
                         report: Path) -> None:
    """Run the coupled sweep, draw the comparison figures, store the results in ``res`` and
    ``OUT/results.json`` and append the section to ``report``."""
    import xarray as xr

    from maglev_drake.studies.sweep import run_sweep

    z0 = np.arange(30.0, 51.0, 10.0 if quick else 1.0)     # quick: a smoke test, 27 cases
    coupled = run_sweep(cfg, out / "sweep_coupled", model="coupled", z0_mm=z0,
                        duration=duration)
    table = xr.open_dataset(out / "sweep" / "sweep.nc").load()
    figs = []
    for k, m in enumerate(coupled.mmf.values):
        p = out / f"fig{12 + k}_compare_mmf{m:g}.png"
        plot_compare(table, coupled, float(m), p)
        figs.append(p.name)
    judged = judge(table, coupled)
    summary = _summary(coupled)
    res["sweep_coupled"] = {"summary": summary, "claims": judged, "figures": figs}
    (out / "results.json").write_text(to_json(res, indent=1))
    report.write_text(report.read_text() + "\n".join(_section(summary, judged, figs, duration))
                      + "\n")


def judge(table, coupled) -> dict:
    """The §5.2 claims on the table sweep and on the coupled sweep's views (module docstring)."""
    return {"table": sweep_claims(claims_view(table)),
            "coupled_full": sweep_claims(claims_view(coupled)),
            "coupled_levitated": sweep_claims(claims_view(coupled, require="levitated")),
            "coupled_5s": sweep_claims(claims_view(coupled, "z_amp_5s", "5s"))}


def _summary(coupled) -> dict:
    """Counts of the coupled sweep: full runs, landings, growth rates, the z_amp window ratio."""
    status = coupled.status.values.ravel()
    sigma = coupled.z_growth_per_s.values.ravel()
    n_5s = int(np.isfinite(coupled.z_amp_5s.values).sum())
    summary = {
        "engine": str(coupled.attrs.get("engine", "drake")),
        "cases": int(status.size), "ok_10s": int((status == "ok").sum()), "ran_5s": n_5s,
        "ended": {k: int((status == k).sum()) for k in np.unique(status) if k != "ok"},
        "growth_per_s": {"min": _f(np.nanmin(sigma)), "median": _f(np.nanmedian(sigma)),
                         "max": _f(np.nanmax(sigma)),
                         "growing": int((sigma > 0).sum()), "with_rate": int(np.isfinite(sigma).sum())},
        "z_amp_ratio_10s_to_5s": _f(np.nanmedian(np.where(
            status.reshape(coupled.z_amp.shape) == "ok",
            coupled.z_amp.values / coupled.z_amp_5s.values, np.nan))),
        "wall_time_s": _f(np.nansum(coupled.wall_time.values)),
        "landed": int(landed(coupled).sum()),
    }
    return summary


def _f(x):
    x = float(x)
    return x if np.isfinite(x) else None


def _section(summary, judged, figs, duration) -> list[str]:
    g = summary["growth_per_s"]
    lines = ["", "## §5.2 re-judged with the coupled model (the table sweep's cases)", "",
             f"{summary['cases']} cases ({summary['engine']} engine, docs/guide/engines.md): "
             f"{summary['ok_10s']} ran the full {duration:g} s, "
             f"{summary['ran_5s']} ran at least 5 s; ended early: "
             + (", ".join(f"{k} {n}" for k, n in summary["ended"].items()) or "none") + "; "
             f"landed on the wheels (▼ in the figures, a result: the growing beat reached them): "
             f"{summary['landed']}. "
             f"Envelope growth rate of z: {g['growing']} of {g['with_rate']} cases grow; "
             f"sigma from {_fmt(g['min'])} to {_fmt(g['max'])} 1/s (median {_fmt(g['median'])}). "
             f"Median z_amp(10 s) / z_amp(5 s) over the full runs: "
             f"{_fmt(summary['z_amp_ratio_10s_to_5s'])}.", "",
             f"| claim | table model, {duration:g} s | coupled, {duration:g} s (full runs) | "
             "coupled, levitated runs only | coupled, z_amp 5 s (runs ≥ 5 s) | verdict |",
             "|---|---|---|---|---|---|"]
    for t, c, cl, c5 in zip(judged["table"], judged["coupled_full"],
                            judged["coupled_levitated"], judged["coupled_5s"]):
        amp = "z_amp" in t["claim"]
        five = f"{_yes(c5['holds'])}: {c5['model']}" if amp else "—"
        if t["holds"] and c["holds"] and (not amp or c5["holds"]):
            verdict = "survives the coupling"
            if not cl["holds"]:
                verdict += " (not on the levitated runs alone)"
        elif t["holds"] and cl["holds"] and not c["holds"]:
            verdict = "survives on the levitated runs only"
        elif amp and c["holds"] != c5["holds"]:
            verdict = "depends on the 10 s window"
        elif t["holds"] and not c["holds"]:
            verdict = "table model only"
        elif not t["holds"] and c["holds"]:
            verdict = "coupled model only"
        else:
            verdict = "holds in neither"
        lines.append(f"| {t['section']}: {t['claim']} | {_yes(t['holds'])}: {t['model']} | "
                     f"{_yes(c['holds'])}: {c['model']} | {_yes(cl['holds'])}: {cl['model']} | "
                     f"{five} | {verdict} |")
    lines += ["", "Figures (table left, coupled right, same axes): " + ", ".join(figs) + "."]
    return lines


def _yes(b):
    return "yes" if b else "**no**"


def _fmt(x):
    return "n/a" if x is None else f"{x:+.3f}"
