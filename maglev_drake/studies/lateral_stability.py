"""Sway, roll and yaw modes by the moving-frame route; the five named modes of the 6-DOF vehicle.

Coordinates of the lateral block (paper axes: y to the right, z down): q = (y, phi, psi), the
body origin's sway, roll (about +x) and yaw (about +z). By mirror symmetry the 6-DOF problem
splits into the vertical block (heave, pitch: :mod:`maglev_drake.studies.stability`, unchanged:
a symmetric motion drives no guidance current) and this lateral block. SCM k of the left wall at
body point (X_k, -b, 0), b = ``vehicle.scm_y``, moves in its local axes (x, n, z) (n: away from
its wall) by B_L q with rows

    x: (0, 0, b),   n: (1, 0, X_k),   z: (0, -b, 0),

and the right wall's SCMs by B_R q = -B_L q (the pitch of the trim, ~1 mrad, is neglected in
these maps). Dynamic stiffness and modes (motion ~ e^{i Omega t}):

    K(Omega) = 2 B_F^T (H_8 + 2 H_S) B_L + K_geo + K_w + i Omega C_w,
    det(-Omega^2 M + K(Omega)) = 0,   M = [[m, -m c, 0], [-m c, J_xx + m c^2, 0], [0, 0, J_zz]]

(H from :mod:`maglev_drake.em.lateral_response` at the coupled trim heights, H_S only with
``ground.cross_connected``; c = ``vehicle.cg_z``, the C.G. at body (0, 0, c), principal axes
along the body's). B_F is B_L without its x rows: as in the time-domain models, the propulsion
balances each SCM's longitudinal force (drag and its fluctuations, so also the yaw moment of a
drag difference between the walls), which therefore does not act on the body. K_geo: the trim forces F_k (wall repulsion +-F_n, lift) and the weight
stay fixed in the world while roll and yaw turn their lever arms r_k: d tau = sum (eps x r_k) x
F_k, K_geo = -d(tau_x, tau_z)/d(phi, psi). Guide wheels (``guide_wheels.enabled``): wheel i at
body (x_i, y_i, z_i) moves sideways by (1, -z_i, x_i) q, a spring k and damper c each:
K_w = k sum b_i b_i^T, C_w = c sum b_i b_i^T.

The 6-DOF mean-force model takes its lateral force from K(0) (:func:`two_wall_curves`): the
same static stiffness at the mean model's trim heights, without the current lag.

The suspended vehicle (``suspension.enabled``, the plant of
:mod:`maglev_drake.dynamics.suspended_plant_6dof`): the lateral block's coordinates are q = (y,
phi, psi, then per bogie b its sway u_b along the body's y if ``suspension.k_y > 0`` and its
roll r_b about the body's x through its centre if ``suspension.k_roll > 0``), both relative to
the body; the bogie's yaw is the body's. Points (paper, the body's rotation R_B = R_z(psi)
R_x(phi), the bogie's R_B R_x(r_b)): body C.G. (0, y, 0) + R_B (x_c, 0, c_B), bogie centre
(0, y, 0) + R_B (X_b, u_b, 0), SCM k of bogie b and side s (0, y, 0) + R_B [(X_b, u_b, 0) +
R_x(r_b) (X_k - X_b, Y_s, 0)] (the trim's bogie offsets of a few mm and its pitch are neglected,
as above). Then

    M = sum_i m_i J_i^T J_i + A_B^T I_B A_B + sum_b J_b A_b^T A_b,
    K(Omega) = 2 B_F^T (H_8 + 2 H_S) B_L + K_geo + K_s + K_w + i Omega (C_s + C_w),

J_i = dr_i/dq of the masses (body m_B at its C.G., bogies m_b at their centres), A the angular
velocity maps (body (phi', 0, psi'), bogie b that plus r_b' e_x), I_B the body's central inertia
(:func:`~maglev_drake.dynamics.suspension.body_inertia`), J_b the bogie's; B_L the
left SCMs' Jacobian in local (x, n = y, z) (the right wall's is -B_L: mirror symmetry);
K_geo = d^2 V / dq^2 of V = -sum F_i . r_i(q) over the trim forces (SCM forces, both walls, drag
left out, and the weights), central differences of the exact positions; K_s, C_s diagonal on
the relative coordinates (2 k_y, 2 c_y per bogie: both sides; k_roll, c_roll); guide wheels on
the body. A bogie locked in sway and roll (``k_y = k_roll = 0``) gives back the rigid lateral
block exactly (the body and bogies sum to the whole vehicle's mass, C.G. and inertia); stiff
springs tend to it. Modes are named by their largest shares (y, b phi, l psi, sum_b |u_b|,
b sum_b |r_b|) one to one: ``sway``, ``roll``, ``yaw``, ``bogie sway k``, ``bogie roll k``
(k by frequency). The vertical block is :func:`stability.modes_at` of the suspended vehicle: its
two lowest modes (the body on its springs) are named heave and pitch by their shares, the
others ``bogie vertical k``.

The suspended lateral block's roots are checked (:func:`resolved_modes`); one the route cannot
resolve is reported as ``unresolved`` with its reason. The modes are solved as the vertical
ones (``stability.solve_mode``: fixed point on
Omega^2 = eig(M^-1 K(Omega)) with secant steps) from the roots of K(0). A lateral direction with
no positive static stiffness (an eigenvalue of M^-1 K(0) <= 0) has no oscillatory mode: it is
reported with ``f_hz`` None and the reason. Names: each mode's shape q (y in m, phi and psi
scaled by b and by l = max |X_k|) is given the name of its largest share, names assigned one to
one (``scipy.optimize.linear_sum_assignment``).
"""

