"""The coupled model integrated in plain compiled code, outside Drake: the measured floor.

Drake-free (numpy and numba): it sits with the vehicle dynamics because it integrates the body.

The same equations as the Drake diagram of :func:`maglev_drake.dynamics.builders.build_coupled_diagram`
(dof=3, constant SCM currents, no dampers, landing wheels off the running surface: the
floor has no wheel contact and no speed profile), written as one numba function of the whole state
y = [x, z_d, theta_d, x_dot, z_dot_d, theta_dot_d, i_1..i_n (kA)] (Drake axes for the body:
z_d = -z, theta_d = -pitch, paper z down; currents in kA as the Drake state):

* the coil currents and the generalized force J^T F of both sides from the compiled kernel the
  Drake system calls, :func:`maglev_drake.em.coupled_kernel.evaluate_3dof` (same table, same
  window, same arithmetic);
* the body: Lagrange's equations of the x -> z -> pitch joint chain,
  :func:`maglev_drake.dynamics.planar_body.body_rates` (the one implementation, tested against
  the MultibodyPlant).

Integrator: Drake's ``runge_kutta5`` as the coupled run uses it (error control off, fixed step
h): the Dormand-Prince 5(4) tableau, propagating the 5th-order solution
(b = [35/384, 0, 500/1113, 125/192, -2187/6784, 11/84]). With error control off the 7th stage
(first-same-as-last, used by the error estimate) is not needed: six derivative evaluations per
step, as Drake counts. Steps of h from t = 0; the last step ends at the run's end (shortened,
or stretched when within 1 % of h). What differs from Drake: (1) Drake's step times accumulate
t + h in floating point and it takes a last sliver step of ~1e-13 s (801 steps, 4806
evaluations for 4 s at 5 ms; the floor: 800 steps, 4800); (2) the order of floating-point
operations (the plant's own dynamics, Drake's vector updates). The equations and the tableau
are the same: the body states agree to ~1e-12 over 4 s (``tests/test_coupled_floor.py``).

:func:`integrate_batch` integrates N vehicles on their own coil lines (the batch of
:func:`maglev_drake.studies.batch_simulate.simulate_batch_coupled`, all active) in one state
vector, with :func:`maglev_drake.em.coupled_kernel.evaluate_batch`.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from maglev_drake.dynamics.planar_body import body_rates
from maglev_drake.em.coupled_kernel import evaluate_3dof, evaluate_batch

# Dormand-Prince 5(4): nodes, stage coefficients and the 5th-order weights (b_7 = 0)
C = np.array([0.0, 1 / 5, 3 / 10, 4 / 5, 8 / 9, 1.0])
A = np.array([[0.0, 0.0, 0.0, 0.0, 0.0],
              [1 / 5, 0.0, 0.0, 0.0, 0.0],
              [3 / 40, 9 / 40, 0.0, 0.0, 0.0],
              [44 / 45, -56 / 15, 32 / 9, 0.0, 0.0],
              [19372 / 6561, -25360 / 2187, 64448 / 6561, -212 / 729, 0.0],
              [9017 / 3168, -355 / 33, 46732 / 5247, 49 / 176, -5103 / 18656]])
B = np.array([35 / 384, 0.0, 500 / 1113, 125 / 192, -2187 / 6784, 11 / 84])
STRETCH = 0.01  # a last step within 1 % of h past the end is stretched to the end (as Drake)


@njit(cache=True, inline="always")
def rk5_stage(y, k, s, hs, ys):
    """The state of stage ``s``: y + hs sum_r A[s, r] k_r."""
    for i in range(y.size):
        acc = y[i]
        for r in range(s):
            acc += hs * A[s, r] * k[r, i]
        ys[i] = acc


@njit(cache=True, inline="always")
def rk5_update(y, k, hs):
    """The 5th-order step: y += hs sum_s B[s] k_s."""
    for i in range(y.size):
        acc = 0.0
        for s in range(6):
            acc += B[s] * k[s, i]
        y[i] += hs * acc


@njit(cache=True)
def derivative(tab, geo, scm_x, offsets, inv_tau, inv_L, motional, body, u, y, yd, f, tau):
    """dy/dt of one vehicle (state layout of the module docstring) into ``yd``; False where a
    height leaves the coupling table."""
    if not evaluate_3dof(tab, geo, scm_x, offsets, inv_tau, inv_L, motional, y[:6], y[6:], u,
                         yd[6:], f, tau):
        return False
    body_rates(body, y, 0, tau, yd)
    return True


@njit(cache=True)
def n_steps(t_end, h):
    """Number of fixed steps of ``h`` to ``t_end`` (the last shortened, or stretched when within
    1 % of h past the end), as Drake's fixed-step simulator."""
    n = int(math.floor(t_end / h))
    rest = t_end - n * h
    if rest > STRETCH * h or n == 0:
        n += 1
    return n


