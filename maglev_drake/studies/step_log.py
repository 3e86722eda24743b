"""The integrator's step log read between its steps: the cubic Hermite of the logged states.

A fixed-step run logs, at each step time t_q, the continuous state x_q and its derivative
xd_q. Between t_q and t_{q+1} (h = t_{q+1} - t_q, fraction r = (t - t_q) / h in [0, 1]) the
state is read as the cubic Hermite

    x(r) = (2r^3 - 3r^2 + 1) x_q + (r^3 - 2r^2 + r) h xd_q + (-2r^3 + 3r^2) x_{q+1}
           + (r^3 - r^2) h xd_{q+1},

exact for a cubic trajectory, with O(h^4) error otherwise; it matches the values and
derivatives at both ends. The recorders of :mod:`maglev_drake.studies.simulate` and
:mod:`maglev_drake.studies.lateral_simulate` read the coil currents this way (so that neither
imports the other for it). No axes: any state vector, in the units it is logged in.
"""

from __future__ import annotations


def hermite_step(x_log, xd_log, t_log, q, r):
    """Cubic Hermite of the logged states on step ``q`` at fraction ``r`` (see module)."""
    h = t_log[q + 1] - t_log[q]
    return ((2 * r ** 3 - 3 * r ** 2 + 1) * x_log[q] + (r ** 3 - 2 * r ** 2 + r) * h * xd_log[q]
            + (-2 * r ** 3 + 3 * r ** 2) * x_log[q + 1] + (r ** 3 - r ** 2) * h * xd_log[q + 1])
