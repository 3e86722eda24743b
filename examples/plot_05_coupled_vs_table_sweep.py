"""
The traversing method: coupled against decoupled
================================================

The paper's §5.2 sweep runs 189 cases (z(0) = 30…50 mm × 3 speeds × 3 MMFs, 10 s each) with
its decoupled table model; ``make reproduce`` runs them again with the coupled model and
re-judges every claim. This example runs a subset, three initial heights at 13 and 15 m/s and
310 kAt, with both models (``run_sweep``: batched, resumable), and draws them the way the
report does (:func:`maglev_drake.output.report_coupled_sweep.plot_compare`): table left,
coupled right, same axes. Hollow and crossed points are runs that ended early.
"""

import tempfile
from pathlib import Path

import numpy as np

from maglev_drake.config import load_config
from maglev_drake.output.report_coupled_sweep import plot_compare
from maglev_drake.studies.sweep import run_sweep

cfg = load_config()
work = Path(tempfile.mkdtemp(prefix="maglev_sweep_"))
grid = dict(z0_mm=[32.0, 40.0, 48.0], speeds=[13.0, 15.0], mmfs=[310.0],
            duration=10.0, progress=False)
table = run_sweep(cfg, work / "table", model="table", **grid)
coupled = run_sweep(cfg, work / "coupled", model="coupled", **grid)
for name, ds in (("table", table), ("coupled", coupled)):
    status = ds.status.values.ravel()
    print(f"{name:8s} {status.size} cases, {int((status == 'ok').sum())} ran 10 s; "
          f"median envelope growth of z {np.nanmedian(ds.z_growth_per_s.values):+.3f} 1/s")

# %%
# The §5.2 metrics against z(0), table model (left) and coupled model (right).

fig_compare = plot_compare(table, coupled, 310.0)