from __future__ import annotations

import math

import numpy as np
import scipy.linalg
import scipy.optimize

from maglev_drake.config import Config
from maglev_drake.em.lateral_response import LateralSide
from maglev_drake.studies.stability import (_check, coupled_trim, modes_at, public_trim,
                                            solve_mode)

LATERAL = ("sway", "roll", "yaw")
VERTICAL = ("heave", "pitch")


def lateral_map(cfg: Config) -> np.ndarray:
    """B_L (3n, 3): local (x, n, z) displacement of the left SCMs per unit (y, phi, psi)."""
    X = np.asarray(cfg.vehicle.scm_x, float)
    b, n = cfg.vehicle.scm_y, len(X)
    B = np.zeros((3 * n, 3))
    B[:n, 2] = b
    B[n:2 * n, 0], B[n:2 * n, 2] = 1.0, X
    B[2 * n:, 1] = -b
    return B


def force_map(cfg: Config) -> np.ndarray:
    """B_L with its x rows zeroed: the longitudinal forces do not act on the body (the
    propulsion balances them at each SCM, module docstring)."""
    B = lateral_map(cfg)
    B[:len(cfg.vehicle.scm_x)] = 0.0
    return B


def lateral_mass(cfg: Config) -> np.ndarray:
    """M of the module docstring."""
    veh = cfg.vehicle
    m, c = veh.mass, veh.cg_z
    return np.array([[m, -m * c, 0.0], [-m * c, veh.inertia[0] + m * c * c, 0.0],
                     [0.0, 0.0, veh.inertia[2]]])


def wheel_matrices(cfg: Config):
    """(K_w, C_w) of the guide wheels (zeros when ``guide_wheels.enabled`` is false)."""
    w = cfg.guide_wheels
    if not w.enabled:
        return np.zeros((3, 3)), np.zeros((3, 3))
    b = np.column_stack([np.ones(len(w.x)), -np.asarray(w.z), np.asarray(w.x)])
    G = b.T @ b
    return w.lateral_stiffness * G, w.lateral_damping * G


def geometric_stiffness(cfg: Config, f_local: np.ndarray, vertical: bool = True) -> np.ndarray:
    """K_geo (3, 3) from the trim forces ``f_local`` (n, 3) of the left wall (local F_x, F_n,
    F_z per SCM, the right wall mirrored) and the weight (module docstring). ``vertical``
    False: the wall repulsions F_n alone (no lift, no weight)."""
    veh = cfg.vehicle
    X = np.asarray(veh.scm_x, float)
    lift = 1.0 if vertical else 0.0
    pts, forces = [], []
    for side, sgn in ((-1.0, 1.0), (1.0, -1.0)):      # left: Y = -b, F_y = +F_n
        for k in range(len(X)):
            pts.append([X[k], side * veh.scm_y, 0.0])
            forces.append([0.0, sgn * f_local[k, 1], lift * f_local[k, 2]])   # drag: propulsion
    pts.append([0.0, 0.0, veh.cg_z])
    forces.append([0.0, 0.0, lift * veh.mass * veh.gravity])
    r, F = np.asarray(pts), np.asarray(forces)
    K = np.zeros((3, 3))
    for j, axis in ((1, 0), (2, 2)):                 # phi about x, psi about z
        eps = np.zeros(3)
        eps[axis] = 1.0
        dtau = (r * (F @ eps)[:, None]).sum(axis=0) - eps * np.sum(r * F)
        K[1, j], K[2, j] = -dtau[0], -dtau[2]
    return K


