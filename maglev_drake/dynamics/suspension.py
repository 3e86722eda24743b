"""Secondary suspension, numpy mechanics: bogie frames carrying the SCMs, hung from the car body.

Paper axes (x forward, z DOWN, pitch nose-up positive), planar: both sides alike, so a planar
bogie stands for the two side bogies of a group (mass, inertia, springs and dampers of
``[suspension]`` doubled). Coordinates (DESIGN.md §10)

    q = (z, theta, z_1, [phi_1], z_2, [phi_2], ...)

body origin height and pitch, then per bogie b its centre's height z_b and, with
``suspension.bogie_pitch``, its own pitch phi_b (else phi_b = theta). Bogie b's centre lies at
body X_b (the mean X of its SCMs) in the SCM plane; its longitudinal link keeps it at
x + X_b cos(theta). SCM k of bogie b:

    z_k = z_b - (X_k - X_b) sin(phi_b),   x_k = x + X_b cos(theta) + (X_k - X_b) cos(phi_b).

Masses: ``vehicle.mass`` and ``vehicle.inertia`` remain the whole vehicle's; the body keeps
m_B = m - sum m_b with its C.G. at body point (x_c, c_B), m_B x_c = -sum m_b X_b, m_B c_B =
m c (c = ``vehicle.cg_z``), and J_B = J_yy + m c^2 - m_B (x_c^2 + c_B^2) - sum (J_b + m_b X_b^2)
(``config.body_pitch_inertia``), so infinitely stiff springs give back the rigid vehicle.
x is free and carries no force: the longitudinal momentum m x' + a(theta) theta' (a = m_B
(c_B cos theta - x_c sin theta) - sin theta sum m_b X_b) is conserved, dx = -(a/m) dtheta, and
the reduced mass matrix is the Schur complement M_qq - a a^T / m.

Springs: offset d_b = z_b - (z - X_b sin theta) of the bogie centre from its attachment point
on the body, potential (1/2) k (d_b - d0_b)^2 + (1/2) k_pitch (phi_b - theta)^2, damper force c
d_b' (linearised: C_s = c g_b g_b^T, g_b = dd_b/dq). The natural offset d0_b = P_b/k (P_b the
spring's share of the body weight, level body: :meth:`SuspendedVehicle.static_loads`) puts the
bogie centres, hence the SCMs, in the body's SCM plane at the design load, as on the rigid
vehicle; the static deflection is P_b / k. Gravity: V = -m_B g z_C - sum m_b g z_b, z_C = z -
x_c sin theta + c_B cos theta.

Generalized forces Q (> 0 pushes q up the axis, i.e. down for heights) from the SCM forces
F_k per side (paper sign, levitation < 0): Q = 2 B_z^T F + Q_gravity + Q_spring, B_z = dz_k/dq;
statics Q = 0. Stiffness -dQ/dq at fixed F: the suspension's linear part K_s plus the geometric
terms of the pitch-dependent lever arms (SCMs, gravity, spring load); with the magnetic
response H the dynamic stiffness is K(Omega) = 2 B_z^T (H_z B_z + H_x B_x) + K_geo + K_s +
i Omega C_s (:mod:`maglev_drake.studies.stability`).
"""

from __future__ import annotations

import math

import numpy as np

from maglev_drake.config import Config, bogie_centres, body_pitch_inertia


