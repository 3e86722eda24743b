"""
Stability map of the heave–pitch modes
======================================

The moving-frame theory of the coupled model (``maglev-drake stability``): the growth rate σ
and damping ratio ζ of both modes from the stiffness–damping matrix H(Ω), re-trimmed at every
speed from 8 to 60 m/s at 310 kAt. Below the levitation speed there is no trim; above it both
modes turn unstable within a few m/s (σ > 0) and stay so.
"""

import numpy as np

from maglev_drake.config import load_config
from maglev_drake.output.plots_stability import plot_growth, plot_root_locus
from maglev_drake.studies.stability import harmonic_modes, stability_map

cfg = load_config()
speeds = np.arange(8.0, 60.0 + 1e-9, 2.0)
ds = stability_map(cfg, speeds, [310.0])
print(ds)

# %%
# Growth rate and damping ratio against speed (σ > 0: the mode grows).

fig_growth = plot_growth(ds)

# %%
# The root locus: each mode's eigenvalue as the speed grows.

fig_locus = plot_root_locus(ds)

# %%
# The cure: an ideal skyhook damper of 529 N s/m at each SCM position damps both modes.

for c in (0.0, 529.0):
    print(f"c = {c:g} N s/m:", [f"f = {m['f_hz']:.3f} Hz, zeta = {100 * m['zeta']:+.2f} %"
                                 for m in harmonic_modes(cfg, 14.0, 310.0, damping=c)])