@njit(cache=True)
def integrate(tab, geo, scm_x, offsets, inv_tau, inv_L, motional, body, u, y0, h, t_end):
    """Fixed-step RK5 (Dormand-Prince) of one vehicle from ``y0`` at t = 0 to ``t_end``.

    Returns (t (n+1,), body states (n+1, 6), final state, derivative evaluations, index of the
    last step completed: n, or the step at which a height left the coupling table)."""
    n = n_steps(t_end, h)
    ny = y0.size
    k = np.empty((6, ny))
    y, ys = y0.copy(), np.empty(ny)
    f = np.empty((scm_x.size, 5))
    tau = np.empty(3)
    t_out = np.empty(n + 1)
    x_out = np.empty((n + 1, 6))
    t_out[0] = 0.0
    x_out[0] = y[:6]
    evals = 0
    t = 0.0
    for step in range(n):
        hs = t_end - t if step == n - 1 else h
        for s in range(6):
            rk5_stage(y, k, s, hs, ys)
            evals += 1
            if not derivative(tab, geo, scm_x, offsets, inv_tau, inv_L, motional, body, u,
                              ys, k[s], f, tau):
                return t_out[:step + 1], x_out[:step + 1], y, evals, step
        rk5_update(y, k, hs)
        t = t + hs if step < n - 1 else t_end
        t_out[step + 1] = t
        x_out[step + 1] = y[:6]
    return t_out, x_out, y, evals, n


@njit(cache=True)
def integrate_batch(tab, geo, scm_x, offsets, inv_tau, inv_L, motional, body, U, plant0,
                    i0, h, t_end):
    """:func:`integrate` of N vehicles at once (one fixed-step RK5 over all their states; the
    batch of :func:`maglev_drake.studies.batch_simulate.simulate_batch_coupled`): ``plant0``
    (N, 6) body states, ``i0`` (N n_coils) currents (kA, vehicle-major), ``U`` (N, 2n) SCM
    inputs. Returns (t (n+1,), body states (n+1, N, 6), final currents, evaluations, steps
    completed: n, or the step at which a vehicle left the coupling table)."""
    nv = plant0.shape[0]
    n = n_steps(t_end, h)
    ny = 6 * nv + i0.size
    y = np.empty(ny)
    y[:6 * nv] = plant0.ravel()
    y[6 * nv:] = i0
    index = np.arange(6 * nv).reshape(nv, 6)
    v_index = index[:, 3:]
    active = np.ones(nv, np.bool_)
    ok = np.empty(nv, np.bool_)
    k = np.empty((6, ny))
    ys = np.empty(ny)
    f = np.empty((nv, scm_x.size, 5))
    tau = np.empty(6 * nv)
    t_out = np.empty(n + 1)
    x_out = np.empty((n + 1, nv, 6))
    t_out[0] = 0.0
    x_out[0] = plant0
    evals, t = 0, 0.0
    for step in range(n):
        hs = t_end - t if step == n - 1 else h
        for s in range(6):
            rk5_stage(y, k, s, hs, ys)
            evals += 1
            ks = k[s]
            evaluate_batch(tab, geo, scm_x, offsets, inv_tau, inv_L, motional, ys[:6 * nv],
                           index, v_index, ys[6 * nv:], U, active, ks[6 * nv:], f, tau, ok)
            if not ok.all():
                return t_out[:step + 1], x_out[:step + 1], y[6 * nv:], evals, step
            for v in range(nv):
                body_rates(body, ys, 6 * v, tau[6 * v + 3:6 * v + 6], ks)
        rk5_update(y, k, hs)
        t = t + hs if step < n - 1 else t_end
        t_out[step + 1] = t
        for v in range(nv):
            x_out[step + 1, v] = y[6 * v:6 * v + 6]
    return t_out, x_out, y[6 * nv:], evals, n