class LateralOperating:
    """The left wall's lateral response at the trim heights, scaled to ``mmf_kat`` (N/m)."""

    def __init__(self, cfg: Config, v: float, mmf_kat: float, z_scm):
        self.cfg = cfg
        self.side = LateralSide(cfg, v, z_scm)
        self.scale = (1e3 * mmf_kat) ** 2
        self.forces = self.scale * self.side.mean_forces(self.side.i0)   # (n, 3) local
        self._cache = {}

    def sway_stiffness(self) -> dict:
        """Magnetic static sway stiffness -dF_y/dy (N/m, both walls, 2 B_F^T H(0) B [y, y]) of
        this wall's coils unconnected (H_8) and cross-connected (H_8 + 2 H_S), whatever the
        config says."""
        B, F = lateral_map(self.cfg), force_map(self.cfg)
        mot = self.cfg.numerics.motional_emf
        H8 = self.scale * self.side.response(0.0, 0, mot).real
        HS = self.scale * self.side.response(0.0, 1, mot).real
        return {"unconnected": float(2 * (F.T @ H8 @ B)[0, 0]),
                "connected": float(2 * (F.T @ (H8 + 2 * HS) @ B)[0, 0])}

    def H(self, omega: complex) -> np.ndarray:
        """H_8 + 2 H_S (cross-connected) or H_8 of one wall at Omega (3n, 3n), memoised."""
        key = complex(omega)
        if key not in self._cache:
            mot = self.cfg.numerics.motional_emf
            H = self.side.response(omega, 0, mot)
            if self.cfg.ground.cross_connected:
                H = H + 2.0 * self.side.response(omega, 1, mot)
            self._cache[key] = self.scale * H
        return self._cache[key]


class GridResponse:
    """H(Omega) of a :class:`LateralOperating` from a grid of real Omega, for the optimiser's
    many solves at one trim (its lateral keys do not move the trim): H and its first two
    derivatives sampled on ``n`` points of [0, ``omega_max``] (central differences of the
    samples), linear in Re Omega between them, and the Taylor series H(a + i b) ~ H(a) +
    i b H'(a) - b^2 / 2 H''(a) off the real axis (H is analytic there; its nearest poles lie
    near Im Omega = +1 / tau, so the series is good for the weakly damped modes the objective
    weighs and poor only for heavily damped ones). The exact route verifies the result."""

    def __init__(self, op: LateralOperating, omega_max: float, n: int):
        self.forces = op.forces
        self.w = np.linspace(0.0, omega_max, n)
        self.h0 = np.array([op.H(w) for w in self.w])
        self.h1 = np.gradient(self.h0, self.w, axis=0)
        self.h2 = np.gradient(self.h1, self.w, axis=0)

    def H(self, omega: complex) -> np.ndarray:
        a, b = complex(omega).real, complex(omega).imag
        u = np.clip((a - self.w[0]) / (self.w[1] - self.w[0]), 0.0, len(self.w) - 1.000001)
        j, t = int(u), u - int(u)
        h0, h1, h2 = ((1 - t) * x[j] + t * x[j + 1] for x in (self.h0, self.h1, self.h2))
        return h0 + 1j * b * h1 - 0.5 * b * b * h2


def lateral_stiffness(cfg: Config, op: LateralOperating, omega: complex,
                      magnetic_only: bool = False) -> np.ndarray:
    """K(Omega) (3, 3) complex of the module docstring (``magnetic_only``: 2 B^T H B alone)."""
    B = lateral_map(cfg)
    K = 2.0 * force_map(cfg).T @ op.H(omega) @ B
    if magnetic_only:
        return K
    Kw, Cw = wheel_matrices(cfg)
    return K + geometric_stiffness(cfg, op.forces) + Kw + 1j * omega * Cw


def static_lateral(cfg: Config, v: float, mmf_kat: float, z_scm):
    """(K_mag, f_local) at SCM heights ``z_scm`` (paper, m, front to rear): the magnetic static
    stiffness 2 B_F^T H(0) B (3, 3, real; the config's wiring) and the left wall's steady
    forces (n, 3; local F_x, F_n, F_z, N)."""
    op = LateralOperating(cfg, v, mmf_kat, z_scm)
    return lateral_stiffness(cfg, op, 0.0, magnetic_only=True).real, op.forces


