"""The 3-DOF car body's equations of motion outside the MultibodyPlant, written once.

Lagrange's equations of the plant's x -> z -> pitch joint chain
(:func:`maglev_drake.dynamics.vehicle.add_vehicle`, dof=3), Drake axes (z up; the paper's
z = -z_d, pitch = -theta_d, :mod:`maglev_drake.dynamics.frames`), C.G. at body point (0, 0, c),
c = -cg_z, so p_cg = (x + c sin(th), z + c cos(th)); mass m, central inertia J = Jyy, gravity g:

    [m, 0, m c cos(th); 0, m, -m c sin(th); m c cos(th), -m c sin(th), J + m c^2] a
        = tau + [m c sin(th) th_dot^2, m c cos(th) th_dot^2 - m g, m g c sin(th)] = r

solved in closed form (the Schur complement J + m c^2 - m c^2 is J):

    th_ddot = (r_2 - c (cos(th) r_0 - sin(th) r_1)) / J,
    x_ddot = (r_0 - m c cos(th) th_ddot) / m,   z_ddot = (r_1 + m c sin(th) th_ddot) / m.

:func:`body_rates` is the one implementation (numba, inlined into the compiled table kernel and
the compiled coupled floor); :func:`planar_accelerations` applies it to a batch of states for the
Drake routes' recorders. Tested against the MultibodyPlant's forward dynamics to 1e-12
(tests/test_table_kernel.py). Drake-free: numpy and numba only.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit


def body_constants(vehicle) -> np.ndarray:
    """(m, J, g, c) of :func:`body_rates` from a :class:`maglev_drake.config.VehicleConfig`."""
    return np.array([vehicle.mass, vehicle.inertia[1], vehicle.gravity, -vehicle.cg_z], float)


@njit(cache=True, inline="always")
def body_rates(body, y, o, tau, yd):
    """Rates of the plant state y[o:o+6] = [x, z, th, x_dot, z_dot, th_dot] (Drake axes) under
    the applied generalized force ``tau`` (3,) into yd[o:o+6]; ``body`` = (m, J, g, c)."""
    m, J, g, c = body[0], body[1], body[2], body[3]
    th, w = y[o + 2], y[o + 5]
    co, si = math.cos(th), math.sin(th)
    r0 = tau[0] + m * c * si * w * w
    r1 = tau[1] + m * c * co * w * w - m * g
    r2 = tau[2] + m * g * c * si
    a2 = (r2 - c * (co * r0 - si * r1)) / J
    yd[o] = y[o + 3]
    yd[o + 1] = y[o + 4]
    yd[o + 2] = w
    yd[o + 3] = (r0 - m * c * co * a2) / m
    yd[o + 4] = (r1 + m * c * si * a2) / m
    yd[o + 5] = a2


@njit(cache=True)
def _batch_rates(body, states, tau, out):
    for k in range(states.shape[0]):
        body_rates(body, states[k], 0, tau[k], out[k])


def planar_accelerations(veh, state, tau) -> np.ndarray:
    """Generalized accelerations (..., 3) of the dof=3 plant for plant states (..., 6) and applied
    generalized forces ``tau`` (..., 3) (:func:`body_rates` per state)."""
    s = np.asarray(state, float)
    t = np.broadcast_to(np.asarray(tau, float), s.shape[:-1] + (3,))
    out = np.empty(s.shape[:-1] + (6,))
    _batch_rates(body_constants(veh), np.ascontiguousarray(s.reshape(-1, 6)),
                 np.ascontiguousarray(t.reshape(-1, 3)), out.reshape(-1, 6))
    return out[..., 3:]
