"""The LQG controller of ``[control]`` (``kind = "lqg"``, ideal sensors) in the compiled engine:
the command of :class:`~maglev_drake.dynamics.systems.lqg_system.LqgSystem`, in numba, with
its gain schedule (:class:`~maglev_drake.dynamics.gain_schedule.GainSchedule`) packed into the
controller's float array.

Paper axes (z DOWN, pitch nose up) from the engine's Drake-axes states (z = -z_d, pitch =
-theta_d, :mod:`maglev_drake.dynamics.frames`); forces per side. At the measured speed v = x_dot

    r = -P(v) (q - q0(v)) - D(v) q_dot,

P, D, q0 interpolated linearly between the two grid speeds around v and clamped at the grid's
ends (:meth:`GainSchedule.weights`, the same arithmetic: (1 - w) a_j + w a_(j+1)), with

* ``scm`` (rigid body): q = (z, gamma) of the body origin, q_dot = (z_dot, gamma_dot);
* ``bogie`` (suspended body): q = (z, theta, z_1, z_2, ...) (:class:`SuspendedVehicle`'s, no
  free bogie pitch), the bogie centres' heights and world vertical velocities from
  :func:`~maglev_drake.dynamics.compiled_suspended.pose` at arm 0 (the Drake route's
  ``SuspendedKinematics.scm_motion`` of the centres).

:mod:`maglev_drake.dynamics.compiled_control` puts r through the skyhook's lag and clips
(u' = (clip(r, -F, F) - u) / T, applied clip(u, -F, F)), the applied forces act as the
skyhook's. The schedule's tables follow the controller's header (:data:`HEADER` values,
:func:`maglev_drake.dynamics.compiled_control.pack`), with ns grid speeds, m actuators and n
coordinates:

    c[9 : 9+ns]                  speeds v_1 < ... < v_ns (m/s)
    next ns m n                  P (ns, m, n), row-major (N/m, N/rad)
    next ns m n                  D (ns, m, n) (N s/m, N s/rad)
    next ns n                    q0 (ns, n) (m, rad)

Drake-free: numpy and numba only.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from maglev_drake.dynamics import compiled_suspended as cs

HEADER = 9   # [site, c_s, c_g, F, T, m, kind, ns, n] (compiled_control.pack)


def tables(schedule, m: int, n: int) -> np.ndarray:
    """The packed tables of ``schedule`` (module docstring) for m actuators, n coordinates."""
    P, D, q0 = schedule.P, schedule.D, schedule.q0
    ns = schedule.speeds.size
    if P.shape != (ns, m, n) or D.shape != (ns, m, n) or q0.shape != (ns, n):
        raise ValueError(f"the schedule's gains are {P.shape}, not ({ns}, {m}, {n})")
    return np.concatenate([schedule.speeds, P.ravel(), D.ravel(), q0.ravel()]).astype(float)


@njit(cache=True)
def weights(speeds, v):
    """(j, j + 1, w) of :meth:`GainSchedule.weights` at speed v (clamped: w in [0, 1])."""
    ns = speeds.size
    if ns == 1 or v <= speeds[0]:
        return 0, 0, 0.0
    if v >= speeds[ns - 1]:
        return ns - 1, ns - 1, 0.0
    j = np.searchsorted(speeds, v, side="right") - 1
    return j, j + 1, (v - speeds[j]) / (speeds[j + 1] - speeds[j])


@njit(cache=True)
def command(c, v, q, qd, r, o):
    """r = -P(v) (q - q0(v)) - D(v) q_dot (module docstring) into r[o:o+m]."""
    m, ns, n = int(c[5]), int(c[7]), int(c[8])
    j, k, w = weights(c[HEADER:HEADER + ns], v)
    op = HEADER + ns
    od, oq = op + ns * m * n, op + 2 * ns * m * n
    for a in range(m):
        sp, sd = 0.0, 0.0
        for i in range(n):
            q0 = (1.0 - w) * c[oq + j * n + i] + w * c[oq + k * n + i]
            p = (1.0 - w) * c[op + (j * m + a) * n + i] + w * c[op + (k * m + a) * n + i]
            d = (1.0 - w) * c[od + (j * m + a) * n + i] + w * c[od + (k * m + a) * n + i]
            sp += -p * (q[i] - q0)
            sd += d * qd[i]
        r[o + a] = sp - sd


@njit(cache=True)
def scm_command(c, y, r, o):
    """The rigid body's command (state y: Drake axes, 6) into r[o:o+m]."""
    q = np.array([-y[1], -y[2]])
    qd = np.array([-y[4], -y[5]])
    command(c, y[3], q, qd, r, o)


@njit(cache=True)
def bogie_command(c, s, y, r, o):
    """The suspended body's command (plant state y: [q, v], Drake axes) into r[o:o+n_bogie]."""
    nq, nb = s.nq, s.xb.size
    q, qd = np.empty(2 + nb), np.empty(2 + nb)
    q[0], q[1], qd[0], qd[1] = -y[1], -y[2], -y[nq + 1], -y[nq + 2]
    pts = np.empty((4, 1))
    for b in range(nb):
        cs.pose(s, y, b, 0.0, pts, 0)
        q[2 + b], qd[2 + b] = pts[1, 0], pts[3, 0]
    command(c, y[nq], q, qd, r, o)
