"""Moving-frame response of both walls to lateral motion: the guidance stiffness-damping matrix.

The vertical route (:mod:`maglev_drake.em.harmonic_response`, DESIGN §7) extended to all three
displacements of an SCM and all three force components, for the meshes of
:mod:`maglev_drake.em.two_side_circuit` (its docstring: figure-eight meshes a_s with coupling
Psi_8, L_8, R_8; with cross-connection the guidance mesh g with Psi_S, L_g, R_g). Local axes of
one side: q, c in (x, n, z), n = the SCM's gap to its own wall (away from it).

One side, SCM k at body X_k (+ a shift dX_k), gap n_k and height z_k, speed v, coil frame s =
x_vehicle - x_coil (ds = v dt), per ampere of MMF (I_k = polarity_k):

* steady figure-eight current: L_8 v i0' + R_8 i0 = -v sum_k I_k Psi_8,x(s + X_k); mean force
  <F_c,l> = (I_l / p) int i0 Psi_8,c(s + X_l) ds. With cross-connection the guidance mesh is
  driven by the difference of the walls' total fluxes, L_g v g0' + R_g g0 = -v (sum_{k,L} I_k
  Psi_S,x - sum_{k,R} I_k Psi_S,x), and adds +-(I_l / p) int g0 Psi_S,c (+ on the left wall);
  a centred vehicle has g0 = 0 (:func:`steady_forces`).
* displacement dq_k = a e^{i Omega t} of SCM k: extra current a e^{i Omega x_j / v} e^{i Omega
  s / v} G_qk(s), L v G' + (R + i Omega L) G = -I_k [v Psi_qx + m_q i Omega Psi_q](s + X_k)
  (m_x = 1: a surge is part of x_dot dPsi/dx; m_n = m_z = ``motional``), and

      H^{cq}_lk(Omega) = -dF_c,l/dq_k = -(I_l/p) int G_qk Psi_c(s + X_l) ds
                                       - delta_lk (I_l/p) int i0 Psi_cq(s + X_l) ds

  (the last term only for the figure-eight mesh: no steady guidance current at the trim).

Both walls. A motion of the vehicle moves the left SCMs by B_L q and the right ones by B_R q
(local axes). Mirror symmetry: a vertical motion has B_R = B_L (the guidance EMF cancels, the
one-side route holds), a lateral one (sway, roll, yaw) B_R = -B_L, for which the guidance mesh
sees twice one wall's flux change and each wall's forces change oppositely, so the lateral
block of the dynamic stiffness is

    K_lat(Omega) = 2 B_L^T (H_8(Omega) + 2 H_S(Omega)) B_L      (H_S only if cross-connected),

H_S being :meth:`LateralSide.response` of the guidance mesh with a single wall's drive.

Numerics: the couplings are sampled on the s grid of the vertical route (``kernel_step``, kept
for |dx| <= reach + ``force_tables.FRONT_MARGIN``) from the exact closed form with the gap per
SCM (``two_side_circuit.loop_coupling``, through its compiled loop
``two_side_kernel.grid_coupling``); the second derivatives Psi_cq are central differences
(step 10 um) of the exact gradients (relative error ~1e-8); the ODEs are integrated exactly for
forcing linear between nodes (``force_tables.relaxation_filter``), the integrals are node sums.
Every term is quadratic in the MMF: computed per A^2.
"""

from __future__ import annotations

import numpy as np

from maglev_drake.config import Config, ConfigError
from maglev_drake.em.circuit import coil_parameters
from maglev_drake.em.force_tables import FRONT_MARGIN, relaxation_filter
from maglev_drake.em.two_side_circuit import mesh_constants
from maglev_drake.em.two_side_kernel import coupling_terms_array, grid_coupling

AXES = ("x", "n", "z")
FD_STEP = 1e-5          # m, central differences of the exact gradients (second derivatives)


def _s_grid(cfg: Config, h: float, cut: float) -> np.ndarray:
    """The vertical route's s grid (``harmonic_response.sample_coupling``) with 2 extra nodes."""
    X = np.asarray(cfg.vehicle.scm_x, float)
    n_lo = int(np.floor((-cut - X.max()) / h)) - 3
    n_hi = int(np.ceil((cut - X.min()) / h)) + 3
    return h * np.arange(n_lo, n_hi + 1)


