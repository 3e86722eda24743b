"""Two sides, eight SCMs: the left and right ground coils as separate (or cross-connected) circuits.

Geometry (paper axes: x forward, y to the RIGHT, z DOWN). The body pose is (x, y, z) of the body
origin and the roll-pitch-yaw angles (phi, theta, psi), R = Rz(psi) Ry(theta) Rx(phi) (the
composition ``dynamics/vehicle.py`` uses; theta > 0 nose up). SCM k of side s sits at body point
r = (X_k, Y_s, 0), Y_L = -scm_y (left), Y_R = +scm_y, so at p + R r, moving at v + w x (R r) with
w the angular velocity in world axes. Each SCM is taken as translated with its centre (its plane
stays parallel to its coil wall: the tilt of a winding by roll or yaw, O(1e-3) rad, is neglected).
The coil walls are the planes y = -(scm_y + g) (left) and y = +(scm_y + g) (right), g =
``ground.lateral_gap``; an SCM's gap to its own wall is n = g + y_k (left), n = g - y_k (right)
(sway y and yaw change the gaps, roll the heights). The far wall (> 2 m away) is neglected.

Loops. Coil j of each side (at x_j) is a figure-eight: an upper loop U (centre z = -zc) and a lower
loop D (+zc), each oriented so that a loop facing an SCM has M > 0 (``inductance.rect_mutual``);
Lambda_U,D(dx, n, dz) = N M_rect of the loop with SCM k (dx = x_k - x_j, dz = z_k - delta_j,
delta_j the coil's vertical offset). Two mesh couplings per SCM and coil, with their exact
gradients in (dx, n, dz) from the closed form (:func:`loop_coupling`, regrouped as
``coil_window.window_coupling`` with the gap per SCM):

    Psi_8 = Lambda_U - Lambda_D   (figure-eight, null flux at dz = 0),
    Psi_S = Lambda_U + Lambda_D   (the loops' total flux).

Circuit at one coil position j (branches U_L, D_L, U_R, D_R):

* ``ground.cross_connected = false`` (the paper's vehicle): each side's figure-eight is one closed
  ring, mesh currents a_L, a_R; loop currents (U_L, D_L, U_R, D_R) = (a_L, -a_L, a_R, -a_R).
* ``true`` (null-flux guidance): the two crossing nodes of the left figure-eight are joined by
  cables to those of the right one (wired so that the left and right totals oppose), so the four
  loops are four branches between two nodes: three meshes a_L, a_R and the guidance current g,
  loop currents (a_L + g, -a_L + g, a_R - g, -a_R - g) (Kirchhoff's current law: their sum is 0).

Kirchhoff's voltage law around each mesh m (mesh matrix C, loop inductance matrix L_l with the
self inductance L_1 of a loop and the mutual M_ud of the two loops of one side, loop resistance
R_1; the cables' impedance is neglected) gives L_m di_m/dt + R_m i_m = e_m with the diagonal

    L_a = 2 L_1 - 2 M_ud = L_8,  R_a = 2 R_1 = R_8;   L_g = 4 (L_1 + M_ud),  R_g = 4 R_1

(the cross terms of C^T L_l C, C^T R_l C vanish for equal loops) and the EMFs

    e_aL = -d/dt sum_{k left} I_k Psi_8,      e_aR = -d/dt sum_{k right} I_k Psi_8,
    e_g  = -d/dt (sum_{k left} I_k Psi_S - sum_{k right} I_k Psi_S),
    -d/dt (I_k Psi) = -I_k (Psi_x x_dot_k + Psi_n n_dot_k + Psi_z z_dot_k) - Psi dI_k/dt,

n_dot_k = +y_dot_k (left), -y_dot_k (right); ``motional=False`` drops the n_dot and z_dot terms
(the paper's v G I). L_8 and R_8 = L_8 / tau are ``circuit.coil_parameters``' (a given
``ground.inductance`` scales L_1 and M_ud by L_8 / L_8,Grover); R_1 = R_8 / 2. Centred (both sides
at equal gaps and heights) Psi_S is the same on both sides, e_g = 0 and no guidance current flows;
a lateral offset drives g, and the force it makes pulls the vehicle back to the centre.

Forces by virtual work at constant currents, per SCM (paper axes):

    F_{x,n,z;k} = I_k sum_j (a_sj dPsi_8/d(x, n, z) + sgn_s g_j dPsi_S/d(x, n, z)),

sgn_L = +1, sgn_R = -1; paper F_y = +F_n (left), -F_n (right): F_n > 0 pushes an SCM away from
its wall. Power balance: sum_k F_k . v_k + sum_m R_m i_m^2 + d/dt (1/2 sum_m L_m i_m^2) =
P_scm = -sum i_m Psi_m dI/dt.

The coupling window is that of one side's model (``coil_window``: ``n_slots`` coils per SCM from
:func:`coil_window.first_slot`, tapered by ``CouplingTable.taper``); with both sides symmetric
(y = roll = yaw = 0) the figure-eight meshes carry exactly the one-side model's currents and
forces (``tests/test_two_side.py``: equal to the one-side reference to 1e-12). Float numpy: the
reference of this model (~1 ms per evaluation); the Drake system evaluates through the compiled
kernel :mod:`maglev_drake.em.two_side_kernel` (the same equations, tested equal to 1e-12).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from maglev_drake.config import Config
from maglev_drake.em.coil_window import _asinh_terms, first_slot
from maglev_drake.em.inductance import (MU0, figure8_self_inductance, rect_mutual,
                                        rect_self_inductance)

KA = 1e3                               # state unit of the mesh currents, A
_K = MU0 / (4 * np.pi)

SIDES = ("left", "right")
SIDE_SIGN = np.array([1.0, -1.0])      # sgn_s: guidance mesh orientation; also F_y = sgn_s F_n


@dataclass(frozen=True)
class MeshConstants:
    """Inductance (H) and resistance (ohm) of the figure-eight mesh and the guidance mesh."""

    L8: float
    R8: float
    Lg: float
    Rg: float
    cross_connected: bool

    @property
    def n_mesh(self) -> int:
        return 3 if self.cross_connected else 2


def mesh_constants(cfg: Config, L8: float, R8: float) -> MeshConstants:
    """L_g, R_g of the module docstring from the loop geometry, consistent with ``L8``, ``R8``."""
    g = cfg.ground
    n2 = g.turns ** 2
    L1 = n2 * rect_self_inductance(g.loop_length, g.loop_height, g.wire_radius)
    Mud = n2 * float(rect_mutual(0.0, 0.0, 2 * g.loop_zc, g.loop_length, g.loop_height,
                                 g.loop_length, g.loop_height, grad=False))
    scale = L8 / (n2 * figure8_self_inductance(g.loop_length, g.loop_height, g.loop_zc,
                                               g.wire_radius))
    return MeshConstants(L8=float(L8), R8=float(R8), Lg=float(4 * (L1 + Mud) * scale),
                         Rg=float(2 * R8),
                         cross_connected=g.cross_connected)


def loop_coupling(terms, turns: int, dx, gap, z):
    """Psi_8 and Psi_S of the module docstring and their gradients, exact closed form.

    Parameters
    ----------
    terms : ``coil_window.coupling_terms(par)`` (the gap in it is not used)
    turns : coil turns
    dx : (n, m) x_scm - x_coil (m)
    gap : (n,) SCM-to-wall gap of each SCM (m, > 0)
    z : (n,) or (n, m) SCM height relative to each coil (paper, down, m)

    Returns
    -------
    (n, m, 2, 4): mesh coupling [Psi_8, Psi_S] x [Psi, dPsi/dx, dPsi/dn, dPsi/dz] (H, H/m per
    SCM ampere); n is the gap (the SCM moving away from its wall).
    """
    t = terms
    dx = np.asarray(dx, float)
    gap = np.asarray(gap, float)
    z = np.broadcast_to(np.asarray(z, float).reshape(len(gap), -1), dx.shape)
    k = -(_K * turns)
    loop = np.where(np.arange(32) < 16, 1.0, -1.0)           # upper loop +, lower loop -
    wx = k * np.stack([t.wx, t.wx * loop], axis=-1)          # (32, 2): Psi_8, Psi_S
    wz = k * np.stack([t.wz, t.wz * loop], axis=-1)
    g2 = (gap * gap)[:, None, None]
    dx3 = dx[..., None]
    # horizontal edges: distance d^2 = gap^2 + ez^2, abscissa u
    ez = z[..., None] + t.oz                                  # (n, m, 32)
    d2 = g2 + ez * ez
    u = t.cx - dx3
    r = np.sqrt(u * u + d2)
    ash = _asinh_terms(u, r, np.sqrt(d2))
    # vertical edges: distance d^2 = gap^2 + ex^2, abscissa uz
    uz = t.cz - z[..., None]
    ex = dx3 + t.ox
    d2v = g2 + ex * ex
    rv = np.sqrt(uz * uz + d2v)
    ashv = _asinh_terms(uz, rv, np.sqrt(d2v))
    gap3 = gap[:, None, None]
    out = np.empty(dx.shape + (2, 4))
    out[..., 0] = -((u * ash - r) @ wx + (uz * ashv - rv) @ wz)
    out[..., 1] = ash @ wx + (rv * ex / d2v) @ wz
    out[..., 2] = gap3 * ((r / d2) @ wx + (rv / d2v) @ wz)
    out[..., 3] = (r * ez / d2) @ wx + ashv @ wz
    return out


def loop_coupling_reference(par, dx, gap, z):
    """:func:`loop_coupling` from ``inductance.rect_mutual`` (the unregrouped closed form)."""
    dx, gap, z = np.broadcast_arrays(*(np.asarray(a, float) for a in (dx, gap, z)))
    up = np.stack(rect_mutual(dx, gap, z + par.loop_zc, par.loop_w, par.loop_h, par.scm_w,
                              par.scm_h), axis=-1)
    lo = np.stack(rect_mutual(dx, gap, z - par.loop_zc, par.loop_w, par.loop_h, par.scm_w,
                              par.scm_h), axis=-1)
    return par.turns * np.stack([up - lo, up + lo], axis=-2)


def rotation(roll, pitch, yaw) -> np.ndarray:
    """R = Rz(yaw) Ry(pitch) Rx(roll), paper axes (3, 3)."""
    cr, sr, cp, sp, cy, sy = (math.cos(roll), math.sin(roll), math.cos(pitch), math.sin(pitch),
                              math.cos(yaw), math.sin(yaw))
    return np.array([[cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
                     [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
                     [-sp, cp * sr, cp * cr]])


def body_points(scm_x, scm_y) -> np.ndarray:
    """Body points (2, n, 3) of the SCM centres, left (Y = -scm_y) then right."""
    X = np.asarray(scm_x, float)
    pts = np.zeros((2, len(X), 3))
    pts[..., 0] = X
    pts[0, :, 1], pts[1, :, 1] = -scm_y, scm_y
    return pts


def scm_kinematics(points, pose, twist):
    """World positions and velocities (2, n, 3) of body ``points`` (2, n, 3).

    ``pose`` = (x, y, z, roll, pitch, yaw), ``twist`` = (x_dot, y_dot, z_dot, w_x, w_y, w_z)
    with w the angular velocity in world axes (paper axes throughout)."""
    rr = points @ rotation(*pose[3:]).T
    pos = np.asarray(pose[:3], float) + rr
    vel = np.asarray(twist[:3], float) + np.cross(np.asarray(twist[3:], float), rr)
    return pos, vel, rr


class TwoSideEvaluation(NamedTuple):
    """One evaluation of the two-side model."""

    forces: np.ndarray   # (2, n, 3) per SCM F_x, F_y, F_z (N, paper axes), left then right
    gaps: np.ndarray     # (2, n) SCM-to-wall gaps (m)
    heights: np.ndarray  # (2, n) SCM heights (m, paper, down)
    rate: np.ndarray     # (n_mesh * n_coils,) di/dt of every mesh current (kA/s)
    scm_power: float     # P_scm = -sum i Psi dI/dt (W, both sides)
    arms: np.ndarray     # (2, n, 3) R r_k, the SCM centres relative to the body origin (m)


@dataclass(frozen=True)
class TwoSideModel:
    """Constants of both sides' circuits (built by ``two_side_coil_current_system``)."""

    par: object              # circuit.CoilParameters
    line: object             # coil_window.CoilLine, the same x on both walls
    points: np.ndarray       # (2, n, 3) body points of the SCMs
    scm_inputs: np.ndarray   # (2n,) default SCM currents [kAt with polarity, kAt/s]
    motional: bool
    cut: float
    n_slots: int
    offsets: np.ndarray | None   # (2, n_coils) vertical coil offsets (m, down) or None
    lateral: np.ndarray | None   # (2, n_coils) lateral coil offsets (m, towards the SCMs) or None
    mesh: MeshConstants
    taper: object            # callable dx -> window weight (CouplingTable.taper)
    terms: object            # coil_window.coupling_terms(par)
    taper_width: float       # the taper's width (m), CouplingTable.taper_width

    @property
    def n_scm(self) -> int:
        return self.points.shape[1]

    @property
    def n_state(self) -> int:
        return self.mesh.n_mesh * self.line.n_coils


