"""Vertical ground-coil offsets (guideway irregularity) seen by a force-table SCM.

The coupled model shifts coil j by delta_j exactly (M_jk = M(x_k - x_j, z_k - delta_j)). The
table model has no coils, only each SCM's steady force F_z(x, z) over a perfect line; its
approximation here gives SCM k the height z_k - delta(x_k), with delta(x) linear between the
offsets of the two coils around the SCM's track position x_k (coil j at x_first + j pitch;
constant beyond the ends). This is quasi-static: it ignores that the coil currents, and so the
force, lag the passage by the coils' tau = L/R and that an SCM couples with several coils.
"""

from __future__ import annotations

import numpy as np


class OffsetProfile:
    """delta(x) (m, paper z down) linear between coil offsets ``offsets`` at x_first + j pitch."""

    def __init__(self, offsets, x_first: float, pitch: float):
        self.offsets = np.asarray(offsets, float)
        if self.offsets.ndim != 1 or len(self.offsets) < 2:
            raise ValueError("need at least two coil offsets")
        self.x_first, self.pitch = float(x_first), float(pitch)

    def __call__(self, x):
        s = (np.asarray(x, float) - self.x_first) / self.pitch
        j = np.clip(np.floor(s).astype(int), 0, len(self.offsets) - 2)
        w = np.clip(s - j, 0.0, 1.0)
        return (1 - w) * self.offsets[j] + w * self.offsets[j + 1]