def two_wall_curves(cfg: Config, v: float, mmf_kat: float, curves):
    """The mean-force ``curves`` (:class:`~maglev_drake.dynamics.mean_levitation.MeanForceCurves`)
    with the two walls' lateral spring (dof=6) at the mean model's dof=6 trim heights.

    K = 2 B_F^T H(0) B + K_geo(F_n) - 2 b^2 cos(pitch) sum k_i e_phi e_phi^T: the magnetic
    static stiffness of both walls (:func:`static_lateral`, the config's wiring: the Fourier
    mean of the steady state over a coil period, no current lag), the geometric stiffness of the wall repulsions F_n (the lifts and the weight give
    theirs in the plant), less the roll stiffness the vertical curves give already (their
    k_i at lever b = ``vehicle.scm_y``, both sides). Guide wheels are in the plant.
    """
    from maglev_drake.dynamics.mean_levitation import LateralSpring
    from maglev_drake.studies.modes import trim

    z_eq, pitch_eq = trim(cfg, curves, 6)
    z_scm = z_eq - np.asarray(cfg.vehicle.scm_x) * np.sin(pitch_eq)
    K_mag, f_local = static_lateral(cfg, v, mmf_kat, z_scm)
    K = K_mag + geometric_stiffness(cfg, f_local, vertical=False)
    K[1, 1] -= 2 * cfg.vehicle.scm_y**2 * np.cos(pitch_eq) * curves.stiffness(z_scm).sum()
    return curves.with_lateral(LateralSpring(K))


def _rx(a):
    c, s = math.cos(a), math.sin(a)
    return np.array([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]])


def _rz(a):
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


class SuspendedLateral:
    """Lateral block of the suspended vehicle (module docstring): coordinates, points, mass,
    springs and the maps of the SCMs."""

    def __init__(self, cfg: Config):
        from maglev_drake.dynamics.suspension import SuspendedVehicle, body_inertia

        self.cfg = cfg
        self.sv = sv = SuspendedVehicle(cfg)
        sp = cfg.suspension
        self.I_B = body_inertia(cfg, sv)
        self.names, self.iu, self.ir = ["y", "roll", "yaw"], [], []
        for b in range(sv.n_bogie):
            for free, idx, kind in ((sp.k_y > 0, self.iu, "y"), (sp.k_roll > 0, self.ir, "roll")):
                if free:
                    idx.append(len(self.names))
                    self.names.append(f"bogie_{b + 1}_{kind}")
        self.n = len(self.names)
        self.masses = np.array([sv.m_body] + [sv.m_b] * sv.n_bogie)

    def _bogie(self, q, b):
        """(u_b, r_b) of bogie b at q (0 where locked)."""
        u = q[self.iu[b]] if self.iu else 0.0
        r = q[self.ir[b]] if self.ir else 0.0
        return u, r

    def points(self, q) -> np.ndarray:
        """World positions (paper) of the left SCMs, the right SCMs, the body C.G. and the bogie
        centres ((2n + 1 + n_bogie, 3)) at q."""
        sv, b_y = self.sv, self.cfg.vehicle.scm_y
        q = np.asarray(q, float)
        R = _rz(q[2]) @ _rx(q[1])
        o = np.array([0.0, q[0], 0.0])
        scm = np.empty((2, len(sv.X), 3))
        centres = []
        for b, xb in enumerate(sv.xb):
            u, r = self._bogie(q, b)
            c = np.array([xb, u, 0.0])
            centres.append(o + R @ c)
            for k in sv.groups[b]:
                for side, y_s in enumerate((-b_y, b_y)):
                    scm[side, k] = o + R @ (c + _rx(r) @ np.array([sv.X[k] - xb, y_s, 0.0]))
        cg = o + R @ np.array([sv.x_c, 0.0, sv.c_body])
        return np.vstack([scm[0], scm[1], cg, np.array(centres)])

    def jacobian(self, h: float = 1e-6) -> np.ndarray:
        """dr/dq (points, 3, n) at q = 0, central differences (error ~h^2, exact positions)."""
        cols = [(self.points(h * e) - self.points(-h * e)) / (2 * h) for e in np.eye(self.n)]
        return np.stack(cols, axis=-1)

    def mass_matrix(self) -> np.ndarray:
        """M (n, n) of the module docstring."""
        n_scm, J = len(self.sv.X), self.jacobian()
        Jm = J[2 * n_scm:]
        M = np.einsum("i,icj,ick->jk", self.masses, Jm, Jm)
        A = np.zeros((3, self.n))
        A[0, 1], A[2, 2] = 1.0, 1.0
        M += A.T @ self.I_B @ A
        for b in range(self.sv.n_bogie):
            Ab = A.copy()
            if self.ir:
                Ab[0, self.ir[b]] = 1.0
            M += self.sv.j_b * Ab.T @ Ab
        return M

    def scm_map(self) -> np.ndarray:
        """B_L (3n, n): local (x, n, z) displacement of the left SCMs per unit q."""
        J = self.jacobian()[:len(self.sv.X)]
        return np.concatenate([J[:, 0], J[:, 1], J[:, 2]])

    def geometric(self, f_local, h: float = 1e-4) -> np.ndarray:
        """K_geo (n, n): Hessian of V(q) = -sum F_i . r_i(q) at q = 0 (module docstring) of the
        left wall's trim forces ``f_local`` (n_scm, 3; the right wall mirrored) and the weights."""
        f = np.asarray(f_local, float)
        g = self.cfg.vehicle.gravity
        F = np.vstack([np.column_stack([0 * f[:, 0], f[:, 1], f[:, 2]]),
                       np.column_stack([0 * f[:, 0], -f[:, 1], f[:, 2]]),
                       np.column_stack([0 * self.masses, 0 * self.masses, self.masses * g])])

        def V(q):
            return -float(np.sum(F * self.points(q)))

        E, K = h * np.eye(self.n), np.empty((self.n, self.n))
        for i in range(self.n):
            for j in range(self.n):
                K[i, j] = (V(E[i] + E[j]) - V(E[i] - E[j]) - V(E[j] - E[i])
                           + V(-E[i] - E[j])) / (4 * h * h)
        return K

    def spring_matrices(self, cfg: Config | None = None):
        """(K_s + K_w, C_s + C_w) (n, n): suspension on the relative coordinates, guide wheels
        on the body's; of ``cfg`` (default this block's config; the same free joints)."""
        cfg = self.cfg if cfg is None else cfg
        sp = cfg.suspension
        K, C = np.zeros((self.n, self.n)), np.zeros((self.n, self.n))
        for idx, k, c in ((self.iu, 2 * sp.k_y, 2 * sp.c_y), (self.ir, sp.k_roll, sp.c_roll)):
            K[idx, idx], C[idx, idx] = k, c
        Kw, Cw = wheel_matrices(cfg)
        K[:3, :3] += Kw
        C[:3, :3] += Cw
        return K, C

    def shares(self, vec) -> np.ndarray:
        """|y|, b|phi|, l|psi|, sum_b |u_b|, b sum_b |r_b| of a mode shape."""
        b, l_ = self.cfg.vehicle.scm_y, float(np.max(np.abs(self.sv.X)))
        a = np.abs(np.asarray(vec))
        return np.array([a[0], b * a[1], l_ * a[2], a[self.iu].sum(), b * a[self.ir].sum()])


