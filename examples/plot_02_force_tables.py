"""
Force tables and the theory equilibrium
=======================================

The steady-state forces of each SCM over one coil pitch at four heights (paper §2.3), and the
total levitation force of the level body against its height with the weight (Fig. 7): their
crossing is the paper's theory height z0. The first call computes the nine tables (3 speeds ×
3 MMFs, ~10 s) and caches them.
"""

from maglev_drake.config import load_config
from maglev_drake.em.equilibrium import equilibrium_table
from maglev_drake.em.force_tables import load_tables
from maglev_drake.output.plots_forces import plot_equilibrium, plot_table_periods

cfg = load_config()
tables = load_tables(cfg, progress=False)
print(tables)

# %%
# One pitch of the steady-state force on each SCM at 14 m/s, 310 kAt: the levitation force
# (negative, z down) rises with the depth below the null plane.

fig_periods = plot_table_periods(tables, 14.0, 310.0)

# %%
# The theory equilibrium z0 over (v, MMF): the paper's cubic through the origin and the three
# grid points nearest the crossing with m g.

fig_equilibrium = plot_equilibrium(tables, cfg.vehicle.mass, cfg.vehicle.gravity)
for row in equilibrium_table(tables, cfg.vehicle.mass, cfg.vehicle.gravity)["z0_mm"]:
    print(f"v = {row['v_mps']:g} m/s, {row['mmf_kat']:g} kAt: z0 = {row['z0_mm']:.2f} mm")