def _window(model: TwoSideModel, pos):
    """Coil indices J (2n, m), their validity and dx = x_k - x_j (2n, m) of every SCM."""
    line, p = model.line, model.par.pitch
    j0, delta = zip(*(first_slot(line, float(xk), model.cut) for xk in pos[..., 0].ravel()))
    slots = np.arange(model.n_slots)
    J = np.add.outer(np.array(j0), slots)
    dx = np.subtract.outer(np.array(delta), p * slots)
    on = (J >= 0) & (J < line.n_coils)
    return np.clip(J, 0, line.n_coils - 1), on, dx


def evaluate(model: TwoSideModel, i_ka, pose, twist, scm_inputs=None) -> TwoSideEvaluation:
    """Forces on all SCMs and the rate of every mesh current for a body pose and twist.

    ``i_ka``: mesh currents (kA), [a_L (n_coils), a_R (n_coils)(, g (n_coils))]; ``pose``,
    ``twist``: :func:`scm_kinematics`; ``scm_inputs`` (2n: kAt, kAt/s, the same on both sides;
    default ``model.scm_inputs``)."""
    pos, vel, arms = scm_kinematics(model.points, pose, twist)
    return evaluate_points(model, i_ka, pos, vel, scm_inputs)._replace(arms=arms)


def evaluate_points(model: TwoSideModel, i_ka, pos, vel, scm_inputs=None) -> TwoSideEvaluation:
    """:func:`evaluate` for SCMs at world positions ``pos`` moving at ``vel`` ((2, n, 3), paper
    axes, left then right: the SCMs of a suspended vehicle's bogies); ``arms`` are ``pos``
    (about the world origin)."""
    u = model.scm_inputs if scm_inputs is None else np.asarray(scm_inputs, float)
    n, nc, mesh = model.n_scm, model.line.n_coils, model.mesh
    pos, vel = np.asarray(pos, float), np.asarray(vel, float)
    sgn = SIDE_SIGN[:, None]
    wall = model.par.gap + model.points[1, 0, 1]                     # |y| of the walls
    gaps = wall + sgn * pos[..., 1]                                  # (2, n)
    J, on, dx = _window(model, pos)                                  # (2n, m)
    side = np.repeat([0, 1], n)[:, None]
    zrel = pos[..., 2].reshape(-1, 1) - (0.0 if model.offsets is None
                                         else model.offsets[side, J])
    grel = gaps.reshape(-1, 1) - (0.0 if model.lateral is None else model.lateral[side, J])
    c = _coupling(model, dx, grel, zrel) * (model.taper(dx) * on)[..., None, None]
    cur = np.tile(u[:n], 2) * KA                                     # I_k (A)
    dcur = np.tile(u[n:], 2) * KA                                    # dI_k/dt (A/s)
    s8 = np.repeat(SIDE_SIGN, n)                                     # sgn_s per SCM
    i8 = i_ka[side * nc + J]                                         # (2n, m) kA
    meshes = [(c[..., 0, :], i8, side * nc + J, mesh.L8, 1.0)]
    if mesh.cross_connected:
        meshes.append((c[..., 1, :], i_ka[2 * nc + J], 2 * nc + J, mesh.Lg, s8[:, None]))
    v = vel.reshape(-1, 3)
    mot = 1.0 if model.motional else 0.0
    rates = np.array([v[:, 0], mot * s8 * v[:, 1], mot * v[:, 2]]).T   # x_dot, n_dot, z_dot
    f = np.zeros((2 * n, 3))
    rate = np.zeros(model.n_state)
    p_scm = 0.0
    for cm, im, idx, L, sg in meshes:
        f += np.sum((sg * im)[..., None] * cm[..., 1:], axis=1)
        e = -(np.einsum("kmc,kc->km", cm[..., 1:], rates) * cur[:, None]
              + cm[..., 0] * dcur[:, None]) * sg
        rate += np.bincount(idx.ravel(), (e / (KA * L)).ravel(), minlength=model.n_state)
        p_scm -= KA * float(np.sum(sg * im * cm[..., 0] * dcur[:, None]))
    f *= (cur * KA)[:, None]                                         # F = I_k sum i[A] dPsi
    forces = np.stack([f[:, 0], s8 * f[:, 1], f[:, 2]], axis=-1).reshape(2, n, 3)
    decay = np.concatenate([np.full(2 * nc, mesh.R8 / mesh.L8),
                            np.full(nc if mesh.cross_connected else 0, mesh.Rg / mesh.Lg)])
    rate -= decay * i_ka
    return TwoSideEvaluation(forces, gaps, pos[..., 2], rate, p_scm, pos)