def _shares(vec, cfg):
    scale = np.array([1.0, cfg.vehicle.scm_y, float(np.max(np.abs(cfg.vehicle.scm_x)))])
    return np.abs(vec) * scale


def lateral_modes(cfg: Config, trim: dict, mmf_kat: float, v: float) -> dict:
    """Sway, roll and yaw modes at a :func:`stability.coupled_trim` result.

    Returns ``modes`` (three dicts: ``name``, ``f_hz``, ``sigma_per_s``, ``zeta``, ``omega``,
    ``shape`` {"y" m, "roll" rad, "yaw" rad: [re, im]}, ``reason`` None or why there is no
    oscillatory mode), ``K0`` (the static stiffness, N/m, N, N m), ``magnetic_K0`` (2 B_F^T
    H(0) B alone), ``trim_forces`` (left wall, local F_x, F_n, F_z per SCM, N) and
    ``sway_stiffness`` ({"unconnected", "connected"}: :meth:`LateralOperating.sway_stiffness`)."""
    op = LateralOperating(cfg, v, mmf_kat, trim["z_scm_m"])
    M = lateral_mass(cfg)

    def Kfun(w):
        return lateral_stiffness(cfg, op, w)

    K0 = Kfun(0.0).real
    lam, vec = scipy.linalg.eig(K0, M)
    order = np.argsort(lam.real)
    found = []
    for j in order:
        l0 = lam[j].real
        if l0 <= 0:
            found.append((None, vec[:, j].real, f"no positive static stiffness: Omega^2 = "
                                                f"{l0:.4g} 1/s^2 of M^-1 K(0)"))
            continue
        w, v_ = solve_mode(Kfun, M, math.sqrt(l0))
        found.append((w, v_, None))
    shares = np.array([_shares(vv, cfg) for _, vv, _ in found])
    rows, cols = scipy.optimize.linear_sum_assignment(-shares)
    names = {r: LATERAL[c] for r, c in zip(rows, cols)}
    modes = [_lateral_dict(names[i], w, vv, why, cfg) for i, (w, vv, why) in enumerate(found)]
    return {"modes": modes, "K0": K0.tolist(),
            "magnetic_K0": lateral_stiffness(cfg, op, 0.0, True).real.tolist(),
            "trim_forces": op.forces.tolist(), "sway_stiffness": op.sway_stiffness()}


