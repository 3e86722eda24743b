"""Report section "how to make the vehicle stable" and the files of a design map.

:func:`write_map` writes what ``maglev-drake design`` leaves in its folder (NetCDF, CSV, JSON
and the figure of :mod:`maglev_drake.output.plots_design`).
"""

from __future__ import annotations

from pathlib import Path

from maglev_drake.output.plots_design import plot_design_map


def write_map(ds, summ: dict, out_dir) -> list[Path]:
    """DIR/design_map.nc, design_map.csv, design_map.json (the summary) and the figure."""
    from maglev_drake.em.force_tables import save_atomic
    from maglev_drake.inputs import to_json
    from maglev_drake.studies.sweep import _write_atomic

    out = Path(out_dir)
    save_atomic(ds, out / "design_map.nc")
    names = [d for d in ds.max_sigma_per_s.dims]
    cols = [k for k, a in ds.data_vars.items() if a.dims == tuple(names)]
    _write_atomic(out / "design_map.csv",
                  ds[cols].to_dataframe().reset_index().to_csv(index=False, float_format="%.10g"))
    _write_atomic(out / "design_map.json", to_json(summ, indent=1))
    return [out / "design_map.nc", out / "design_map.csv", out / "design_map.json",
            *plot_design_map(ds, out)]
