"""The guide pages' figures, drawn at build time by the plotting code the commands and the
report use (``maglev_drake.output``), from small computations or the stored long-run results.

Each figure is written to ``docs/_generated/figures/<name>.png`` and shown by its guide page
(``{figure} ../_generated/figures/<name>.png``). Costs on the 2-core machine: ~1-5 s each
(the moving-frame maps are ~0.1-1 s per point).

* ``stability_growth``: ``stability --v 8:30:2 --mmf 300,310,320`` (σ and ζ against speed);
* ``design_spacing``: ``design --vary bogie_spacing=0.36:1.14:8 --v 10:30:4 --mmf 310``;
* ``lateral_map``: ``stability --dof 6 --v 16:40:6 --mmf 310`` cross-connected, no guide wheels;
* ``whole_run``: the report's whole run (profile 0:0,6:14,14:14,20:0 at 310 kAt);
* ``bifurcation``: the report's bifurcation diagram from ``analyses/results/bifurcation_310.json``.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

MMF = 310.0


def stability_growth(cfg, path: Path) -> None:
    from maglev_drake.output.plots_stability import plot_growth
    from maglev_drake.studies.stability import stability_map

    plot_growth(stability_map(cfg, np.arange(8.0, 30.1, 2.0), [300.0, 310.0, 320.0]), path)


def design_spacing(cfg, path: Path) -> None:
    from maglev_drake.output.plots_design import plot_curve
    from maglev_drake.studies import design as de

    axes = {"bogie_spacing": de.grid_values("bogie_spacing", 0.36, 1.14, 8, cfg)}
    ds, _ = de.design_map(cfg, axes, [10.0, 14.0, 18.0, 22.0, 26.0, 30.0], MMF,
                          de.Constraints())
    plot_curve(ds, path)


def lateral_map(cfg, path: Path) -> None:
    from maglev_drake.output.plots_lateral import plot_lateral_map
    from maglev_drake.studies.lateral_stability import six_dof_map

    guided = cfg.replace(ground={"cross_connected": True}, guide_wheels={"enabled": False})
    plot_lateral_map(six_dof_map(guided, np.arange(16.0, 40.1, 6.0), [MMF]), path)


def whole_run(cfg, path: Path) -> None:
    from maglev_drake.output.plots_run import plot_whole_run
    from maglev_drake.output.report_whole_run import PROFILE
    from maglev_drake.speed_profile import SpeedProfile
    from maglev_drake.studies.simulate import simulate

    prof = SpeedProfile.parse("profile", PROFILE, cfg)
    r = simulate(cfg, "coupled", prof.v_max, MMF, None, float(prof.t[-1]), profile=prof)
    plot_whole_run(r.dataset, cfg.vehicle.touchdown_z, r.report, path)


def bifurcation(cfg, path: Path) -> None:
    from maglev_drake.output.plots_bifurcation import plot_bifurcation_run
    from maglev_drake.output.report_whole_run import BIFURCATION, bifurcation_results

    bif = json.loads(BIFURCATION.read_text())
    plot_bifurcation_run(bifurcation_results(bif), path, bif["map_onset_mps"])


FIGURES = {f.__name__: f for f in (stability_growth, design_spacing, lateral_map, whole_run,
                                   bifurcation)}


def write_all(gen: Path) -> list[Path]:
    """Draw every figure into ``gen/figures``; return their paths."""
    from maglev_drake.config import load_config

    cfg = load_config()
    out = gen / "figures"
    out.mkdir(parents=True, exist_ok=True)
    paths = []
    for name, draw in FIGURES.items():
        draw(cfg, out / f"{name}.png")
        paths.append(out / f"{name}.png")
    return paths
