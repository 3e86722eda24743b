"""Decoupled force-table levitation (paper §4 (1)): each SCM reads its own steady-state table.

SCM i of the vehicle at body pose (x, z, gamma) (paper axes, z down, pitch nose-up) sits at
body point (X_i, Y_i, 0), i.e. at track position and height

    x_i = x + X_i cos(gamma),    z_i = z - X_i sin(gamma) (+ Y_i cos(gamma) sin(roll), dof=6)

and feels the vertical force F_z,i(x_i - X_i, z_i) of its table, which was tabulated against the
vehicle position x (SCM i at x + X_i) at pitch 0; the table coordinate is therefore
x + X_i (cos(gamma) - 1), taken modulo the coil pitch p. No coil-current dynamics: the force is
the periodic steady state at the instantaneous height (no magnetic damping, no lag).

Interpolation: a tensor-product cubic spline per SCM, periodic in x (the table is one pitch on
[0, p)) and not-a-knot in z. It is C2 in both variables, which keeps the error-controlled
integrator's steps long, and it is 4th-order accurate: on the 2 mm x 2 mm grid a harmonic of
order n of the 0.36 m pitch has a relative interpolation error ~ (2 pi n h / p)^4 / 384, 1.6e-5
for n = 8. Flat in x, it reduces exactly to the not-a-knot z-spline of
:class:`maglev_drake.dynamics.mean_levitation.MeanForceCurves`; a table linear in z is reproduced exactly.

Range: outside the table's z range the edge cell's polynomial continues (it is never clamped,
so the vector field stays smooth within an integrator step), and :meth:`ForceTable.margin`
reports each SCM's distance inside the range (negative outside). Callers must stop on a negative
margin: :mod:`maglev_drake.studies.simulate` does.

Forces are per SCM on one side, paper sign (levitation < 0); left and right tables are equal.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from scipy.interpolate import CubicSpline

from maglev_drake.dynamics.vehicle import generalized_force_from_scm, paper_kinematics, paper_state, scm_heights_lr

_POWERS = np.array([3, 2, 1, 0])


class ForceTable:
    """Bicubic spline of the vertical force F_z,i(x, z) of every SCM on one side.

    Parameters
    ----------
    z : array (n_z,)
        Strictly increasing heights of the grid, m (paper z, down).
    x : array (n_x,)
        Uniform vehicle positions ``k p / n_x``, k = 0 .. n_x - 1, m.
    fz : array (n_scm, n_z, n_x)
        Force of SCM i on one side, N, paper sign.
    pitch : float
        Ground-coil pitch p, m (the period in x).
    """

    def __init__(self, z, x, fz, pitch):
        z, x = np.asarray(z, float), np.asarray(x, float)
        fz = np.asarray(fz, float)
        nx = len(x)
        if z.ndim != 1 or len(z) < 4 or np.any(np.diff(z) <= 0):
            raise ValueError("z must be a strictly increasing 1-D grid of at least 4 points")
        if not np.allclose(x, np.arange(nx) * pitch / nx, rtol=0, atol=1e-9 * pitch):
            raise ValueError(f"x must be the uniform grid k p / {nx} on [0, p), p = {pitch}")
        if fz.ndim != 3 or fz.shape[1:] != (len(z), nx):
            raise ValueError(f"fz must have shape (n_scm, {len(z)}, {nx}), got {fz.shape}")
        if not np.all(np.isfinite(fz)):
            raise ValueError("fz must be finite")
        self.z, self.x, self.fz, self.pitch = z, x, fz, float(pitch)
        self.hx = self.pitch / nx
        # z first: coefficients (4, n_z - 1, n_scm, n_x), then each periodic in x.
        cz = CubicSpline(z, fz, axis=1, bc_type="not-a-knot").c
        xp = np.append(x, self.pitch)
        cz = np.concatenate([cz, cz[..., :1]], axis=-1)
        cxz = CubicSpline(xp, cz, axis=-1, bc_type="periodic").c  # (4_x, n_x, 4_z, n_z-1, scm)
        # c[j_z, j_x, i] is the 4 x 4 block of SCM i's cell: F = sum_ab c[a, b] dz^(3-a) dx^(3-b).
        c = np.ascontiguousarray(np.transpose(cxz, (3, 1, 4, 2, 0)))
        # one flat row of 16 coefficients per (z cell, x cell, SCM): a single gather per call
        self._c = c.reshape(-1, 4, 4)
        self._scm = np.arange(fz.shape[0])
        self._nx = nx
        hz = np.diff(z)
        self._inv_hz = 1.0 / hz[0] if np.allclose(hz, hz[0], rtol=1e-12, atol=0) else None

    @classmethod
    def from_dataset(cls, ds):
        """From :func:`maglev_drake.em.force_tables.table_for` output (``fz`` on dims scm, z, x)."""
        fz = ds["fz"].transpose("scm", "z", "x")
        return cls(ds["z"].values, ds["x"].values, fz.values, ds.attrs["pitch"])

    @property
    def coefficients(self) -> np.ndarray:
        """(n_z - 1) n_x n_scm blocks of 4 x 4 cell coefficients, row (j_z n_x + j_x) n_scm + i."""
        return self._c

    @property
    def inv_hz(self) -> float | None:
        """1 / z spacing of a uniform grid, else None."""
        return self._inv_hz

    @property
    def n_scm(self) -> int:
        return self.fz.shape[0]

    @property
    def z_range(self) -> tuple[float, float]:
        return float(self.z[0]), float(self.z[-1])

    def force(self, x_t, z_i):
        """Force of each SCM, N, paper sign.

        ``x_t`` and ``z_i`` broadcast together with the SCMs on the last axis (any leading batch
        axes, e.g. (..., 2, n) for left and right); ``x_t`` is the table coordinate (any real,
        taken modulo p), ``z_i`` the SCM height. Outside the z range the edge cells extrapolate.
        """
        x_t, z_i = np.asarray(x_t, float), np.asarray(z_i, float)
        if z_i.shape[-1:] != (self.n_scm,):
            raise ValueError(f"the last axis must hold the {self.n_scm} SCMs, got {z_i.shape}")
        q, dx = np.divmod(x_t, self.hx)
        jx = q.astype(np.intp) % self._nx
        if self._inv_hz is not None:  # uniform grid (the paper's 2 mm): no search
            jz = np.floor((z_i - self.z[0]) * self._inv_hz).astype(np.intp)
        else:
            jz = np.searchsorted(self.z, z_i, side="right") - 1
        jz = np.minimum(np.maximum(jz, 0), len(self.z) - 2)  # (ufuncs: np.clip costs ~10 us)
        dz = z_i - self.z[jz]
        c = self._c[(jz * self._nx + jx) * self.n_scm + self._scm]  # (..., n_scm, 4_z, 4_x)
        cz = c @ (dx[..., None] ** _POWERS)[..., None]  # (..., n_scm, 4, 1): polynomial in dz
        return (dz[..., None, None] ** _POWERS @ cz)[..., 0, 0]

    def margin(self, z_i):
        """Distance of each height inside the z range, m: positive inside, negative outside."""
        z_i = np.asarray(z_i, float)
        return np.minimum(z_i - self.z[0], self.z[-1] - z_i)


def _pitch_basis(scm_x):
    """``B`` (n, 3 nv) with J^T f = [f B]_0 + cos(gamma) [f B]_1 + sin(gamma) [f B]_2 (dof=3).

    For dof=3 the generalized force of world-vertical SCM forces depends on the pose only through
    the rotation about y, so it is exactly linear in (1, cos gamma, sin gamma). The three terms
    are identified from :func:`generalized_force_from_scm` at gamma = 0, pi/2, pi and checked at
    another angle; evaluating the map costs one small matmul instead of ~140 us per call.
    """
    n = len(scm_x)

    def jt(pitch):
        kin = paper_kinematics(paper_state(3, 0.0, pitch), 3)
        return generalized_force_from_scm(np.eye(n), kin, scm_x, 3)  # (n, nv)

    t0, t90, t180 = jt(0.0), jt(0.5 * np.pi), jt(np.pi)
    b = ((t0 + t180) / 2, (t0 - t180) / 2, t90 - (t0 + t180) / 2)
    g = 0.3
    if not np.allclose(b[0] + np.cos(g) * b[1] + np.sin(g) * b[2], jt(g), rtol=1e-12, atol=1e-12):
        raise AssertionError("generalized_force_from_scm is not linear in (1, cos, sin) of pitch")
    return np.concatenate(b, axis=1)


class TableLevitation:
    """The table model's force law for one plant model: state -> SCM forces, J^T F, heights.

    Parameters
    ----------
    vehicle : VehicleConfig
        SCM positions (``scm_x``, ``scm_y``).
    table : ForceTable
        One table per SCM (the same on both sides).
    dof : 3 or 6
        The plant model (:func:`maglev_drake.dynamics.vehicle.add_vehicle`).
    height_offset : callable, optional
        delta(x_k) (m, paper z down) of the guideway under an SCM at track position x_k: the
        SCM reads its table at z_k - delta (:class:`maglev_drake.em.coil_offsets.OffsetProfile`).
    lateral : LateralSpring, optional
        The two walls' lateral force (dof=6,
        :class:`maglev_drake.dynamics.mean_levitation.LateralSpring`, as the mean model's), added
        to ``tau``; None: the tables' vertical forces alone (one wall per side).
    """

    def __init__(self, vehicle, table: ForceTable, dof: int, height_offset=None, lateral=None):
        if table.n_scm != len(vehicle.scm_x):
            raise ValueError(f"table has {table.n_scm} SCMs, the vehicle {len(vehicle.scm_x)}")
        self.vehicle, self.table, self.dof = vehicle, table, dof
        if lateral is not None and dof != 6:
            raise ValueError("the walls' lateral spring acts in dof=6 only")
        self.height_offset, self.lateral = height_offset, lateral
        self.scm_x = np.asarray(vehicle.scm_x, float)
        self._basis = _pitch_basis(self.scm_x) if dof == 3 else None

    def __call__(self, state) -> "TableForces":
        """Forces at plant state(s) ``state`` (batch axes first); see :class:`TableForces`."""
        x = self.scm_x
        if self.dof == 3:  # left and right are equal; paper (x, z, pitch) = (q0, -q1, -q2)
            s = np.asarray(state, float)
            pitch = -s[..., 2:3]
            cp, sp = np.cos(pitch), np.sin(pitch)
            x_t = s[..., 0:1] + x * (cp - 1)
            z1 = -s[..., 1:2] - x * sp
            if self.height_offset is not None:
                z1 = z1 - self.height_offset(s[..., 0:1] + x * cp)
            f1 = self.table.force(x_t, z1)
            g = f1 @ self._basis
            nv = g.shape[-1] // 3
            tau = g[..., :nv] + cp * g[..., nv:2 * nv] + sp * g[..., 2 * nv:]
            return TableForces(tau, f1[..., None, :], z1[..., None, :])
        kin = paper_kinematics(state, self.dof)
        pitch = np.asarray(kin.pitch)[..., None]
        cp, sp = np.cos(pitch), np.sin(pitch)
        x_t = np.asarray(kin.x)[..., None] + x * (cp - 1)
        z_lr = scm_heights_lr(kin, x, self.vehicle.scm_y)  # (..., 2, n)
        if self.height_offset is not None:
            z_lr = z_lr - self.height_offset(x_t + x)[..., None, :]
        f = self.table.force(x_t[..., None, :], z_lr)
        tau = generalized_force_from_scm(both_sides(f), kin, x, self.dof, self.vehicle.scm_y)
        if self.lateral is not None:
            tau = tau + self.lateral.generalized_force(state)
        return TableForces(tau, f, z_lr)


class TableForces(NamedTuple):
    """What :class:`TableLevitation` computes for a state (batch axes first).

    ``tau`` (..., nv): plant generalized force (J^T F, both sides). ``f`` (..., s, n): SCM
    forces, N, paper sign, and ``z_scm`` (..., s, n): SCM heights (paper z, down), m, with s = 2
    rows (left, right), or s = 1 when both sides are equal (dof=3); :func:`both_sides` expands
    them to the 2n per-SCM order left 1..n, right 1..n.
    """

    tau: np.ndarray
    f: np.ndarray
    z_scm: np.ndarray


def both_sides(a):
    """(..., s, n) with s = 1 (equal sides) or 2 -> (..., 2n): left 1..n then right 1..n."""
    a = np.asarray(a)
    return np.broadcast_to(a, a.shape[:-2] + (2, a.shape[-1])).reshape(a.shape[:-2] + (-1,))