def _coupling(model: TwoSideModel, dx, gap, z):
    """:func:`loop_coupling` with a gap per slot (lateral coil offsets) or per SCM."""
    if gap.shape[1] == 1:
        return loop_coupling(model.terms, model.par.turns, dx, gap[:, 0], z)
    flat = loop_coupling(model.terms, model.par.turns, dx.reshape(-1, 1), gap.reshape(-1),
                         np.broadcast_to(z, dx.shape).reshape(-1))
    return flat.reshape(dx.shape + (2, 4))


def joule_power(model: TwoSideModel, i_ka) -> float:
    """sum_m R_m i_m^2 over every mesh (W)."""
    nc, mesh = model.line.n_coils, model.mesh
    i = KA * np.asarray(i_ka)
    out = mesh.R8 * float(i[:2 * nc] @ i[:2 * nc])
    return out + (mesh.Rg * float(i[2 * nc:] @ i[2 * nc:]) if mesh.cross_connected else 0.0)


def magnetic_energy(model: TwoSideModel, i_ka) -> float:
    """1/2 sum_m L_m i_m^2 (J)."""
    nc, mesh = model.line.n_coils, model.mesh
    i = KA * np.asarray(i_ka)
    out = 0.5 * mesh.L8 * float(i[:2 * nc] @ i[:2 * nc])
    return out + (0.5 * mesh.Lg * float(i[2 * nc:] @ i[2 * nc:]) if mesh.cross_connected
                  else 0.0)