class SuspendedVehicle:
    """Mechanics of the suspended planar vehicle of ``cfg`` (module docstring)."""

    def __init__(self, cfg: Config):
        veh, sp = cfg.vehicle, cfg.suspension
        self.cfg = cfg
        self.X = np.asarray(veh.scm_x, float)
        self.groups = [np.array([k - 1 for k in grp]) for grp in sp.groups]
        self.xb = bogie_centres(cfg)
        self.n_bogie = len(self.groups)
        self.pitch_free = bool(sp.bogie_pitch)
        self.m_b, self.j_b = 2 * sp.bogie_mass, 2 * sp.bogie_inertia
        self.k, self.c, self.k_p = 2 * sp.k_z, 2 * sp.c_z, 2 * sp.k_pitch
        self.m = veh.mass
        self.g = veh.gravity
        self.m_body = veh.mass - self.m_b * self.n_bogie
        self.x_c = -self.m_b * self.xb.sum() / self.m_body
        self.c_body = veh.mass * veh.cg_z / self.m_body
        self.j_body = body_pitch_inertia(cfg)
        per = 2 if self.pitch_free else 1
        self.n = 2 + per * self.n_bogie
        self.iz = [2 + per * b for b in range(self.n_bogie)]
        self.iphi = [2 + per * b + 1 if self.pitch_free else 1 for b in range(self.n_bogie)]
        self.bogie_of = np.empty(len(self.X), int)
        for b, grp in enumerate(self.groups):
            self.bogie_of[grp] = b
        self.d0 = self.static_loads() / self.k

    # ------------------------------------------------------------------ kinematics
    def heights(self, q) -> np.ndarray:
        """SCM heights z_k (m, down) at coordinates q."""
        b = self.bogie_of
        zb = np.asarray(q)[self.iz][b]
        phi = np.asarray(q)[self.iphi][b]
        return zb - (self.X - self.xb[b]) * np.sin(phi)

    def _a(self, theta) -> float:
        """x-theta inertia coupling a(theta) (kg m) of the module docstring."""
        return (self.m_body * (self.c_body * math.cos(theta) - self.x_c * math.sin(theta))
                - math.sin(theta) * self.m_b * self.xb.sum())

    def scm_maps(self, q):
        """B_z, B_x (n_scm, n): SCM heave and surge per unit q (x eliminated)."""
        q = np.asarray(q, float)
        theta = q[1]
        Bz, Bx = np.zeros((len(self.X), self.n)), np.zeros((len(self.X), self.n))
        dx = -self._a(theta) / self.m                   # body x per unit theta
        for k, b in enumerate(self.bogie_of):
            arm, phi = self.X[k] - self.xb[b], q[self.iphi[b]]
            Bz[k, self.iz[b]] = 1.0
            Bz[k, self.iphi[b]] += -arm * math.cos(phi)
            Bx[k, 1] += dx - self.xb[b] * math.sin(theta)
            Bx[k, self.iphi[b]] += -arm * math.sin(phi)
        return Bz, Bx

    def _spring_rows(self, q):
        """g_b = d d_b / dq (n_bogie, n) and the spring extensions d_b - d0_b (m)."""
        q = np.asarray(q, float)
        G = np.zeros((self.n_bogie, self.n))
        G[:, 0] = -1.0
        G[:, 1] = self.xb * math.cos(q[1])
        for b in range(self.n_bogie):
            G[b, self.iz[b]] = 1.0
        d = q[self.iz] - q[0] + self.xb * math.sin(q[1]) - self.d0
        return G, d

    # ------------------------------------------------------------------ matrices
    def mass_matrix(self, q) -> np.ndarray:
        """Reduced mass matrix (n, n) at q, x eliminated (module docstring)."""
        theta = float(q[1])
        s, c = math.sin(theta), math.cos(theta)
        M = np.zeros((self.n, self.n))
        M[0, 0] = self.m_body
        M[0, 1] = M[1, 0] = self.m_body * (-self.x_c * c - self.c_body * s)
        M[1, 1] = (self.j_body + self.m_body * (self.x_c ** 2 + self.c_body ** 2)
                   + self.m_b * s * s * (self.xb ** 2).sum())
        for b in range(self.n_bogie):
            M[self.iz[b], self.iz[b]] += self.m_b
            M[self.iphi[b], self.iphi[b]] += self.j_b
        a = np.zeros(self.n)
        a[1] = self._a(theta)
        return M - np.outer(a, a) / self.m

    def spring_matrices(self, q):
        """K_s (linear spring part) and C_s (dampers), (n, n) each, at q."""
        G, _ = self._spring_rows(q)
        K = self.k * G.T @ G
        C = self.c * G.T @ G
        if self.pitch_free and self.k_p > 0:
            for b in range(self.n_bogie):
                e = np.zeros(self.n)
                e[self.iphi[b]], e[1] = 1.0, -1.0
                K += self.k_p * np.outer(e, e)
        return K, C

    def geometric(self, q, fz) -> np.ndarray:
        """Stiffness of the pitch-dependent lever arms at fixed loads (n, n): SCM forces ``fz``
        (per side, paper sign), gravity, spring loads."""
        q = np.asarray(q, float)
        theta = q[1]
        K = np.zeros((self.n, self.n))
        for k, b in enumerate(self.bogie_of):
            i = self.iphi[b]
            K[i, i] += -2 * fz[k] * (self.X[k] - self.xb[b]) * math.sin(q[i])
        K[1, 1] += self.m_body * self.g * (self.c_body * math.cos(theta)
                                           - self.x_c * math.sin(theta))
        _, d = self._spring_rows(q)
        K[1, 1] += -(self.k * d * self.xb).sum() * math.sin(theta)
        return K

    def stiffness(self, q, fz, Hz, Hx, omega) -> np.ndarray:
        """K(Omega) = 2 B_z^T (H_z B_z + H_x B_x) + K_geo + K_s + i Omega C_s (both sides)."""
        Bz, Bx = self.scm_maps(q)
        Ks, Cs = self.spring_matrices(q)
        return (2 * Bz.T @ (Hz @ Bz + Hx @ Bx) + self.geometric(q, fz) + Ks
                + 1j * omega * Cs)

    def residual(self, q, fz) -> np.ndarray:
        """Generalized forces Q(q) (N, N m) for SCM forces ``fz`` per side; statics Q = 0."""
        q = np.asarray(q, float)
        theta = q[1]
        Bz, _ = self.scm_maps(q)
        Q = 2 * Bz.T @ np.asarray(fz, float)
        Q[0] += self.m_body * self.g
        Q[1] += self.m_body * self.g * (-self.x_c * math.cos(theta) - self.c_body * math.sin(theta))
        for b in range(self.n_bogie):
            Q[self.iz[b]] += self.m_b * self.g
        G, d = self._spring_rows(q)
        Q -= self.k * G.T @ d
        if self.pitch_free and self.k_p > 0:
            for b in range(self.n_bogie):
                rel = q[self.iphi[b]] - theta
                Q[self.iphi[b]] -= self.k_p * rel
                Q[1] += self.k_p * rel
        return Q

    def from_rigid(self, z, pitch) -> np.ndarray:
        """Coordinates with every SCM where the rigid body at (z, pitch) puts it, the bogies at
        their attachment points (a start for the trim)."""
        q = np.zeros(self.n)
        q[0], q[1] = z, pitch
        for b in range(self.n_bogie):
            q[self.iz[b]] = z - self.xb[b] * math.sin(pitch)
            if self.pitch_free:
                q[self.iphi[b]] = pitch
        return q

    def static_loads(self) -> np.ndarray:
        """Spring load per planar bogie (N, > 0 compresses: the body's weight it carries),
        level body: the body's force and moment balance about its C.G."""
        xb, w = self.xb, self.m_body * self.g
        if self.n_bogie == 1:
            return np.array([w])
        # least-norm loads with sum P = w and sum P (X_b - x_c) = 0 (statically determinate for 2)
        A = np.vstack([np.ones_like(xb), xb - self.x_c])
        return A.T @ np.linalg.solve(A @ A.T, np.array([w, 0.0]))

    def deflections(self, q) -> np.ndarray:
        """Static spring deflections (m, > 0 compressed) at a trim q of both sides together."""
        return -self._spring_rows(q)[1]


