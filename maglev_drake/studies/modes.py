"""Static equilibrium and heave-pitch modes of the mean-force model.

Trim: heave and pitch balance of the SCM springs against the weight, in paper terms

    2 sum_i F_i(z_i) + m g = 0,
    -2 sum_i X_i cos(gamma) F_i(z_i) - m g Z_cg sin(gamma) = 0,      z_i = z - X_i sin(gamma),

evaluated through the same pure functions the Drake systems call (generalized SCM and gravity
forces of :mod:`maglev_drake.dynamics.vehicle`), solved with scipy.

Modes: Drake ``Linearize`` of the mean-force diagram at the trim with every velocity zero (the
model does not depend on x, so this is an equilibrium). Eigenvalues of A: the rigid-body x mode
(lambda = 0) is discarded; each remaining pair ``lambda = -zeta w_n +- i w_d`` is one mode with
frequency ``w_d / 2 pi`` (the damped frequency, what a beat shows) and damping ratio
``zeta = -Re(lambda) / |lambda|``. Mode shapes are the eigenvector's heave (paper z of the body
origin, m) and pitch (rad) parts, phase-rotated to real, scaled so
``heave**2 + (l pitch)**2 = 1`` with ``l = max |X_i|`` (so heave and l*pitch are the shares of
the end SCM's motion), with the larger share positive. For dof=6 the lateral modes (y, roll,
yaw; decoupled by the left-right symmetry) are listed apart, named sway, roll, yaw by their
largest share (y, b roll, l yaw; b = ``vehicle.scm_y``), one to one; with the curves of
:func:`maglev_drake.studies.lateral_stability.two_wall_curves` they carry both walls' static
lateral stiffness.

Suspended vehicle (:func:`suspended_modes`, ``[suspension]``, 3-DOF body): the Drake plant of
:mod:`maglev_drake.dynamics.suspended_plant` (body, bogie sliders along the body's z, springs,
dampers, gravity) with the springs F_k(z_k) at the SCMs on the bogies. Trim: the moving-frame
statics Q(q) = 0 of :class:`maglev_drake.dynamics.suspension.SuspendedVehicle` as the start,
then zero accelerations of the Drake diagram (x free). Linearisation: A = d(x_dot)/dx of the
diagram's time derivatives by central differences (the suspended kinematics are float-only;
steps 1e-7 m or rad and 1e-6 per s, truncation ~1e-10 relative). Modes are the oscillatory
eigenvalues, named heave, pitch, bogie_b (and bogie_b_pitch) by the largest share (body z,
l pitch, slider s_b, l bogie pitch), one to one; the dampers make them decay.

Hand check (:func:`hand_modes`): with q = (x, z, gamma) and c = Z_cg,
M = [[m, 0, m c cos g], [0, m, -m c sin g], [m c cos g, -m c sin g, J_yy + m c^2]] and
K = -dQ/dq at the trim, k_i = -dF_i/dz:

    K_zz = 2 sum k_i,   K_zg = K_gz = -2 cos g sum k_i X_i,
    K_gg = 2 cos^2 g sum k_i X_i^2 - 2 sin g sum X_i F_i + m g c cos g,

x row and column zero (x free); the generalized eigenproblem K phi = w^2 M phi has one zero root
(x) and the two heave-pitch roots.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.linalg
import scipy.optimize
from pydrake.systems.framework import InputPortSelection, OutputPortSelection
from pydrake.systems.primitives import Linearize

from maglev_drake.dynamics.builders import build_mean_force_diagram
from maglev_drake.config import Config
from maglev_drake.dynamics.mean_levitation import MeanForceCurves, OutsideGrid, mean_force_model
from maglev_drake.dynamics.frames import pitch_paper, z_paper
from maglev_drake.dynamics.vehicle import gravity_generalized_force, paper_kinematics, paper_state, set_initial_state

# Velocity index of the heave and pitch generalized forces, and position indices of the
# vertical-plane (x, z, pitch) and lateral (y, roll, yaw) coordinates, per model.
_V_HEAVE_PITCH = {3: (1, 2), 6: (5, 1)}
_Q_VERTICAL = {3: (0, 1, 2), 6: (3, 5, 1)}
_Q_LATERAL = {3: (), 6: (4, 0, 2)}
# |lambda| below this (rad/s) is the rigid-body x mode.
_RIGID_TOL = 1e-6
LATERAL_NAMES = ("sway", "roll", "yaw")      # as studies.lateral_stability.LATERAL


class NoTrim(ValueError):
    """The mean-force model has no (stable) static equilibrium at this speed, MMF and vehicle:
    a property of the inputs, not a failure of the solver."""


def _balance(zp, cfg: Config, curves: MeanForceCurves, dof: int):
    """Heave and pitch generalized-force residuals (N, N m) at paper (z, pitch)."""
    state = paper_state(dof, zp[0], zp[1])
    _, tau = mean_force_model(state, cfg.vehicle, curves, dof)
    tau = tau + gravity_generalized_force(paper_kinematics(state, dof), cfg.vehicle, dof)
    return tau[list(_V_HEAVE_PITCH[dof])]


def trim(cfg: Config, curves: MeanForceCurves, dof: int = 3):
    """Static equilibrium ``(z_eq, pitch_eq)`` (paper: m, down; rad, nose up) of the mean model.

    Starts from the level-body heave balance at the shallowest height where the total lift
    grows past the weight (a force curve peaks and falls again deep in the coil, which gives a
    second, unstable crossing). Raises :class:`NoTrim` (a ValueError) if the springs cannot
    carry the weight within the curves' grid or the trim solve fails.
    """
    veh = cfg.vehicle
    weight = veh.mass * veh.gravity

    def heave(z):  # level body: total levitation + weight
        return 2 * curves.force(np.full(len(veh.scm_x), z)).sum() + weight

    grid = np.array([heave(z) for z in curves.z])
    lift = np.flatnonzero((grid[:-1] > 0) & (grid[1:] <= 0))  # the lowest stable crossing
    if len(lift) == 0:
        raise NoTrim(f"the mean forces cannot carry the weight {weight:.0f} N for a level "
                         f"body within z = [{1e3 * curves.z[0]:g}, {1e3 * curves.z[-1]:g}] mm")
    z0 = scipy.optimize.brentq(heave, curves.z[lift[0]], curves.z[lift[0] + 1], xtol=1e-12)
    try:
        sol = scipy.optimize.root(_balance, [z0, 0.0], args=(cfg, curves, dof), method="hybr",
                                  options={"xtol": 1e-13})
        res = _balance(sol.x, cfg, curves, dof)
    except OutsideGrid as e:  # the pitch balance sends an SCM beyond the curves
        raise NoTrim(f"no trim found near z = {1e3 * z0:.2f} mm: {e}") from None
    if not sol.success or np.max(np.abs(res)) > 1e-8 * weight:
        raise NoTrim(f"no trim found near z = {1e3 * z0:.2f} mm ({sol.message.rstrip('.')})")
    return float(sol.x[0]), float(sol.x[1])


@dataclass(frozen=True)
class Mode:
    """One oscillatory heave-pitch mode (shape normalised as in the module docstring)."""

    eigenvalue: complex
    heave: float
    pitch: float

    @property
    def freq_hz(self) -> float:
        return abs(self.eigenvalue.imag) / (2 * np.pi)

    @property
    def damping_ratio(self) -> float:
        return -self.eigenvalue.real / abs(self.eigenvalue) + 0.0  # no -0.0

    def to_dict(self) -> dict:
        return {"freq_hz": self.freq_hz, "damping_ratio": self.damping_ratio,
                "heave": self.heave, "pitch": self.pitch,
                "eigenvalue_re": self.eigenvalue.real, "eigenvalue_im": self.eigenvalue.imag}


@dataclass(frozen=True)
class ModeTable:
    """Linearised modes of the mean-force model at its trim, sorted by frequency.

    ``modes``: the heave-pitch modes. ``lateral_eigenvalues``: the sway, roll and yaw modes
    of dof=6 (one eigenvalue per pair, by frequency), ``lateral_names`` their names (largest
    share, one to one). ``real_eigenvalues``: non-rigid real eigenvalues, empty
    unless the trim is statically unstable or a mode overdamped.
    """

    dof: int
    z_eq: float
    pitch_eq: float
    modes: tuple[Mode, ...]
    lateral_eigenvalues: tuple[complex, ...]
    real_eigenvalues: tuple[float, ...]
    lateral_names: tuple[str, ...] = ()

    def to_dict(self) -> dict:
        def lam(e, name):
            return {"name": name, "freq_hz": abs(e.imag) / (2 * np.pi),
                    "damping_ratio": -e.real / abs(e) + 0.0,
                    "eigenvalue_re": e.real, "eigenvalue_im": e.imag}

        return {"dof": self.dof, "trim": {"z_eq": self.z_eq, "pitch_eq": self.pitch_eq},
                "modes": [m.to_dict() for m in self.modes],
                "lateral_modes": [lam(e, n) for e, n in zip(self.lateral_eigenvalues,
                                                             self.lateral_names)],
                "real_eigenvalues": list(self.real_eigenvalues)}


def _shape(phi_q, dof, lever):
    """(heave m, pitch rad) of a complex position eigenvector, normalised."""
    iq = _Q_VERTICAL[dof]
    hp = np.array([-phi_q[iq[1]], -phi_q[iq[2]]])  # Drake z, pitch -> paper (frames.py signs)
    share = hp * [1.0, lever]
    big = share[np.argmax(np.abs(share))]
    hp = (hp * abs(big) / big).real  # phase-rotate so the larger share is real and positive
    return hp / np.hypot(hp[0], lever * hp[1])


def _linearized(cfg: Config, curves: MeanForceCurves, dof: int, z_eq: float, pitch_eq: float):
    """Eigenvalues and eigenvectors of A of the mean-force diagram at the trim, and nq."""
    diagram, h = build_mean_force_diagram(cfg, curves, dof)
    context = diagram.CreateDefaultContext()
    set_initial_state(h.plant, h.plant.GetMyMutableContextFromRoot(context), dof, z_eq, pitch_eq)
    lin = Linearize(diagram, context, InputPortSelection.kNoInput, OutputPortSelection.kNoOutput)
    lam, vec = np.linalg.eig(lin.A())
    return lam, vec, h.plant.num_positions()


def _lateral_names(shapes, cfg: Config) -> list:
    """Names (sway, roll, yaw) of lateral position eigenvectors (Drake y_d, roll_d, yaw_d),
    one to one by the largest share (y, b roll, l yaw)."""
    if not shapes:
        return []
    scale = np.array([1.0, cfg.vehicle.scm_y, max(abs(x) for x in cfg.vehicle.scm_x)])
    rows, cols = scipy.optimize.linear_sum_assignment(-np.abs(np.array(shapes)) * scale)
    names = dict(zip(rows, cols))
    return [LATERAL_NAMES[names[k]] for k in range(len(shapes))]


def linearize_modes(cfg: Config, curves: MeanForceCurves, dof: int = 3) -> ModeTable:
    """Linearise the mean-force diagram at :func:`trim` and tabulate its modes.

    The diagram has no input ports (the plant's actuation and spatial-force inputs are optional
    and stay unconnected) and its outputs are not needed: only A is used.

    Parameters
    ----------
    cfg : Config
    curves : MeanForceCurves
        The mean force per SCM against height
        (:func:`maglev_drake.dynamics.mean_levitation.curves_for`); for dof=6 those of
        :func:`maglev_drake.studies.lateral_stability.two_wall_curves` (the walls' lateral force).
    dof : {3, 6}, optional

    Returns
    -------
    ModeTable
        The trim and ``modes`` (``freq_hz``, ``damping_ratio``, shapes), by frequency.

    Examples
    --------
    The paper's quasi-static modes at 14 m/s, 310 kAt (the paper: about 2 and 2.4 Hz):

    >>> from maglev_drake.config import load_config
    >>> from maglev_drake.dynamics.mean_levitation import curves_for
    >>> cfg = load_config()
    >>> [round(m.freq_hz, 2) for m in linearize_modes(cfg, curves_for(cfg, 14.0, 310.0)).modes]
    [2.02, 2.35]
    """
    z_eq, pitch_eq = trim(cfg, curves, dof)
    lam, vec, nq = _linearized(cfg, curves, dof, z_eq, pitch_eq)
    lever = max(abs(x) for x in cfg.vehicle.scm_x)
    modes, lateral, shapes, real = [], [], [], []
    for e, v in zip(lam, vec.T):
        if abs(e) < _RIGID_TOL or e.imag < 0:
            continue
        q = v[:nq]  # translations in m, rotations weighted by the lever arm
        vert = np.linalg.norm(q[list(_Q_VERTICAL[dof])] * [1.0, 1.0, lever])
        lat = np.linalg.norm(q[list(_Q_LATERAL[dof])] * [1.0, lever, lever][:len(_Q_LATERAL[dof])])
        if lat > vert:
            lateral.append(complex(e))
            shapes.append(q[list(_Q_LATERAL[dof])])
        elif e.imag == 0:
            real.append(float(e.real))
        else:
            heave, pitch = _shape(q, dof, lever)
            modes.append(Mode(complex(e), float(heave), float(pitch)))
    modes.sort(key=lambda m: m.freq_hz)
    named = sorted(zip(lateral, _lateral_names(shapes, cfg)), key=lambda p: abs(p[0].imag))
    return ModeTable(dof, z_eq, pitch_eq, tuple(modes), tuple(e for e, _ in named),
                     tuple(sorted(real)), tuple(n for _, n in named))


def suspended_statics(cfg: Config, curves: MeanForceCurves) -> np.ndarray:
    """Trim q of the moving-frame suspended vehicle
    (:class:`maglev_drake.dynamics.suspension.SuspendedVehicle` coordinates, paper) carried by
    the mean-force curves: Q(q) = 0 with F_k = F_k(z_k(q)), from the rigid trim."""
    from maglev_drake.dynamics.suspension import SuspendedVehicle

    sv = SuspendedVehicle(cfg)
    q0 = sv.from_rigid(*trim(cfg, curves, 3))

    def residual(q):
        return sv.residual(q, curves.force(sv.heights(q)))

    try:
        sol = scipy.optimize.root(residual, q0, method="hybr", options={"xtol": 1e-13})
    except OutsideGrid as e:
        raise NoTrim(f"no suspended trim: {e}") from None
    if not sol.success or np.max(np.abs(residual(sol.x))) > 1e-8 * cfg.vehicle.mass * cfg.vehicle.gravity:
        raise NoTrim(f"no suspended trim ({sol.message.rstrip('.')})")
    return sol.x


def _derivatives(diagram, context, plant_context, plant, x):
    """The diagram's time derivatives of the plant state at plant state ``x``."""
    plant.SetPositionsAndVelocities(plant_context, x)
    return diagram.EvalTimeDerivatives(context).get_vector().CopyToVector()


def _drake_trim(diagram, context, h, x0):
    """Plant state of the Drake suspended diagram at rest with zero accelerations (all
    positions but x, which carries no force), from ``x0``."""
    nq = h.plant.num_positions()
    pctx = h.plant.GetMyMutableContextFromRoot(context)

    def accel(q):
        x = x0.copy()
        x[1:nq] = q
        return _derivatives(diagram, context, pctx, h.plant, x)[nq + 1:]

    sol = scipy.optimize.root(accel, x0[1:nq], method="hybr", options={"xtol": 1e-14})
    if np.max(np.abs(accel(sol.x))) > 1e-8:       # m/s^2, rad/s^2: 1e-9 g
        raise NoTrim(f"no trim of the suspended Drake diagram ({sol.message.rstrip('.')})")
    x = x0.copy()
    x[1:nq] = sol.x
    return x


def _fd_jacobian(diagram, context, h, x0, steps):
    """A = d(x_dot)/dx of the diagram at plant state ``x0`` by central differences."""
    pctx = h.plant.GetMyMutableContextFromRoot(context)
    A = np.empty((len(x0), len(x0)))
    for k, step in enumerate(steps):
        e = np.zeros(len(x0))
        e[k] = step
        A[:, k] = (_derivatives(diagram, context, pctx, h.plant, x0 + e)
                   - _derivatives(diagram, context, pctx, h.plant, x0 - e)) / (2 * step)
    return A


def _suspended_names(cfg: Config, h) -> tuple[list, np.ndarray]:
    """Mode names (heave, pitch, bogie_b[, bogie_b_pitch]) and the position indices and
    lever arms whose shares name them."""
    lever = max(abs(x) for x in cfg.vehicle.scm_x)
    names, cols = ["heave", "pitch"], [(1, 1.0), (2, lever)]
    for b, (jz, jp) in enumerate(zip(h.vehicle.bogie_z, h.vehicle.bogie_pitch), 1):
        names.append(f"bogie_{b}")
        cols.append((jz.position_start(), 1.0))
        if jp is not None:
            names.append(f"bogie_{b}_pitch")
            cols.append((jp.position_start(), lever))
    return names, np.array(cols)


def suspended_modes(cfg: Config, curves: MeanForceCurves) -> dict:
    """Modes of the suspended vehicle (``[suspension]``, 3-DOF body) on the mean-force springs.

    The Drake diagram of :func:`maglev_drake.dynamics.suspended_builder.build_suspended_mean_diagram`
    (MultibodyPlant: body, bogie sliders, springs, dampers, gravity; the springs at the SCMs
    on the bogies) about its trim (:func:`_drake_trim`, started from
    :func:`suspended_statics`), A = d(x_dot)/dx by central differences of the diagram's time
    derivatives (steps 1e-7 m or rad, 1e-6 per s: the kinematics are float-only, so no
    AutoDiff ``Linearize``). Returns ``dof``, ``suspended``, ``trim`` (paper ``z_m``,
    ``pitch_rad`` of the body, ``bogie_offsets_m``: slider positions), ``modes`` (``name``,
    ``freq_hz``, ``damping_ratio``, ``eigenvalue_re``, ``eigenvalue_im``; by frequency) and
    ``real_eigenvalues`` (overdamped, non-rigid)."""
    from maglev_drake.dynamics.suspended_builder import build_suspended_mean_diagram

    diagram, h = build_suspended_mean_diagram(cfg, curves)
    context = diagram.CreateDefaultContext()
    nq = h.plant.num_positions()
    x = _drake_trim(diagram, context, h, h.force.kin.plant_state(
        h.vehicle, suspended_statics(cfg, curves)))
    A = _fd_jacobian(diagram, context, h, x, np.r_[np.full(nq, 1e-7), np.full(nq, 1e-6)])
    lam, vec = np.linalg.eig(A)
    names, cols = _suspended_names(cfg, h)
    keep = [k for k in range(len(lam)) if abs(lam[k]) > _RIGID_TOL * 1e3 and lam[k].imag > 0]
    shares = np.abs(vec[cols[:, 0].astype(int)][:, keep]).T * cols[:, 1]
    rows, which = scipy.optimize.linear_sum_assignment(-shares)
    modes = [{"name": names[c], "freq_hz": float(lam[keep[r]].imag / (2 * np.pi)),
              "damping_ratio": float(-lam[keep[r]].real / abs(lam[keep[r]])),
              "eigenvalue_re": float(lam[keep[r]].real), "eigenvalue_im": float(lam[keep[r]].imag)}
             for r, c in zip(rows, which)]
    real = sorted(float(e.real) for e in lam if abs(e.imag) == 0 and abs(e) > 1e-3)
    offsets = [float(x[j.position_start()]) for j in h.vehicle.bogie_z]
    return {"dof": 3, "suspended": True,
            "trim": {"z_m": float(z_paper(x[1])), "pitch_rad": float(pitch_paper(x[2])),
                     "bogie_offsets_m": offsets},
            "modes": sorted(modes, key=lambda m: m["freq_hz"]), "real_eigenvalues": real}


def hand_matrices(cfg: Config, curves: MeanForceCurves):
    """Hand-built (K, M) in q = (x, z, pitch), paper convention, at the dof=3 trim."""
    veh = cfg.vehicle
    m, jyy, c, g = veh.mass, veh.inertia[1], veh.cg_z, veh.gravity
    x = np.asarray(veh.scm_x)
    z_eq, p = trim(cfg, curves, 3)
    zi = z_eq - x * np.sin(p)
    k, f = curves.stiffness(zi), curves.force(zi)
    cp, sp = np.cos(p), np.sin(p)
    kzz = 2 * k.sum()
    kzg = -2 * cp * (k * x).sum()
    kgg = 2 * cp**2 * (k * x**2).sum() - 2 * sp * (x * f).sum() + m * g * c * cp
    K = np.array([[0.0, 0.0, 0.0], [0.0, kzz, kzg], [0.0, kzg, kgg]])
    M = np.array([[m, 0.0, m * c * cp], [0.0, m, -m * c * sp],
                  [m * c * cp, -m * c * sp, jyy + m * c**2]])
    return K, M


def hand_modes(cfg: Config, curves: MeanForceCurves) -> np.ndarray:
    """Heave-pitch natural frequencies (Hz, ascending) from :func:`hand_matrices`.

    Raises :class:`NoTrim` if a non-rigid root is not positive (statically unstable trim).
    """
    w2 = np.sort(scipy.linalg.eigvals(*hand_matrices(cfg, curves)).real)
    w2 = np.delete(w2, np.argmin(np.abs(w2)))  # the free x
    if np.any(w2 <= 0):
        raise NoTrim(f"statically unstable trim: w^2 = {w2}")
    return np.sqrt(w2) / (2 * np.pi)