class TwoSideKernelData(NamedTuple):
    """Constant inputs of :func:`maglev_drake.em.two_side_kernel.evaluate_fast` (its leading
    arguments, passed by field name)."""

    terms: np.ndarray    # (7, 32) edge-pair terms, two_side_kernel.coupling_terms_array
    geo: np.ndarray      # line, circuit and window constants, two_side_kernel.pack
    points: np.ndarray   # (2, n, 3) body points of the SCMs, contiguous
    offsets: np.ndarray  # (2, n_coils) vertical coil offsets (m, down), or (0, 0) for none
    lateral: np.ndarray  # (2, n_coils) lateral coil offsets (m), or (0, 0) for none


def evaluate_compiled(model: TwoSideModel, kd: TwoSideKernelData, i_ka, pose, twist,
                      scm_inputs=None) -> TwoSideEvaluation:
    """:func:`evaluate` through :func:`maglev_drake.em.two_side_kernel.evaluate_fast`
    (``kd`` = :func:`kernel_args`)."""
    from maglev_drake.em.two_side_kernel import evaluate_fast

    u = model.scm_inputs if scm_inputs is None else np.asarray(scm_inputs, float)
    n = model.n_scm
    rate = np.empty(model.n_state)
    forces, arms = np.empty((2 * n, 3)), np.empty((2 * n, 3))
    pose, twist = np.asarray(pose, float), np.asarray(twist, float)
    p = evaluate_fast(kd.terms, kd.geo, kd.points, kd.offsets, kd.lateral,
                      np.asarray(i_ka, float), pose, twist, u, rate, forces, arms)
    return _evaluation(model, forces, arms.reshape(2, n, 3) + pose[:3], rate, p,
                       arms.reshape(2, n, 3))