def _numbers(omega) -> dict:
    """``f_hz``, ``sigma_per_s``, ``zeta``, ``omega`` of a root Omega (motion ~ e^{i Omega t})."""
    omega = complex(omega)
    sigma = -omega.imag
    return {"f_hz": omega.real / (2 * np.pi), "sigma_per_s": sigma + 0.0,
            "zeta": -sigma / abs(omega) + 0.0, "omega": [omega.real, omega.imag]}


def _lateral_dict(name, omega, vec, reason, cfg):
    sh = _shares(vec, cfg)
    big = vec[int(np.argmax(sh))]
    unit = vec * abs(big) / big / np.linalg.norm(sh)
    shape = {k: [float(np.real(unit[i])), float(np.imag(unit[i]))]
             for i, k in enumerate(("y", "roll", "yaw"))}
    if omega is None:
        return {"name": name, "f_hz": None, "sigma_per_s": None, "zeta": None, "omega": None,
                "shape": shape, "reason": reason}
    return {"name": name, **_numbers(omega), "shape": shape, "reason": None}

def suspended_lateral(cfg: Config, op, springs=None):
    """(K(Omega) function, M, SuspendedLateral) of the suspended lateral block at ``op`` (a
    :class:`LateralOperating` or :class:`GridResponse`). ``springs``: the (K_s + K_w, C_s +
    C_w) to use instead of ``cfg``'s (the optimiser's designs share the rest)."""
    sl = SuspendedLateral(cfg)
    B = sl.scm_map()
    BF = B.copy()
    BF[:len(sl.sv.X)] = 0.0
    K0 = sl.geometric(op.forces)
    Ks, Cs = sl.spring_matrices() if springs is None else springs

    def Kfun(w):
        return 2.0 * BF.T @ op.H(w) @ B + K0 + Ks + 1j * w * Cs
    return Kfun, sl.mass_matrix(), sl


def resolved_modes(Kfun, M) -> list:
    """Roots of det(K(Omega) - Omega^2 M) from each eigenvalue of M^-1 K(0)
    (:func:`stability._distinct_modes`), each checked: [(Omega, vector) or None]. None where
    the root is not resolved: K(Omega) not finite (a decay faster than the coils' response
    integral converges: Im Omega beyond ~R / L, an overdamped bogie) or a residual
    s_min / s_max of K(Omega) - Omega^2 M above 1e-8 (a start the secant never left)."""
    from maglev_drake.studies.stability import _distinct_modes

    lam = np.sort(scipy.linalg.eigvals(Kfun(0.0).real, M).real)
    with np.errstate(all="ignore"):
        try:
            found = _distinct_modes(Kfun, M, [math.sqrt(x) for x in lam])
        except (RuntimeError, ValueError, np.linalg.LinAlgError):
            return [None] * len(lam)
        out = []
        for w, vec in found:
            A = Kfun(w) - w * w * M
            sv = np.linalg.svd(A, compute_uv=False) if np.all(np.isfinite(A)) else None
            out.append((w, vec) if sv is not None and sv[-1] <= 1e-8 * sv[0] else None)
    return out

def names_by_shares(shares, n_sway: int, n_roll: int, freqs) -> list:
    """Names of modes from their shares (m, 5: y, b phi, l psi, sum |u_b|, b sum |r_b|), one
    to one: ``sway``, ``roll``, ``yaw``, ``n_sway`` times ``bogie sway k`` and ``n_roll`` times
    ``bogie roll k`` (k in the order of ``freqs``)."""
    cols = list(LATERAL) + ["bogie sway"] * n_sway + ["bogie roll"] * n_roll
    pick = {"sway": 0, "roll": 1, "yaw": 2, "bogie sway": 3, "bogie roll": 4}
    shares = np.asarray(shares)[:, [pick[n] for n in cols]]
    rows, c = scipy.optimize.linear_sum_assignment(-shares)
    names = {r: cols[j] for r, j in zip(rows, c)}
    count = {}
    for i in sorted(names, key=lambda i: freqs[i]):
        if names[i].startswith("bogie"):
            count[names[i]] = count.get(names[i], 0) + 1
            names[i] = f"{names[i]} {count[names[i]]}"
    return [names.get(i, "other") for i in range(len(shares))]