def _parallel(d) -> np.ndarray:
    """P(d) = |d|^2 1 - d d^T (3, 3)."""
    d = np.asarray(d, float)
    return float(d @ d) * np.eye(3) - np.outer(d, d)


def body_inertia(cfg: Config, sv: "SuspendedVehicle") -> np.ndarray:
    """Central inertia tensor I_B (3, 3, paper axes, kg m^2) of the 6-DOF suspended vehicle's car
    body (:mod:`maglev_drake.dynamics.suspended_plant_6dof`'s docstring)."""
    veh = cfg.vehicle
    r_g = np.array([0.0, 0.0, veh.cg_z])
    out = np.diag(np.asarray(veh.inertia, float)) - sv.m_body * _parallel(
        np.array([sv.x_c, 0.0, sv.c_body]) - r_g)
    for xb in sv.xb:
        out -= sv.j_b * np.eye(3) + sv.m_b * _parallel(np.array([xb, 0.0, 0.0]) - r_g)
    return out


def lateral_joints(cfg: Config) -> tuple:
    """The bogies' lateral joints of the 6-DOF suspended plant
    (:mod:`maglev_drake.dynamics.suspended_plant_6dof`), ``(name, damping, stiffness)`` for
    :func:`~maglev_drake.dynamics.suspended_plant.add_bogies` (Drake units, both sides)."""
    sp = cfg.suspension
    out = []
    if sp.k_y > 0:
        out.append(("y", 2.0 * sp.c_y, 2.0 * sp.k_y))
    if sp.k_roll > 0:
        out.append(("roll", sp.c_roll, sp.k_roll))
    return tuple(out)
