"""The controller of ``[control]`` in the compiled engine, skyhook or LQG (ideal sensors): the
Drake systems' equations (:mod:`maglev_drake.dynamics.systems.control_system`,
:mod:`maglev_drake.dynamics.systems.lqg_system`), in numba, for both bodies.

Paper axes (z DOWN, pitch nose up; the engine's states are Drake's, z_d = -z, theta_d =
-pitch, :mod:`maglev_drake.dynamics.frames`); forces per side, both sides alike. The actuator
forces are continuous states appended to the engine's state vector, after the window's
currents (:mod:`maglev_drake.dynamics.compiled_engine`): y = [body (nb), currents (W),
f_1..f_m], integrated by the same RK5 tableau and steps. One first-order lag T = 1 / w_a +
tau (:attr:`~maglev_drake.dynamics.control_law.ControlLaw.lag`), the command clipped to the
force limit F before the lag and the applied force clipped again (the actuator's output
saturates), in :class:`ControlSystem`'s order of operations
(:func:`~maglev_drake.dynamics.systems.control_system.fast_rate`,
:func:`~maglev_drake.dynamics.systems.control_system.fast_generalized_force`):

* ``scm`` (rigid body, m = n SCMs): z_dot_k = z_dot - X_k cos(pitch) pitch_dot,
  f_k' = (clip(-c_s z_dot_k, -F, F) - f_k) / T; applied a_k = clip(f_k, -F, F), generalized
  force [0, -2 sum a_k, 2 cos(theta_d) sum X_k a_k] (Drake axes; as the skyhook dampers');
* ``bogie`` (suspended body, m = n bogies, :class:`BogieControlSystem`): u_b' =
  (clip(c_s z_dot_att,b - c_g z_dot_b, -F, F) - u_b) / T with z_dot_att,b = -(z_dot_d - X_b
  cos(theta_d) theta_dot_d) the body's attachment point and z_dot_b the bogie centre's world
  vertical velocity (:mod:`maglev_drake.dynamics.compiled_suspended`'s kinematics, arm 0);
  applied a_b = clip(u_b, -F, F), the generalized force -2 a_b on the slider s_b.

The LQG (``kind = "lqg"``, ideal sensors) takes the same lag, clips, applied forces and record,
its command r in place of the skyhook's (:mod:`maglev_drake.dynamics.compiled_lqg`: the gain
schedule over the measured speed, r = -P(v) (q - q0(v)) - D(v) q_dot).

Packed ``control`` (:func:`pack`): [site (0 none, 1 scm, 2 bogie), c_s, c_g, F, T, m, kind (0
skyhook, 1 lqg), ns, n], then with the LQG its schedule's ns grid speeds, P, D and q0 tables
(n coordinates; layout in :mod:`~maglev_drake.dynamics.compiled_lqg`). The
record (:mod:`maglev_drake.studies.control_run`, the Drake route's) takes the actuators'
states from the step log; the power they feed into the vehicle is P = sum_sides sum_k a_k
z_dot_k (SCMs: :func:`scm_outputs`, compiled) or -2 sum_b a_b s_dot_b (bogies). Drake-free.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from maglev_drake.config import Config
from maglev_drake.dynamics import compiled_lqg as cl
from maglev_drake.dynamics import compiled_suspended as cs
from maglev_drake.dynamics.control_law import ControlLaw

NONE, SCM, BOGIE = 0, 1, 2
KINDS = ("skyhook", "lqg")   # c[6]


def pack(cfg: Config, susp: cs.SuspensionData, schedule=None) -> np.ndarray:
    """The packed controller of ``cfg.control`` (module docstring) on the body ``susp``
    (``nq = 0``: the rigid one), the LQG's gains from ``schedule``
    (:class:`~maglev_drake.dynamics.gain_schedule.GainSchedule`, the Drake route's:
    :func:`maglev_drake.studies.control_run.control_schedule`); site 0 when disabled."""
    if not cfg.control.enabled:
        return np.zeros(cl.HEADER)
    law = ControlLaw(cfg)
    if law.kind not in KINDS:
        raise ValueError(f"the compiled engine runs the skyhook or LQG controller, not "
                         f"{law.kind!r}")
    site = SCM if law.site == "scm" else BOGIE
    if (site == BOGIE) != (susp.nq > 0):
        raise ValueError(f"control.where = {law.site!r} does not fit this body")
    m = len(cfg.vehicle.scm_x) if site == SCM else susp.xb.size
    head = [site, law.sky, law.ground, law.limit, law.lag, m, KINDS.index(law.kind), 0, 0]
    if law.kind == "skyhook":
        return np.array(head, float)
    if schedule is None:
        raise ValueError("the LQG controller needs its gain schedule (stability.lqg_schedule)")
    if site == BOGIE and np.any(susp.ip >= 0):
        raise ValueError("the LQG's bogie actuators take no free bogie pitch")
    n = 2 if site == SCM else 2 + m
    head[7:] = schedule.speeds.size, n
    return np.concatenate([np.array(head, float), cl.tables(schedule, m, n)])


@njit(cache=True, inline="always")
def n_states(c):
    """The controller's states m (0: none)."""
    return int(c[5]) if c[0] > 0 else 0