def suspended_lateral_modes(cfg: Config, trim: dict, mmf_kat: float, v: float) -> dict:
    """The suspended vehicle's lateral modes (module docstring) at a coupled trim: as
    :func:`lateral_modes` (``modes``, ``K0``, ``magnetic_K0``, ``trim_forces``,
    ``sway_stiffness``), ``coordinates`` the names of q and each mode's ``shape`` over them."""
    op = LateralOperating(cfg, v, mmf_kat, trim["z_scm_m"])
    Kfun, M, sl = suspended_lateral(cfg, op)
    K0 = Kfun(0.0).real
    lam = np.sort(scipy.linalg.eigvals(K0, M).real)
    if np.any(lam <= 0):
        modes = [{"name": n, "f_hz": None, "sigma_per_s": None, "zeta": None, "omega": None,
                  "shape": None, "reason": f"no positive static stiffness: Omega^2 = {lam[0]:.4g}"
                                          " 1/s^2 of M^-1 K(0)"} for n in LATERAL]
    else:
        roots = resolved_modes(Kfun, M)
        found = [r for r in roots if r is not None]
        modes = [{"name": name, **_numbers(w), "reason": None,
                  "shape": {n: [float(z.real), float(z.imag)]
                            for n, z in zip(sl.names, vv / vv[np.argmax(np.abs(vv))])}}
                 for name, (w, vv) in zip(names_by_shares(
                     [sl.shares(vv) for _, vv in found], len(sl.iu), len(sl.ir),
                     [w.real for w, _ in found]), found)]
        modes += [{"name": "unresolved", "f_hz": None, "sigma_per_s": None, "zeta": None,
                   "omega": None, "shape": None, "reason": "root not resolved by the moving-"
                   "frame route (resolved_modes: an overdamped bogie mode?)"}
                  for r in roots if r is None]
    B = lateral_map(cfg)
    return {"modes": modes, "K0": K0[:3, :3].tolist(),
            "magnetic_K0": (2.0 * force_map(cfg).T @ op.H(0.0) @ B).real.tolist(),
            "trim_forces": op.forces.tolist(), "sway_stiffness": op.sway_stiffness(),
            "coordinates": sl.names}


def _vertical_named(cfg: Config, vert: list) -> list:
    """The vertical block's modes named: heave and pitch one to one by their shares (heave,
    l pitch) among the two lowest (the body's), the others ``bogie vertical k``."""
    lever = float(np.max(np.abs(cfg.vehicle.scm_x)))
    low = sorted(range(len(vert)), key=lambda i: vert[i]["f_hz"])
    shares = np.array([[abs(complex(*vert[i]["shape"]["heave"])),
                        lever * abs(complex(*vert[i]["shape"]["pitch"]))] for i in low[:2]])
    rows, cols = scipy.optimize.linear_sum_assignment(-shares)
    names = {low[r]: VERTICAL[c] for r, c in zip(rows, cols)}
    names.update({i: f"bogie vertical {k}" for k, i in enumerate(low[2:], start=1)})
    return [{"name": names[i], **{k: vert[i][k] for k in ("f_hz", "sigma_per_s", "zeta",
                                                          "omega", "shape")},
             "reason": None} for i in sorted(names, key=lambda i: (i not in low[:2], i))]


def six_dof_modes(cfg: Config, v: float, mmf_kat: float) -> dict:
    """The named modes (heave, pitch, sway, roll, yaw; with the suspension also the bogies')
    at the coupled trim, moving-frame route: the vertical block of :func:`stability.modes_at`
    and the lateral block above (rigid or suspended).
    Returns ``v_mps``, ``mmf_kat``, ``trim``, ``modes`` (each with ``name``, ``f_hz``,
    ``sigma_per_s``, ``zeta``, ``reason``), ``lateral`` (the lateral block's matrices),
    ``cross_connected`` and ``guide_wheels``."""
    _check(cfg, v, mmf_kat)
    trim = coupled_trim(cfg, v, mmf_kat)
    out = {"v_mps": float(v), "mmf_kat": float(mmf_kat), "trim": public_trim(trim),
           "cross_connected": cfg.ground.cross_connected,
           "guide_wheels": cfg.guide_wheels.enabled}
    if not trim["levitates"]:
        return {**out, "modes": [], "lateral": None,
                "reason": trim.get("reason", "no trim")}
    modes = _vertical_named(cfg, modes_at(cfg, trim))
    lat = (suspended_lateral_modes if cfg.suspension.enabled else lateral_modes)(
        cfg, trim, mmf_kat, v)
    modes += lat["modes"]
    return {**out, "modes": modes, "lateral": {k: lat[k] for k in ("K0", "magnetic_K0",
                                                                     "trim_forces",
                                                                     "sway_stiffness")}}

