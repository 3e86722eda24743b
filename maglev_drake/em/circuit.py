"""Dynamic-circuit model of the ground coils and the magnetic forces on the SCMs (paper Eq. 9-12).

Each figure-eight ground coil j (one side of the guideway) carries a current i_j; each SCM k
carries its MMF I_k = polarity_k * MMF (a single-turn equivalent). With M_jk the flux linkage of
coil j per ampere of SCM k (``inductance.figure8_mutual``, scaled by the coil's turns):

    R i + L di/dt = e,    e_j = -d/dt(sum_k M_jk I_k)
                              = -sum_k (dM_jk/dx x_dot_k + dM_jk/dz z_dot_k) I_k

The first term is the paper's v G I (G = dM/dx); the second, the motional EMF of heave and pitch,
is switchable (``motional=False`` gives the paper's form). L is the coils' inductance: a scalar
(diagonal L: the coils are not connected and their mutual inductance is neglected; the paper's
Eq. 9 allows a full L matrix, which these kernels accept but the models do not build).

Forces on SCM k by virtual work at constant currents (paper Eq. 10-12):

    F_{x,y,z;k} = I_k sum_j i_j dM_jk/d(x, y, z)_k

z is DOWN, so levitation is a negative F_z; F_x < 0 is drag for forward motion; F_y > 0 pushes
the SCM away from the wall (dy = y_scm - y_coil = +lateral gap). Power balance:
sum_k F_k . v_k = -sum_j R i_j^2 - d/dt(1/2 i^T L i) (the SCM currents are constant).

All kernels are pure numpy, broadcast over leading batch axes and run on AutoDiff object arrays.
Array layout: coupling matrices (..., n_coils, n_scm), SCM vectors (..., n_scm), coil vectors
(..., n_coils).
"""

from __future__ import annotations

import functools
from dataclasses import dataclass

import numpy as np

from maglev_drake.config import Config
from maglev_drake.em.inductance import figure8_mutual, figure8_self_inductance


@dataclass(frozen=True)
class CoilParameters:
    """Geometry and electrical constants the kernels need, derived once from a Config."""

    scm_w: float
    scm_h: float
    loop_w: float
    loop_h: float
    loop_zc: float
    gap: float
    turns: int
    L: float
    R: float
    pitch: float

    @property
    def tau(self) -> float:
        return self.L / self.R

    @property
    def reach(self) -> float:
        """Largest |x_scm - x_coil| at which an SCM and a coil still overlap along x."""
        return 0.5 * (self.scm_w + self.loop_w)


@functools.lru_cache(maxsize=8)
def coil_parameters(cfg: Config) -> CoilParameters:
    """L from Grover's formula (unless given), R = L / tau (tau is the calibrated constant);
    kept per configuration in the process (frozen; the self-inductance costs ~1 ms and every
    case of a sweep builds its models several times)."""
    g, s = cfg.ground, cfg.scm
    n = g.turns
    L = g.inductance or n * n * figure8_self_inductance(g.loop_length, g.loop_height, g.loop_zc,
                                                         g.wire_radius)
    return CoilParameters(scm_w=s.length, scm_h=s.height, loop_w=g.loop_length,
                          loop_h=g.loop_height, loop_zc=g.loop_zc, gap=g.lateral_gap, turns=n,
                          L=L, R=L / g.time_constant, pitch=g.pitch)


def forcing_row(par: CoilParameters, z: float, grid: tuple) -> np.ndarray:
    """The single-SCM current kernel's forcing -dM/dx / L (1/m per SCM ampere) at relative
    height ``z`` (m) on the grid ``np.arange(*grid)`` of x_scm - x_coil (read-only)."""
    _, dmx, _, _ = coupling(par, np.arange(*grid)[None, :], np.array([[z]]))
    f = -dmx[0] / par.L
    f.flags.writeable = False
    return f


def coupling(par: CoilParameters, dx, z, grad=True):
    """Coil-SCM flux linkage per SCM ampere, M(dx, z), and dM/dx, dM/dy, dM/dz.

    ``dx = x_scm - x_coil`` and the SCM height ``z`` (paper, down) broadcast together.
    """
    out = figure8_mutual(dx, par.gap, z, par.scm_w, par.scm_h, par.loop_w, par.loop_h,
                         par.loop_zc, grad)
    if not grad:
        return par.turns * out
    return tuple(par.turns * o for o in out)


def coil_emf(dM_dx, dM_dz, scm_current, x_dot, z_dot, motional=True):
    """EMF e_j = -sum_k (dM_jk/dx x_dot_k [+ dM_jk/dz z_dot_k]) I_k (V)."""
    rate = dM_dx * x_dot[..., None, :]
    if motional:
        rate = rate + dM_dz * z_dot[..., None, :]
    return -np.sum(rate * scm_current, axis=-1)


def current_rate(i, emf, R, L):
    """di/dt = L^-1 (e - R i); ``L`` a scalar or an (n, n) matrix."""
    rhs = emf - R * i
    if np.ndim(L) == 0:
        return rhs / L
    return np.linalg.solve(L, rhs[..., None])[..., 0]


def scm_forces(i, scm_current, dM):
    """F_k = I_k sum_j i_j dM_jk (N) for one gradient component ``dM`` (..., n_coils, n_scm)."""
    return scm_current * np.sum(i[..., :, None] * dM, axis=-2)


def joule_power(i, R):
    """Total resistive loss sum_j R i_j^2 (W)."""
    return R * np.sum(i * i, axis=-1)


def magnetic_energy(i, L):
    """Energy 1/2 i^T L i stored in the ground coils' own inductance (J)."""
    if np.ndim(L) == 0:
        return 0.5 * L * np.sum(i * i, axis=-1)
    return 0.5 * np.einsum("...i,ij,...j->...", i, L, i)
