"""The integrator's step log read between its steps: the cubic Hermite of the logged states.

A fixed-step run logs, at each step time t_q, the continuous state x_q and its derivative
xd_q. Between t_q and t_{q+1} (h = t_{q+1} - t_q, fraction r = (t - t_q) / h in [0, 1]) the
state is read as the cubic Hermite

    x(r) = (2r^3 - 3r^2 + 1) x_q + (r^3 - 2r^2 + r) h xd_q + (-2r^3 + 3r^2) x_{q+1}
           + (r^3 - r^2) h xd_{q+1},

exact for a cubic trajectory, with O(h^4) error otherwise; it matches the values and
derivatives at both ends. The recorders of :mod:`maglev_drake.studies.simulate` and
:mod:`maglev_drake.studies.lateral_simulate` read the coil currents this way (so that neither
imports the other for it); :func:`cubic_hermite` evaluates the same interpolant over a whole
log at many times, in scipy's arithmetic. No axes: any state vector, in the units it is logged
in.
"""

from __future__ import annotations

import numpy as np


def hermite_step(x_log, xd_log, t_log, q, r):
    """Cubic Hermite of the logged states on step ``q`` at fraction ``r`` (see module)."""
    h = t_log[q + 1] - t_log[q]
    return ((2 * r ** 3 - 3 * r ** 2 + 1) * x_log[q] + (r ** 3 - 2 * r ** 2 + r) * h * xd_log[q]
            + (-2 * r ** 3 + 3 * r ** 2) * x_log[q + 1] + (r ** 3 - r ** 2) * h * xd_log[q + 1])


def cubic_hermite(t, y, dy, tt):
    """Piecewise cubic Hermite interpolant of values and derivatives given at the knots ``t``
    (along axis 0), at times ``tt`` (1-D, inside [t[0], t[-1]]): on [t_q, t_q+1], with
    s = tt - t_q, h = t_q+1 - t_q, m = (y_q+1 - y_q) / h and c = (dy_q + dy_q+1 - 2 m) / h,
    y(s) = y_q + dy_q s + ((m - dy_q) / h - c) s^2 + (c / h) s^3, summed from the constant
    term with the powers of s accumulated: ``scipy.interpolate.CubicHermiteSpline``'s
    coefficients and evaluation, bit for bit (tests/test_speed_paths.py), without importing
    scipy.interpolate (~0.2 s)."""
    h = np.diff(t)[:, None]
    slope = np.diff(y, axis=0) / h
    c = (dy[:-1] + dy[1:] - 2 * slope) / h
    coef = (y[:-1], dy[:-1], (slope - dy[:-1]) / h - c, c / h)
    q = np.clip(np.searchsorted(t, tt, side="right") - 1, 0, len(t) - 2)
    s = (tt - t[q])[:, None]
    out, power = np.zeros((len(tt), y.shape[1])), np.ones_like(s)
    for k, ck in enumerate(coef):
        out = out + ck[q] * power * 1.0
        if k < 3:
            power = power * s
    return out
