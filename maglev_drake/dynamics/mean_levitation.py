"""Mean levitation force of each SCM as a function of its height: a nonlinear spring.

``F_i(z)`` is the Fourier mean over one coil pitch of SCM i's steady-state vertical force on one
side (paper Eq. 15-16), paper sign: z is the SCM centre's depth below the null plane (down
positive) and levitation is negative, so ``F_i`` decreases with z. The stiffness is defined
positive for a restoring spring,

    k_i(z) = -dF_i/dz   [N/m]

Each curve is a not-a-knot cubic spline through the grid values (scipy ``CubicSpline``); on
interval ``[z_j, z_j+1]``, with ``d = z - z_j``, ``F = ((c0 d + c1) d + c2) d + c3``.
The interval is picked from the float value of z (``.value()`` for AutoDiff), the polynomial is
then evaluated on z itself, so the functions run on floats, batch arrays and AutoDiff object
arrays alike. Heights outside the grid raise a ValueError; the spline is never extrapolated.

In the vehicle (:func:`mean_force_model`) each SCM's height follows from the body pose
(:func:`maglev_drake.dynamics.vehicle.scm_heights_lr`; left and right differ only when the dof=6 body
rolls) and each side's SCM i carries ``F_i`` at its own height, a world-vertical force at its
body point (so the weight and these lifts give their own geometric roll stiffness).

Both walls (dof=6, :class:`LateralSpring`, optional on the curves): the lateral force of the
two walls' steady state, linear about the symmetric trim. In paper lateral coordinates
q = (y, phi, psi) (sway m, roll about +x, yaw about +z, rad) the generalized force is

    Q = (F_y, M_x, M_z) = -K q,

K the two walls' static stiffness (the Fourier mean over a coil period, no current lag) less
what the vertical curves already give (:func:`maglev_drake.studies.modes.two_wall_curves`
builds it). Q is applied as a world torque and force at the body origin (Drake axes through
:func:`maglev_drake.dynamics.frames.paper_to_drake`). Assumption: small lateral motion
(|y| << the lateral gap, |phi|, |psi| << 1), the trim pitch neglected in the maps, as in
:mod:`maglev_drake.studies.lateral_stability`.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.interpolate import CubicSpline

from maglev_drake.dynamics.frames import paper_to_drake
from maglev_drake.dynamics.vehicle import generalized_force_from_scm, paper_kinematics, scm_heights_lr


def _values(z):
    """Float values of a float or AutoDiff (object) array."""
    z = np.asarray(z)
    if z.dtype == object:
        return np.vectorize(lambda a: a.value() if hasattr(a, "value") else float(a),
                            otypes=[float])(z)
    return z.astype(float)


class OutsideGrid(ValueError):
    """An SCM height left the grid of the force curves (never extrapolated)."""


@dataclass(frozen=True)
class LateralSpring:
    """Linear lateral force of both walls about the symmetric trim (module docstring).

    Parameters
    ----------
    stiffness : array (3, 3)
        K, paper (y, phi, psi) -> -(F_y, M_x, M_z): N/m, N, N m per m or rad.
    """

    stiffness: np.ndarray

    def generalized_force(self, state):
        """The dof=6 plant's generalized force (..., 6) of Q = -K q for plant states (..., 12)."""
        s = np.asarray(state)
        kin = paper_kinematics(s, 6)
        y = paper_to_drake(np.stack([s[..., 3], s[..., 4], s[..., 5]], axis=-1))[..., 1]
        q = (y, kin.roll, kin.yaw)
        Q = [-sum(self.stiffness[r, c] * q[c] for c in range(3)) for r in range(3)]
        zero = 0.0 * Q[0]
        torque = paper_to_drake(np.stack([Q[1], zero, Q[2]], axis=-1))
        force = paper_to_drake(np.stack([zero, Q[0], zero], axis=-1))
        return np.concatenate([torque, force], axis=-1)