class LateralSide:
    """Couplings, steady state and response of ONE wall (per A^2 of MMF).

    Parameters
    ----------
    cfg : Config
    v : speed (m/s)
    z_scm : (n,) SCM heights (m, paper, down)
    gap : (n,) gaps to the wall (m); default ``ground.lateral_gap``
    dx_scm : (n,) shifts of the SCMs along x (m); default 0
    """

    def __init__(self, cfg: Config, v: float, z_scm, gap=None, dx_scm=None):
        if not (np.isfinite(v) and v > 0):
            raise ConfigError("v", v, "must be > 0 m/s")
        par = coil_parameters(cfg)
        self.mesh = mesh_constants(cfg, par.L, par.R)
        self.v, self.h, self.p = float(v), cfg.numerics.kernel_step, cfg.ground.pitch
        self.pol = np.asarray(cfg.vehicle.polarity, float)
        n = len(self.pol)
        z = np.asarray(z_scm, float)
        gap = np.full(n, par.gap) if gap is None else np.asarray(gap, float)
        X0 = np.asarray(cfg.vehicle.scm_x, float)
        X = X0 + (0.0 if dx_scm is None else np.asarray(dx_scm, float))
        if z.shape != (n,) or gap.shape != (n,) or not np.all(np.isfinite(z)):
            raise ConfigError("z_scm", z_scm, f"must be {n} finite heights (m)")
        cut = par.reach + FRONT_MARGIN
        s = _s_grid(cfg, self.h, cut)
        dx = s[None, :] + X[:, None]
        # nodes kept by the nominal positions: a shifted SCM keeps the same nodes (no jump)
        keep = np.abs(s[None, :] + X0[:, None]) <= cut + 1e-12
        terms = coupling_terms_array(par)

        def psi(ddx=0.0, dn=0.0, dz=0.0):
            out = np.empty(dx.shape + (2, 4))
            grid_coupling(terms, dx + ddx, gap + dn, z + dz, keep, out)
            return out

        self._psi_at = psi
        c = psi()
        self.psi = c[..., 0], c[..., 1:]          # (n, ns, 2) values, (n, ns, 2, 3) gradient
        self._hess = None
        self.i0 = self.steady_current(0)

    @property
    def hess(self) -> np.ndarray:
        """(n, ns, 2, 3, 3) second derivatives Psi_cq (central differences of the exact
        gradients, computed on first use: the steady state does not need them)."""
        if self._hess is None:
            e = FD_STEP
            hess = np.empty(self.psi[1].shape + (3,))
            for a, key in enumerate(("ddx", "dn", "dz")):
                hess[..., a, :] = (self._psi_at(**{key: e})[..., 1:]
                                   - self._psi_at(**{key: -e})[..., 1:]) / (2 * e)
            self._hess = 0.5 * (hess + np.swapaxes(hess, -1, -2))
        return self._hess

    def drive(self, mesh: int) -> np.ndarray:
        """-sum_k I_k Psi_x(s + X_k) of mesh 0 (figure-eight) or 1 (total flux), per A."""
        return -(self.pol @ self.psi[1][:, :, mesh, 0])

    def _lr(self, mesh):
        m = self.mesh
        return (m.L8, m.R8) if mesh == 0 else (m.Lg, m.Rg)

    def steady_current(self, mesh: int, drive=None) -> np.ndarray:
        """Steady current of a mesh (A per A of MMF) for ``drive`` (default this wall's)."""
        L, R = self._lr(mesh)
        f = self.drive(mesh) if drive is None else drive
        return relaxation_filter(f / L, R / (L * self.v), self.h)

    def mean_forces(self, i0, mesh: int = 0, sign: float = 1.0) -> np.ndarray:
        """(n, 3) coil-period mean F_x, F_n, F_z (N per A^2) of a steady mesh current i0."""
        g = self.psi[1][:, :, mesh, :]                         # (n, ns, 3)
        return sign * self.pol[:, None] * np.einsum("s,nsc->nc", i0, g) * (self.h / self.p)

    def response(self, omega: complex, mesh: int = 0, motional: bool = True) -> np.ndarray:
        """H^{cq}_lk(Omega) (3n, 3n) complex, N/m per A^2, index [c n + l, q n + k], c, q in
        :data:`AXES`; mesh 0 with the static term of i0, mesh 1 (guidance) without."""
        L, R = self._lr(mesh)
        n = self.pol.size
        grad, hess = self.psi[1][..., mesh, :], self.hess[..., mesh, :, :]
        m = np.array([1.0, float(motional), float(motional)])
        w = complex(omega)
        # forcing of G_qk: -(I_k / L)(Psi_qx + i Omega m_q / v Psi_q); Psi_q = grad[..., q]
        psi_q = np.moveaxis(grad, -1, 0)                       # (3, n, ns)
        psi_qx = np.moveaxis(hess[..., 0], -1, 0)              # d/dx of Psi_q
        f = -(self.pol[None, :, None] / L) * (psi_qx + (1j * w / self.v) * m[:, None, None]
                                               * psi_q)
        G = relaxation_filter(f, R / (L * self.v) + 1j * w / self.v, self.h)   # (3, n, ns)
        dF = np.einsum("qks,lsc->clqk", G, grad) * (self.h / self.p)
        dF = dF * self.pol[None, :, None, None]
        H = -dF.reshape(3 * n, 3 * n)
        if mesh == 0:
            stat = -self.pol[:, None, None] * np.einsum("s,lscq->lcq", self.i0, hess) \
                * (self.h / self.p)
            for c in range(3):
                for q in range(3):
                    H[c * n:(c + 1) * n, q * n:(q + 1) * n] += np.diag(stat[:, c, q])
        return H


def steady_forces(cfg: Config, v: float, local_left, local_right) -> np.ndarray:
    """Coil-period mean forces (2, n, 3) in local axes (F_x, F_n, F_z per A^2) of both walls.

    ``local_left``, ``local_right``: (n, 3) shifts of each SCM from its nominal place (x, n, z
    in local axes: dx along the track, the gap change, the height z in absolute terms minus 0;
    i.e. (dX_k, n_k - g, z_k)). The guidance current (cross-connected) is driven by the walls'
    total-flux difference (module docstring)."""
    par = coil_parameters(cfg)
    sides = [LateralSide(cfg, v, loc[:, 2], par.gap + loc[:, 1], loc[:, 0])
             for loc in (np.asarray(local_left, float), np.asarray(local_right, float))]
    out = np.stack([s.mean_forces(s.i0) for s in sides])
    if cfg.ground.cross_connected:
        g0 = sides[0].steady_current(1, sides[0].drive(1) - sides[1].drive(1))
        out[0] += sides[0].mean_forces(g0, 1, 1.0)
        out[1] += sides[1].mean_forces(g0, 1, -1.0)
    return out
