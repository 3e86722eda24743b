"""Compiled (numba) float fast path of the table model's force law and planar dynamics (dof=3).

The same equations as the numpy reference
:class:`maglev_drake.dynamics.table_levitation.TableLevitation`
(dof=3, no guideway offsets) and :mod:`maglev_drake.dynamics.planar_body`,
for N vehicles in one loop, each on its own table of a stack (e.g. one per speed) and with its own
force factor s_k = (MMF_k / MMF_table)^2. For vehicle k with Drake state
``[x, z_d, theta_d, x_dot, z_dot_d, theta_dot_d]`` (z up), paper pitch gamma = -theta_d and SCM i
at body abscissa X_i:

    x_t,i = x + X_i (cos gamma - 1)      (table coordinate, modulo the pitch p)
    z_i   = -z_d - X_i sin gamma         (SCM height, paper z down)
    F_i   = sum_ab c[a, b] dz^(3-a) dx^(3-b)     (the bicubic cell of :class:`ForceTable`)
    tau   = s_k ([F B]_0 + cos gamma [F B]_1 + sin gamma [F B]_2)

with B the pitch basis of the generalized force (both sides: left = right). The accelerations
are the body's equations of :func:`maglev_drake.dynamics.planar_body.body_rates`. ``tests/test_table_kernel.py`` checks
both against the references to 1e-12 relative, and the accelerations against the MultibodyPlant.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from maglev_drake.dynamics.planar_body import body_constants, body_rates


@njit(cache=True)
def _forces(coef, grid, zgrid, scm_x, basis, table_id, scale, states, tau, f, z_scm):
    """tau (N, 3), f (N, n) (table units, unscaled) and z_scm (N, n) of N vehicles."""
    z0, inv_hz, nz, hx, nx = grid[0], grid[1], int(grid[2]), grid[3], int(grid[4])
    n = scm_x.shape[0]
    pw = np.empty(4)
    g = np.empty(basis.shape[1])
    for k in range(states.shape[0]):
        x, zd, thd = states[k, 0], states[k, 1], states[k, 2]
        cp, sp = math.cos(-thd), math.sin(-thd)
        g[:] = 0.0
        tid = table_id[k]
        for i in range(n):
            X = scm_x[i]
            xt = x + X * (cp - 1.0)
            zi = -zd - X * sp
            q = math.floor(xt / hx)
            dx = xt - q * hx
            jx = int(q) % nx
            jz = int(math.floor((zi - z0) * inv_hz))
            jz = min(max(jz, 0), nz - 2)
            dz = zi - zgrid[jz]
            c = coef[tid, (jz * nx + jx) * n + i]
            pw[3] = 1.0
            pw[2] = dx
            pw[1] = dx * dx
            pw[0] = pw[1] * dx
            fi = 0.0
            for a in range(4):
                row = c[a, 0] * pw[0] + c[a, 1] * pw[1] + c[a, 2] * pw[2] + c[a, 3]
                fi = fi * dz + row
            f[k, i] = fi
            z_scm[k, i] = zi
            for m in range(basis.shape[1]):
                g[m] += fi * basis[i, m]
        for m in range(3):
            tau[k, m] = scale[k] * (g[m] + cp * g[3 + m] + sp * g[6 + m])


@njit(cache=True)
def _derivatives(coef, grid, zgrid, scm_x, basis, table_id, scale, states, body, xdot, z_scm):
    """Time derivatives (N, 6) of N planar vehicles under their table forces; z_scm (N, n)."""
    nveh = states.shape[0]
    tau = np.empty((nveh, 3))
    f = np.empty((nveh, scm_x.shape[0]))
    _forces(coef, grid, zgrid, scm_x, basis, table_id, scale, states, tau, f, z_scm)
    for k in range(nveh):
        body_rates(body, states[k], 0, tau[k], xdot[k])


class TableKernel:
    """A stack of :class:`~maglev_drake.dynamics.table_levitation.ForceTable` (same grids) and
    the vehicle's SCM layout, packed for the compiled evaluation.

    Parameters
    ----------
    vehicle : VehicleConfig
    tables : sequence of ForceTable
        Equal z and x grids and SCM count; vehicle k reads ``tables[table_id[k]]``.
    """

    def __init__(self, vehicle, tables):
        from maglev_drake.dynamics.table_levitation import _pitch_basis

        tables = list(tables)
        t0 = tables[0]
        if t0.inv_hz is None:
            raise ValueError("the compiled table path needs a uniform z grid")
        for t in tables[1:]:
            if not (np.array_equal(t.z, t0.z) and np.array_equal(t.x, t0.x)
                    and t.n_scm == t0.n_scm and t.pitch == t0.pitch):
                raise ValueError("the stacked force tables must share their z and x grids")
        if t0.n_scm != len(vehicle.scm_x):
            raise ValueError(f"table has {t0.n_scm} SCMs, the vehicle {len(vehicle.scm_x)}")
        self.coef = np.ascontiguousarray(np.stack([t.coefficients for t in tables]))
        self.grid = np.array([t0.z[0], t0.inv_hz, len(t0.z), t0.hx, len(t0.x)], float)
        self.scm_x = np.asarray(vehicle.scm_x, float)
        self.basis = np.ascontiguousarray(_pitch_basis(self.scm_x))
        self.body = body_constants(vehicle)
        self.z = np.ascontiguousarray(t0.z)

    def forces(self, states, table_id, scale):
        """(tau (N, 3), f (N, n), z_scm (N, n)) at Drake states (N, >= 3); f unscaled."""
        states = np.ascontiguousarray(states, float)
        n = len(states)
        tau, f, z = np.empty((n, 3)), np.empty((n, len(self.scm_x))), np.empty((n, len(self.scm_x)))
        _forces(self.coef, self.grid, self.z, self.scm_x, self.basis, table_id, scale, states,
                tau, f, z)
        return tau, f, z

    def derivatives(self, states, table_id, scale, xdot=None, z=None):
        """(x_dot (N, 6), z_scm (N, n)) of N planar vehicles at Drake states (N, 6), written
        into ``xdot`` and ``z`` when given (C-contiguous float arrays of those shapes)."""
        states = np.ascontiguousarray(states, float)
        if xdot is None:
            xdot, z = np.empty((len(states), 6)), np.empty((len(states), len(self.scm_x)))
        _derivatives(self.coef, self.grid, self.z, self.scm_x, self.basis, table_id, scale, states,
                     self.body, xdot, z)
        return xdot, z


def warm_up():
    """Compile (or load from numba's cache) the kernel for the argument types the systems use."""
    n = 2
    coef = np.zeros((1, 4 * n, 4, 4))
    grid = np.array([0.0, 1.0, 3.0, 1.0, 2.0])
    _derivatives(coef, grid, np.arange(3.0), np.zeros(n), np.zeros((n, 9)),
                 np.zeros(1, np.int64), np.ones(1), np.zeros((1, 6)), np.ones(4),
                 np.empty((1, 6)), np.empty((1, n)))