class MeanForceCurves:
    """Per-side, per-SCM mean vertical force ``F_i(z)`` on a z grid.

    Parameters
    ----------
    z : array (n_z,)
        Strictly increasing SCM heights, m (paper z, down).
    f_mean : array (n_scm, n_z)
        Mean vertical force of SCM i (front to rear) on one side at each height, N, paper sign.
    lateral : LateralSpring, optional
        The two walls' lateral force (dof=6 only); None: no lateral magnetic force.
    """

    def __init__(self, z, f_mean, lateral: LateralSpring | None = None):
        z = np.asarray(z, float)
        f = np.atleast_2d(np.asarray(f_mean, float))
        if z.ndim != 1 or len(z) < 4 or np.any(np.diff(z) <= 0):
            raise ValueError("z must be a strictly increasing 1-D grid of at least 4 points")
        if f.shape[1] != len(z):
            raise ValueError(f"f_mean must have shape (n_scm, {len(z)}), got {f.shape}")
        if not np.all(np.isfinite(f)):
            raise ValueError("f_mean must be finite")
        self.z, self.f_mean, self.lateral = z, f, lateral
        self._spline = CubicSpline(z, f, axis=1, bc_type="not-a-knot")
        self._c = self._spline.c  # (4, n_z - 1, n_scm)

    def with_lateral(self, lateral: LateralSpring) -> "MeanForceCurves":
        """The same curves with the two walls' lateral spring."""
        return MeanForceCurves(self.z, self.f_mean, lateral)

    @property
    def n_scm(self) -> int:
        return self.f_mean.shape[0]

    def _interval(self, z_i):
        """Interval index (..., n_scm) and offset d = z - z_j, checking the grid range."""
        z_i = np.asarray(z_i)
        if z_i.shape[-1:] != (self.n_scm,):
            raise ValueError(f"heights must have {self.n_scm} entries on the last axis, "
                             f"got shape {z_i.shape}")
        val = _values(z_i)
        out = (val < self.z[0]) | (val > self.z[-1]) | ~np.isfinite(val)
        if np.any(out):
            idx = np.argwhere(out)[0]
            raise OutsideGrid(
                f"SCM {idx[-1] + 1} at z = {1e3 * val[tuple(idx)]:.3f} mm is outside the "
                f"mean-force grid [{1e3 * self.z[0]:g}, {1e3 * self.z[-1]:g}] mm")
        j = np.clip(np.searchsorted(self.z, val, side="right") - 1, 0, len(self.z) - 2)
        return j, z_i - self.z[j]

    def force(self, z_i):
        """Mean force ``F_i(z_i)``, N, paper sign; ``z_i`` has the SCMs on its last axis."""
        j, d = self._interval(z_i)
        c = self._c[:, j, np.arange(self.n_scm)]
        return ((c[0] * d + c[1]) * d + c[2]) * d + c[3]

    def stiffness(self, z_i):
        """Restoring stiffness ``k_i = -dF_i/dz`` at ``z_i``, N/m (> 0 for a stable spring)."""
        j, d = self._interval(z_i)
        c = self._c[:, j, np.arange(self.n_scm)]
        return -((3 * c[0] * d + 2 * c[1]) * d + c[2])


def mean_force_model(state, vehicle, curves: MeanForceCurves, dof: int):
    """SCM forces and the generalized force of the mean-force model for a plant state.

    Returns ``(f, tau)``: ``f`` (..., 2n) per-SCM vertical force, paper sign, left 1..n then
    right 1..n; ``tau`` (..., nv) the plant's generalized force (with ``curves.lateral`` for
    dof=6).
    """
    kin = paper_kinematics(state, dof)
    heights = scm_heights_lr(kin, vehicle.scm_x, vehicle.scm_y)
    sides = []
    for k, side in enumerate(("left", "right")):
        try:
            sides.append(curves.force(heights[..., k, :]))
        except OutsideGrid as e:
            raise OutsideGrid(f"{side} {e}") from None
    f = np.concatenate(sides, axis=-1)
    tau = generalized_force_from_scm(f, kin, vehicle.scm_x, dof, vehicle.scm_y)
    if dof == 6 and curves.lateral is not None:
        tau = tau + curves.lateral.generalized_force(state)
    return f, tau


def curves_for(cfg, v: float, mmf_kat: float) -> MeanForceCurves:
    """The Fourier-mean curves F_z_mean,i(z) of the force tables at (v, MMF)."""
    from maglev_drake.em.force_tables import table_for

    tab = table_for(cfg, v, mmf_kat)
    return MeanForceCurves(tab.z.values, tab.fz_mean.values)