def _num(x):
    return None if x is None or not np.isfinite(x) else float(x)


def six_dof_map(cfg: Config, speeds, mmfs, progress: bool = False) -> dict:
    """:func:`six_dof_modes` over speeds x MMFs: the JSON of ``stability --dof 6``.

    ``modes``: one row per point and named mode (``v_mps``, ``mmf_kat``, ``name``, ``f_hz``,
    ``sigma_per_s``, ``zeta``, ``reason``); ``trim``: per point ``z_mm``, ``pitch_mrad``,
    ``k_sway_n_per_m`` (magnetic static sway stiffness 2 B_F^T H(0) B [y, y], both walls, of
    the config's wiring), ``k_sway_unconnected_n_per_m`` and ``k_sway_connected_n_per_m`` (the
    same for either wiring: the guidance stiffness with and without cross-connection), or the
    reason it does not levitate; ``onset``: per MMF and mode name the lowest grid speed from which
    it grows (``v_mps``, linear interpolation of sigma between grid speeds; None if it never
    does) and the speeds where it has no oscillatory mode (``no_mode_mps``);
    ``worst_sigma_per_s`` the largest sigma of every mode and point, ``no_mode_count`` the rows
    without a mode (no positive static stiffness);
    ``cross_connected``, ``guide_wheels``; ``lateral``: per point the 3x3 static matrices."""
    from tqdm.auto import tqdm

    rows, trims, lateral = [], [], []
    pts = [(float(m), float(v)) for m in mmfs for v in speeds]
    for m, v in tqdm(pts, desc="6-DOF modes", unit="point", disable=not progress):
        r = six_dof_modes(cfg, v, m)
        tr = r["trim"]
        lev = tr["levitates"]
        trims.append({"v_mps": v, "mmf_kat": m,
                      "z_mm": 1e3 * tr["z_m"] if lev else None,
                      "pitch_mrad": 1e3 * tr["pitch_rad"] if lev else None,
                      "k_sway_n_per_m": r["lateral"]["magnetic_K0"][0][0] if lev else None,
                      "k_sway_unconnected_n_per_m":
                          r["lateral"]["sway_stiffness"]["unconnected"] if lev else None,
                      "k_sway_connected_n_per_m":
                          r["lateral"]["sway_stiffness"]["connected"] if lev else None,
                      "reason": None if lev else r.get("reason")})
        lateral.append({"v_mps": v, "mmf_kat": m, **(r["lateral"] or {})})
        for md in r["modes"]:
            rows.append({"v_mps": v, "mmf_kat": m, "name": md["name"],
                         "f_hz": _num(md["f_hz"]), "sigma_per_s": _num(md["sigma_per_s"]),
                         "zeta": _num(md["zeta"]), "reason": md["reason"]})
    sig = [r["sigma_per_s"] for r in rows]
    return {"dof": 6, "modes": rows, "trim": trims, "onset": _onsets(rows, mmfs),
            "worst_sigma_per_s": max((x for x in sig if x is not None), default=None),
            "no_mode_count": sum(x is None for x in sig),
            "cross_connected": cfg.ground.cross_connected,
            "guide_wheels": cfg.guide_wheels.enabled, "lateral": lateral}


def _onsets(rows, mmfs):
    out = []
    for m in mmfs:
        for name in VERTICAL + LATERAL:
            mine = sorted((r["v_mps"], r["sigma_per_s"]) for r in rows
                          if r["mmf_kat"] == float(m) and r["name"] == name)
            onset = None
            prev = None
            for v, s in mine:
                if s is not None and s > 0:
                    if prev is None or prev[1] is None:
                        onset = v
                    else:
                        onset = prev[0] + (v - prev[0]) * (-prev[1]) / (s - prev[1])
                    break
                prev = (v, s)
            out.append({"mmf_kat": float(m), "name": name, "v_mps": onset,
                        "no_mode_mps": [v for v, s in mine if s is None]})
    return out