@njit(cache=True, inline="always")
def clip1(x, limit):
    """x clipped to [-limit, limit] (``control_system.clip1``'s order: max, then min)."""
    return min(max(x, -limit), limit)


@njit(cache=True, inline="always")
def _lag(c, y, o, yd):
    """u' = (clip(r, -F, F) - u) / T of the m actuators (states y[o:o+m]), the commands r in
    yd[o:o+m] on entry (the LQG's)."""
    for k in range(int(c[5])):
        yd[o + k] = (clip1(yd[o + k], c[3]) - y[o + k]) / c[4]


@njit(cache=True)
def scm_rates(c, scm_x, y, o, yd):
    """f_k' of the SCM actuators (states y[o:o+n]) into yd[o:o+n] (module docstring)."""
    if c[6] > 0:
        cl.scm_command(c, y, yd, o)
        _lag(c, y, o, yd)
        return
    zd, pd = -y[4], math.cos(y[2]) * -y[5]
    for k in range(scm_x.size):
        yd[o + k] = (clip1(-c[1] * (zd - scm_x[k] * pd), c[3]) - y[o + k]) / c[4]


@njit(cache=True)
def scm_force(c, scm_x, y, f, o, tau):
    """Add the generalized force (both sides) of the SCM actuators' states f[o:o+n] at the
    body state y to ``tau`` (3)."""
    s, mx = 0.0, 0.0
    for k in range(scm_x.size):
        a = clip1(f[o + k], c[3])
        s += a
        mx += scm_x[k] * a
    tau[1] += -2.0 * s
    tau[2] += 2.0 * math.cos(y[2]) * mx


@njit(cache=True)
def _scm_samples(c, scm_x, ps, force, tau, f2, power):
    """:func:`scm_outputs` into ``tau``, ``f2``, ``power``."""
    n = scm_x.size
    for i in range(ps.shape[0]):
        y = ps[i]
        tau[i, :] = 0.0
        scm_force(c, scm_x, y, force[i], 0, tau[i])
        zd, pd = -y[4], math.cos(y[2]) * -y[5]
        p = 0.0
        for k in range(n):
            a = clip1(force[i, k], c[3])
            f2[i, k] = a
            f2[i, n + k] = a
            p += a * (zd - scm_x[k] * pd)
        power[i] = 2.0 * p


def scm_outputs(c: np.ndarray, scm_x: np.ndarray, ps, force):
    """(generalized force (N, 3), applied forces (N, 2n: left 1..n, then right; paper sign),
    power fed into the vehicle P = sum_sides sum_k a_k z_dot_k (N; W)) of the SCM actuators'
    states ``force`` (N, n) at the rigid body's states ``ps`` (N, 6, Drake axes): the record of
    :func:`~maglev_drake.dynamics.systems.control_system.control_outputs`, compiled (no Drake
    import on the rigid vehicle's compiled route)."""
    N, n = len(ps), scm_x.size
    tau, f2, power = np.empty((N, 3)), np.empty((N, 2 * n)), np.empty(N)
    _scm_samples(c, scm_x, np.ascontiguousarray(ps, float), np.ascontiguousarray(force, float),
                 tau, f2, power)
    return tau, f2, power


@njit(cache=True)
def bogie_rates(c, s, y, o, yd):
    """u_b' of the bogie actuators (states y[o:o+n_bogie]) into yd (module docstring)."""
    if c[6] > 0:
        cl.bogie_command(c, s, y, yd, o)
        _lag(c, y, o, yd)
        return
    nq = s.nq
    cth, zd, thd = math.cos(y[2]), y[nq + 1], y[nq + 2]
    pts = np.empty((4, 1))
    for b in range(s.xb.size):
        cs.pose(s, y, b, 0.0, pts, 0)
        att = -(zd - s.xb[b] * cth * thd)
        yd[o + b] = (clip1(c[1] * att - c[2] * pts[3, 0], c[3]) - y[o + b]) / c[4]


@njit(cache=True)
def bogie_force(c, s, y, o, tau):
    """The bogie actuators' generalized force into ``tau`` (nq): -2 clip(u_b) on each slider."""
    tau[:] = 0.0
    for b in range(s.iz.size):
        tau[s.iz[b]] -= 2.0 * clip1(y[o + b], c[3])