def evaluate_points_compiled(model: TwoSideModel, kd: TwoSideKernelData, i_ka, pos, vel,
                             scm_inputs=None) -> TwoSideEvaluation:
    """:func:`evaluate_points` through
    :func:`maglev_drake.em.two_side_kernel.evaluate_points_fast`."""
    from maglev_drake.em.two_side_kernel import evaluate_points_fast

    u = model.scm_inputs if scm_inputs is None else np.asarray(scm_inputs, float)
    n = model.n_scm
    rate, forces = np.empty(model.n_state), np.empty((2 * n, 3))
    pos = np.ascontiguousarray(pos, float).reshape(2, n, 3)
    p = evaluate_points_fast(kd.terms, kd.geo, kd.offsets, kd.lateral, np.asarray(i_ka, float),
                             pos.reshape(2 * n, 3),
                             np.ascontiguousarray(vel, float).reshape(2 * n, 3), u, rate, forces)
    return _evaluation(model, forces, pos, rate, p, pos)


def _evaluation(model, forces, pos, rate, p_scm, arms) -> TwoSideEvaluation:
    """The :class:`TwoSideEvaluation` of a compiled evaluation (gaps and heights from ``pos``)."""
    wall = model.par.gap + model.points[1, 0, 1]
    return TwoSideEvaluation(forces.reshape(pos.shape), wall + SIDE_SIGN[:, None] * pos[..., 1],
                             pos[..., 2], rate, p_scm, arms)


def kernel_args(model: TwoSideModel) -> TwoSideKernelData:
    """The :class:`TwoSideKernelData` of ``model``."""
    from maglev_drake.em.two_side_kernel import coupling_terms_array, pack

    empty = np.zeros((0, 0))
    return TwoSideKernelData(
        coupling_terms_array(model.par), pack(model), np.ascontiguousarray(model.points),
        empty if model.offsets is None else np.ascontiguousarray(model.offsets),
        empty if model.lateral is None else np.ascontiguousarray(model.lateral))
