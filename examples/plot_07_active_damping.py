"""
Active damping in the loop
==========================

The ``[control]`` skyhook and LQG controllers (``dynamics/control_law.py``,
``dynamics/gain_schedule.py``) against the passive vehicle: the smallest damping ratio ζ over
both (rigid) or all four (suspended) heave–pitch modes from the moving-frame route, 10–30 m/s
at 310 kAt. Rigid: damper coils at the SCMs;
suspended with ``c_z = 0``: actuators between bogies and body instead of the dampers. The
loop's actuator lag, delay and sampling are in K(Ω) as the frequency response G(Ω).
"""

import matplotlib.pyplot as plt
import numpy as np

from maglev_drake.config import load_config
from maglev_drake.studies.control_robustness import vehicles
from maglev_drake.studies.stability import harmonic_modes

cfg = load_config()
speeds = np.arange(10.0, 30.0 + 1e-9, 4.0)
closed = vehicles(cfg)
cases = {"rigid, passive": cfg, "rigid, controller": closed["rigid"],
         "suspended c_z = 0, passive": closed["suspended"].replace(control={"enabled": False}),
         "suspended c_z = 0, controller": closed["suspended"],
         "rigid, LQG": closed["rigid"].replace(control={"kind": "lqg"}),
         "suspended c_z = 0, LQG": closed["suspended"].replace(control={"kind": "lqg"})}
zeta = {name: [min(m["zeta"] for m in harmonic_modes(c, v, 310.0)) for v in speeds]
        for name, c in cases.items()}

# %%
# Smallest damping ratio against speed (ζ < 0: a mode grows). The target is 5 %.

fig, ax = plt.subplots(figsize=(7, 4))
for name, z in zeta.items():
    ax.plot(speeds, 100 * np.asarray(z), "o-", label=name)
ax.axhline(5.0, color="k", lw=0.8, ls="--")
ax.set_xlabel("speed (m/s)")
ax.set_ylabel("smallest zeta (%)")
ax.legend()
fig.tight_layout()
